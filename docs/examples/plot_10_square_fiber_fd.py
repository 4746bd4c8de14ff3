"""
Finite differences: a square with one fiber
===========================================

The built-in ``square-fiber-fd`` scene: a square network contracting
around a myosin spot, with one contractile fiber near the bottom edge, on the paper's staggered
finite-difference grid with the paper's fixed-point coupling. Any rectangular scene can pick this
solver with ``solver.method = "fd"``; FEM is the default face of femfib, FD the reference.

The example runs the scene on FD and, with one word changed, on FEM, and compares them.
"""

import tomllib

import matplotlib.pyplot as plt
import numpy as np

import femfib

base = tomllib.loads(femfib.builtin_scenes()["square-fiber-fd"].read_text())
base["time"].update(end=0.4, save_every=0.02)
fd = femfib.simulate(femfib.load_scene(base), out=None, progress=False)

fem_scene = tomllib.loads(femfib.builtin_scenes()["square-fiber-fd"].read_text())
fem_scene["time"].update(end=0.4, save_every=0.02)
# FEM: P2 velocity; FPI diverges with P2 point loads, so the implicit coupling
fem_scene["solver"] = {"method": "fem", "mesh_size": 0.06, "fiber_mesh_size": 0.03, "coupling": "implicit"}
fem = femfib.simulate(femfib.load_scene(fem_scene), out=None, progress=False)

# %%
# Fiber length and maximum bound myosin on both discretisations.
fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
for label, run in (("FD 64²", fd), ("FEM P2", fem)):
    ax[0].plot(run.series["time"], run.series["length:bottom"], label=label)
    ax[1].plot(run.series["time"], run.series["max_bound_myosin"], label=label)
ax[0].set_ylabel("length:bottom")
ax[1].set_ylabel("max_bound_myosin")
for a in ax:
    a.set_xlabel("time")
    a.legend()
fig.tight_layout()

# %%
# The vertical velocity along x = 0.5 at the end: the fiber at y = 0.1 and the spot at y = 0.5.
y = np.linspace(0.01, 0.99, 99)
fig, ax = plt.subplots(figsize=(6, 3.5))
for label, run in (("FD 64²", fd), ("FEM P2", fem)):
    u = run.velocity(np.column_stack([np.full_like(y, 0.5), y]))
    ax.plot(y, u[:, 1], label=label)
ax.axhline(0, color="k", lw=0.5)
ax.set_xlabel("y (x = 0.5)")
ax.set_ylabel("u_y")
ax.legend()
fig.tight_layout()
