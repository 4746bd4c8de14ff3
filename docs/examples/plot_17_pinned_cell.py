"""
A cell held at its corners: the edges settle into arcs (``pinned-cell``)
========================================================================

The built-in ``pinned-cell`` scene: the default cell's outline is free (``domain.boundary = "free"``)
but held at its four corners (``domain.pins``), under a line tension ``domain.tension = 0.1``; a
uniform myosin pulls every edge inward and a contractile fiber lines each edge. The edges between
the pins bow inward and settle into circular arcs whose radius follows Laplace's law
R = (T + γ)/σ (T the fiber's tension, γ the line tension, σ the network's pull), which
``studies/free_boundary/pinned_cell.py`` measures (:doc:`/howto/free-outline`).
"""

import matplotlib.pyplot as plt
import numpy as np

import femfib
from femfib.tools import plots

scene = femfib.load_scene(femfib.builtin_scenes()["pinned-cell"])
run = femfib.simulate(scene, out=None, progress=False)
print(run)

# %%
# The outline in every saved frame (``run.outline(frame)``), the pins, and the fibers at the end in
# the colours of femfib's pictures.
fig, ax = plt.subplots(figsize=(6, 6))
n = len(run.times)
for k in range(n):
    xy = run.outline(k)
    ax.plot(*np.vstack([xy, xy[:1]]).T, "-", lw=1, color=plt.cm.viridis(k / (n - 1)))
pins = np.asarray(scene.domain.pins)
ax.plot(pins[:, 0], pins[:, 1], "ks", ms=6, label="pins")
colours = plots.fiber_colours(run)
for name, X in run.fibers.items():
    ax.plot(X[-1, :, 0], X[-1, :, 1], "-", lw=2, color=colours[name], label=f"fiber {name}")
fig.colorbar(plt.cm.ScalarMappable(cmap="viridis", norm=plt.Normalize(0, run.times[-1])), ax=ax, label="t")
ax.set_aspect("equal")
ax.legend(fontsize=8, loc="center")
ax.set_title("the outline settles between its pins")

# %%
# The last frame as ``femfib run`` draws it, beside the series (the area falls, then levels off as
# the arcs settle).
fig = plots.overview(run)
