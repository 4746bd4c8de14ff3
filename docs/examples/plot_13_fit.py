"""
Fitting fiber parameters to a recoil
====================================

``femfib fit SCENE DATA.csv --fit KE,Fs --out DIR`` fits scene parameters to a measured recoil
after a laser cut, with femfib itself as the forward model: weighted least squares, the Jacobian
by forward differences whose p + 1 runs go through the sweep engine. Beside it, the usual
isolated Kelvin–Voigt fit L(t) = L∞ + (L0 − L∞) e^(−t/τ) shows how much the network biases the
naive reading (:doc:`/howto/fitting`).

Here the "measurement" is made by femfib: a tiny FD scene (16², one adhered fiber cut at
t = 0.5, the slip law with a fiber radius 0.003) is run with K_E = 1, F_s = 0.2, its piece's
length sampled and given 1 % noise; then K_E and F_s are fitted from a start 50 % off.
"""

import tomllib
import warnings

import matplotlib.pyplot as plt
import numpy as np
from dask.distributed import Client

import femfib
from femfib.tools.fit import fit

SCENE = """
name = "passive-recoil"
[network]
mu = 0.6
lam = 0.4
[[fiber]]
name = "fiber"
points = [[0.2, 0.5], [0.8, 0.5]]
n_points = 12
KE = 1.0
xi = 0.035
Fs = 0.2
v0 = 15.0
motion = "slip"
radius = 0.003
adhesion = { k = 100.0, nodes = "ends" }
[[event]]
time = 0.5
ablate = { fiber = "fiber", after_node = 5 }
[time]
dt = 0.02
end = 2.5
save_every = 0.05
adaptive = { tol = 1e-3 }
[solver]
method = "fd"
grid = 16
coupling = "implicit"
stiff_forces = "implicit"
"""
truth = tomllib.loads(SCENE)
# the 16² grid does not resolve the cut's gap: femfib warns (studies/cut_resolution); the fit
# uses the same grid as the data, so the warning does not matter here
warnings.simplefilter("ignore", femfib.UnresolvedCutWarning)
run = femfib.simulate(femfib.load_scene(truth), out=None, progress=False)
t, L = run.series["time"], run.series["length:fiber.0"]  # the piece left of the cut
keep = t > 0.55
rng = np.random.default_rng(1)
data = {
    "time": t[keep] - 0.5,  # data times count from the cut
    "length:fiber.0": L[keep] * (1 + 0.01 * rng.standard_normal(keep.sum())),
}

# %%
# The fit starts from K_E = 1.5, F_s = 0.1 (the values in the scene it is given). An in-process
# dask client runs the forward runs one after the other.
start = tomllib.loads(SCENE)
start["fiber"][0].update(KE=1.5, Fs=0.1)
with Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None) as client:
    result = fit(start, data, "KE,Fs", client=client, progress=False)
for q, v, e in zip(result.parameters, result.value, result.stderr):
    print(f"{q.name} = {v:.4f} ± {e:.4f}")
print(f"{result.forward_runs} forward runs")
nv = result.naive["length:fiber.0"]
print(
    f"naive isolated fit: tau = {nv['tau']:.3f}, apparent Fs/KE = {nv['Fs_over_KE']:.3f}, "
    f"implied xi = {nv['xi']:.3f} (true 0.035)"
)

# %%
# The naive fit reads the recoil's time constant as if the piece were alone, and so attributes
# the network's resistance to the fiber's own viscosity: its implied ξ is far above the true
# 0.035 (``studies/ablation_inference`` measures this bias and the fit's interval coverage).

# %%
# The data, the network-corrected fit and the naive one.
fig, ax = plt.subplots(figsize=(6.5, 4))
ax.plot(data["time"], data["length:fiber.0"], "o", ms=3, color="0.4", label="synthetic data (1 % noise)")
ax.plot(
    data["time"],
    result.best["length:fiber.0"],
    "-",
    lw=2,
    label="femfib fit: " + ", ".join(f"{q.name} = {v:.3f}" for q, v in zip(result.parameters, result.value)),
)
Lf = nv["L_inf"] + (nv["L0"] - nv["L_inf"]) * np.exp(-(data["time"] - nv["t0"]) / nv["tau"])
ax.plot(data["time"], Lf, "--", label=f"naive isolated fit: τ = {nv['tau']:.3g}")
ax.set_xlabel("time since the cut")
ax.set_ylabel("length of the piece")
ax.legend(fontsize=8)
fig.tight_layout()
