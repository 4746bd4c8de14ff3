"""
A cell in physical units
========================

A scene may give its quantities with units — ``"25 um"``, ``"0.12 nN*s/um"``, ``"0.5 s"`` — and a
``[units]`` table of reference scales; femfib converts each to the model's dimensionless value
before anything is checked or computed (:doc:`/units`). Here a disk 50 µm across, a myosin spot
at its centre and one adhered contractile fiber, written twice: in micrometres, seconds and
nanonewtons, and as its dimensionless twin with the reference scales R = 50 µm, T = 10 s and
f0 = 1 nN worked out by hand (μ = 0.12 nN·s/µm ÷ f0·T/R = 0.6, ζ = 8·10⁻⁵ nN·s/µm³ ÷ f0·T/R³ = 1,
K_E = 2 nN ÷ f0 = 2, v0 = 1.5 /s ÷ 1/T = 15, k_adh = 2 nN/µm ÷ f0/R = 100, ...). The two run to the
same series; the physical run's pictures are drawn in µm and s.
"""

import tempfile
import tomllib
from pathlib import Path

import numpy as np

import femfib
from femfib.tools import plots

PHYSICAL = """
name = "cell-um"
[units]
length = "50 um"              # R
time = "10 s"                 # T = zeta R^2 / (M m0)
force = "1 nN"                # f0 = M m0 R
[domain]
shape = "disk"
center = ["25 um", "25 um"]
radius = "25 um"
[network]
mu = "0.12 nN*s/um"           # a 2D viscosity: force x time / length
lam = "0.08 nN*s/um"
zeta = "8e-5 nN*s/um^3"       # drag per area and velocity
[myosin]
alpha = "0.1 1/s"
beta = "0.1 1/s"
d0 = "0.25 um^2/s"
bound = [{ gaussian = { center = ["25 um", "25 um"], width = "5 um", amplitude = 1.0 } }]
free = [{ gaussian = { center = ["25 um", "25 um"], width = "5 um", amplitude = 1.0 } }]
[[fiber]]
name = "fiber"
points = [["12.5 um", "15 um"], ["37.5 um", "15 um"]]
n_points = 30
KE = "2 nN"
xi = "0.18 nN*s"
Fs = "0.5 nN"
v0 = "1.5 1/s"                # free velocity per unit length
adhesion = { k = "2 nN/um", nodes = "ends" }
[time]
dt = "0.02 s"
end = "4 s"
save_every = "0.2 s"
[solver]
method = "fem"
mesh_size = "2.5 um"
"""

TWIN = """
name = "cell"
[domain]
shape = "disk"
center = [0.5, 0.5]
radius = 0.5
[network]
mu = 0.6
lam = 0.4
zeta = 1.0
[myosin]
alpha = 1.0
beta = 1.0
d0 = 0.001
bound = [{ gaussian = { center = [0.5, 0.5], width = 0.1, amplitude = 1.0 } }]
free = [{ gaussian = { center = [0.5, 0.5], width = 0.1, amplitude = 1.0 } }]
[[fiber]]
name = "fiber"
points = [[0.25, 0.3], [0.75, 0.3]]
n_points = 30
KE = 2.0
xi = 0.018
Fs = 0.5
v0 = 15.0
adhesion = { k = 100.0, nodes = "ends" }
[time]
dt = 0.002
end = 0.4
save_every = 0.02
[solver]
method = "fem"
mesh_size = 0.05
"""

physical = femfib.load_scene(tomllib.loads(PHYSICAL))
twin = femfib.load_scene(tomllib.loads(TWIN))
print("\n".join(physical.units.comment_lines()[:6]))

# %%
# Both scenes run; the physical one into a folder, which then holds ``series_units.csv`` beside
# ``series.csv`` (whose values stay the model's: the output contract).
tmp = Path(tempfile.mkdtemp())
run = femfib.simulate(physical, out=tmp / "cell-um", progress=False)
run_twin = femfib.simulate(twin, progress=False)
for column in ("max_speed", "length:fiber", "total_myosin"):
    a, b = run.series[column], run_twin.series[column]
    print(f"{column:14s} largest relative difference {np.max(np.abs(a - b) / np.abs(b).max()):.1e}")
print((tmp / "cell-um" / "series_units.csv").read_text())

# %%
# The overview of the physical run: lengths in µm, times in s, speeds in µm/s.
plots.overview(run)
