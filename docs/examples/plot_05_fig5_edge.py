"""
Fig 5 (edge): a fiber near the boundary is stretched by inflow
==============================================================

The built-in ``fig5-edge`` scene: the same fiber as ``fig5-centre`` but at y = 0.1, close to the
free (no-stress) boundary. The paper finds the edge fiber bent by the flow perpendicular to it
for small K_E. femfib's study (FD 100², FPI) finds the centre fiber 1.26–1.42× *slower* than the
edge one, where the paper says "slightly faster"; the authors' own code agrees with femfib
(the :doc:`/validation` page, "Checked against the authors' code").

This example runs both positions at a coarse grid and compares their lengths.
"""

import tomllib

import matplotlib.pyplot as plt
import numpy as np

import femfib

scenes = {
    "fig5-edge": femfib.builtin_scenes()["fig5-edge"],
    "fig5-centre": femfib.builtin_scenes()["fig5-centre"],
}
runs = {}
for name, path in scenes.items():
    d = tomllib.loads(path.read_text())
    d["solver"]["grid"] = 40
    d["time"].update(dt=2e-3, end=0.6, save_every=0.02)
    runs[name] = femfib.simulate(femfib.load_scene(d), out=None, progress=False)

# %%
# The edge fiber contracts faster than the centre one over the same time.
fig, ax = plt.subplots(figsize=(6, 4))
for name, run in runs.items():
    ax.plot(run.series["time"], run.series["length:fiber"], label=name)
ax.set_xlabel("time")
ax.set_ylabel("fiber length")
ax.legend()
fig.tight_layout()

# %%
# The flow perpendicular to the fibers, u_y along the line x = 0.5 through their midpoints. The
# centre fiber pushes the network away from itself on both sides (u_y < 0 below it, > 0 above):
# the perpendicular outflow of Fig S3. Around the edge fiber the network moves toward the
# interior on both sides, carrying the fiber with it; with a small K_E this bends the fiber
# (Fig 5c–e on the :doc:`/validation` page).
y = np.linspace(0.0, 1.0, 201)
fig, ax = plt.subplots(figsize=(6, 3.5))
for name, run in runs.items():
    u = run.velocity(np.column_stack([np.full_like(y, 0.5), y]), frame=-1)
    ax.plot(y, u[:, 1], label=name)
ax.axvline(0.1, color="tab:blue", ls=":", label="edge fiber (y = 0.1)")
ax.axvline(0.5, color="tab:orange", ls=":", label="centre fiber (y = 0.5)")
ax.axhline(0, color="k", lw=0.5)
ax.set_xlabel("y (x = 0.5)")
ax.set_ylabel("u_y")
ax.legend(fontsize=8)
fig.tight_layout()
