"""
A cell traced from a microscopy mask
====================================

The built-in ``mask-cell`` scene: the domain is ``shape = "mask"``, a binary image
(``sample-cell-mask.png``, shipped beside the scene) whose largest foreground region is traced at
sub-pixel accuracy, smoothed and meshed. A closed cortical ring follows the traced outline 0.03
inside it, and a myosin spot sits in the middle.

A scene read from a dict resolves relative file names against the working directory, so the
example makes the mask's path absolute. This run writes an output folder (in a temporary
directory) so that the folder-based plotting functions can draw it.
"""

import tempfile
import tomllib
import warnings
from pathlib import Path

import matplotlib.pyplot as plt

import femfib
from femfib.tools import plots

path = femfib.builtin_scenes()["mask-cell"]
scene = tomllib.loads(path.read_text())
scene["domain"]["file"] = str(path.parent / scene["domain"]["file"])
scene["time"].update(end=0.3, save_every=0.1)
scene["solver"].update(mesh_size=0.07, fiber_mesh_size=0.035)

tmp = tempfile.mkdtemp()
out = Path(tmp) / "mask-cell"
with warnings.catch_warnings(record=True) as caught:  # what the tracing reports about the mask
    warnings.simplefilter("always")
    run = femfib.simulate(femfib.load_scene(scene), out=out, progress=False)
for w in caught:
    print(f"{w.category.__name__}: {w.message}")
print(sorted(p.name for p in out.iterdir() if not p.name.endswith(".vtu")))

# %%
# The tracing warns about what it ignores: debris (regions other than the largest) and a hole
# (an unsegmented nucleus). The output folder's files are listed above; :doc:`/howto/restart`
# ("Files a run leaves") says what each holds.
#
# ``plots.myosin_map`` (``femfib plot DIR --kind myosin``) draws one saved frame from the
# folder alone: the bound myosin, the flow arrows, the fiber and the domain.
png = plots.myosin_map(out, Path(tmp) / "myosin.png")
img = plt.imread(png)
fig = plt.figure(figsize=(6.5, 6.5 * img.shape[0] / img.shape[1]))
ax = fig.add_axes((0, 0, 1, 1))
ax.imshow(img)
ax.set_axis_off()

# %%
# The ring's length, from the series.
fig, ax = plt.subplots(figsize=(6, 3.5))
ax.plot(run.series["time"], run.series["length:ring"], "o-", color=plots.fiber_colours(run)["ring"])
ax.set_xlabel("time")
ax.set_ylabel("ring length")
fig.tight_layout()
