"""
A cell whose outline moves: protrusion at the front, contraction at the rear
=============================================================================

The built-in ``motile-cell`` outline with a free boundary (``domain.boundary = "free"``, FEM 2D):
the outline moves with the network's normal velocity plus a protrusion speed, here
``protrusion = { speed = 0.2, center = [0.5, 0.78], width = 0.5 }``, a Gaussian in arc length about
the leading edge's point nearest ``center``. A myosin spot toward the rear pulls the network (and
the rear of the outline) in; the transverse arc is kept without its adhesion, so nothing anchors the
cell to the substrate. The mesh follows the outline (arbitrary Lagrangian–Eulerian), the myosin is
carried on it conservatively, and gmsh remeshes when the triangles degrade
(:doc:`/howto/free-outline`). The studies ``studies/free_boundary/motile_cell.py`` and
``pinned_cell.py`` measure such cells.
"""

import tomllib

import matplotlib.pyplot as plt
import numpy as np

import femfib
from femfib.tools import plots

scene = tomllib.loads(femfib.builtin_scenes()["motile-cell"].read_text())
arc = scene.pop("fiber")[0]  # the transverse arc; the axis fiber is dropped
arc.pop("adhesion")  # no adhered ends: the cell is free to move
scene["fiber"] = [arc]
scene["domain"].update(boundary="free", protrusion={"speed": 0.2, "center": [0.5, 0.78], "width": 0.5})
spot = [{"gaussian": {"center": [0.5, 0.32], "width": 0.1, "amplitude": 1.0}}]
scene["myosin"].update(bound=spot, free=spot)
scene["time"].update(dt=0.01, end=1.5, save_every=0.1)
scene["solver"].update(mesh_size=0.06, fiber_mesh_size=0.03)
sc = femfib.load_scene(scene)
model = femfib.build_model(sc)
run = femfib.simulate(sc, model=model, out=None, progress=False)
print(run, f"remeshes: {model.motion.remeshes}")

# %%
# The outline in every saved frame (``run.outline(frame)``: its vertices, counter-clockwise), the
# centroid's track from the series, and the fiber at the start and at the end.
fig, ax = plt.subplots(figsize=(6.5, 5.5))
n = len(run.times)
for k in range(n):
    xy = run.outline(k)
    ax.plot(*np.vstack([xy, xy[:1]]).T, "-", lw=1, color=plt.cm.viridis(k / (n - 1)))
ax.plot(run.series["centroid_x"], run.series["centroid_y"], "k+-", ms=5, label="centroid")
colours = plots.fiber_colours(run)  # each fiber in the colour of femfib's pictures
for name, X in run.fibers.items():
    ax.plot(X[0, :, 0], X[0, :, 1], ":", color=colours[name])
    ax.plot(X[-1, :, 0], X[-1, :, 1], "-", lw=2, color=colours[name], label=f"fiber {name}")
fig.colorbar(plt.cm.ScalarMappable(cmap="viridis", norm=plt.Normalize(0, run.times[-1])), ax=ax, label="t")
ax.set_aspect("equal")
ax.legend(fontsize=8)
ax.set_title("the outline over time")

# %%
# The last frame on its own (moved, remeshed) mesh, as ``femfib run`` draws it (``overview.png``):
# bound myosin, the flow and the fiber, the outline at t = 0 dashed, beside the series.
fig = plots.overview(run)

# %%
# The flow can be sampled on any frame's own mesh: ``run.velocity(points, frame, outside=np.nan)``
# gives NaN where a point lies outside that frame's outline. Here the front's normal speed, on
# a ring of points just inside the moving outline.
xy = run.outline(-1)
inward = 0.02 * (xy.mean(axis=0) - xy) / np.linalg.norm(xy.mean(axis=0) - xy, axis=1)[:, None]
u = run.velocity(xy + inward, -1, outside=np.nan)
tangent = np.roll(xy, -1, axis=0) - np.roll(xy, 1, axis=0)
normal = np.column_stack([tangent[:, 1], -tangent[:, 0]]) / np.linalg.norm(tangent, axis=1)[:, None]
fig, ax = plt.subplots(figsize=(6.5, 3.2))
ax.plot(np.arange(len(xy)), np.sum(u * normal, axis=1), ".-", color="k")
ax.axhline(0, color="0.6", lw=0.5)
ax.set(xlabel="outline vertex (counter-clockwise)", ylabel="network u·n just inside")
fig.tight_layout()

# %%
# The series of a free run has the area, the centroid and the perimeter of the outline:
# the front gains area faster than the rear loses it.
fig, ax = plt.subplots(1, 2, figsize=(10, 3.5))
ax[0].plot(run.series["time"], run.series["area"], "o-")
ax[0].set(xlabel="time", ylabel="area")
ax[1].plot(run.series["time"], run.series["centroid_y"] - run.series["centroid_y"][0], "o-")
ax[1].set(xlabel="time", ylabel="centroid displacement toward the front")
fig.tight_layout()
