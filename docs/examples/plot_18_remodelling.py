"""
Fibers that remodel: properties along the length, turnover, bonds that let go
=============================================================================

Isolated contractile fibers (no network: each node has a linear drag). First a fiber whose K_E
alternates 1 and 3 by segment (``KE = [1, 3, 1, ...]``): each segment settles at its own length
Δq (1 − F_s/K_E); with ``turnover = 5`` (a Maxwell fiber) every segment keeps shortening, at its
own rate (F_s/K_E)/τ. Then a fiber adhered at every node whose bonds break
(``adhesion.rupture_force``), cut in the middle: below the cut end's load F_0 no bond breaks,
above it the front peels the pieces (:doc:`/howto/remodelling`).
"""

import matplotlib.pyplot as plt
import numpy as np

import femfib
from femfib.reference.remodelling import free_end_bond_force

n = 21
alternating = [1.0 if k % 2 == 0 else 3.0 for k in range(n - 1)]


def fiber_scene(**keys):
    fiber = {"name": "f", "points": [[0.0, 0.0], [1.0, 0.0]], "n_points": n, "Fs": 0.2, "xi": 0.05, "drag": 0.01}
    fiber.update(keys)
    return {
        "domain": {"origin": [-1.0, -1.0], "size": [3.0, 2.0]},
        "fiber": [fiber],
        "time": {"dt": 0.02, "end": 20.0, "save_every": 0.2},
    }


kv = femfib.simulate(fiber_scene(KE=alternating), progress=False)
maxwell = femfib.simulate(fiber_scene(KE=alternating, turnover=5.0), progress=False)

# %%
# The segments' lengths over time (divided by the rest spacing Δq = 1/20): K_E = 1 segments settle
# at 0.8, K_E = 3 ones at 0.933; with turnover both decay, at 0.04 and 0.0133 per unit time.
fig, ax = plt.subplots(1, 2, figsize=(11, 4))
dq = 1.0 / (n - 1)
for run, style, label in ((kv, "-", "kelvin-voigt"), (maxwell, "--", "maxwell, turnover 5")):
    lengths = np.linalg.norm(np.diff(run.fibers["f"], axis=1), axis=2) / dq
    t = run.fiber_times["f"]
    ax[0].plot(t, lengths[:, 0], style, color="tab:blue", label=f"K_E = 1, {label}")
    ax[0].plot(t, lengths[:, 1], style, color="tab:orange", label=f"K_E = 3, {label}")
ax[0].set_xlabel("t")
ax[0].set_ylabel("segment length / Δq")
ax[0].legend(fontsize=7)
ax[0].set_title("alternating K_E, with and without turnover")

# %%
# A fiber adhered at every node (bond k (X − Z)/Δq, k = K_E = 1), its end segments without myosin
# so that its own ends load their bonds less than a cut does, cut at t = 1. The cut end's bond
# carries F_0 = F_s k/(k + K_E (1 − r)), r = 0.382; the series counts each piece's bonds.
F0, _ = free_end_bond_force(0.2, 1.0, 1.0)
Fs = [0.0 if (s < 12 or s >= 48) else 0.2 for s in range(60)]
for factor, style in ((1.03, "-"), (0.97, "--")):
    scene = fiber_scene(
        points=[[0.0, 0.0], [1.2, 0.0]],
        n_points=61,
        KE=1.0,
        Fs=Fs,
        xi=0.01,
        adhesion={"k": 1.0, "nodes": "all", "rupture_force": factor * F0},
    )
    scene["event"] = [{"time": 1.0, "ablate": {"fiber": "f", "after_node": 30}}]
    scene["time"] = {"dt": 5e-3, "end": 4.0, "save_every": 0.05}
    run = femfib.simulate(scene, progress=False)
    s = run.series
    bonds = np.where(np.isfinite(s["bonds:f"]), s["bonds:f"], s["bonds:f.0"] + s["bonds:f.1"])
    ax[1].plot(s["time"], bonds, style, label=f"rupture force {factor:g} F_0")
ax[1].set_xlabel("t")
ax[1].set_ylabel("bonds holding")
ax[1].set_title("peeling after a cut at t = 1")
ax[1].legend(fontsize=8)
fig.tight_layout()
