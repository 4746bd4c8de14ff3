"""
Fig 2: flow toward a myosin spot
================================

The built-in ``fig2-spot-flow`` scene: a Gaussian bound-myosin spot in the middle of a square,
on the paper's staggered finite-difference grid (``solver.method = "fd"``). Bound myosin makes an
isotropic contractile stress, ``σ = [m + (λ − 2μ/3) div u] I + μ(∇u + ∇uᵀ)``, so the network
flows toward the spot: centripetally, fastest on the spot's flank. Row 0 of the series is the
solve from the initial myosin, the paper's Fig 2 situation.

The study ``studies/fig2_spot_flow`` sweeps μ at 128² and finds the maximum speed falling like
μ^−0.879 and the maximum gradient like μ^−0.914 (the paper: about μ^−0.9). Here a coarse grid
and three values of μ show the trend.
"""

import tomllib

import matplotlib.pyplot as plt
import numpy as np

import femfib

base = tomllib.loads(femfib.builtin_scenes()["fig2-spot-flow"].read_text())
base["solver"]["grid"] = 48
base["time"].update(end=0.02, save_every=0.01)

# %%
# One run at the scene's μ = 0.6: the flow field of the first frame and the velocity along the
# midline y = 0.5 (negative right of the spot, positive left of it: toward the centre).
run = femfib.simulate(femfib.load_scene(base), out=None, progress=False)
g = np.linspace(0.02, 0.98, 21)
P = np.array([(x, y) for y in g for x in g])
U = run.velocity(P, frame=0)
x = np.linspace(0, 1, 201)
line = run.velocity(np.column_stack([x, np.full_like(x, 0.5)]), frame=0)

fig, ax = plt.subplots(1, 2, figsize=(10, 4.5))
ax[0].quiver(P[:, 0], P[:, 1], U[:, 0], U[:, 1], np.hypot(U[:, 0], U[:, 1]), cmap="viridis")
ax[0].set_aspect("equal")
ax[0].set_title("network flow at t = 0")
ax[1].plot(x, line[:, 0])
ax[1].axhline(0, color="k", lw=0.5)
ax[1].set_xlabel("x (y = 0.5)")
ax[1].set_ylabel("u_x")
ax[1].set_title("centripetal along the midline")
fig.tight_layout()

# %%
# The maximum speed against μ (λ = 2μ/3): it falls roughly like a power of μ.
mus = np.array([0.06, 0.19, 0.6])
speeds = []
for mu in mus:
    d = tomllib.loads(femfib.builtin_scenes()["fig2-spot-flow"].read_text())
    d["network"].update(mu=float(mu), lam=float(2 * mu / 3))
    d["solver"]["grid"] = 48
    d["time"].update(end=0.0, save_every=None)  # the initial solve only
    r = femfib.simulate(femfib.load_scene(d), out=None, progress=False)
    speeds.append(r.series["max_speed"][0])
slope = np.polyfit(np.log(mus), np.log(speeds), 1)[0]
fig, ax = plt.subplots(figsize=(5, 4))
ax.loglog(mus, speeds, "o-")
ax.set_xticks(mus, [f"{m:g}" for m in mus])
ax.minorticks_off()
ax.set_xlabel("μ")
ax.set_ylabel("max |u| at t = 0")
ax.set_title(f"slope {slope:.2f} (48² grid; the study at 128²: −0.879)")
fig.tight_layout()
