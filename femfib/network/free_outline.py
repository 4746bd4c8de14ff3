"""A free outline's motion (``domain.boundary = "free"``, 2D FEM): the mesh that moves with the outline,
what is rebuilt on it every step, and the remesh when its triangles degrade.

:class:`FreeOutline` holds the evolving mesh of a run beside its motion (:mod:`femfib.network.ale`: the
outline's velocity, its harmonic extension into the mesh, the myosin carried on the moving mesh) and
its conservative transfer to a new mesh (:mod:`femfib.network.remap`). The meshing itself (gmsh) is
passed in by the caller (``mesher``), so that this package does not depend on the geometry layer.
"""

from __future__ import annotations

import numpy as np

__all__ = ["FreeOutline", "MeshMotionError", "COARSEN_EDGE"]


class MeshMotionError(ValueError):
    """The moving mesh cannot take a step (a triangle would turn over)."""


#: a remesh drops outline vertices closer than this many mesh sizes to a neighbour (where the outline
#: contracts, normal motion crowds its vertices towards a corner)
COARSEN_EDGE = 0.3


class FreeOutline:
    """A free outline's motion (``domain.boundary = "free"``, 2D FEM): moves the mesh of a
    :class:`femfib.model.Model` each step and rebuilds what depends on the geometry (the network's operator and
    its factorisation, its point locator, the myosin transport's matrices), carrying the myosin over
    conservatively (:mod:`femfib.network.ale`: the outline's vertices move with the normal network
    velocity plus the protrusion, pins do not move, the interior follows by harmonic extension), and
    remeshes the current outline when a triangle's radius ratio falls below solver.remesh_quality.

    ``mesh`` is the present skfem mesh; ``remeshes`` counts remeshes; ``last_quality`` is the worst
    radius ratio after the last step; ``timings`` the wall time of moving (mesh velocity, myosin
    transfer) and rebuilding (assembly, factorisation).
    """

    def __init__(self, scene, model, mesher):
        from femfib.network.ale import MovingOperator, WarmFactor, boundary_loop, nearest_loop_vertices

        self.scene, self.model = scene, model
        self.mesher = mesher  # (outline points (k, 2), mesh size) -> a CellMesh of that polygon
        self.remeshes = 0
        self.timings: dict[str, float] = {}
        self._previous = None
        self._after_remesh = None  # the worst radius ratio right after the last remesh
        mesh = model.grid
        self._assembler = MovingOperator(model.network)  # the operator on this mesh's moved vertices
        self._solver = WarmFactor(model.network.operator, lu=model.network.lu)
        loop = boundary_loop(mesh.t, mesh.p)
        xy = mesh.p[:, loop].T
        # the pins: the boundary vertices nearest the scene's points, kept by position (a remesh keeps
        # the pinned vertices, so each is found again where it stays)
        pins = scene.domain.pins
        self.pin_points = xy[nearest_loop_vertices(xy, pins)] if pins else np.zeros((0, 2))
        self._bind(mesh)
        self.initial = (mesh, model.mesh)  # where every run of the model starts (reset)
        self.last_quality = float(self.quality().min())

    def record(self) -> dict:
        """What a restart needs besides the mesh: the remeshes so far and the quality after the last."""
        return {"remeshes": self.remeshes, "after_remesh": self._after_remesh}

    def restore(self, record: dict | None) -> None:
        if record:
            self.remeshes, self._after_remesh = record["remeshes"], record["after_remesh"]
        self.last_quality = float(self.quality().min())

    def reset(self) -> None:
        """Back on the initial mesh (a new run of a model that has run before)."""
        mesh, cell_mesh = self.initial
        if self.mesh is not mesh:
            self._assembler = self._solver = None
            net, tr = self._discretise(mesh)
            self._install(mesh, net, tr)
            self.model.mesh = cell_mesh
        self.remeshes = 0
        self._after_remesh = None
        self.last_quality = float(self.quality().min())

    # -- the present mesh ------------------------------------------------------------------------

    def _bind(self, mesh) -> None:
        from femfib.network.ale import boundary_loop, nearest_loop_vertices

        same = getattr(self, "mesh", None) is not None and np.array_equal(mesh.t, self.mesh.t)
        self.mesh = mesh
        if not same:  # a moved mesh keeps its outline's vertices (and their order: no triangle turns over)
            self.loop = boundary_loop(mesh.t, mesh.p)
        xy = mesh.p[:, self.loop].T
        self.pinned = nearest_loop_vertices(xy, self.pin_points) if len(self.pin_points) else np.zeros(0, np.int64)

    def outline(self, mesh=None) -> np.ndarray:
        """The outline's vertices (k, 2), counter-clockwise, of the present mesh (or of `mesh`)."""
        from femfib.network.ale import boundary_loop

        if mesh is None or mesh is self.mesh:
            return self.mesh.p[:, self.loop].T.copy()
        return mesh.p[:, boundary_loop(mesh.t, mesh.p)].T.copy()

    def quality(self) -> np.ndarray:
        from femfib.network.ale import radius_ratios

        return radius_ratios(self.mesh.p, self.mesh.t)

    def _discretise(self, mesh, factor: bool = True):
        """(network, transport) on `mesh`. A moved mesh (the triangles of the present one) has its
        operator reassembled in closed form and solved by CG preconditioned with an earlier
        factorisation, refactored when CG slows (:class:`femfib.network.ale.WarmFactor`); a new mesh
        (a remesh, a saved frame's) is assembled and factored afresh."""
        from femfib.network.ale import MovingOperator, WarmFactor
        from femfib.network.fem import FEMNetwork
        from femfib.network.fem_myosin import FEMMyosin

        sc = self.scene
        same = self._assembler is not None and np.array_equal(mesh.t, self._assembler.mesh.t)
        if factor and same:
            A = self._assembler(mesh.p)
            net = FEMNetwork(mesh, sc.network, order=sc.solver.order, operator=A, solver=self._solver.with_operator(A))
        else:
            net = FEMNetwork(mesh, sc.network, order=sc.solver.order, factor=factor)
            if factor:
                self._assembler, self._solver = MovingOperator(net), WarmFactor(net.operator, lu=net.lu)
        tr = FEMMyosin(mesh, sc.myosin, net, dg_order=sc.solver.myosin_order) if sc.myosin is not None else None
        return net, tr

    def _install(self, mesh, net, tr) -> None:
        self._previous = (self.mesh, self.model.network, self.model.transport)
        self.model.network, self.model.transport, self.model.grid = net, tr, mesh
        self._bind(mesh)

    def use(self, mesh) -> None:
        """Put the model on `mesh` (a level's mesh: the previous one after a failed step, or a
        checkpoint's on restart)."""
        if mesh is None or mesh is self.mesh:
            return
        if self._previous is not None and self._previous[0] is mesh:
            _, net, tr = self._previous
        else:
            net, tr = self._discretise(mesh)
        self._install(mesh, net, tr)

    def sampling(self, mesh):
        """(network, transport) on `mesh` (a saved level's) for sampling and pictures: the network only
        interpolates (no factorisation)."""
        return self._discretise(mesh, factor=False)

    # -- one step --------------------------------------------------------------------------------

    def boundary_velocity(self, u) -> np.ndarray:
        """V (k, 2) at the outline's vertices: (u·n + v_p) n, zero at the pins."""
        from femfib.network.ale import protrusion_speeds, vertex_normals

        xy = self.mesh.p[:, self.loop].T
        n = vertex_normals(xy)
        uv = self.model.network.velocity_at_vertices(u)[self.loop]
        V = ((uv * n).sum(axis=1) + protrusion_speeds(xy, self.scene.domain.protrusion))[:, None] * n
        V[self.pinned] = 0.0
        return V

    def mesh_velocity(self, u) -> np.ndarray:
        """w (nv, 2): the harmonic extension of the outline's velocity."""
        from femfib.network.ale import harmonic_extension

        return harmonic_extension(self.mesh, self.loop, self.boundary_velocity(u))

    def advance(self, m, b, u, dt: float, w: np.ndarray | None = None):
        """(m, b, advection substeps) at the next level, the model moved onto its mesh. `w`: a
        prescribed mesh velocity (nv, 2) instead of the outline's (tests)."""
        import time as _time

        from femfib.network.ale import (
            ale_bound_step,
            ale_dg1_step,
            ale_free_step,
            facet_velocities,
            moved_mesh,
            outline_crossing,
            radius_ratios,
            turned_over,
        )

        t0 = _time.perf_counter()
        mesh, net, tr = self.mesh, self.model.network, self.model.transport
        w = self.mesh_velocity(u) if w is None else np.asarray(w, float)
        new = moved_mesh(mesh, w, dt)
        over = turned_over(mesh.p, new.p, mesh.t)
        if over.any():
            k = int(np.argmax(over))
            x, y = mesh.p[:, mesh.t[:, k]].mean(axis=1)
            raise MeshMotionError(self._turned_over(k, x, y, dt))
        at = outline_crossing(new.p[:, self.loop].T)
        if at is not None:
            raise MeshMotionError(
                f"the outline crosses itself near ({at[0]:.4g}, {at[1]:.4g}): the network draws it into a cusp whose "
                "sides pass through each other (no membrane tension smooths it); stop the run earlier, or spread "
                "the contraction there"
            )
        q = radius_ratios(new.p, new.t)
        sub = 0
        if tr is not None:
            if tr.dg_order == 0:
                ends, mid = facet_velocities(net, u)
                m, sub = ale_bound_step(mesh, m, ends, mid, w, dt)
            else:
                m, sub = ale_dg1_step(mesh, m, u, w, dt, net.basis.elem, self.scene.myosin, tr.limit)
        t1 = _time.perf_counter()
        net1, tr1 = self._discretise(new)
        t2 = _time.perf_counter()
        if tr is not None:
            b = ale_free_step(mesh, b, w, dt, tr.Mb, tr1.Mb)
            m, b = tr1.react_diffuse(m, b, dt)
        self._install(new, net1, tr1)
        self._solver = net1.lu
        self.last_quality = float(q.min())
        t3 = _time.perf_counter()
        self.timings["move"] = self.timings.get("move", 0.0) + (t1 - t0) + (t3 - t2)
        self.timings["rebuild"] = self.timings.get("rebuild", 0.0) + (t2 - t1)
        # remesh below the threshold, but not again while the last remesh's own quality (set by the
        # outline, whose vertices a remesh keeps: a spike at a pin) has not fallen by a further 30 %
        floor = self._after_remesh
        if 0 < self.last_quality < self.scene.solver.remesh_quality and (
            floor is None or self.last_quality < 0.7 * floor
        ):
            m, b = self.remesh(m, b)
            self._after_remesh = self.last_quality
        return m, b, sub

    def _turned_over(self, k: int, x: float, y: float, dt: float) -> str:
        """The error of a step that would turn triangle k (centre (x, y)) over."""
        mesh = self.mesh
        at = f"near ({x:.4g}, {y:.4g})"
        edge = float(np.linalg.norm(mesh.p[:, mesh.t[0, k]] - mesh.p[:, mesh.t[1, k]]))
        if len(self.pin_points):
            d = np.linalg.norm(self.pin_points - [x, y], axis=1)
            j = int(np.argmin(d))
            if d[j] < 4 * edge:
                px, py = self.pin_points[j]
                return (
                    f"the outline has pinched to a spike at the pin domain.pins[{j}] ({px:.4g}, {py:.4g}) and folds "
                    f"over {at}: the network retracts around the pin, which does not move (no membrane tension "
                    "smooths it); move or drop the pin, or stop the run earlier"
                )
        return (
            f"the moving mesh turns over a triangle {at} in one step of dt = {dt:g}: lower time.dt, or raise "
            f"solver.remesh_quality (now {self.scene.solver.remesh_quality:g}) to remesh sooner"
        )

    def remesh(self, m, b, mesh_size: float | None = None):
        """(m, b) on a new mesh of the present outline, carried over conservatively
        (:mod:`femfib.network.remap`: m by exact overlap, b interpolated with a constant fix-up; ∫ m and
        ∫ b kept to round-off; limited P1-DG by its cell means, a constant in each new cell). gmsh
        keeps every outline vertex but those closer than COARSEN_EDGE mesh sizes to a neighbour (pins
        are kept): an outline whose vertices are spaced well is the same polygon. The new mesh is
        uniform at `mesh_size` (default solver.mesh_size; a grading toward the fibers is not kept).
        The velocity is solved afresh on it by the time loop; the fibers do not change."""
        from femfib.network.ale import coarsened_outline
        from femfib.network.remap import interpolate_free, overlap_matrix, remap_bound

        old, net, tr = self.mesh, self.model.network, self.model.transport
        h = mesh_size or self.scene.solver.mesh_size
        xy = coarsened_outline(self.outline(), COARSEN_EDGE * h, self.pinned)
        cell_mesh = self.mesher(xy, h)
        new = cell_mesh.to_skfem()
        net1, tr1 = self._discretise(new)
        if tr is not None:
            W = overlap_matrix(old.p, old.t, new.p, new.t)
            # P1-DG: its cell means, each new cell taking its mean as a constant (first order)
            m = remap_bound(tr.cell_values(m), W, tr.areas, tr1.areas)
            if tr1.dg_order == 1:
                m = np.repeat(m, 3)
            b = interpolate_free(b, net.locator, old.t, new.p.T, tr.wb, tr1.wb)
        self._install(new, net1, tr1)
        self.model.mesh = cell_mesh
        self.remeshes += 1
        self.last_quality = float(self.quality().min())
        return m, b
