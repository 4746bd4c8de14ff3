"""
Fig 5 (centre): a contractile fiber shortens in a passive network
=================================================================

The built-in ``fig5-centre`` scene: a fiber of rest length 0.75 across the middle of a square,
with stall force F_s = 0.5 and elastic modulus K_E = 2, in a network without myosin. The fiber
contracts toward the length L0 (1 − F_s/K_E) it would reach alone; the network resists, so it
gets there more slowly than an isolated fiber, whose time constant is
τ_L = (ξ + F_s/v0)/K_E.

The scene uses the paper's coupling, the fixed-point iteration (``coupling = "fpi"``), which
converges here on the FD grid. The study ``studies/fig5_fiber_in_network`` sweeps K_E and μ and
fits τ_L; this example fits τ_L of one coarse run.
"""

import tomllib

import matplotlib.pyplot as plt
import numpy as np
from scipy.optimize import curve_fit

import femfib
from femfib.tools.plots import fiber_colours

scene = tomllib.loads(femfib.builtin_scenes()["fig5-centre"].read_text())
scene["solver"]["grid"] = 40
scene["time"].update(dt=2e-3, end=1.0, save_every=0.02)
run = femfib.simulate(femfib.load_scene(scene), out=None, progress=False)

t, L = run.series["time"], run.series["length:fiber"]


def recoil(t, L_inf, tau):
    return L_inf + (L[0] - L_inf) * np.exp(-t / tau)


(L_inf, tau), _ = curve_fit(recoil, t, L, p0=(0.6, 0.3))
isolated = (0.018 + 0.5 / 15.0) / 2.0  # (ξ + F_s/v0)/K_E

# %%
# Length over time with the exponential fit.
fig, ax = plt.subplots(figsize=(6, 4))
colour = fiber_colours(run)["fiber"]  # the fiber's colour in femfib's pictures
ax.plot(t, L, "o", ms=3, color=colour, label="femfib (FD 40²)")
ax.plot(t, recoil(t, L_inf, tau), "-", color="k", label=f"fit: τ_L = {tau:.3f}")
ax.set_xlabel("time")
ax.set_ylabel("fiber length")
ax.set_title(f"isolated fiber would have τ_L = {isolated:.4f}")
ax.legend()
fig.tight_layout()

# %%
# The telescopic velocity profile: each node moves toward the midpoint with a speed that grows
# linearly with its distance from it.
X = run.fibers["fiber"]
V = (X[1] - X[0]) / (t[1] - t[0])
fig, ax = plt.subplots(figsize=(6, 3.5))
ax.plot(X[0, :, 0], V[:, 0], ".-", color=colour)
ax.axhline(0, color="k", lw=0.5)
ax.set_xlabel("node x")
ax.set_ylabel("node velocity dx/dt (first frame)")
fig.tight_layout()
