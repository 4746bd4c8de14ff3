"""
The default scene: a cell with four peripheral fibers
=====================================================

``femfib run`` with no argument runs this scene: a cell pinned at four adhesion corners, its
concave edges lined by four contractile stress fibers 0.05 inside the outline, the bulk network
contracting around a central bound-myosin spot. Finite elements (P2 velocity on a gmsh mesh graded
toward the fibers) with the implicit fiber–network coupling.

Here the scene is read from its TOML file into a dict, coarsened and shortened, and run in memory
(``out=None``): the result is a :class:`~femfib.Run` with the series, the fibers and the
velocity field.
"""

import tomllib

import matplotlib.pyplot as plt
import numpy as np

import femfib
from femfib.tools import plots

scene = tomllib.loads(femfib.builtin_scenes()["default"].read_text())
scene["time"]["end"] = 0.5  # the shipped scene runs to t = 1
scene["solver"]["mesh_size"] = 0.07
scene["solver"]["fiber_mesh_size"] = 0.035
run = femfib.simulate(femfib.load_scene(scene), out=None, progress=False)
print(run)

# %%
# The picture ``femfib run`` writes as ``overview.png``: the last frame (bound myosin, flow
# arrows, the outline and the fibers) beside the time series. ``plots.overview(run, path)`` writes
# it; without a path it returns the matplotlib figure.
fig = plots.overview(run)

# %%
# The same run as data: each fiber's nodes over the saved frames (frames × nodes × 2), and the
# series columns as arrays, each fiber in the colour of femfib's pictures (``plots.fiber_colours``).
# The fibers' ends are adhered, so they bow inward as they contract. The cell is symmetric, so the
# four lengths are one curve: drawn widest first, each stays visible.
colours = plots.fiber_colours(run)
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4.5))
for i, (name, X) in enumerate(run.fibers.items()):
    ax1.plot(X[0, :, 0], X[0, :, 1], ":", color="0.6")
    ax1.plot(X[-1, :, 0], X[-1, :, 1], "-", lw=2, color=colours[name], label=name)
    ax2.plot(run.series["time"], run.series[f"length:{name}"], color=colours[name], lw=7 - 1.6 * i, label=name)
ax1.set_aspect("equal")
ax1.set_title("fibers at t = 0 (dotted) and at the end")
ax1.legend(fontsize=8)
ax2.set_xlabel("time")
ax2.set_ylabel("fiber length")
ax2.legend(fontsize=8)
fig.tight_layout()

# %%
# The network velocity can be sampled anywhere inside the cell; here along the diagonal.
s = np.linspace(0.2, 0.8, 41)
u = run.velocity(np.column_stack([s, s]))
fig, ax = plt.subplots(figsize=(6, 3.5))
ax.plot(s, (u[:, 0] + u[:, 1]) / np.sqrt(2))
ax.axhline(0, color="k", lw=0.5)
ax.set_xlabel("x = y along the diagonal")
ax.set_ylabel("velocity along the diagonal")
ax.set_title("inflow toward the spot at (0.5, 0.5)")
fig.tight_layout()
