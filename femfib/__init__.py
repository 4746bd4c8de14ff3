"""femfib: contractile stress fibers embedded in bulk actomyosin networks.

The model of Savinov, Peskin & Mogilner, solved by finite elements (scikit-fem, gmsh meshes of
cell-shaped domains) or by the paper's staggered-grid finite differences.

    >>> import femfib
    >>> scene = femfib.load_scene("scene.toml")        # or a dict
    >>> run = femfib.simulate(scene, out="results")    # run.series, run.fibers, run.velocity(...)
"""

from __future__ import annotations

__version__ = "0.1.0"

from .scene import SceneError, load_scene, scene_to_dict  # noqa: E402
from .simulation import SimulationError, State, UnresolvedCutWarning, steps  # noqa: E402
from .model import build_model  # noqa: E402
from .run import simulate, default_scene, builtin_scenes  # noqa: E402

__all__ = ["load_scene", "simulate", "steps", "build_model", "SceneError", "SimulationError", "State",
           "scene_to_dict", "default_scene", "builtin_scenes", "UnresolvedCutWarning", "__version__"]
