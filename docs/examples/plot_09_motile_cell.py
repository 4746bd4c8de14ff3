"""
A keratocyte-like motile cell
=============================

The built-in ``motile-cell`` scene: a smooth closed outline through 15 points
(``shape = "outline"``), a transverse arc 0.08 behind the leading edge (a fiber along part of
the outline, ``boundary = { from, to, offset }``, followed counter-clockwise from the boundary
point nearest ``from`` to the one nearest ``to``) and a straight fiber along the long axis, both
with adhered ends, and a myosin spot between them.
"""

import tomllib

import matplotlib.pyplot as plt
import numpy as np

import femfib
from femfib.tools.plots import fiber_colours

scene = tomllib.loads(femfib.builtin_scenes()["motile-cell"].read_text())
scene["time"].update(end=0.5, save_every=0.1)
scene["solver"].update(mesh_size=0.07, fiber_mesh_size=0.035)
run = femfib.simulate(femfib.load_scene(scene), out=None, progress=False)

# %%
# Flow and fibers at the end. The velocity is sampled on a grid over the cell's bounding box in
# one call; ``outside=np.nan`` gives NaN where the grid leaves the cell (``quiver`` skips those).
# ``fiber_colours`` gives each fiber the colour femfib's own pictures draw it in.
g = np.linspace(0.0, 1.0, 26)
P = np.array([(x, y) for y in g for x in g])
U = run.velocity(P, outside=np.nan)
colours = fiber_colours(run)
outline = np.array(scene["domain"]["points"] + scene["domain"]["points"][:1])

fig, ax = plt.subplots(figsize=(6.5, 5.5))
ax.plot(outline[:, 0], outline[:, 1], "k.", ms=4, label="outline's control points")
ax.quiver(P[:, 0], P[:, 1], U[:, 0], U[:, 1], np.hypot(U[:, 0], U[:, 1]), cmap="viridis")
for name, X in run.fibers.items():
    ax.plot(X[0, :, 0], X[0, :, 1], ":", color="0.5")
    ax.plot(X[-1, :, 0], X[-1, :, 1], "-", lw=2.5, color=colours[name], label=name)
ax.set_aspect("equal")
ax.legend(fontsize=8)
ax.set_title(f"t = {run.series['time'][-1]:g}")

# %%
# Far from the fibers the network flows more slowly than next to them: ``network_speed`` is the
# largest speed farther than 4 local mesh spacings from every fiber, ``fiber_speed`` the largest
# node speed (here the fastest point is a fiber node, so max_speed and fiber_speed coincide).
fig, ax = plt.subplots(figsize=(6, 3.5))
for col, style, lw in (("max_speed", "o-", 4), ("fiber_speed", "x--", 1.5), ("network_speed", "s-", 1.5)):
    ax.plot(run.series["time"], run.series[col], style, lw=lw, label=col)  # the widest first: all visible
ax.set_xlabel("time")
ax.legend()
fig.tight_layout()
