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
fig, ax = plt.subplots(figsize=(12, 5), dpi=100)
ax.imshow(img)
ax.set_axis_off()

# %%
# The cut: the left fiber's two pieces (``left.0``, ``left.1``) exist from t = 0.5 on and recoil,
# while the three intact fibers keep their length.
t = run.series["time"]
fig, ax = plt.subplots(figsize=(6.5, 4))
for column, values in run.series.items():
    if column.startswith("length:"):
        ax.plot(t, values, label=column.removeprefix("length:"))
ax.axvline(scene["event"][0]["time"], color="0.5", ls=":", lw=1)
ax.set_xlabel("time")
ax.set_ylabel("fiber length")
ax.legend(fontsize=8)
fig.tight_layout()
