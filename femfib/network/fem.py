"""Finite-element network: vector P2 (or P1) velocity on a triangle mesh, with scikit-fem.

Weak form (DESIGN.md, "Equations"): find u such that for every test v

    ∫ 2μ ε(u):ε(v) + (λ − 2μ/3) div u div v + ζ u·v  =  −∫ m div v  +  Σ_k F_k · v(X_k),

the natural boundary condition being the no-stress condition σ·n = 0. The matrix A does not
change in time: it is assembled and factored (SuperLU) once, at construction.

Velocity dof ordering is scikit-fem's ``ElementVector`` ordering (the two components of one
scalar dof are adjacent); this module never assumes it: the map from (scalar dof, component)
to vector dof is read from the bases' ``element_dofs`` (``FEMNetwork.component_dofs``).

Point loads and interpolation use the *scalar* Lagrange basis evaluated at the points
(scikit-fem's ``probes`` fails for vector elements, its issue #973, and its element finder does
not say which point is outside), interleaved into the vector dofs: ``P`` has rows ``2i + c``
(point i, component c). The spread of point forces is ``P.T @ F.ravel()``, so spread and
interpolation are adjoint by construction.
"""

from __future__ import annotations

import functools
import time as _time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import skfem
from scipy.spatial import cKDTree
from skfem import Basis, BilinearForm, ElementTriP1, ElementTriP2, ElementVector, LinearForm, asm
from skfem.helpers import ddot, div, dot, sym_grad

from femfib.network import OutsideDomainError, index_dtype
from femfib.network.dg import dg_element
from femfib.network.fem_myosin import FEMMyosin

__all__ = [
    "FEMNetwork",
    "build_fem",
    "viscous_form",
    "bulk_form",
    "drag_form",
    "myosin_form",
    "traction_form",
    "body_force_form",
    "PointLocator",
    "locate_or_mark",
]


# ----------------------------------------------------------------------------- weak forms


def viscous_form(mu: float) -> BilinearForm:
    """∫ 2μ ε(u):ε(v)."""

    @BilinearForm
    def viscous(u, v, w):
        return 2.0 * mu * ddot(sym_grad(u), sym_grad(v))

    return viscous


def bulk_form(mu: float, lam: float) -> BilinearForm:
    """∫ (λ − 2μ/3) div u div v."""
    c = lam - 2.0 * mu / 3.0

    @BilinearForm
    def bulk(u, v, w):
        return c * div(u) * div(v)

    return bulk


def drag_form(zeta: float) -> BilinearForm:
    """∫ ζ u·v (friction with the substrate)."""

    @BilinearForm
    def drag(u, v, w):
        return zeta * dot(u, v)

    return drag


@BilinearForm
def myosin_form(m, v, w):
    """Coupling −∫ m div v (trial m scalar, test v vector): the load of the active stress m I."""
    return -m * div(v)


def body_force_form(f) -> LinearForm:
    """∫ f·v for a callable f(x, y) -> (2, ...) array (manufactured solutions)."""

    @LinearForm
    def body(v, w):
        fx = f(w.x[0], w.x[1])
        return fx[0] * v[0] + fx[1] * v[1]

    return body


def traction_form(g) -> LinearForm:
    """∫_∂Ω g·v on a FacetBasis; g(x, y, nx, ny) -> (2, ...) (use the discrete normal w.n)."""

    @LinearForm
    def traction(v, w):
        gx = g(w.x[0], w.x[1], w.n[0], w.n[1])
        return gx[0] * v[0] + gx[1] * v[1]

    return traction


# ----------------------------------------------------------------------------- point location


class PointLocator:
    """Find the triangle containing each point and its reference coordinates.

    Candidates come from a k-d tree of centroids; a point none of them contains is checked
    against every triangle; a point that no triangle contains (barycentric coordinates all
    ≥ −tol, tol relative to the triangle) raises :class:`OutsideDomainError` naming the first.
    """

    def __init__(self, mesh, tol: float = 1e-10, k: int = 8, inverse_jacobians: np.ndarray | None = None):
        self.mesh = mesh
        p, t = mesh.p, mesh.t
        self.b = p[:, t[0]].T  # (nt, 2)
        if inverse_jacobians is None:
            A = np.stack([p[:, t[1]] - p[:, t[0]], p[:, t[2]] - p[:, t[0]]], axis=-1)  # (2, nt, 2): A[i, e, j]
            A = np.moveaxis(A, 1, 0)  # (nt, 2, 2), columns: edge vectors
            inverse_jacobians = np.linalg.inv(A)
        self.Ainv = inverse_jacobians  # (nt, 2, 2): reference coordinates per unit of x − b
        self.k = min(k, t.shape[1])
        self.tol = tol
        self.reach = reach_of(p, t)  # (locate_or_mark)

    @functools.cached_property
    def tree(self):
        """A k-d tree of the triangles' centroids (made at the first search outside the hinted cells)."""
        p, t = self.mesh.p, self.mesh.t
        return cKDTree(p[:, t].mean(axis=1).T)

    def _ref(self, X, cells):
        d = X - self.b[cells]
        return np.einsum("nij,nj->ni", self.Ainv[cells], d)

    @staticmethod
    def min_barycentric(xi):
        return np.minimum(np.minimum(xi[..., 0], xi[..., 1]), 1.0 - xi[..., 0] - xi[..., 1])

    def __call__(self, X: np.ndarray, hint: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(cells (n,), reference coordinates (n, 2)) of the points X (n, 2).

        hint: a guess of each point's triangle (e.g. where it was a step ago); points found in
        their guessed triangle skip the tree search."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        n = X.shape[0]
        if n == 0:
            return np.zeros(0, dtype=np.int64), np.zeros((0, 2))
        if not np.all(np.isfinite(X)):
            i = int(np.argmax(~np.all(np.isfinite(X), axis=1)))
            raise OutsideDomainError(i, X[i], f"point {i} is not finite: {tuple(X[i])}")
        if hint is not None and len(hint) == n:
            hint = np.asarray(hint, dtype=np.int64)
            xi = self._ref(X, hint)
            ok = self.min_barycentric(xi) >= -self.tol
            if ok.all():
                return hint, xi
            rest = np.flatnonzero(~ok)
            try:
                cells, xi_rest = self(X[rest])
            except OutsideDomainError as e:
                raise OutsideDomainError(int(rest[e.index]), e.point) from None
            out_c, out_xi = hint.copy(), xi
            out_c[~ok], out_xi[~ok] = cells, xi_rest
            return out_c, out_xi
        _, cand = self.tree.query(X, self.k)
        cand = np.asarray(cand).reshape(n, -1)
        d = X[:, None, :] - self.b[cand]
        xi = np.einsum("nkij,nkj->nki", self.Ainv[cand], d)
        mb = self.min_barycentric(xi)
        best = np.argmax(mb, axis=1)
        cells = cand[np.arange(n), best]
        bestval = mb[np.arange(n), best]
        bad = np.flatnonzero(bestval < -self.tol)
        for i in bad:  # rare: full search
            d = X[i] - self.b
            xi_all = np.einsum("nij,nj->ni", self.Ainv, d)
            mb_all = self.min_barycentric(xi_all)
            j = int(np.argmax(mb_all))
            if mb_all[j] < -self.tol:
                raise OutsideDomainError(int(i), X[i])
            cells[i] = j
        return cells, self._ref(X, cells)


def locate_or_mark(locator, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(cells, reference coordinates, inside) of points X (n, d) with a :class:`PointLocator` or
    :class:`~femfib.network.fem3d.PointLocator3D`: as the locator itself, but a point no cell holds
    (or a point that is not finite) is marked outside (cell −1) instead of raising. A cell holding
    X has its centroid within the cell's own reach (largest centroid–vertex distance) of X, so a
    point that none of its k nearest centroids' cells holds is checked against the cells whose
    centroids lie within the mesh's largest reach: exact, and cheap for points far outside."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    n, d = X.shape
    cells = np.full(n, -1, dtype=np.int64)
    xi = np.zeros((n, d))
    finite = np.all(np.isfinite(X), axis=1)
    idx = np.flatnonzero(finite)
    if not len(idx):
        return cells, xi, cells >= 0
    _, cand = locator.tree.query(X[idx], locator.k)
    cand = np.asarray(cand).reshape(len(idx), -1)
    ref = np.einsum("nkij,nkj->nki", locator.Ainv[cand], X[idx, None, :] - locator.b[cand])
    mb = locator.min_barycentric(ref)
    best = np.argmax(mb, axis=1)
    ok = mb[np.arange(len(idx)), best] >= -locator.tol
    cells[idx[ok]] = cand[ok, best[ok]]
    reach = locator.reach
    for i in idx[~ok]:
        near = np.asarray(locator.tree.query_ball_point(X[i], reach), dtype=np.int64)
        if not len(near):
            continue  # farther than any cell's reach from every centroid: outside
        r = np.einsum("nij,nj->ni", locator.Ainv[near], X[i] - locator.b[near])
        m = locator.min_barycentric(r)
        j = int(np.argmax(m))
        if m[j] >= -locator.tol:
            cells[i] = near[j]
    inside = cells >= 0
    c = cells[inside]
    xi[inside] = np.einsum("nij,nj->ni", locator.Ainv[c], X[inside] - locator.b[c])
    return cells, xi, inside


def reach_of(p: np.ndarray, t: np.ndarray) -> float:
    """The largest distance from a cell's centroid to its vertices (p (d, n_points), t (k, n_cells))."""
    P = p[:, t]  # (d, k, n_cells)
    return float(np.sqrt(((P - P.mean(axis=1, keepdims=True)) ** 2).sum(axis=0)).max()) * (1 + 1e-9)


# ----------------------------------------------------------------------------- network


def reference_basis(element, xi: np.ndarray, nloc: int) -> np.ndarray:
    """The values (nloc, n) of `element`'s local basis at reference points xi (n, dim): P1 and P2
    on triangles in closed form (scikit-fem's polynomials and order, without their gradients),
    any other element through its ``lbasis``."""
    if isinstance(element, (ElementTriP1, ElementTriP2)):
        x, y = xi[:, 0], xi[:, 1]
        l0 = 1.0 - x - y
        if isinstance(element, ElementTriP1):
            return np.stack([l0, x, y])
        # vertices λ(2λ − 1), then the edges 0–1, 1–2, 0–2: 4 λᵢ λⱼ
        return np.stack(
            [l0 * (2.0 * l0 - 1.0), x * (2.0 * x - 1.0), y * (2.0 * y - 1.0), 4.0 * l0 * x, 4.0 * x * y, 4.0 * l0 * y]
        )
    return np.array([element.lbasis(xi.T, k)[0] for k in range(nloc)])


class LagrangePoints:
    """What a vector Lagrange network (2D or 3D, ``dim`` components) does with points: the
    interpolation matrix from located cells, spreading point forces, values and speeds at the
    Lagrange nodes, sampling. Needs ``element_dofs`` (the vector basis's, (dim n_local, n_elements)),
    ``n_local`` (scalar dofs per element), ``scalar_element``, ``n_dofs``, ``component_dofs`` and
    ``nodes``."""

    dim = 2

    def _point_matrix(self, cells: np.ndarray, xi: np.ndarray) -> sp.csr_matrix:
        """P (dim N × n_dofs) for points at reference coordinates xi in `cells`: row dim·i + c
        holds the nloc basis functions of point i's cell (a fixed pattern, filled directly)."""
        d, n = self.dim, len(cells)
        nloc = self.n_local
        phi = reference_basis(self.scalar_element, xi, nloc)  # (nloc, n)
        vd = self.element_dofs  # (d nloc, n_elements), rows d k + c
        cols = vd[:, cells].reshape(nloc, d, n).transpose(2, 1, 0)  # (n, d, nloc)
        data = np.broadcast_to(phi.T[:, None, :], (n, d, nloc))
        itype = index_dtype(self.n_dofs, d * n * nloc)
        indptr = np.arange(0, d * n * nloc + 1, nloc, dtype=itype)
        return sp.csr_matrix(
            (np.ascontiguousarray(data).ravel(), np.ascontiguousarray(cols, dtype=itype).ravel(), indptr),
            shape=(d * n, self.n_dofs),
            copy=False,
        )

    def spread(self, X: np.ndarray, F: np.ndarray) -> np.ndarray:
        """Load vector of point forces F (N, dim) at X (N, dim): Σ_k F_k · v(X_k)."""
        return self.interpolation(X).T @ np.asarray(F, dtype=float).ravel()

    def nodal_values(self, u: np.ndarray) -> np.ndarray:
        """(n_nodes, dim) velocity at the Lagrange nodes (vertices, and edge midpoints for P2)."""
        return np.asarray(u)[self.component_dofs]

    def max_speed(self, u: np.ndarray) -> float:
        return float(np.max(np.linalg.norm(self.nodal_values(u), axis=1)))

    def node_speeds(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(positions (n, dim), |u| (n,)) at the Lagrange nodes, as max_speed measures them."""
        return self.nodes, np.linalg.norm(self.nodal_values(u), axis=1)

    def sample(self, u: np.ndarray, points: np.ndarray, outside: float | None = None) -> np.ndarray:
        """The velocity (n, dim) at points (n, dim). A point outside the mesh raises
        :class:`OutsideDomainError`, or with `outside` (a number, e.g. NaN) gets that value."""
        if outside is None:
            return (self.interpolation(points) @ u).reshape(-1, self.dim)
        X = np.atleast_2d(np.asarray(points, dtype=float)).reshape(-1, self.dim)
        cells, xi, inside = locate_or_mark(self.locator, X)
        out = np.full((len(X), self.dim), float(outside))
        if inside.any():
            out[inside] = (self._point_matrix(cells[inside], xi[inside]) @ u).reshape(-1, self.dim)
        return out


class FEMNetwork(LagrangePoints):
    """The network force balance on a skfem.MeshTri with vector P2 (order=2) or P1 velocity.

    Attributes: ``basis`` (vector CellBasis), ``scalar_basis``, ``operator`` (A, CSR),
    ``n_dofs``, ``spacing`` (mean edge length of the mesh; ``spacing_near(X)`` gives the mean
    edge length of the triangles containing X), ``component_dofs`` ((n_nodes, 2): vector dof of
    each Lagrange node and component), ``nodes`` ((n_nodes, 2) Lagrange node coordinates),
    ``factor_time`` (s). ``factor=False``: no factorisation (a network that only interpolates, such as
    the one of a saved frame of a free outline's run). A moving mesh's network comes with its
    ``operator`` assembled and a ``solver`` (anything with ``solve(load)``) made elsewhere
    (:mod:`femfib.network.ale`).
    """

    def __init__(
        self,
        mesh,
        network,
        order: int = 2,
        permc_spec: str = "MMD_AT_PLUS_A",
        factor: bool = True,
        operator: sp.csr_matrix | None = None,
        solver=None,
    ):
        if order not in (1, 2):
            raise ValueError(f"velocity order must be 1 or 2, got {order}")
        self.mesh = mesh
        self.network = network
        self.order = order
        self.intorder = 2 * order  # exact for every term with P1/P2 velocity and P0/P1 myosin
        selem = ElementTriP2() if order == 2 else ElementTriP1()
        self.scalar_element = selem
        self.element = ElementVector(selem)
        self.n_dofs = int(self.basis.N)
        mu, lam, zeta = network.mu, network.lam, network.zeta
        self.forms = {"viscous": viscous_form(mu), "bulk": bulk_form(mu, lam), "drag": drag_form(zeta)}
        if operator is None:
            operator = sum(asm(f, self.basis) for f in self.forms.values())
        self.operator = operator.tocsr()
        t0 = _time.perf_counter()
        if solver is not None:  # a solver of this operator made elsewhere (a moving mesh's)
            self.lu = solver
        elif not factor:  # sampling and interpolation only (a saved frame's mesh): no solve
            self.lu = None
        elif permc_spec in ("MMD_AT_PLUS_A",):
            self.lu = spla.splu(self.operator.tocsc(), permc_spec=permc_spec, options=dict(SymmetricMode=True))
        else:
            self.lu = spla.splu(self.operator.tocsc(), permc_spec=permc_spec)
        self.factor_time = _time.perf_counter() - t0

        # (scalar node, component) -> vector dof, from the element dof tables
        sd, vd = self.scalar_basis.element_dofs, self.basis.element_dofs
        nloc = sd.shape[0]
        comp = np.empty((self.scalar_basis.N, 2), dtype=np.int64)
        for k in range(nloc):
            for c in range(2):
                comp[sd[k], c] = vd[2 * k + c]
        self.component_dofs = comp
        self.element_dofs, self.n_local = vd, nloc
        self.facet_dofs = self.basis.facet_dofs  # (2, n_facets) for P2, (0, n_facets) for P1
        self.vertex_dofs = comp[self.scalar_basis.nodal_dofs[0]]  # (n_vertices, 2)
        # each Lagrange node is a vertex (P1, P2) or a facet's midpoint (P2): the mean of these two vertices
        ends = np.empty((self.scalar_basis.N, 2), dtype=np.int64)
        ends[self.scalar_basis.nodal_dofs[0]] = np.arange(mesh.p.shape[1])[:, None]
        if order == 2:
            ends[self.scalar_basis.facet_dofs[0]] = mesh.facets.T
        self._node_ends = ends
        self._locate(mesh, self.scalar_basis.doflocs.T.copy())
        self._coupling: dict[int, sp.csr_matrix] = {}

    def _locate(self, mesh, nodes=None, inverse_jacobians=None) -> None:
        """The geometry of the present vertex positions: the Lagrange nodes (given, or each the mean of
        its two ends), the edges, the point locator."""
        if nodes is None:
            nodes = 0.5 * (mesh.p[:, self._node_ends[:, 0]] + mesh.p[:, self._node_ends[:, 1]]).T
        self.nodes = nodes
        edges = mesh.p[:, mesh.facets[1]] - mesh.p[:, mesh.facets[0]]
        self.edge_lengths = np.linalg.norm(edges, axis=0)
        self.spacing = float(self.edge_lengths.mean())
        self.locator = PointLocator(mesh, inverse_jacobians=inverse_jacobians)
        self._last_cells = None  # triangles of the last interpolated points: the next search starts there

    @functools.cached_property
    def basis(self):
        """The vector Lagrange CellBasis (made when first asked for on a moved mesh)."""
        return Basis(self.mesh, self.element, intorder=self.intorder)

    @functools.cached_property
    def scalar_basis(self):
        return Basis(self.mesh, self.scalar_element, intorder=self.intorder)

    def on_moved_mesh(
        self, mesh, operator: sp.csr_matrix, solver, coupling: dict | None = None, inverse_jacobians=None
    ) -> FEMNetwork:
        """This network on `mesh`, the same triangles with their vertices moved: the dof tables shared,
        the geometry (nodes, edges, point locator) recomputed, the operator (and the myosin's coupling
        matrices, ``{dg_order: B}``) assembled elsewhere, ``solver`` anything with ``solve(load)``;
        ``inverse_jacobians`` (nt, 2, 2) the triangles' J⁻¹ if known. The bases are made only if
        something asks for them."""
        new = object.__new__(FEMNetwork)
        keep = ("network", "order", "intorder", "scalar_element", "element", "n_dofs", "forms", "component_dofs")
        keep += ("element_dofs", "n_local", "facet_dofs", "vertex_dofs", "_node_ends")
        new.__dict__.update({k: self.__dict__[k] for k in keep})
        new.mesh, new.operator, new.lu, new.factor_time = mesh, operator, solver, 0.0
        new._locate(mesh, inverse_jacobians=inverse_jacobians)
        new._last_cells = self._last_cells  # the fibers have moved little: start the search where they were
        new._coupling = dict(coupling or {})
        return new

    # -- the interface -------------------------------------------------------------------

    def solve(self, load: np.ndarray) -> np.ndarray:
        return self.lu.solve(np.asarray(load, dtype=float))

    def coupling_matrix(self, dg_order: int = 0) -> sp.csr_matrix:
        """B (n_dofs × n_m) with B @ m = −∫ m div v, m in P0 (dg_order 0) or P1-DG (1)."""
        if dg_order not in self._coupling:
            mb = Basis(self.mesh, dg_element(dg_order), intorder=self.intorder)
            self._coupling[dg_order] = asm(myosin_form, mb, self.basis).tocsr()
        return self._coupling[dg_order]

    def myosin_load(self, m: np.ndarray) -> np.ndarray:
        """−∫ m div v; m is bound myosin in P0 (one value per triangle) or P1-DG (3 per triangle,
        scikit-fem's ElementTriDG(ElementTriP1) ordering): told apart by its length."""
        m = np.asarray(m, dtype=float)
        nt = self.mesh.t.shape[1]
        if m.shape == (nt,):
            return self.coupling_matrix(0) @ m
        if m.shape == (3 * nt,):
            return self.coupling_matrix(1) @ m
        raise ValueError(f"bound myosin has {m.shape} values; expected {nt} (P0) or {3 * nt} (P1-DG)")

    def interpolation(self, X: np.ndarray) -> sp.csr_matrix:
        """P (2N × n_dofs): rows 2i, 2i+1 give u_x, u_y at point i."""
        X = np.atleast_2d(np.asarray(X, dtype=float)).reshape(-1, 2)
        n = X.shape[0]
        hint = self._last_cells if self._last_cells is not None and len(self._last_cells) == n else None
        cells, xi = self.locator(X, hint=hint)
        self._last_cells = cells
        return self._point_matrix(cells, xi)

    def velocity_at_vertices(self, u: np.ndarray) -> np.ndarray:
        return np.asarray(u)[self.vertex_dofs]

    def gradient_max(self, u: np.ndarray) -> float:
        """Largest Frobenius norm of ∇u over the quadrature points (the paper's max flow gradient)."""
        g = self.basis.interpolate(u).grad  # (2, 2, nt, nq)
        return float(np.sqrt((g**2).sum(axis=(0, 1))).max())

    def spacing_near(self, X: np.ndarray) -> float:
        """Mean edge length of the triangles containing the points X."""
        cells, _ = self.locator(X)
        return float(self.edge_lengths[self.mesh.t2f[:, np.unique(cells)]].mean())

    # -- helpers for tests and studies -----------------------------------------------------

    def load_from(self, body=None, traction=None) -> np.ndarray:
        """∫ f·v + ∫_∂Ω g·v for callables f(x, y), g(x, y, nx, ny) (manufactured solutions)."""
        b = np.zeros(self.n_dofs)
        if body is not None:
            b += asm(body_force_form(body), Basis(self.mesh, self.basis.elem, intorder=self.intorder + 4))
        if traction is not None:
            fb = skfem.FacetBasis(self.mesh, self.basis.elem, intorder=self.intorder + 4)
            b += asm(traction_form(traction), fb)
        return b

    def errors(self, u: np.ndarray, exact, grad_exact) -> tuple[float, float]:
        """(L2 error, H1-seminorm error) against exact(x, y) -> (2, ...) and
        grad_exact(x, y) -> (2, 2, ...) (grad[i, j] = ∂u_i/∂x_j)."""
        qb = Basis(self.mesh, self.basis.elem, intorder=self.intorder + 4)
        uh = qb.interpolate(u)
        x = np.asarray(qb.global_coordinates())
        e = np.asarray(uh) - exact(x[0], x[1])
        ge = uh.grad - grad_exact(x[0], x[1])
        dx = qb.dx
        return float(np.sqrt(((e**2).sum(axis=0) * dx).sum())), float(np.sqrt(((ge**2).sum(axis=(0, 1)) * dx).sum()))


def build_fem(mesh, scene):
    """(FEMNetwork, FEMMyosin or None) for a scene, on a skfem.MeshTri (or an object with .to_skfem())."""
    if hasattr(mesh, "to_skfem"):
        mesh = mesh.to_skfem()
    if scene.network is None:
        raise ValueError("scene has no [network]: the FEM network needs one")
    net = FEMNetwork(mesh, scene.network, order=scene.solver.order)
    myo = None
    if scene.myosin is not None:
        myo = FEMMyosin(mesh, scene.myosin, net, dg_order=scene.solver.myosin_order)
    return net, myo
