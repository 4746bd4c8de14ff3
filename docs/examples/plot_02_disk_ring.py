"""
A disk cell with a closed cortical ring
=======================================

The built-in ``disk-ring`` scene: a disk of radius 0.45 with a closed fiber 0.04 inside its edge
(``boundary = { offset = 0.04 }``: no ``from``/``to``, so the fiber runs along the whole outline
and is closed) and a central myosin spot. The ring's rest length is its initial length; the
contracting network drags it inward while it pulls on the network in turn.
"""

import tomllib

import matplotlib.pyplot as plt
import numpy as np

import femfib
from femfib.tools.plots import fiber_colours

scene = tomllib.loads(femfib.builtin_scenes()["disk-ring"].read_text())
scene["time"].update(end=0.5, save_every=0.1)
scene["solver"].update(mesh_size=0.07, fiber_mesh_size=0.035)
run = femfib.simulate(femfib.load_scene(scene), out=None, progress=False)


def velocity_on_grid(run, n=19, lo=0.0, hi=1.0):
    """Velocity on an n × n grid over the cell's bounding box: NaN outside the cell."""
    g = np.linspace(lo, hi, n)
    P = np.array([(x, y) for y in g for x in g])
    return P, run.velocity(P, outside=np.nan)


# %%
# The ring at the start and at the end, over the flow of the last frame.
P, U = velocity_on_grid(run)  # quiver draws no arrow where U is NaN
ring = run.fibers["ring"]
colour = fiber_colours(run)["ring"]  # the ring's colour in every femfib picture
fig, ax = plt.subplots(figsize=(5.5, 5.5))
ax.add_patch(plt.Circle((0.5, 0.5), 0.45, fill=False, color="0.3"))
ax.quiver(P[:, 0], P[:, 1], U[:, 0], U[:, 1], color="tab:cyan")
for k, style in ((0, ":"), (-1, "-")):
    X = np.vstack([ring[k], ring[k][:1]])  # close the polyline
    ax.plot(X[:, 0], X[:, 1], style, color=colour, lw=2)
ax.set_aspect("equal")
ax.set_title(f"ring at t = 0 (dotted) and t = {run.series['time'][-1]:g}; flow")

# %%
# The ring's length and the bound myosin's peak over time: the spot compacts as the network
# carries the myosin inward.
fig, ax = plt.subplots(1, 2, figsize=(9, 3.5))
ax[0].plot(run.series["time"], run.series["length:ring"], "o-", color=colour)
ax[0].set_ylabel("ring length")
ax[1].plot(run.series["time"], run.series["max_bound_myosin"], "o-", color="k")
ax[1].set_ylabel("max bound myosin")
for a in ax:
    a.set_xlabel("time")
fig.tight_layout()
