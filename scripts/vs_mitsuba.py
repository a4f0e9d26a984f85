#!/usr/bin/env python3
"""A mesh on a floor under one point light, 1 sample a pixel: whitted's render time
against Mitsuba 3's on the same rays (one camera ray and one shadow ray a pixel).

    vs_mitsuba.py WHITTED MESH.ply [--size 1920x1080] [--rounds 3] [--variant llvm_ad_rgb]
    vs_mitsuba.py --terrain OUT.ply [--grid 256]     # writes a heightfield mesh

Both renderers get the same camera (framing the mesh's bounds), the same diffuse mesh,
the same floor under it and the same point light. Mitsuba runs the `direct` integrator
with emitter_samples=1 and bsdf_samples=0 (a camera ray, then one shadow ray towards
the light per hit), after one untimed render that compiles its kernels; whitted runs
`whitted render SCENE.toml` and reports its render time ("in X s", the scene built
before it, as Mitsuba's scene is loaded before its timer). The rounds alternate between
the two; the medians give the ratio. Needs `pip install mitsuba numpy`; the LLVM
variants need Debian's `libllvm19` (see scripts/vs_mitsuba.sh).
"""
import argparse
import os
import re
import statistics
import struct
import subprocess
import sys
import tempfile
import time


def read_ply_bounds(path):
    """The bounds of a binary little-endian PLY's float x y z vertices (what meshes.py
    and --terrain write)."""
    with open(path, "rb") as f:
        header = []
        while True:
            line = f.readline()
            if not line:
                raise SystemExit(f"{path}: no end_header")
            line = line.decode("ascii", "replace").strip()
            header.append(line)
            if line == "end_header":
                break
        nv, props, in_vertex = 0, [], False
        for h in header:
            w = h.split()
            if w[:2] == ["element", "vertex"]:
                nv, in_vertex = int(w[2]), True
            elif w[:1] == ["element"]:
                in_vertex = False
            elif w[:1] == ["property"] and in_vertex:
                props.append(w[1])
        if "binary_little_endian" not in " ".join(header):
            raise SystemExit(f"{path}: only binary little-endian PLY is read here")
        sizes = {"float": 4, "float32": 4, "double": 8, "uchar": 1, "int": 4, "uint": 4}
        stride = sum(sizes[p] for p in props)
        data = f.read(nv * stride)
    lo = [float("inf")] * 3
    hi = [float("-inf")] * 3
    for k in range(nv):
        x, y, z = struct.unpack_from("<fff", data, k * stride)
        for a, v in enumerate((x, y, z)):
            lo[a] = min(lo[a], v)
            hi[a] = max(hi[a], v)
    return lo, hi


def write_terrain(path, grid):
    """A fractal heightfield of grid x grid vertices (2 (grid-1)^2 triangles) as PLY."""
    import math
    import random

    rnd = random.Random(7)
    waves = [(rnd.uniform(0.5, 8.0), rnd.uniform(0, 6.3), rnd.uniform(0, 6.3), rnd.uniform(-1, 1))
             for _ in range(24)]
    size = 20.0
    verts = []
    for j in range(grid):
        for i in range(grid):
            x = (i / (grid - 1) - 0.5) * size
            z = (j / (grid - 1) - 0.5) * size
            h = 0.0
            for f, px, pz, d in waves:
                h += math.sin(f * x / size * 6.3 + px) * math.cos(f * (z + d * x) / size * 6.3 + pz) / f
            verts.append((x, 1.2 * h + 1.5, z))
    faces = []
    for j in range(grid - 1):
        for i in range(grid - 1):
            a = j * grid + i
            b, c, d = a + 1, a + grid, a + grid + 1
            faces.append((a, c, b))
            faces.append((b, c, d))
    with open(path, "wb") as f:
        f.write((f"ply\nformat binary_little_endian 1.0\nelement vertex {len(verts)}\n"
                 "property float x\nproperty float y\nproperty float z\n"
                 f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n").encode())
        for v in verts:
            f.write(struct.pack("<fff", *v))
        for t in faces:
            f.write(struct.pack("<Biii", 3, *t))
    print(f"{path}: terrain, {len(verts)} vertices, {len(faces)} triangles")


def setup(lo, hi, width, height):
    """Camera, light and floor for a mesh with bounds lo..hi."""
    c = [(a + b) / 2 for a, b in zip(lo, hi)]
    ext = [b - a for a, b in zip(lo, hi)]
    r = max(ext) * 0.75
    fov = 40.0
    eye = [c[0] + 0.3 * r, c[1] + 0.9 * r, c[2] - 2.2 * r]
    light = [c[0] - 1.5 * r, c[1] + 3.0 * r, c[2] - 2.0 * r]
    floor_y = lo[1]
    return dict(center=c, eye=eye, light=light, fov=fov, floor_y=floor_y, radius=r,
                width=width, height=height)


def whitted_toml(mesh, s, intensity):
    v = lambda p: "[" + ", ".join(f"{x:.6f}" for x in p) + "]"
    return f"""# written by scripts/vs_mitsuba.py
[render]
width = {s['width']}
height = {s['height']}
samples = 1
max_depth = 1
background = [0.0, 0.0, 0.0]

[camera]
position = {v(s['eye'])}
look_at = {v(s['center'])}
fov = {s['fov']}

[materials.mesh]
color = [0.7, 0.7, 0.7]
ambient = 0.0
diffuse = 1.0
specular = 0.0

[materials.floor]
color = [0.5, 0.5, 0.5]
ambient = 0.0
diffuse = 1.0
specular = 0.0

[[lights]]
type = "point"
position = {v(s['light'])}
color = [{intensity}, {intensity}, {intensity}]

[[objects]]
type = "plane"
point = [0.0, {s['floor_y']:.6f}, 0.0]
normal = [0.0, 1.0, 0.0]
material = "floor"

[[objects]]
type = "mesh"
file = "{os.path.abspath(mesh)}"
material = "mesh"
"""


def mitsuba_scene(mi, mesh, s):
    # Mitsuba's point light falls off as 1/d^2, whitted's does not: as bright at the mesh.
    power = sum((a - b) ** 2 for a, b in zip(s["center"], s["light"]))
    fr = s["radius"] * 40
    fy = s["floor_y"]
    return {
        "type": "scene",
        "integrator": {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0},
        "sensor": {
            "type": "perspective",
            "fov": s["fov"],
            "fov_axis": "y",
            "to_world": mi.ScalarTransform4f().look_at(origin=s["eye"], target=s["center"], up=[0, 1, 0]),
            "film": {"type": "hdrfilm", "width": s["width"], "height": s["height"],
                     "rfilter": {"type": "box"}},
            "sampler": {"type": "independent", "sample_count": 1},
        },
        "light": {"type": "point", "position": s["light"],
                  "intensity": {"type": "rgb", "value": [power] * 3}},
        "mesh": {"type": "ply", "filename": os.path.abspath(mesh),
                 "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.7, 0.7, 0.7]}}},
        "floor": {"type": "rectangle",
                  "to_world": mi.ScalarTransform4f().translate([s["center"][0], fy, s["center"][2]])
                  @ mi.ScalarTransform4f().rotate([1, 0, 0], -90) @ mi.ScalarTransform4f().scale(fr),
                  "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.5, 0.5, 0.5]}}},
    }


def whitted_time(cmd, toml, mesh, out):
    allow = ["--allow-path", os.path.dirname(os.path.abspath(mesh))]
    p = subprocess.run(cmd + ["render", toml, "-o", out] + allow, capture_output=True, text=True)
    if p.returncode != 0:
        raise SystemExit(f"whitted failed ({p.returncode}):\n{p.stderr}")
    m = re.search(r"rendered .* in ([0-9.]+) s", p.stderr)
    if not m:
        raise SystemExit(f"no render time in whitted's output:\n{p.stderr}")
    rays = re.search(r"rays: ([0-9.]+)M primary, ([0-9.]+)M shadow", p.stderr)
    path = re.search(r"accel \S+, (.*?) in [0-9.]+ s", p.stderr)
    return float(m.group(1)), (rays.groups() if rays else None), (path.group(1) if path else "?")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("whitted", nargs="?")
    ap.add_argument("mesh", nargs="?")
    ap.add_argument("--size", default="1920x1080")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--terrain", metavar="OUT.ply")
    ap.add_argument("--grid", type=int, default=256)
    a = ap.parse_args()
    if a.terrain:
        write_terrain(a.terrain, a.grid)
        return 0
    if not (a.whitted and a.mesh):
        ap.error("WHITTED and MESH are needed (or --terrain OUT.ply)")
    try:
        import mitsuba as mi
        import drjit as dr
    except ImportError as e:
        raise SystemExit(f"vs_mitsuba: {e}: pip install mitsuba numpy (see scripts/vs_mitsuba.sh)")
    try:
        mi.set_variant(a.variant)
    except Exception as e:  # noqa: BLE001 - mitsuba raises plain exceptions
        raise SystemExit(f"vs_mitsuba: variant {a.variant}: {e} (the llvm variants need libllvm19)")
    width, height = (int(x) for x in a.size.lower().split("x"))
    lo, hi = read_ply_bounds(a.mesh)
    s = setup(lo, hi, width, height)
    with tempfile.TemporaryDirectory() as tmp:
        toml = os.path.join(tmp, "scene.toml")
        with open(toml, "w") as f:
            f.write(whitted_toml(a.mesh, s, 1.0))
        scene = mitsuba_scene(mi, a.mesh, s)
        t0 = time.perf_counter()
        ms = mi.load_dict(scene)
        load_s = time.perf_counter() - t0
        img = mi.render(ms, spp=1)  # compiles the kernels: not timed
        dr.eval(img)
        dr.sync_thread()
        cmd = a.whitted.split()
        wt, mt = [], []
        info = None
        for r in range(a.rounds):
            t, rays, path = whitted_time(cmd, toml, a.mesh, os.path.join(tmp, "w.png"))
            wt.append(t)
            info = (rays, path)
            t0 = time.perf_counter()
            img = mi.render(ms, spp=1, seed=r + 1)
            dr.eval(img)
            dr.sync_thread()
            mt.append(time.perf_counter() - t0)
            print(f"round {r + 1}: whitted {t:.3f} s, mitsuba {mt[-1]:.3f} s", file=sys.stderr)
    w, m = statistics.median(wt), statistics.median(mt)
    rays, path = info
    print(f"vs_mitsuba: {a.mesh}, {width}x{height}, 1 spp, one point light; mitsuba {mi.__version__} {a.variant} "
          f"(direct, emitter_samples 1, bsdf_samples 0; scene load {load_s:.2f} s), whitted: {path}"
          + (f", {rays[0]}M primary + {rays[1]}M shadow rays" if rays else ""))
    print(f"render time, median of {a.rounds}: whitted {w:.3f} s (rounds {', '.join(f'{x:.3f}' for x in wt)}), "
          f"mitsuba {m:.3f} s (rounds {', '.join(f'{x:.3f}' for x in mt)})")
    print(f"ratio: whitted is {m / w:.2f}x as fast as mitsuba (> 1: faster)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
