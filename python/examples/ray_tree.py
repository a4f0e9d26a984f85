# %% [markdown]
# # The ray tree of one pixel
#
# A walk through the lecture's recursion `I = I_Phong + k_s·I_r + k_t·I_t` for one real
# pixel of the lecture scene. The cells (`# %%`) run one by one in Jupyter (through
# jupytext) or VS Code, or all at once as a script:
#
#     python python/examples/ray_tree.py

# %%
import pathlib

import numpy as np

import whitted

try:
    ROOT = pathlib.Path(__file__).resolve().parents[2]
except NameError:  # in a notebook, run from python/examples/
    ROOT = pathlib.Path.cwd().resolve().parents[1]
scene = whitted.Scene.load(ROOT / "scenes" / "lecture.toml")
W, H = 320, 180
image = scene.render(width=W, height=H, samples=1)
image  # in Jupyter, the image shows here (sRGB)

# %% [markdown]
# Pick a pixel on the glass sphere: the object-id AOV says which object each pixel's
# primary ray hits.

# %%
ids = scene.aov("object-id", width=W, height=H)[..., 0]
glass = next(o for o in scene.objects if o.material == "glass")
ys, xs = np.nonzero(ids == glass.index)
x, y = int(xs.mean()), int(ys.mean())
print(f"pixel ({x}, {y}) sees object {glass.index} ({glass.type}, material {glass.material})")

# %% [markdown]
# `explain` traces that pixel's centre sample through the renderer's own integrator and
# returns every ray as plain dicts (the schema of docs/explain.md).

# %%
tree = scene.explain(x, y, width=W, height=H)
root = tree["tree"]
print("pixel colour (linear RGB):", tree["color"])
print("rays it cost:", tree["stats"])

# %% [markdown]
# Each node holds its Phong term (ambient plus the lights it sees) and its children,
# weighted by `k_s` (reflected) or `k_t` (refracted). Walk the tree:

# %%
def show(node, indent=""):
    hit = node["hit"]
    what = "miss (background)" if hit is None else (
        f"{hit['shape']} #{hit['object']} at t={hit['t']:.3f}, "
        f"{'entering' if hit['entering'] else 'leaving'} (n {hit['ior_from']} -> {hit['ior_to']})"
    )
    print(f"{indent}{node['kind']} (depth {node['depth']}, weight {node['weight']:.3f}): {what}")
    for light in node["lights"]:
        print(f"{indent}  light {light['light']}: {light['verdict']}")
    print(f"{indent}  I_Phong = {np.round(node['phong'], 4)}, total = {np.round(node['total'], 4)}")
    for child in node["children"]:
        show(child, indent + "    ")
    for cut in node["cut_off"]:
        print(f"{indent}    {cut['kind']} cut off by max_depth (weight {cut['weight']:.3f})")


show(root)

# %% [markdown]
# The tree recomposes the pixel: the root's total is `I_Phong` plus each child's
# contribution (`weight × total`), and it is, bit for bit, the pixel the renderer wrote.

# %%
recomposed = np.float32(root["phong"])
for child in root["children"]:
    recomposed = recomposed + np.float32(child["contribution"])
print("I_Phong + sum of contributions:", recomposed)
print("root total:                    ", np.float32(root["total"]))
print("the rendered pixel:            ", image.array[y, x])
assert np.array_equal(np.float32(tree["color"]), image.array[y, x])

# %% [markdown]
# How deep does the tree go, and how many rays of each kind?

# %%
def walk(node):
    yield node
    for child in node["children"]:
        yield from walk(child)


nodes = list(walk(root))
kinds = {}
for n in nodes:
    kinds[n["kind"]] = kinds.get(n["kind"], 0) + 1
print(f"{len(nodes)} traced rays, deepest at depth {max(n['depth'] for n in nodes)}:", kinds)
