"""
Fig 6: a bent fiber straightens and drives vortices
===================================================

The built-in ``fig6-bending`` scene: a nearly inextensible (K_E = 100) fiber of length 0.6 bent
into a parabola, with bending modulus K_B = 0.02, in a passive network (μ = 0.1897). It
straightens with the curvature time τ_C ∝ μ/K_B and stirs the network into a pair of vortices.

The paper's explicit scheme needed dt = 5e-5 here; the scene treats the elastic and bending forces
implicitly (``solver.stiff_forces = "implicit"``, with ``coupling = "implicit"``) and steps at
dt = 1e-3. ``studies/fig6_bending_in_network`` finds slopes −1.05 in K_B and +1.01 in μ.
"""

import tomllib

import matplotlib.pyplot as plt
import numpy as np

import femfib
from femfib.tools.plots import fiber_colours

scene = tomllib.loads(femfib.builtin_scenes()["fig6-bending"].read_text())
scene["solver"]["grid"] = 48
scene["time"].update(dt=4e-3, end=1.0, save_every=0.04)
run = femfib.simulate(femfib.load_scene(scene), out=None, progress=False)

# %%
# Snapshots of the fiber and the flow of the first frame: vortices on either side, the fiber's
# middle rising and its ends spreading.
X = run.fibers["fiber"]
t = run.series["time"]
g = np.linspace(0.1, 0.9, 21)
P = np.array([(x, y) for y in g for x in g])
U = run.velocity(P, frame=1)
fig, ax = plt.subplots(figsize=(6, 5.5))
ax.quiver(P[:, 0], P[:, 1], U[:, 0], U[:, 1], color="tab:cyan")
colour = fiber_colours(run)["fiber"]  # its colour in femfib's pictures; later snapshots darker
for j, k in enumerate(np.linspace(0, len(X) - 1, 5).astype(int)):
    ax.plot(X[k, :, 0], X[k, :, 1], "-", lw=2, color=colour, alpha=0.3 + 0.175 * j, label=f"t = {t[k]:.2f}")
ax.set_aspect("equal")
ax.legend(fontsize=8)
ax.set_title("fiber snapshots; flow at the first saved step")

# %%
# The sag of the midpoint below the chord decays roughly exponentially.
mid = X.shape[1] // 2
sag = 0.5 * (X[:, 0, 1] + X[:, -1, 1]) - X[:, mid, 1]
fig, ax = plt.subplots(figsize=(6, 3.5))
ax.semilogy(t, sag, "o-", ms=3, color=colour)
ax.set_xlabel("time")
ax.set_ylabel("sag of the midpoint")
fig.tight_layout()
