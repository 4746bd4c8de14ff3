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
from femfib.io.fields import frame_fields
from femfib.tools.plots import draw_frame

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
for name, X in run.fibers.items():
    ax.plot(X[0, :, 0], X[0, :, 1], ":", color="tab:red")
    ax.plot(X[-1, :, 0], X[-1, :, 1], "-", lw=2, color="tab:red", label=f"fiber {name}")
fig.colorbar(plt.cm.ScalarMappable(cmap="viridis", norm=plt.Normalize(0, run.times[-1])), ax=ax, label="t")
ax.set_aspect("equal")
ax.legend(fontsize=8)
ax.set_title("the outline over time")

# %%
# The last frame on its own (moved, remeshed) mesh: bound myosin, the flow and the fiber.
state = run.final
points, cells, point_data, cell_data = frame_fields(run.model, state)
fig, ax = plt.subplots(figsize=(6.5, 5.5))
draw_frame(ax, points, cells, point_data, cell_data, [f.X for f in state.fibers], title=f"t = {state.t:g}")
ax.set_aspect("equal")

# %%
# The series of a free run has the area, the centroid and the perimeter of the outline:
# the front gains area faster than the rear loses it.
fig, ax = plt.subplots(1, 2, figsize=(10, 3.5))
ax[0].plot(run.series["time"], run.series["area"], "o-")
ax[0].set(xlabel="time", ylabel="area")
ax[1].plot(run.series["time"], run.series["centroid_y"] - run.series["centroid_y"][0], "o-")
ax[1].set(xlabel="time", ylabel="centroid displacement toward the front")
fig.tight_layout()
