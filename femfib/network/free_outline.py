"""A free outline's motion (``domain.boundary = "free"``, 2D FEM): the mesh that moves with the outline,
what is rebuilt on it every step, the line tension it carries, and the remesh when its triangles
degrade.

:class:`FreeOutline` holds the evolving mesh of a run beside its motion (:mod:`femfib.network.ale`: the
outline's velocity, its extension into the mesh, the myosin carried on the moving mesh), the closed-form
reassembly on moved vertices (:mod:`femfib.network.moving_mesh`) and the conservative transfer to a new
mesh (:mod:`femfib.network.remap`). The meshing itself (gmsh) is passed in by the caller (``mesher``),
so that this package does not depend on the geometry layer.

The outline's motion in time
    Each outline vertex moves with V = (u·n + v_p) n (:mod:`femfib.network.ale`). Over a step h from
    level n the vertices move by the second-order Adams–Bashforth rule of variable step,

        X⁺ = X + h [Vⁿ + (h / 2hₙ₋₁)(Vⁿ − Vⁿ⁻¹)],

    Vⁿ⁻¹ the velocity the step into level n started with (kept in the level's record, ``record``) and
    hₙ₋₁ that step; the first step and the first after a remesh are forward Euler's. Local error
    O(h³): second order, with no velocity solve beyond the one each level needs anyway. Its local error
    is estimated against the trapezoidal rule once Vⁿ⁺¹ is known (:meth:`FreeOutline.outline_error`).
    Explicit, it is stable for h |λ| < 1 on the real axis (forward Euler: 2), λ the rate of the
    stiffest outline mode; a line tension sets that rate (``domain.tension``, below).

Line tension (``domain.tension = γ``)
    The traction σ n = −γ κ n on the outline (κ > 0 where it is convex), the boundary term
    ∫ (σ n)·v ds = −γ ∫ κ n·v ds of the weak form. The outline is a polygon, whose curvature sits at its
    vertices: the exact variation of γ × its perimeter is a point force γ (t_i − t_{i−1}) at each vertex
    (t_i the unit tangent of edge i, vertex i → i + 1). Point loads make the discrete velocity at the
    vertex that carries one, and with it the outline's motion, depend on the mesh (the discrete Green's
    function at its own load point: first order in h, measured 12 %, 6 %, 3 % of a disk's contraction
    at h = 0.1, 0.05, 0.025). The load is therefore the traction of the recovered curvature vector,

        −κ n ≈ H_i = (t_i − t_{i−1}) / ½(L_{i−1} + L_i)     at vertex i (L_i the length of edge i),

    linear along each straight edge and integrated exactly against the velocity's basis (P2: L/6 of
    its vertex value to each end's dof, L/3 of the two ends' sum to the midpoint's; P1: L(g_a/3 + g_b/6)),
    which is second order and sums to zero over the closed outline (no net force). A pinned vertex has
    H = 0: the pin holds the membrane there and takes the kink's pull. On a disk of radius R the load is
    the pressure γ/R of Laplace's law.

The tension's time step
    Explicit, the tension's stiffest mode is a zigzag of the outline's vertices, whose rate λ_max is
    the network's response to a normal traction of wavelength ~2L (L the edge length). On a smooth
    outline that is a half-space's, λ_max ≈ C (γ / L) (c + 2μ) / (2μ (c + μ)) with c = λ − 2μ/3 and
    C = 1.08 ± 0.07 (measured over μ = 0.3–1.2, λ = 0–2, studies/free_boundary/tension_disk; the drag ζ
    plays no part at that wavelength); near a sharp corner the cell is a thin wedge, far more mobile
    (the default cell's 50° corners, pinned: λ_max 28 times the smooth estimate). So λ_max is
    measured, by Arnoldi iteration on the outline's linearised normal motion under its tension (a network
    solve a product, :meth:`FreeOutline.tension_rate`), at the start and after each remesh, and
    followed in between by the smooth estimate's ratio (which tracks the shortest edge).

    Adams–Bashforth is stable for dt λ_max < 1 (forward Euler: 2). ``solver.tension_scheme = "auto"`` takes the
    tension explicitly (the outline second order) at fixed steps while dt λ_max stays below TENSION_EXPLICIT
    (0.8), and implicitly from the step it passes it (``"explicit"`` and ``"implicit"`` hold one treatment
    throughout; an explicit step above the limit grows a zigzag, the remesh that crowded vertices call for
    lowering λ_max). Implicit, the tension is linearised: the load at the step's end, F(X + dt V) ≈ F(X) − dt K
    V with K the perimeter's Hessian on the vertices' normal motion, K = γ Σ_edges (1/L_e) r_e r_eᵀ, r_e·V =
    n_e·(V_b − V_a) restricted to the normal parts (n_e the edge's normal), which adds dt K to the network's
    operator (symmetric positive semidefinite: the operator stays SPD), and the outline moves by forward Euler
    with the velocity so solved: first order, and unconditionally stable for the linear problem (the
    amplification factor's stiff limit is 1 − G/K, G the load's true stiffness, between 0 and 1 where K ≥ G/2:
    the perimeter's Hessian is 1 to 3 times the recovered curvature's on every mode: measured on a regular
    64-gon, 1.005 for its longest waves to 2.99 for the zigzag). Explicit Adams–Bashforth and an implicit part
    do not mix at the stiff limit (with the trapezoidal rule the amplification reaches 2.4, with backward Euler
    1): the outline is second order only where the tension is explicit. Adaptive steps keep the tension explicit
    and stay below 0.8/λ_max (``"implicit"`` is refused with them: its operator is made for one step size).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from femfib.network import PhaseTimes

__all__ = ["FreeOutline", "MeshMotionError", "COARSEN_EDGE", "curvature_vectors", "tension_load"]


class MeshMotionError(ValueError):
    """The moving mesh cannot take a step (a triangle would turn over)."""


#: a remesh drops outline vertices closer than this many mesh sizes to a neighbour (where the outline
#: contracts, normal motion crowds its vertices towards a corner)
COARSEN_EDGE = 0.3
#: the constant C of the line tension's stiffest rate on a smooth outline (module docstring): measured
#: 1.01–1.15
TENSION_RATE = 1.2
#: fixed steps with dt λ_max below this take the line tension explicitly (module docstring)
TENSION_EXPLICIT = 0.8
#: Arnoldi restarts of the tension's stiffest rate at most, and its relative tolerance
RATE_ITERATIONS, RATE_TOL = 20, 1e-4


def curvature_vectors(xy: np.ndarray) -> np.ndarray:
    """H (k, 2) = (t_i − t_{i−1}) / ½(L_{i−1} + L_i) at the vertices of the closed counter-clockwise
    polygon xy (k, 2): the recovered −κ n (module docstring); on a regular polygon inscribed in a circle
    of radius R, |H| → 1/R at second order."""
    d = np.roll(xy, -1, axis=0) - xy  # edge i: vertex i -> i + 1
    L = np.linalg.norm(d, axis=1)
    t = d / L[:, None]
    return (t - np.roll(t, 1, axis=0)) / (0.5 * (L + np.roll(L, 1)))[:, None]


def tension_load(xy: np.ndarray, gamma: float, held=(), order: int = 2):
    """(vertex loads (k, 2), edge-midpoint loads (k, 2) or None for P1) of the line tension γ on the
    closed counter-clockwise polygon xy (k, 2), edge i joining vertices i and i + 1: the traction γ H
    (:func:`curvature_vectors`, zero at the vertices `held`) linear along each edge, integrated exactly
    against the P2 (or P1) basis (module docstring)."""
    g = gamma * curvature_vectors(xy)
    g[np.asarray(held, dtype=np.int64)] = 0.0
    L = np.linalg.norm(np.roll(xy, -1, axis=0) - xy, axis=1)[:, None]
    g_next = np.roll(g, -1, axis=0)
    if order == 2:
        vertex = (L + np.roll(L, 1, axis=0)) / 6.0 * g
        return vertex, L / 3.0 * (g + g_next)
    vertex = L * (g / 3.0 + g_next / 6.0)  # from edge i (vertex i is its start)
    vertex += np.roll(L, 1, axis=0) * (g / 3.0 + np.roll(g, 1, axis=0) / 6.0)  # from edge i − 1 (its end)
    return vertex, None


def normal_stiffness(xy: np.ndarray, normals: np.ndarray, gamma: float, held=()):
    """(rows, cols, values) in the outline's vertex coordinates (2k: vertex i's x, y at 2i, 2i + 1) of
    K = γ Σ_edges (1/L_e) r_e r_eᵀ, r_e·V = n_e·((n_b·V_b) n_b − (n_a·V_a) n_a): the perimeter's Hessian
    on the vertices' normal motion (module docstring), the vertices `held` (pins) left out."""
    k = len(xy)
    d = np.roll(xy, -1, axis=0) - xy
    L = np.linalg.norm(d, axis=1)
    ne = np.column_stack([d[:, 1], -d[:, 0]]) / L[:, None]  # edge i's outward normal
    a, b = np.arange(k), (np.arange(k) + 1) % k
    free = np.ones(k)
    free[np.asarray(held, dtype=np.int64)] = 0.0
    # r_e over the 4 coordinates (a_x, a_y, b_x, b_y)
    ca = -(ne * normals[a]).sum(axis=1) * free[a]
    cb = (ne * normals[b]).sum(axis=1) * free[b]
    r = np.column_stack([ca[:, None] * normals[a], cb[:, None] * normals[b]])  # (k, 4)
    idx = np.column_stack([2 * a, 2 * a + 1, 2 * b, 2 * b + 1])
    vals = (gamma / L)[:, None, None] * r[:, :, None] * r[:, None, :]
    rows = np.broadcast_to(idx[:, :, None], (k, 4, 4))
    cols = np.broadcast_to(idx[:, None, :], (k, 4, 4))
    return rows.ravel(), cols.ravel(), vals.ravel()


class _Topology:
    """What one set of triangles keeps while its vertices move: the closed-form assemblers, the
    harmonic extension (factored on the positions the triangles had when made) and the network and
    transport whose dof tables the moved ones share."""

    def __init__(self, network, transport, loop):
        from femfib.network.moving_mesh import MovingOperator, MovingP1

        mesh = network.mesh
        self.t = mesh.t
        self.network, self.transport = network, transport
        self.operator = MovingOperator(network)
        self.p1 = MovingP1(mesh.t, mesh.p.shape[1])
        self.loop = loop
        self.set_reference(mesh.p)
        self.closed_form_transport = transport is not None and transport.dg_order == 0 and transport.free_order == 1
        from femfib.network.ale import facet_flips

        self.flips = facet_flips(mesh.p, mesh)
        # the facet of each outline edge (loop[i], loop[i + 1])
        f = mesh.facets
        bf = mesh.boundary_facets()
        index = {(min(a, b), max(a, b)): int(k) for k, (a, b) in zip(bf, f.T[bf].tolist())}
        nxt = np.roll(loop, -1)
        self.edge_facets = np.array([index[(min(a, b), max(a, b))] for a, b in zip(loop.tolist(), nxt.tolist())])

    def set_reference(self, p) -> None:
        """The harmonic extension on the Laplacian of the triangles at the positions p (2, nv)."""
        from femfib.network.moving_mesh import HarmonicExtension

        self.reference = p
        self.extension = HarmonicExtension(p, self.t, self.loop)

    def holds(self, mesh) -> bool:
        return mesh.t is self.t or np.array_equal(mesh.t, self.t)


class FreeOutline:
    """A free outline's motion (``domain.boundary = "free"``, 2D FEM): moves the mesh of a
    :class:`femfib.model.Model` each step and rebuilds what depends on the geometry (the network's
    operator and its solver, its point locator, the myosin transport's matrices), carrying the myosin
    over conservatively (:mod:`femfib.network.ale`: the outline's vertices move with the normal network
    velocity plus the protrusion, second order in time (module docstring), pins do not move, the
    interior follows by harmonic extension); remeshes the current outline when a triangle's radius
    ratio falls below solver.remesh_quality (:meth:`remesh_due`, :meth:`remesh`).

    ``mesh`` is the present skfem mesh; ``remeshes`` counts remeshes; ``last_quality`` is the worst
    radius ratio after the last step; ``timings`` the wall time of each phase of a moved step (the mesh
    velocity, the mesh checks, the myosin carried on the moving mesh, the rebuild of the operator, the
    network and the transport on the moved mesh, remeshes); :meth:`counts` the solves' work.

    ``mesher(points, mesh_size, refine_near=None, refine_size=None)`` meshes the closed polygon through
    `points` keeping them as vertices (graded to refine_size near the polylines refine_near) and returns
    a CellMesh (:func:`femfib.geometry.mesh.mesh_polygon`).
    """

    def __init__(self, scene, model, mesher):
        from femfib.geometry.outline import pin_problems
        from femfib.network.ale import boundary_loop, nearest_loop_vertices
        from femfib.network.moving_mesh import WarmFactor
        from femfib.scene.checks import SceneError

        self.scene, self.model = scene, model
        self.mesher = mesher
        mesh = model.grid
        # the size a remesh makes: solver.mesh_size, or a mesh file's own (its median edge)
        self.remesh_size = float(scene.solver.mesh_size)
        if getattr(scene.solver, "mesh_file", None):
            f = mesh.facets
            self.remesh_size = float(np.median(np.linalg.norm(mesh.p[:, f[1]] - mesh.p[:, f[0]], axis=0)))
        self.tension = float(getattr(scene.domain, "tension", 0.0) or 0.0)
        self.remeshes = 0
        self.timings = PhaseTimes()
        self._previous = None
        self._after_remesh = None  # the worst radius ratio right after the last remesh
        self._edge_after_remesh = None  # and the shortest outline edge
        self._velocity, self._dt = None, 0.0  # the outline velocity the last step started with, and its step
        # the tension's stiffest rate as measured, and the smooth estimate's then; the implicit step (or 0)
        self._rate, self._rate_estimate, self.implicit_dt = None, None, 0.0
        loop = boundary_loop(mesh.t, mesh.p)
        self._stats = {"CG iterations": 0, "refactors": 0}  # of the moved meshes' solves, over the run
        self._topology = _Topology(model.network, model.transport, loop)
        self._solver = WarmFactor(model.network.operator, lu=model.network.lu, stats=self._stats)
        xy = mesh.p[:, loop].T
        # the pins: the boundary vertices nearest the scene's points, kept by position (a remesh keeps
        # the pinned vertices, so each is found again where it stays)
        pins = scene.domain.pins
        far = pin_problems(pins, xy, scene.solver.mesh_size)  # validate refuses them first; build_model too
        if far:
            raise SceneError.of(far)
        self.pin_points = xy[nearest_loop_vertices(xy, pins)] if pins else np.zeros((0, 2))
        self._bind(mesh)
        # where every run of the model starts (reset): the mesh, and what was built on it
        self.initial = (mesh, model.mesh, model.network, model.transport, self._topology)
        self.last_quality = float(self.quality().min())

    def counts(self) -> dict:
        """The remeshes so far, and the CG iterations and refactors of the moved meshes' solves."""
        return {"remeshes": self.remeshes, **self._stats}

    def record(self) -> dict:
        """What the level just reached keeps besides its mesh (a restart's, and the next step's): the
        remeshes so far, the quality after the last, the outline velocity (k, 2) the step into it
        started with and that step (None and 0 at the start and after a remesh), and the vertex positions
        (2, nv) whose Laplacian extends the outline's velocity into the mesh (the mesh's when it was made)."""
        return {
            "remeshes": self.remeshes,
            "after_remesh": self._after_remesh,
            "velocity": self._velocity,
            "dt": self._dt,
            "reference": self._topology.reference,
            "edge_after_remesh": self._edge_after_remesh,
            "tension_rate": self._rate,
            "tension_estimate": self._rate_estimate,
            "implicit_dt": self.implicit_dt,
        }

    def restore(self, record: dict | None) -> None:
        """Continue from a level's :meth:`record` (a restart: the model already on the level's mesh)."""
        if record:
            self.remeshes, self._after_remesh = record["remeshes"], record["after_remesh"]
            self._velocity, self._dt = record.get("velocity"), record.get("dt", 0.0)
            self._edge_after_remesh = record.get("edge_after_remesh")
            self._rate, self._rate_estimate = record.get("tension_rate"), record.get("tension_estimate")
            if record.get("implicit_dt", 0.0) != self.implicit_dt:  # the operator with the tension's part
                self.implicit_dt = record.get("implicit_dt", 0.0)
                self.use_rebuilt()
            ref = record.get("reference")
            topo = self._topology
            if ref is not None and topo.holds(self.mesh) and np.shape(ref) == np.shape(topo.reference):
                if not np.array_equal(ref, topo.reference):
                    topo.set_reference(np.asarray(ref, float))
        self.last_quality = float(self.quality().min())

    def reset(self) -> None:
        """Back on the initial mesh (a new run of a model that has run before)."""
        from femfib.network.moving_mesh import WarmFactor

        mesh, cell_mesh, net, tr, topology = self.initial
        if self.mesh is not mesh:
            self._topology = topology
            self._solver = WarmFactor(net.operator, lu=net.lu, stats=self._stats)
            self._install(mesh, net, tr)
            self.model.mesh = cell_mesh
        self.remeshes = 0
        self._after_remesh = self._edge_after_remesh = None
        self._velocity, self._dt = None, 0.0
        self._rate = self._rate_estimate = None
        self.implicit_dt = 0.0
        self.last_quality = float(self.quality().min())

    # -- the present mesh ------------------------------------------------------------------------

    def _bind(self, mesh) -> None:
        from femfib.network.ale import boundary_loop, nearest_loop_vertices

        same = getattr(self, "mesh", None) is not None and (
            mesh.t is self.mesh.t or np.array_equal(mesh.t, self.mesh.t)
        )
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
        """(network, transport) on `mesh`. A moved mesh (the triangles of the present topology) has its
        operator, the myosin's coupling and (P0 bound, P1 free myosin) the transport's matrices
        reassembled in closed form (:mod:`femfib.network.moving_mesh`), the network solved by CG
        preconditioned with an earlier factorisation, refactored when CG slows
        (:class:`femfib.network.moving_mesh.WarmFactor`); a new mesh (a remesh, a saved frame's) is
        assembled and factored afresh and becomes the topology the next moves keep."""
        from femfib.network.fem import FEMNetwork
        from femfib.network.fem_myosin import FEMMyosin
        from femfib.network.moving_mesh import ElementGeometry, WarmFactor

        sc, times, topo = self.scene, self.timings, self._topology
        if factor and topo.holds(mesh):
            with times("operator"):
                g = ElementGeometry(mesh.p, mesh.t)
                A = topo.operator(mesh.p, g)
                if self.implicit_dt:
                    A = A + self._implicit_part(topo.network, mesh, topo.loop)
                coupling = {}
                if sc.myosin is not None:
                    dg = sc.solver.myosin_order
                    coupling[dg] = topo.operator.myosin_coupling(mesh.p, dg, g)
            with times("network"):
                net = topo.network.on_moved_mesh(
                    mesh, A, self._solver.with_operator(A), coupling, inverse_jacobians=g.Jinv
                )
            with times("transport"):
                tr = None
                if topo.closed_form_transport:
                    p1 = topo.p1
                    dM, dK, dQ = p1.mass(g), p1.stiffness(g), p1.p0_schur(g)
                    tr = topo.transport.on_moved_mesh(
                        mesh, p1.matrix(dM), p1.matrix(dK), p1.p0_coupling(g), (p1.pattern, dM, dK, dQ, p1.diagonal)
                    )
                elif sc.myosin is not None:
                    tr = FEMMyosin(mesh, sc.myosin, net, dg_order=sc.solver.myosin_order)
            return net, tr
        with times("new mesh"):
            from femfib.network.ale import boundary_loop

            implicit = factor and self.implicit_dt
            net = FEMNetwork(mesh, sc.network, order=sc.solver.order, factor=factor and not implicit)
            if implicit:  # the operator with the tension's implicit part, factored
                loop = boundary_loop(mesh.t, mesh.p)
                A = (net.operator + self._implicit_part(net, mesh, loop)).tocsr()
                net = FEMNetwork(mesh, sc.network, order=sc.solver.order, operator=A)
            tr = FEMMyosin(mesh, sc.myosin, net, dg_order=sc.solver.myosin_order) if sc.myosin is not None else None
            if factor:
                self._topology = _Topology(net, tr, boundary_loop(mesh.t, mesh.p))
                self._solver = WarmFactor(net.operator, lu=net.lu, stats=self._stats)
        return net, tr

    def _implicit_part(self, net, mesh, loop) -> sp.csr_matrix:
        """dt K on the network's velocity dofs (the tension's linearised implicit part, module docstring):
        K the perimeter's Hessian on the outline vertices' normal motion at `mesh`, the pins held."""
        from femfib.network.ale import nearest_loop_vertices, vertex_normals

        xy = mesh.p[:, loop].T
        held = nearest_loop_vertices(xy, self.pin_points) if len(self.pin_points) else ()
        rows, cols, vals = normal_stiffness(xy, vertex_normals(xy), self.tension, held)
        dofs = net.vertex_dofs[loop].ravel()  # coordinate 2i + c of loop vertex i
        n = net.n_dofs
        return sp.csr_matrix((self.implicit_dt * vals, (dofs[rows], dofs[cols])), shape=(n, n))

    def use_rebuilt(self) -> None:
        """The model's network rebuilt on the present mesh (after the tension's treatment changed)."""
        net, tr = self._discretise(self.mesh)
        self._previous = None
        self.model.network, self.model.transport = net, tr

    def _install(self, mesh, net, tr) -> None:
        self._previous = (self.mesh, self.model.network, self.model.transport)
        self.model.network, self.model.transport, self.model.grid = net, tr, mesh
        self._bind(mesh)

    def use(self, mesh) -> None:
        """Put the model on `mesh` (a level's mesh: the previous one after a failed or rejected step, or
        a checkpoint's on restart)."""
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

    # -- the outline's velocity and its tension --------------------------------------------------

    def boundary_velocity(self, u) -> np.ndarray:
        """V (k, 2) at the outline's vertices: (u·n + v_p) n, zero at the pins."""
        from femfib.network.ale import protrusion_speeds, vertex_normals

        xy = self.mesh.p[:, self.loop].T
        n = vertex_normals(xy)
        uv = self.model.network.velocity_at_vertices(u)[self.loop]
        V = ((uv * n).sum(axis=1) + protrusion_speeds(xy, self.scene.domain.protrusion))[:, None] * n
        V[self.pinned] = 0.0
        return V

    def step_velocity(self, u, dt: float, record: dict | None = None) -> np.ndarray:
        """The outline's velocity (k, 2) over a step dt from the level with network velocity u and
        record `record` (its :meth:`record`): Adams–Bashforth's Vⁿ + (dt / 2hₙ₋₁)(Vⁿ − Vⁿ⁻¹), or Vⁿ
        where the level has no earlier velocity on this outline (module docstring)."""
        V = self.boundary_velocity(u)
        prev, h = (record or {}).get("velocity"), (record or {}).get("dt", 0.0)
        if prev is None or h <= 0 or np.shape(prev) != V.shape:
            return V
        return V + (0.5 * dt / h) * (V - np.asarray(prev))

    def mesh_velocity(self, u, dt: float | None = None, record: dict | None = None) -> np.ndarray:
        """w (nv, 2): the harmonic extension of the outline's velocity (:meth:`step_velocity`, or Vⁿ when
        dt is not given)."""
        V = self.boundary_velocity(u) if dt is None else self.step_velocity(u, dt, record)
        if self._topology.holds(self.mesh):
            return self._topology.extension(V)
        from femfib.network.ale import harmonic_extension

        return harmonic_extension(self.mesh, self.loop, V)

    def outline_load(self) -> np.ndarray | None:
        """The line tension's load on the network's velocity dofs at the present outline (None without
        ``domain.tension``): the traction γ H of the recovered curvature, zero at the pins (module
        docstring)."""
        if not self.tension:
            return None
        return self._load_at(self.mesh.p[:, self.loop].T)

    def _load_at(self, xy: np.ndarray) -> np.ndarray:
        """The tension's load (n_dofs,) with the outline's vertices at xy (k, 2) (the present network's
        dofs: a small displacement of the present outline)."""
        net = self.model.network
        vertex, midpoint = tension_load(xy, self.tension, self.pinned, order=net.order)
        load = np.zeros(net.n_dofs)
        np.add.at(load, net.vertex_dofs[self.loop], vertex)
        if midpoint is not None:
            topo = self._topology
            if topo.holds(self.mesh):
                facets = topo.edge_facets
            else:  # pragma: no cover - the model is always on its topology's mesh when it moves
                facets = _Topology(net, None, self.loop).edge_facets
            np.add.at(load, net.facet_dofs[:, facets].T, midpoint)
        return load

    def _smooth_rate(self) -> float:
        """The tension's stiffest rate on a smooth outline at the present shortest edge (module docstring)."""
        nw = self.scene.network
        c = nw.lam - 2.0 * nw.mu / 3.0
        mobility = (c + 2.0 * nw.mu) / (2.0 * nw.mu * (c + nw.mu))
        return TENSION_RATE * self.tension * mobility / self._shortest_edge()

    def tension_rate(self) -> float:
        """λ_max of the outline's linearised normal motion under its tension at the present outline: the
        largest |eigenvalue| of J: δ ↦ n·u(δ) at the vertices, u the network's response to the load's
        change under normal displacements δ n (zero at the pins), by Arnoldi iteration (ARPACK, a network
        solve a product, finite differences of the load; seeded: the same at every run)."""
        import scipy.sparse.linalg as spla

        from femfib.network.ale import vertex_normals

        net = self.model.network
        xy = self.mesh.p[:, self.loop].T
        n = vertex_normals(xy)
        free = np.ones(len(xy))
        free[self.pinned] = 0.0
        base = self._load_at(xy)
        eps = 1e-6 * self._shortest_edge()

        def apply(v):
            v = np.asarray(v, dtype=float).ravel() * free
            du = net.solve((self._load_at(xy + eps * v[:, None] * n) - base) / eps)
            return (net.velocity_at_vertices(du)[self.loop] * n).sum(axis=1) * free

        k = len(xy)
        J = spla.LinearOperator((k, k), matvec=apply, dtype=float)
        v0 = np.random.default_rng(0).standard_normal(k) * free
        try:
            vals = spla.eigs(J, k=1, which="LM", v0=v0, tol=RATE_TOL, ncv=min(k - 1, 24), maxiter=RATE_ITERATIONS)[0]
            return float(np.abs(vals).max())
        except spla.ArpackNoConvergence as e:  # pragma: no cover - the estimates so far, with a margin
            return 1.2 * float(np.abs(e.eigenvalues).max()) if len(e.eigenvalues) else self._smooth_rate()

    def _measure_rate(self) -> None:
        self._rate, self._rate_estimate = self.tension_rate(), self._smooth_rate()

    def prepare(self, dt: float, adaptive: bool) -> str | None:
        """At the start of a run of time step dt: the tension's stiffest rate measured, and its treatment
        chosen by solver.tension_scheme (module docstring; auto: explicit where dt λ_max < TENSION_EXPLICIT
        or the steps are adaptive, linearised implicit otherwise). Returns what was chosen, one line (None
        without a tension)."""
        if not self.tension:
            return None
        self._measure_rate()
        x, scheme = dt * self._rate, self.scene.solver.tension_scheme
        if scheme == "explicit" or (scheme == "auto" and (adaptive or x < TENSION_EXPLICIT)):
            why = (
                "asked for"
                if scheme == "explicit"
                else "adaptive steps stay below it"
                if adaptive
                else f"explicit up to {TENSION_EXPLICIT:g}"
            )
            return f"line tension explicit (second-order outline): dt λ_max = {x:.3g} ({why})"
        self._go_implicit(dt)
        return f"line tension linearised implicit (first-order outline): dt λ_max = {x:.3g}" + (
            f", above the explicit {TENSION_EXPLICIT:g} (λ_max {self._rate:.3g}, the outline's stiffest mode)"
            if scheme == "auto"
            else " (asked for)"
        )

    def _go_implicit(self, dt: float) -> None:
        self.implicit_dt = float(dt)
        self.use_rebuilt()

    def stiffened(self, dt: float) -> str | None:
        """With solver.tension_scheme = "auto" at fixed steps dt: the tension taken implicitly from now on
        where the outline has stiffened past the explicit limit (dt λ_max ≥ TENSION_EXPLICIT); the line
        saying so, or None."""
        if not self.tension or self.implicit_dt or self.scene.solver.tension_scheme != "auto":
            return None
        x = dt / self.stable_dt()
        if x < TENSION_EXPLICIT:
            return None
        self._go_implicit(dt)
        return f"line tension linearised implicit from here (first-order outline): dt λ_max reached {x:.3g}"

    def stable_dt(self) -> float:
        """The largest explicit step the line tension allows at the present outline, 1/λ_max (module
        docstring: measured at the start and after each remesh, followed by the smooth estimate in
        between); inf without a tension or with its implicit treatment."""
        if not self.tension or self.implicit_dt:
            return np.inf
        rate = self._smooth_rate()
        if self._rate is not None and self._rate_estimate:
            rate *= self._rate / self._rate_estimate
        return 1.0 / rate

    def outline_error(self, record: dict | None, u_new, dt: float) -> float:
        """The local error (a length, max over the outline's vertices) of the step of size dt just taken
        from the level with record `record`, u_new the network velocity at the new level: the distance
        between the Adams–Bashforth step and the trapezoidal rule's, (dt/2)|Vⁿ⁺¹ − Vⁿ − r(Vⁿ − Vⁿ⁻¹)| with
        r = dt/hₙ₋₁ (forward Euler's step: (dt/2)|Vⁿ⁺¹ − Vⁿ|)."""
        V0 = self._velocity
        if V0 is None:
            return 0.0
        V1 = self.boundary_velocity(u_new)
        if V1.shape != V0.shape:  # pragma: no cover - the loop is kept through a step
            return 0.0
        d = V1 - V0
        prev, h = (record or {}).get("velocity"), (record or {}).get("dt", 0.0)
        if prev is not None and h > 0 and np.shape(prev) == V0.shape:
            d = d - (dt / h) * (V0 - np.asarray(prev))
        return 0.5 * dt * float(np.abs(d).max())

    # -- one step --------------------------------------------------------------------------------

    def advance(self, m, b, u, dt: float, record: dict | None = None, w: np.ndarray | None = None):
        """(m, b, advection substeps) at the next level, the model moved onto its mesh (no remesh: see
        :meth:`remesh_due`). `record`: the present level's :meth:`record` (the outline's previous
        velocity, for the second-order step); `w`: a prescribed mesh velocity (nv, 2) instead of the
        outline's (tests)."""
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

        times = self.timings
        if self.implicit_dt and abs(dt - self.implicit_dt) > 1e-12 * dt:
            raise MeshMotionError(
                f"the line tension's implicit part was made for steps of {self.implicit_dt:g}, not {dt:g}"
            )
        mesh, net, tr = self.mesh, self.model.network, self.model.transport
        topo = self._topology if self._topology.holds(mesh) else None
        with times("mesh velocity"):
            velocity = self.boundary_velocity(u) if w is None else None
            if w is None:
                # Adams–Bashforth, or forward Euler with the velocity of the implicit tension
                V = velocity if self.implicit_dt else self.step_velocity(u, dt, record)
                w = topo.extension(V) if topo is not None else self.mesh_velocity(u, dt, record)
            w = np.asarray(w, float)
        with times("mesh checks"):
            new = moved_mesh(mesh, w, dt)
            over = turned_over(mesh.p, new.p, mesh.t)
            if over.any():
                k = int(np.argmax(over))
                x, y = mesh.p[:, mesh.t[:, k]].mean(axis=1)
                raise MeshMotionError(self._turned_over(k, x, y, dt))
            at = outline_crossing(new.p[:, self.loop].T)
            if at is not None:
                raise MeshMotionError(
                    f"the outline crosses itself near ({at[0]:.4g}, {at[1]:.4g}): the network draws it into a cusp "
                    "whose sides pass through each other; stop the run earlier, spread the contraction there, or "
                    "give the outline a line tension (domain.tension)"
                )
            q = radius_ratios(new.p, new.t)
        sub = 0
        if tr is not None:
            with times("bound myosin"):
                if tr.dg_order == 0:
                    ends, mid = facet_velocities(net, u)
                    m, sub = ale_bound_step(mesh, m, ends, mid, w, dt, flip=topo.flips if topo is not None else None)
                else:
                    m, sub = ale_dg1_step(mesh, m, u, w, dt, net.element, self.scene.myosin, tr.limit)
        net1, tr1 = self._discretise(new)
        if tr is not None:
            with times("free myosin"):
                p1 = topo.p1 if topo is not None and tr.free_order == 1 else None
                b = ale_free_step(mesh, b, w, dt, tr.Mb, tr1.Mb, p1=p1)
            with times("exchange"):
                m, b = tr1.react_diffuse(m, b, dt)
        self._install(new, net1, tr1)
        self._solver = net1.lu
        self.last_quality = float(q.min())
        self._velocity, self._dt = velocity, dt
        return m, b, sub

    def remesh_due(self, dt: float | None = None) -> bool:
        """True when a triangle's radius ratio is below solver.remesh_quality, or when the next step dt
        would be above the line tension's explicit limit (:meth:`stable_dt`, which the shortest outline
        edge sets) while outline vertices crowd closer than COARSEN_EDGE mesh sizes (a remesh drops them);
        but not again while what the last remesh left (set by the outline, whose vertices a remesh keeps:
        a spike at a pin) has not fallen by a further 30 %."""
        floor = self._after_remesh
        if 0 < self.last_quality < self.scene.solver.remesh_quality and (
            floor is None or self.last_quality < 0.7 * floor
        ):
            return True
        if not self.tension or dt is None or dt <= self.stable_dt():
            return False
        edge, last = self._shortest_edge(), self._edge_after_remesh
        return edge < COARSEN_EDGE * self.remesh_size and (last is None or edge < 0.7 * last)

    def _shortest_edge(self) -> float:
        xy = self.mesh.p[:, self.loop].T
        return float(np.linalg.norm(np.roll(xy, -1, axis=0) - xy, axis=1).min())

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
                remedy = "raise domain.tension" if self.tension else "give the outline a line tension (domain.tension)"
                return (
                    f"the outline has pinched to a spike at the pin domain.pins[{j}] ({px:.4g}, {py:.4g}) and folds "
                    f"over {at}: the network retracts around the pin, which does not move; {remedy}, move or drop "
                    "the pin, or stop the run earlier"
                )
        return (
            f"the moving mesh turns over a triangle {at} in one step of dt = {dt:g}: lower time.dt, or raise "
            f"solver.remesh_quality (now {self.scene.solver.remesh_quality:g}) to remesh sooner"
        )

    def remesh(self, m, b, mesh_size: float | None = None, fibers=()):
        """(m, b) on a new mesh of the present outline, carried over conservatively
        (:mod:`femfib.network.remap`: P0 m by exact overlap, limited P1-DG by the exact L2 projection of
        its linear pieces on the overlaps (second order, then limited), b interpolated with a constant
        fix-up; ∫ m and ∫ b kept to round-off). gmsh keeps every outline vertex but those closer than
        COARSEN_EDGE mesh sizes to a neighbour (pins are kept): an outline whose vertices are spaced well
        is the same polygon. The new mesh has size `mesh_size` (default solver.mesh_size, or the median edge
        of a solver.mesh_file's mesh), graded to
        solver.fiber_mesh_size near the present `fibers` (FiberStates) as the first mesh was near their
        initial polylines. The velocity is solved afresh on it by the time loop; the fibers do not
        change."""
        from femfib.network.ale import coarsened_outline
        from femfib.network.remap import interpolate_free, overlap_matrix, remap_bound, remap_dg1

        old, net, tr = self.mesh, self.model.network, self.model.transport
        sc = self.scene
        h = mesh_size or self.remesh_size
        xy = coarsened_outline(self.outline(), COARSEN_EDGE * h, self.pinned)
        hr = sc.solver.fiber_mesh_size
        lines = []
        if fibers and hr is not None and hr < h:
            lines = [np.vstack([f.X, f.X[:1]]) if f.closed else np.asarray(f.X) for f in fibers]
        cell_mesh = self.mesher(xy, h, refine_near=lines or None, refine_size=hr if lines else None)
        new = cell_mesh.to_skfem()
        net1, tr1 = self._discretise(new)
        if tr is not None:
            W = overlap_matrix(old.p, old.t, new.p, new.t)
            if tr.dg_order == 0:
                m = remap_bound(m, W, tr.areas, tr1.areas)
            else:
                m = tr1.limit(remap_dg1(m, old.p, old.t, new.p, new.t, tr.areas, tr1.areas), slopes=False)
            b = interpolate_free(b, net.locator, old.t, new.p.T, tr.wb, tr1.wb)
        self._install(new, net1, tr1)
        self.model.mesh = cell_mesh
        self.remeshes += 1
        self._velocity, self._dt = None, 0.0  # the next step starts with forward Euler
        self.last_quality = float(self.quality().min())
        self._after_remesh = self.last_quality
        self._edge_after_remesh = self._shortest_edge()
        if self.tension and not self.implicit_dt:
            self._measure_rate()
        return m, b
