"""What rendering from Python costs over the CLI: the lecture scene at 1080p (its own
settings: 4 samples per pixel, depth 8), CLI and Python runs alternating.

    cargo build --release
    python python/benchmarks/overhead.py [--runs 6] [--cli target/release/whitted]

Two figures per run:
- render: the CLI's own "in X s" (the renderer's time, as it prints it) against the time
  around `scene.render()` in Python (the scene build, the polling thread, the copy into
  the image);
- process: the whole `whitted render` command against the whole Python program (the
  interpreter, numpy and the module imported, the scene read, rendered and saved), in
  wall-clock seconds and in CPU seconds (user + system, all threads), which a busy
  machine disturbs less than wall-clock time.
Both write the same PFM file, which is checked.
"""

import argparse
import pathlib
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[2]

PY = """
import sys, time
t0 = time.perf_counter()
import whitted
scene = whitted.Scene.load(sys.argv[1])
t1 = time.perf_counter()
image = scene.render()
t2 = time.perf_counter()
image.save(sys.argv[2])
print(t2 - t1, image.stats["seconds"])
"""


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--runs", type=int, default=6)
    p.add_argument("--cli", default=str(ROOT / "target" / "release" / "whitted"))
    p.add_argument("--scene", default=str(ROOT / "scenes" / "lecture.toml"))
    args = p.parse_args()
    tmp = pathlib.Path(tempfile.mkdtemp())
    rows = []

    def cpu():
        r = resource.getrusage(resource.RUSAGE_CHILDREN)
        return r.ru_utime + r.ru_stime

    def run_cli():
        c, t = cpu(), time.perf_counter()
        done = subprocess.run(
            [args.cli, "render", args.scene, "-o", tmp / "cli.pfm"],
            capture_output=True, text=True, check=True,
        )
        wall, used = time.perf_counter() - t, cpu() - c
        return float(re.search(r" in ([0-9.]+) s", done.stderr).group(1)), wall, used

    def run_python():
        c, t = cpu(), time.perf_counter()
        out = subprocess.run(
            [sys.executable, "-c", PY, args.scene, tmp / "py.pfm"],
            capture_output=True, text=True, check=True,
        )
        wall, used = time.perf_counter() - t, cpu() - c
        render, inner = map(float, out.stdout.split())
        return render, inner, wall, used

    for run in range(args.runs):
        # Alternate which goes first, so that neither always follows the other.
        if run % 2 == 0:
            cli_render, cli_process, cli_cpu = run_cli()
            py_render, py_inner, py_process, py_cpu = run_python()
        else:
            py_render, py_inner, py_process, py_cpu = run_python()
            cli_render, cli_process, cli_cpu = run_cli()
        same = (tmp / "cli.pfm").read_bytes() == (tmp / "py.pfm").read_bytes()
        rows.append((cli_render, py_render, cli_process, py_process, cli_cpu, py_cpu))
        print(
            f"run {run + 1}: render CLI {cli_render:.3f} s, Python {py_render:.3f} s "
            f"(renderer {py_inner:.3f} s); process CLI {cli_process:.3f} s, "
            f"Python {py_process:.3f} s; CPU CLI {cli_cpu:.2f} s, Python {py_cpu:.2f} s; "
            f"same pixels: {same}"
        )
        if not same:
            return 1
    med = [statistics.median(c) for c in zip(*rows)]
    print(
        f"median: render Python/CLI = {med[1] / med[0]:.4f} ({med[1]:.3f} / {med[0]:.3f} s); "
        f"process Python/CLI = {med[3] / med[2]:.4f} ({med[3]:.3f} / {med[2]:.3f} s); "
        f"CPU Python/CLI = {med[5] / med[4]:.4f} ({med[5]:.2f} / {med[4]:.2f} s)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
