"""
Figs 7 and 8: peripheral fibers, and the recoil after a cut
===========================================================

The paper's flagship, the built-in ``fig7-fig8-peripheral`` scene: four fibers 0.1 inside the
edges of a square, their ends adhered (k = 100), in a contractile network around a myosin spot.
The fibers bow inward; at t = 30 the left one is cut between nodes 31 and 32 and its pieces
retract (the paper's Fig 8 and S4). The shipped scene runs the paper's scheme (FD 128², FPI,
dt = 1e-3, 50 000 steps); the study ``studies/fig7_fig8_peripheral_fibers`` finds the cut piece's
τ_L = 3.89 and final length 0.3072 (the paper: 3.86 and 0.307).

Here the same scene runs at 96² with the cut moved to t = 1 and made four segments wide
(``ablate.remove = 3``), on the adaptive time step with the implicit coupling and implicit stiff
forces (``time.adaptive = true``, ``solver.coupling = "implicit"``,
``solver.stiff_forces = "implicit"``): the combination ``studies/bench_flagship.py`` measures as
the fast one. Why the wider cut: a one-segment cut leaves a gap of 0.0119, narrower than the FD
kernel (4 h = 0.042 at 96²); the two new ends' pulls then land on the same unknowns and cancel,
and the pieces hardly retract. femfib warns about such a cut (``UnresolvedCutWarning``), and
``studies/cut_resolution`` shows that even the paper's 128² does not resolve it
(:doc:`/validation`).
"""

import tomllib
import warnings

import matplotlib.pyplot as plt
import numpy as np

import femfib
from femfib.tools.plots import fiber_colours

scene = tomllib.loads(femfib.builtin_scenes()["fig7-fig8-peripheral"].read_text())
scene["solver"].update(grid=96, coupling="implicit", stiff_forces="implicit")
scene["time"].update(dt=1e-3, end=3.0, save_every=0.1, adaptive=True)
scene["event"][0]["time"] = 1.0
scene["event"][0]["ablate"]["remove"] = 3  # a gap of four segments
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always", femfib.UnresolvedCutWarning)
    run = femfib.simulate(femfib.load_scene(scene), out=None, progress=False)
print(run)
for w in caught:
    print(f"{w.category.__name__}: {w.message}")

# %%
# The fibers before the cut and at the end; the left fiber's two pieces are named
# ``left.0`` and ``left.1``.
colours = fiber_colours(run)  # as femfib's pictures draw them (the pieces in their fiber's colour)
fig, ax = plt.subplots(figsize=(5.5, 5.5))
times = run.fiber_times
for name, X in run.fibers.items():
    k = np.searchsorted(times[name], 1.0) if name in ("bottom", "top", "right", "left") else -1
    ax.plot(X[min(k, len(X) - 1), :, 0], X[min(k, len(X) - 1), :, 1], ":", color="0.5")
    ax.plot(X[-1, :, 0], X[-1, :, 1], "--" if name.endswith(".1") else "-", lw=2, color=colours[name], label=name)
ax.set_xlim(0, 1)
ax.set_ylim(0, 1)
ax.set_aspect("equal")
ax.legend(fontsize=8, loc="center")
ax.set_title("at the cut (dotted) and at t = 3")

# %%
# Lengths over time: the pieces of the cut fiber retract, the intact fibers hardly change. The
# series holds NaN for a fiber in the frames where it does not exist.
fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
for col, v in run.series.items():
    if col.startswith("length:"):
        name = col.split(":", 1)[1]
        style = "--" if name.endswith(".1") else "-"
        ax[1 if "." in name else 0].plot(run.series["time"], v, style, color=colours[name], label=col)
for a, title in zip(ax, ("intact fibers", "pieces of the cut fiber")):
    a.axvline(1.0, color="k", ls=":", lw=0.8)
    a.set_xlabel("time")
    a.set_title(title)
    a.legend(fontsize=8)
ax[0].set_ylabel("length")
fig.tight_layout()

# %%
# The adaptive step: small right after the cut (the step restarts from ``time.dt``), then growing.
fig, ax = plt.subplots(figsize=(6.5, 3))
ax.semilogy(run.series["time"], run.series["dt"], ".-")
ax.set_xlabel("time")
ax.set_ylabel("dt of the saved step")
fig.tight_layout()
