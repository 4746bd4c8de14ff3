"""
From a segmented image to a simulated cell
==========================================

The route from a microscopy mask to a scene: look at the image, decide the pixel size (scene
units per pixel) and the origin, trace it (``domain.shape = "mask"``), and put fibers along the
traced outline. Pixel (row r, column c) of an H-row image covers
``x0 + s·[c, c+1] × y0 + s·[H−1−r, H−r]``, so row 0 is the top of the picture. On the command
line ``femfib mask IMAGE --pixel-size s --out preview.png`` draws the trace over the image first.

This example uses the sample mask shipped with femfib (``meshes/sample_cell_mask.py`` draws it), at
a different scale from the ``mask-cell`` scene: the image spans 1.2 units instead of 1, and the
cell has two open fibers, one along each flank, and a uniform myosin start.
"""

import warnings

import matplotlib.pyplot as plt
import numpy as np

import femfib
from femfib.tools.plots import fiber_colours

image = femfib.builtin_scenes()["mask-cell"].parent / "sample-cell-mask.png"
pixels = plt.imread(image)
H, W = pixels.shape[:2]
s, x0, y0 = 1.2 / W, -0.1, -0.1

fig, ax = plt.subplots(figsize=(5, 5))
ax.imshow(pixels, cmap="gray", extent=[x0, x0 + s * W, y0, y0 + s * H])
ax.set_title(f"{image.name}: {W} × {H} pixels, s = {s:.4g}")

# %%
# The scene, as a dict (the same keys as a TOML file). The fibers' ``boundary`` tables follow the
# traced outline counter-clockwise between the outline points nearest ``from`` and ``to``.
scene = {
    "name": "traced-cell",
    "domain": {"shape": "mask", "file": str(image), "pixel_size": s, "origin": [x0, y0], "threshold": 0.5},
    "network": {"mu": 0.6, "lam": 0.4, "zeta": 1.0},
    "myosin": {
        "alpha": 0.5623,
        "beta": 0.5623,
        "d0": 0.00178,
        "bound": [{"uniform": {"amplitude": 0.5}}],
        "free": [{"gaussian": {"center": [0.5, 0.5], "width": 0.15, "amplitude": 1.0}}],
    },
    "fiber": [
        {
            "name": "lower",
            "boundary": {"from": [0.2, 0.3], "to": [0.8, 0.3], "offset": 0.04},
            "n_points": 30,
            "KE": 2.0,
            "xi": 0.018,
            "Fs": 0.5,
            "adhesion": {"k": 100.0, "nodes": "ends"},
        },
        {
            "name": "upper",
            "boundary": {"from": [0.8, 0.7], "to": [0.2, 0.7], "offset": 0.04},
            "n_points": 30,
            "KE": 2.0,
            "xi": 0.018,
            "Fs": 0.5,
            "adhesion": {"k": 100.0, "nodes": "ends"},
        },
    ],
    "time": {"dt": 5e-3, "end": 0.3, "save_every": 0.05},
    "solver": {
        "method": "fem",
        "mesh_size": 0.08,
        "fiber_mesh_size": 0.04,
        "coupling": "implicit",
        "stiff_forces": "implicit",
    },
}
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    run = femfib.simulate(femfib.load_scene(scene), out=None, progress=False)
for w in caught:
    print(f"{w.category.__name__}: {w.message}")

# %%
# The fibers over the image, and the flow at the end.
g = np.linspace(-0.05, 1.05, 24)
P = np.array([(x, y) for y in g for x in g])
U = run.velocity(P, outside=np.nan)  # NaN outside the traced cell: no arrow there
colours = fiber_colours(run)
fig, ax = plt.subplots(figsize=(5.5, 5.5))
ax.imshow(pixels, cmap="gray", alpha=0.35, extent=[x0, x0 + s * W, y0, y0 + s * H])
ax.quiver(P[:, 0], P[:, 1], U[:, 0], U[:, 1], color="tab:cyan")
for name, X in run.fibers.items():
    ax.plot(X[-1, :, 0], X[-1, :, 1], "-", lw=2.5, color=colours[name], label=name)
ax.legend(fontsize=8)
ax.set_title(f"t = {run.series['time'][-1]:g}")
