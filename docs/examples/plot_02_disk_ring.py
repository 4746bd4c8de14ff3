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

scene = tomllib.loads(femfib.builtin_scenes()["disk-ring"].read_text())
scene["time"].update(end=0.5, save_every=0.1)
scene["solver"].update(mesh_size=0.07, fiber_mesh_size=0.035)
run = femfib.simulate(femfib.load_scene(scene), out=None, progress=False)


def velocity_inside(run, n=19, lo=0.0, hi=1.0):
    """Velocity on an n × n grid, keeping the points that lie inside the mesh."""
    g = np.linspace(lo, hi, n)
    pts, vel = [], []
    for p in np.array([(x, y) for y in g for x in g]):
        try:
            vel.append(run.velocity(p)[0])
            pts.append(p)
        except ValueError:  # outside the cell
            pass
    return np.array(pts), np.array(vel)


# %%
# The ring at the start and at the end, over the flow of the last frame.
P, U = velocity_inside(run)
ring = run.fibers["ring"]
fig, ax = plt.subplots(figsize=(5.5, 5.5))
ax.add_patch(plt.Circle((0.5, 0.5), 0.45, fill=False, color="0.3"))
ax.quiver(P[:, 0], P[:, 1], U[:, 0], U[:, 1], color="tab:cyan")
for k, style in ((0, ":"), (-1, "-")):
    X = np.vstack([ring[k], ring[k][:1]])  # close the polyline
    ax.plot(X[:, 0], X[:, 1], style, color="tab:orange", lw=2)
ax.set_aspect("equal")
ax.set_title(f"ring at t = 0 (dotted) and t = {run.series['time'][-1]:g}; flow")

# %%
# The ring's length and the bound myosin's peak over time: the spot compacts as the network
# carries the myosin inward.
fig, ax = plt.subplots(1, 2, figsize=(9, 3.5))
ax[0].plot(run.series["time"], run.series["length:ring"], "o-")
ax[0].set_ylabel("ring length")
ax[1].plot(run.series["time"], run.series["max_bound_myosin"], "o-", color="tab:red")
ax[1].set_ylabel("max bound myosin")
for a in ax:
    a.set_xlabel("time")
fig.tight_layout()
