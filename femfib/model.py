"""From a scene to its discretisation: the network solver and myosin transport it needs.

A scene switches on only the physics it needs: no network for isolated fibers, no myosin
transport without [myosin]. Building factors the network operator once; a sweep that reuses a
model (same domain, network and solver settings) does not refactor.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


from .scene import Scene

__all__ = ["Model", "build_model"]


@dataclass
class Model:
    kind: str  # "fd", "fem" or "isolated"
    network: Any = None  # NetworkSolver or None
    transport: Any = None  # MyosinTransport or None
    grid: Any = None  # the FD StaggeredGrid or the FEM mesh
    mesh: Any = None  # the femfib.meshes.CellMesh for FEM


def build_model(scene: Scene) -> Model:
    if scene.network is None:
        return Model(kind="isolated")
    if scene.solver.method == "fd":
        from .network.fd import FDNetwork, StaggeredGrid
        from .network.fd_myosin import FDMyosin

        d = scene.domain
        grid = StaggeredGrid(d.origin, d.size, scene.solver.grid)
        network = FDNetwork(grid, scene.network)
        transport = FDMyosin(grid, scene.myosin) if scene.myosin is not None else None
        return Model(kind="fd", network=network, transport=transport, grid=grid)
    from .meshes import mesh_for_scene
    from .network.fem import build_fem

    cell_mesh = mesh_for_scene(scene)
    network, transport = build_fem(cell_mesh, scene)
    return Model(kind="fem", network=network, transport=transport, grid=network.mesh, mesh=cell_mesh)
