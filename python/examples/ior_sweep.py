"""Sweep the glass sphere's index of refraction in the lecture scene and follow one pixel.

    python python/examples/ior_sweep.py                 # prints the table
    python python/examples/ior_sweep.py --plot sweep.png  # and plots it (needs matplotlib)

The pixel is on the glass sphere as the camera sees it (found with the object-id AOV),
halfway from its middle to its lower edge. At an index of 1 the sphere bends nothing and
the pixel shows the floor straight behind it; as the index grows, the ray through the
pixel bends further and meets other squares of the checkered floor.
"""

import argparse
import pathlib
import sys

import numpy as np

import whitted

ROOT = pathlib.Path(__file__).resolve().parents[2]


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scene", default=str(ROOT / "scenes" / "lecture.toml"))
    p.add_argument("--width", type=int, default=320)
    p.add_argument("--height", type=int, default=180)
    p.add_argument("--samples", type=int, default=1)
    p.add_argument("--from", dest="lo", type=float, default=1.0)
    p.add_argument("--to", dest="hi", type=float, default=2.4)
    p.add_argument("--steps", type=int, default=15)
    p.add_argument("--plot", metavar="IMAGE", help="also plot the sweep (matplotlib)")
    args = p.parse_args()

    scene = whitted.Scene.load(args.scene)
    size = dict(width=args.width, height=args.height)
    glass = scene.materials["glass"]
    ball = next(o for o in scene.objects if o.material == "glass")

    # A pixel under the sphere: among those whose primary ray hits it, the column of
    # their middle, halfway down from the middle to the sphere's lowest pixel.
    ids = scene.aov("object-id", **size)[..., 0]
    ys, xs = np.nonzero(ids == ball.index)
    x = int(round(xs.mean()))
    y = int(round((ys.mean() + ys.max()) / 2))
    print(f"glass sphere (object {ball.index}) seen around pixel ({x}, {y})")

    iors = np.linspace(args.lo, args.hi, args.steps)
    values = []
    print(" ior     red    green   blue   (linear)")
    for ior in iors:
        glass.ior = float(ior)
        rgb = scene.render(samples=args.samples, **size).array[y, x]
        values.append(rgb.copy())
        print(f"{ior:5.2f}  {rgb[0]:.4f}  {rgb[1]:.4f}  {rgb[2]:.4f}")
    values = np.array(values)

    if args.plot:
        try:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
        except ImportError:
            print("matplotlib is not installed: pip install matplotlib", file=sys.stderr)
            return 1
        fig, ax = plt.subplots(figsize=(6, 3.5))
        for k, c in enumerate("rgb"):
            ax.plot(iors, values[:, k], color=c, marker="o", ms=3, label="RGB"[k])
        ax.set_xlabel("index of refraction of the glass sphere")
        ax.set_ylabel(f"pixel ({x}, {y}), linear")
        ax.legend()
        fig.tight_layout()
        fig.savefig(args.plot, dpi=120)
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
