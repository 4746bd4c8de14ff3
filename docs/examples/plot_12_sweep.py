"""
A parameter sweep
=================

A sweep varies scene keys over a base scene and runs every point in its own folder, on
dask.distributed: ``femfib sweep SWEEP.toml --out DIR`` with ``--workers N`` local processes, or
``--scheduler tcp://host:8786`` for a cluster (:doc:`/howto/sweeps`). ``DIR/summary.csv`` gets a
row per point with the varied values, ``status``, ``wall_time`` and headline numbers: final
max speed, myosin peak and width, and each fiber's final length and τ_L.

From Python the same engine is ``femfib.tools.sweep.run_sweep``. It takes an existing dask ``client``;
here an in-process one (threads, no worker processes), which is enough for small FD points. The
sweep varies the network viscosity μ and the fiber's stall force for the ``fig5-centre`` fiber.
"""

import tempfile
import tomllib
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from dask.distributed import Client

import femfib
from femfib.tools.sweep import load_sweep, run_sweep

base = tomllib.loads(femfib.builtin_scenes()["fig5-centre"].read_text())
base["solver"].update(grid=32, coupling="implicit")  # implicit: FPI fails at small μ
base["time"].update(dt=4e-3, end=0.8, save_every=0.04)
sweep = load_sweep(
    {
        "base": base,
        "combine": "grid",  # every combination; "zip" takes the i-th values together
        "vary": [
            {"key": "network.mu", "values": [0.1, 0.3, 0.6, 1.2]},
            {"key": "fiber.fiber.Fs", "values": [0.25, 0.5]},  # fiber keys as fiber.<name>.<key>
        ],
    }
)
print(len(sweep.points()), "points")

out = Path(tempfile.mkdtemp()) / "sweep"
with Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None) as client:
    rows = run_sweep(sweep, out, client=client, progress=False)
print((out / "summary.csv").read_text().splitlines()[0])

# %%
# τ_L of the fiber against μ, one line per stall force.
fig, ax = plt.subplots(figsize=(6, 4))
for Fs in (0.25, 0.5):
    pick = [r for r in rows if r["fiber.fiber.Fs"] == Fs and r["status"] == "completed"]
    mu = np.array([r["network.mu"] for r in pick])
    tau = np.array([r["tau_L:fiber"] for r in pick])
    ax.loglog(mu, tau, "o-", label=f"F_s = {Fs}")
ax.set_xlabel("μ")
ax.set_ylabel("τ_L (exponential fit)")
ax.legend()
ax.set_title("the network slows the contraction")
fig.tight_layout()
