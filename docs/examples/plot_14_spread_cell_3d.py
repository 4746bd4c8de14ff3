"""
A three-dimensional spread cell
===============================

A scene is three-dimensional when ``domain.shape`` is ``box``, ``ball``, ``spread-cell`` or
``extruded``. A ``spread-cell`` is a flattened cell on the substrate z = 0: a 2D ``footprint``
(any 2D domain table) under a dome of the given ``height``, with a thinner ``rim`` at the edge.
Points then have three coordinates, the faces ``basal``, ``apical`` and ``side`` are named, and
``network.basal_friction`` adds friction on the basal face besides the bulk drag ζ. The solver is
FEM on tetrahedra (vector P2 velocity, P0 bound myosin, P1 free myosin) with the implicit
coupling by Krylov (:doc:`/howto/three-d`).

This coarse example puts a myosin spot and one straight basal fiber in a disk-footprint cell.
"""

import matplotlib.pyplot as plt
import numpy as np

import femfib

scene = {
    "name": "spread-cell",
    "domain": {
        "shape": "spread-cell",
        "height": 0.15,
        "rim": 0.03,
        "footprint": {"shape": "disk", "center": [0.5, 0.5], "radius": 0.45},
    },
    "network": {"mu": 0.6, "lam": 0.4, "zeta": 1.0, "basal_friction": 2.0},
    "myosin": {
        "alpha": 0.5623,
        "beta": 0.5623,
        "d0": 0.00178,
        "bound": [{"gaussian": {"center": [0.5, 0.5, 0.05], "width": 0.12, "amplitude": 1.0}}],
        "free": [{"gaussian": {"center": [0.5, 0.5, 0.05], "width": 0.12, "amplitude": 1.0}}],
    },
    "fiber": [
        {
            "name": "basal",
            "points": [[0.3, 0.4, 0.03], [0.7, 0.4, 0.03]],
            "n_points": 16,
            "KE": 2.0,
            "xi": 0.018,
            "Fs": 0.5,
            "adhesion": {"k": 100.0, "nodes": "ends"},
        }
    ],
    "time": {"dt": 0.01, "end": 0.2, "save_every": 0.02},
    "solver": {"method": "fem", "mesh_size": 0.1, "coupling": "implicit", "stiff_forces": "implicit"},
}
run = femfib.simulate(femfib.load_scene(scene), out=None, progress=False)
print(run)

# %%
# The picture ``femfib run`` writes as ``overview.png`` for a 3D cell: the basal plane at the
# fibers' height above the vertical section through them (one colour scale, the true maximum on
# the bar), beside the series; a fiber lying in the section is drawn as its projection.
from femfib.tools import plots

fig = plots.overview(run)

# %%
# The flow sampled by hand in a horizontal slice near the substrate (z = 0.03) and in the vertical
# section y = 0.5: ``run.velocity`` takes 3D points, and with ``outside=np.nan`` a grid over the
# cell's bounding box in one call (NaN where it leaves the cell: ``quiver`` skips those).
g = np.linspace(0.05, 0.95, 17)
P = np.array([(x, y, 0.03) for y in g for x in g])
U = run.velocity(P, outside=np.nan)
S = np.array([(x, 0.5, z) for z in np.linspace(0.005, 0.15, 8) for x in np.linspace(0.05, 0.95, 25)])
V = run.velocity(S, outside=np.nan)
X = run.fibers["basal"]
colour = plots.fiber_colours(run)["basal"]  # the fiber's colour in femfib's pictures

fig, ax = plt.subplots(1, 2, figsize=(12, 4.8), gridspec_kw={"width_ratios": [1, 1.4]})
ax[0].quiver(P[:, 0], P[:, 1], U[:, 0], U[:, 1], color="tab:cyan")
ax[0].plot(X[-1, :, 0], X[-1, :, 1], "-", color=colour, lw=2.5, label="basal fiber")
ax[0].set_aspect("equal")
ax[0].legend(fontsize=8)
ax[0].set_title("slice z = 0.03")
ax[1].quiver(S[:, 0], S[:, 2], V[:, 0], V[:, 2], color="tab:cyan", angles="xy")
ax[1].set_aspect(3.0)  # z stretched threefold
ax[1].set_xlabel("x")
ax[1].set_ylabel("z")
ax[1].set_title("section y = 0.5 (u_x, u_z; z stretched 3×)")
fig.tight_layout()

# %%
# The series work as in 2D.
fig, ax = plt.subplots(figsize=(6, 3.2))
ax.plot(run.series["time"], run.series["length:basal"], "o-", color=colour)
ax.set_xlabel("time")
ax.set_ylabel("length:basal")
fig.tight_layout()
