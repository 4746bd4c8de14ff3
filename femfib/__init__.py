"""femfib: contractile stress fibers embedded in bulk actomyosin networks.

The model of Savinov, Peskin & Mogilner, solved by finite elements (scikit-fem, gmsh meshes of
cell-shaped domains) or by the paper's staggered-grid finite differences.

    >>> import femfib
    >>> scene = femfib.load_scene("scene.toml")        # or a dict
    >>> run = femfib.simulate(scene, out="results")    # run.series, run.fibers, run.velocity(...)

The package, bottom to top (each layer imports only the ones below it): :mod:`femfib.scene` (plain
data), :mod:`femfib.geometry`, :mod:`femfib.fibers` and :mod:`femfib.network`,
:mod:`femfib.coupling`, :mod:`femfib.model` (scene to discretisation), :mod:`femfib.stepping` (the
time loop), :mod:`femfib.validate`, :mod:`femfib.io` (runs and their files), :mod:`femfib.tools`
(sweeps, fits, comparison, pictures), :mod:`femfib.cli`. :mod:`femfib.reference` stands apart.
"""

from __future__ import annotations

__version__ = "0.2.0"

from femfib.io.output import Run
from femfib.io.run import default_scene, restart, simulate
from femfib.model import build_model, load_scene
from femfib.scene import SceneError, builtin_scenes, scene_to_dict
from femfib.stepping.stepper import SimulationError, State, UnresolvedCutWarning, steps

__all__ = [
    "load_scene",
    "simulate",
    "restart",
    "steps",
    "build_model",
    "Run",
    "SceneError",
    "SimulationError",
    "State",
    "scene_to_dict",
    "default_scene",
    "builtin_scenes",
    "UnresolvedCutWarning",
    "__version__",
]
