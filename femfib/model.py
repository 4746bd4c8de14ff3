"""From a scene to its discretisation: :func:`load_scene` and :func:`build_model`.

:func:`load_scene` reads and validates a scene (:func:`femfib.scene.parse_scene`) and resolves what
needs its geometry (:func:`femfib.geometry.resolve_scene`); :func:`build_model` makes the network
solver and the myosin transport the scene needs.

A scene switches on only the physics it needs: no network for isolated fibers, no myosin
transport without [myosin]. Building factors the network operator once; a sweep that reuses a
model (same domain, network and solver settings) does not refactor.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from femfib.geometry import resolve_scene
from femfib.network.free_outline import FreeOutline, MeshMotionError
from femfib.scene import Scene, parse_scene

__all__ = ["Model", "FreeOutline", "MeshMotionError", "build_model", "free_outline", "load_scene"]


def load_scene(source) -> Scene:
    """Read, validate and resolve a scene from a TOML path, a dict or a Scene.

    Raises :class:`~femfib.scene.SceneError` naming the key at fault; nothing is computed or written
    before. Fibers along the outline come back with their points, a mask domain traced.
    """
    return resolve_scene(parse_scene(source))


@dataclass
class Model:
    kind: str  # "fd", "fem" (2D or 3D: see dimension) or "isolated"
    network: Any = None  # NetworkSolver or None
    transport: Any = None  # MyosinTransport or None
    grid: Any = None  # the FD StaggeredGrid or the FEM mesh
    mesh: Any = None  # the femfib.geometry.mesh.CellMesh for FEM (femfib.geometry.mesh3d.CellMesh3D in 3D;
    # a free outline: the one it started from or was last remeshed to, before the motion since)
    dimension: int = 2
    motion: Any = None  # a free outline (domain.boundary = "free"): its FreeOutline, which moves the mesh

    def at(self, mesh) -> Model:
        """The model on `mesh` (a saved level's skfem mesh of a free outline's run), for sampling and
        pictures: itself when that is its mesh (or the outline is fixed), else a network that only
        interpolates (no factorisation) and the myosin transport on that mesh."""
        if self.motion is None or mesh is None or mesh is self.grid:
            return self
        net, tr = self.motion.sampling(mesh)
        return Model(kind="fem", network=net, transport=tr, grid=mesh, mesh=None, motion=None)


def build_model(scene: Scene) -> Model:
    """The discretisation of a scene (loaded by :func:`load_scene` or resolved here)."""
    scene = resolve_scene(scene)
    if scene.network is None:
        return Model(kind="isolated")
    if scene.solver.method == "fd":
        from femfib.network.fd import FDNetwork, StaggeredGrid
        from femfib.network.fd_myosin import FDMyosin

        d = scene.domain
        grid = StaggeredGrid(d.origin, d.size, scene.solver.grid)
        network = FDNetwork(grid, scene.network)
        transport = FDMyosin(grid, scene.myosin) if scene.myosin is not None else None
        return Model(kind="fd", network=network, transport=transport, grid=grid)
    if scene.dimension == 3:
        return _build_model_3d(scene)
    from femfib.geometry.mesh import mesh_for_scene
    from femfib.network.fem import build_fem

    cell_mesh = mesh_for_scene(scene)
    network, transport = build_fem(cell_mesh, scene)
    model = Model(kind="fem", network=network, transport=transport, grid=network.mesh, mesh=cell_mesh)
    if scene.domain.free:
        model.motion = free_outline(scene, model)
    return model


def free_outline(scene: Scene, model: Model) -> FreeOutline:
    """The motion of a free outline (``domain.boundary = "free"``) for a 2D FEM model, remeshing with gmsh
    (:func:`femfib.geometry.mesh.mesh_polygon`). Raises SceneError when the mesh has more than one
    boundary (holes: a mesh file's, or a mask's region whose holes are kept)."""
    from femfib.geometry.mesh import mesh_polygon
    from femfib.scene.checks import SceneError

    try:
        return FreeOutline(scene, model, mesher=mesh_polygon)
    except ValueError as e:
        if "one closed boundary" not in str(e):
            raise
        key = "solver.mesh_file" if scene.solver.mesh_file else "domain.boundary"
        raise SceneError.of(
            [
                (
                    key,
                    "a free outline moves one closed outline, and this mesh has holes: mesh the cell without them, "
                    "or keep the outline fixed",
                )
            ]
        ) from None


def mesh_for_scene_3d(scene: Scene):
    """The tetrahedral mesh (femfib.meshes3d.CellMesh3D) of a 3D scene: its domain at
    solver.mesh_size, graded to solver.fiber_mesh_size near the fibers' initial polylines.
    Raises SceneError naming ``fiber[i].points`` if a fiber point lies outside the domain."""

    from femfib.geometry import mesh3d as meshes3d
    from femfib.network import OutsideDomainError
    from femfib.network.fem3d import PointLocator3D
    from femfib.scene.checks import SceneError

    d, solver = scene.domain, scene.solver
    if solver.mesh_file:
        raise SceneError(
            "scene key 'solver.mesh_file': reading a 3D mesh file is not supported yet; "
            "give the domain's shape and mesh_size"
        )
    hr = solver.fiber_mesh_size
    kw: dict[str, Any] = {}
    if scene.fibers and hr is not None and hr < solver.mesh_size:
        kw = dict(
            refine_near=[np.asarray(f.points + ((f.points[0],) if f.closed else ()), float) for f in scene.fibers],
            refine_size=hr,
        )
    h = solver.mesh_size
    if d.shape == "box":
        mesh = meshes3d.box(d.origin, d.size, h, **kw)
    elif d.shape == "ball":
        mesh = meshes3d.ball(d.center, d.radius, h, **kw)
    elif d.shape == "extruded":
        mesh = meshes3d.extruded(d.footprint, d.thickness, h, **kw)
    else:
        mesh = meshes3d.spread_cell(d.footprint, d.height, h, h_rim=d.rim, layers=d.layers, **kw)
    if scene.fibers:
        locate = PointLocator3D(mesh.to_skfem())
        for i, f in enumerate(scene.fibers):
            pts = np.asarray(f.points, float)
            try:
                locate(pts)
            except OutsideDomainError as e:
                raise SceneError(
                    f"scene key 'fiber[{i}].points': point {e.index} {tuple(pts[e.index])} of "
                    f"fiber '{f.name}' lies outside the {d.shape} domain"
                ) from None
    return mesh


def _build_model_3d(scene: Scene) -> Model:
    from femfib.network.fem3d import FEMNetwork3D
    from femfib.network.fem3d_myosin import FEMMyosin3D

    cell_mesh = mesh_for_scene_3d(scene)
    mesh = cell_mesh.to_skfem()
    network = FEMNetwork3D(
        mesh,
        scene.network,
        order=scene.solver.order,
        basal_friction=scene.network.basal_friction,
        basal_contact=scene.network.basal_contact,
    )
    transport = (
        FEMMyosin3D(mesh, scene.myosin, network, dg_order=scene.solver.myosin_order)
        if scene.myosin is not None
        else None
    )
    return Model(kind="fem", network=network, transport=transport, grid=mesh, mesh=cell_mesh, dimension=3)
