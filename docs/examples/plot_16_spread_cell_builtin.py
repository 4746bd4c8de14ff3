"""
The built-in 3D scene: a spread cell on glass, one fiber cut
============================================================

The built-in ``spread-cell`` scene (``femfib run spread-cell``): the concave cell of the default
scene as the footprint of a flat dome 0.09 high on an impenetrable substrate, four peripheral
fibers along its basal edges, a myosin spot in the middle, and the left fiber cut at t = 0.5. It
is the flagship's ablation in three dimensions, as ``studies/spread_cell_3d`` runs it at finer
meshes. The scene runs here as shipped, in a few seconds.
"""

import tempfile
import tomllib
from pathlib import Path

import matplotlib.pyplot as plt

import femfib
from femfib.tools import plots

scene = tomllib.loads(femfib.builtin_scenes()["spread-cell"].read_text())
run = femfib.simulate(femfib.load_scene(scene), out=None, progress=False)
print(run)

# %%
# The picture ``femfib run`` writes as ``overview.png``: for a 3D run the basal plane at the
# fibers' height and a vertical section through them, beside the series.
with tempfile.TemporaryDirectory() as tmp:
    img = plt.imread(plots.overview(run, Path(tmp) / "overview.png"))
fig, ax = plt.subplots(figsize=(12, 12 * img.shape[0] / img.shape[1]), dpi=100)
ax.imshow(img)
ax.set_axis_off()

# %%
# The cut: the left fiber's two pieces (``left.0``, ``left.1``) exist from t = 0.5 on and recoil
# alike, the cut being at the fiber's middle (right: their lines lie on each other). The intact
# fibers change length by less than 1e-3 (left: the change from t = 0); after the cut they
# lengthen, the right one, opposite the cut, the most.
t = run.series["time"]
cut = scene["event"][0]["time"]
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
for name, style in (("bottom", "-"), ("right", "--"), ("top", ":"), ("left", "-.")):
    L = run.series[f"length:{name}"]
    ax1.plot(t, L - L[0], style, lw=2, label=name + (" (until the cut)" if name == "left" else ""))
for name, style in (("left.0", "-"), ("left.1", "--")):
    ax2.plot(t, run.series[f"length:{name}"], style, lw=2, label=name)
for ax in (ax1, ax2):
    ax.axvline(cut, color="0.5", ls=":", lw=1)
    ax.set_xlabel("time")
    ax.legend(fontsize=9)
ax1.set_ylabel("length change L(t) − L(0)")
ax2.set_ylabel("piece length")
ax2.set_title("the pieces of the cut fiber")
fig.tight_layout()
