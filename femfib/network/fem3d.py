"""Finite-element network in three dimensions: vector P2 (or P1) velocity on tetrahedra, scikit-fem.

The weak form is the 2D one (DESIGN.md, "Equations"; :mod:`femfib.network.fem`): find u with, for
every test v,

    ∫ 2μ ε(u):ε(v) + (λ − 2μ/3) div u div v + ζ u·v + ∫_basal k u·v
        =  −∫ m div v  +  Σ_k F_k · v(X_k),

the natural boundary condition being no stress, σ·n = 0, except that on the face named ``basal``
(a mesh from :mod:`femfib.meshes3d`) an optional friction with the substrate, coefficient
``basal_friction`` = k (force per area per velocity), adds the traction −k u. The bulk forms are
those of the 2D module (they are dimension-free); the matrix A does not change in time.

Solvers (``solver=``): ``"direct"`` factors A once with SuperLU (symmetric mode, MMD_AT_PLUS_A);
``"amg-cg"`` runs conjugate gradients preconditioned by pyamg's smoothed aggregation, built once
with the six rigid-body modes as near-null space, warm-started from the last solution;
``"auto"`` picks by the number of unknowns (:data:`DIRECT_MAX_DOFS`, measured by
studies/bench_network_3d.py); ``"none"`` only assembles (for callers that impose Dirichlet
conditions on ``operator`` themselves, e.g. ζ = 0 drag problems, where A alone is singular).

Point loads and interpolation use the scalar Lagrange basis at the points (scikit-fem issue #973),
interleaved into the vector dofs: ``P`` has rows ``3i + c`` (point i, component c), ``P.T`` spreads.
"""

from __future__ import annotations

import time as _time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.spatial import cKDTree
from skfem import Basis, ElementTetP1, ElementTetP2, ElementVector, FacetBasis, LinearForm, asm

from femfib.network import OutsideDomainError
from femfib.network.dg import dg_element_3d
from femfib.network.fem import LagrangePoints, bulk_form, drag_form, myosin_form, reach_of, viscous_form

__all__ = ["FEMNetwork3D", "PointLocator3D", "DIRECT_MAX_DOFS", "SOLVERS", "rigid_body_modes"]

# Above this many velocity unknowns "auto" uses AMG-preconditioned CG instead of SuperLU.
# Measured (studies/bench_network_3d.py, slab meshes, P2, loaded 2-core machine): SuperLU factors
# 18k unknowns in 3.6 s (124 MB), 40k in 30 s (445 MB), 74k in 250 s (1.27 GB, maxrss 3.3 GB) and
# then solves in 0.06 / 0.2 / 1.0 s; AMG-CG (rtol 1e-10, 25 iterations) sets up in 3–6 s and
# solves in 1.9 / 5.0 / 7.0 s (warm). Direct is cheaper after 0–41 solves at every measured size,
# so a time loop wants it as long as the factor fits: the limit is memory (the factor grows like
# n^1.7), set at the largest measured size.
DIRECT_MAX_DOFS = 80_000
SOLVERS = ("auto", "direct", "amg-cg", "none")
#: the basal face: "friction" (isotropic, ∫ k u·v) or "no-penetration" (friction k on the tangential
#: part, u·n = 0 by a penalty NO_PENETRATION_PENALTY (2μ + λ)/h on the normal part)
BASAL_CONTACTS = ("friction", "no-penetration")
NO_PENETRATION_PENALTY = 1e6


def _contact_form(k: float, kn: float):
    from skfem import BilinearForm
    from skfem.helpers import dot

    @BilinearForm
    def contact(u, v, w):
        un, vn = dot(u, w.n), dot(v, w.n)
        return k * (dot(u, v) - un * vn) + kn * un * vn

    return contact


def rigid_body_modes(nodes: np.ndarray, component_dofs: np.ndarray, n_dofs: int) -> np.ndarray:
    """(n_dofs, 6): the three translations and three rotations at the Lagrange nodes."""
    x = nodes - nodes.mean(axis=0)
    B = np.zeros((n_dofs, 6))
    for c in range(3):
        B[component_dofs[:, c], c] = 1.0
    for k, (i, j) in enumerate([(0, 1), (1, 2), (2, 0)]):  # rotation in the (i, j) plane
        B[component_dofs[:, i], 3 + k] = -x[:, j]
        B[component_dofs[:, j], 3 + k] = x[:, i]
    return B


class PointLocator3D:
    """The tetrahedron holding each point and its reference coordinates (k-d tree of centroids,
    then a full search for the rare miss); a point no tetrahedron holds (barycentric coordinates
    all ≥ −tol) raises :class:`OutsideDomainError` naming the first."""

    def __init__(self, mesh, tol: float = 1e-10, k: int = 12):
        p, t = mesh.p, mesh.t
        self.b = p[:, t[0]].T
        A = np.stack([p[:, t[1]] - p[:, t[0]], p[:, t[2]] - p[:, t[0]], p[:, t[3]] - p[:, t[0]]], axis=-1)
        self.Ainv = np.linalg.inv(np.moveaxis(A, 1, 0))  # (nt, 3, 3)
        self.tree = cKDTree(p[:, t].mean(axis=1).T)
        self.k = min(k, t.shape[1])
        self.tol = tol
        self.reach = reach_of(p, t)  # (locate_or_mark)

    @staticmethod
    def min_barycentric(xi):
        return np.minimum(xi.min(axis=-1), 1.0 - xi.sum(axis=-1))

    def __call__(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        n = X.shape[0]
        if n == 0:
            return np.zeros(0, dtype=np.int64), np.zeros((0, 3))
        if not np.all(np.isfinite(X)):
            i = int(np.argmax(~np.all(np.isfinite(X), axis=1)))
            raise OutsideDomainError(i, X[i], f"point {i} is not finite: {tuple(X[i])}")
        _, cand = self.tree.query(X, self.k)
        cand = np.asarray(cand).reshape(n, -1)
        xi = np.einsum("nkij,nkj->nki", self.Ainv[cand], X[:, None, :] - self.b[cand])
        mb = self.min_barycentric(xi)
        best = np.argmax(mb, axis=1)
        cells = cand[np.arange(n), best]
        for i in np.flatnonzero(mb[np.arange(n), best] < -self.tol):
            xi_all = np.einsum("nij,nj->ni", self.Ainv, X[i] - self.b)
            mb_all = self.min_barycentric(xi_all)
            j = int(np.argmax(mb_all))
            if mb_all[j] < -self.tol:
                p = X[i]
                raise OutsideDomainError(
                    int(i), p, f"point {int(i)} at ({p[0]:.6g}, {p[1]:.6g}, {p[2]:.6g}) is outside the domain"
                )
            cells[i] = j
        return cells, np.einsum("nij,nj->ni", self.Ainv[cells], X - self.b[cells])


def elasticity_matrix(
    scalar_basis, vector_basis, mu: float, lam: float, zeta: float, chunk: int = 4096
) -> sp.csr_matrix:
    """A of ∫ 2μ ε(u):ε(v) + (λ − 2μ/3) div u div v + ζ u·v, assembled from the scalar basis.

    The same matrix as ``asm(viscous_form + bulk_form + drag_form, vector_basis)`` (a test checks
    it), 10–20× faster: scikit-fem's vector assembly evaluates sym_grad for each of the 30 × 30
    local pairs of P2 tetrahedra. With u = φ_j e_d, v = φ_i e_c, the local entry is
    μ (δ_cd ∇φ_i·∇φ_j + ∂_d φ_i ∂_c φ_j) + (λ − 2μ/3) ∂_c φ_i ∂_d φ_j + ζ δ_cd φ_i φ_j.
    """
    nloc = len(scalar_basis.basis)
    G = np.array([scalar_basis.basis[i][0].grad for i in range(nloc)])  # (nloc, 3, nt, nq)
    V = np.array([np.asarray(scalar_basis.basis[i][0]) for i in range(nloc)])  # (nloc, nt, nq)
    dx = scalar_basis.dx  # (nt, nq)
    vd = vector_basis.element_dofs  # (3 nloc, nt), rows 3i + c
    c_bulk = lam - 2.0 * mu / 3.0
    eye = np.eye(3)
    rows, cols, vals = [], [], []
    nt = dx.shape[0]
    for e0 in range(0, nt, chunk):
        sl = slice(e0, min(e0 + chunk, nt))
        g, w = G[:, :, sl], dx[sl]
        GG = np.einsum("iceq,jdeq,eq->eijcd", g, g, w, optimize=True)
        MM = np.einsum("ieq,jeq,eq->eij", V[:, sl], V[:, sl], w, optimize=True)
        tr = np.einsum("eijcc->eij", GG)
        loc = (
            mu * (tr[..., None, None] * eye + GG.transpose(0, 1, 2, 4, 3))
            + c_bulk * GG
            + zeta * MM[..., None, None] * eye
        )  # (e, i, j, c, d)
        loc = loc.transpose(0, 1, 3, 2, 4).reshape(-1, 3 * nloc, 3 * nloc)  # rows 3i + c, cols 3j + d
        d = vd[:, sl].T  # (e, 3 nloc)
        rows.append(np.broadcast_to(d[:, :, None], loc.shape).ravel())
        cols.append(np.broadcast_to(d[:, None, :], loc.shape).ravel())
        vals.append(loc.ravel())
    N = vector_basis.N
    return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(N, N)).tocsr()


def body_force_form_3d(f) -> LinearForm:
    """∫ f·v for a callable f(x, y, z) -> (3, ...)."""

    @LinearForm
    def body(v, w):
        fx = f(w.x[0], w.x[1], w.x[2])
        return fx[0] * v[0] + fx[1] * v[1] + fx[2] * v[2]

    return body


def traction_form_3d(g) -> LinearForm:
    """∫ g·v on a FacetBasis for g(x, y, z, n) -> (3, ...), n the discrete outward normal (3, ...)."""

    @LinearForm
    def traction(v, w):
        gx = g(w.x[0], w.x[1], w.x[2], w.n)
        return gx[0] * v[0] + gx[1] * v[1] + gx[2] * v[2]

    return traction


class FEMNetwork3D(LagrangePoints):
    """The network force balance on a skfem.MeshTet (or a CellMesh3D) with vector P2/P1 velocity.

    Same interface as :class:`femfib.network.fem.FEMNetwork` with three components:
    ``solve``, ``myosin_load``, ``interpolation`` (P of shape (3N, n_dofs)), ``spread``,
    ``max_speed``, ``node_speeds``, ``sample``, ``spacing``; ``operator`` is A (CSR).
    ``basal_friction`` needs a boundary named ``basal``. ``solver`` is one of :data:`SOLVERS`;
    ``solver_used`` says which was chosen; ``setup_time`` is the factorisation or AMG setup (s);
    ``last_iterations`` the CG iterations of the last solve (0 for direct).
    """

    dim = 3

    def __init__(
        self,
        mesh,
        network,
        order: int = 2,
        basal_friction: float = 0.0,
        solver: str = "auto",
        rtol: float = 1e-10,
        basal_contact: str = "friction",
    ):
        if hasattr(mesh, "to_skfem"):
            mesh = mesh.to_skfem()
        if order not in (1, 2):
            raise ValueError(f"velocity order must be 1 or 2, got {order}")
        if solver not in SOLVERS:
            raise ValueError(f"network solver must be one of {', '.join(SOLVERS)}; got {solver!r}")
        k = float(basal_friction)
        if not (np.isfinite(k) and k >= 0):
            raise ValueError(f"network.basal_friction must be >= 0, got {basal_friction}")
        self.mesh, self.network, self.order, self.basal_friction = mesh, network, order, k
        self.intorder = 2 * order
        selem = ElementTetP2() if order == 2 else ElementTetP1()
        self.scalar_element = selem
        self.basis = Basis(mesh, ElementVector(selem), intorder=self.intorder)
        self.scalar_basis = Basis(mesh, selem, intorder=self.intorder)
        self.n_dofs = int(self.basis.N)
        mu, lam, zeta = network.mu, network.lam, network.zeta
        self.forms = {"viscous": viscous_form(mu), "bulk": bulk_form(mu, lam)}
        if zeta:
            self.forms["drag"] = drag_form(zeta)
        A = elasticity_matrix(self.scalar_basis, self.basis, mu, lam, zeta)
        if basal_contact not in BASAL_CONTACTS:
            raise ValueError(f"network.basal_contact must be one of {', '.join(BASAL_CONTACTS)}, got {basal_contact!r}")
        self.basal_contact = basal_contact
        if k > 0 or basal_contact == "no-penetration":
            if "basal" not in (mesh.boundaries or {}):
                raise ValueError(
                    "network.basal_friction needs a mesh with a boundary named 'basal' "
                    "(box, extruded or spread-cell domains)"
                )
            fb = FacetBasis(mesh, self.basis.elem, facets=mesh.boundaries["basal"], intorder=self.intorder)
            if basal_contact == "friction":
                A = A + asm(drag_form(k), fb)
            else:  # tangential friction k, normal velocity penalised to zero (the substrate is impenetrable)
                h = float(np.linalg.norm(mesh.p[:, mesh.edges[1]] - mesh.p[:, mesh.edges[0]], axis=0).mean())
                kn = NO_PENETRATION_PENALTY * (2 * mu + lam) / h
                A = A + asm(_contact_form(k, kn), fb)
        self.operator = A.tocsr()

        sd, vd = self.scalar_basis.element_dofs, self.basis.element_dofs
        comp = np.empty((self.scalar_basis.N, 3), dtype=np.int64)
        for kk in range(sd.shape[0]):
            for c in range(3):
                comp[sd[kk], c] = vd[3 * kk + c]
        self.component_dofs = comp
        self.nodes = self.scalar_basis.doflocs.T.copy()
        self.element_dofs, self.n_local = vd, sd.shape[0]

        edges = mesh.p[:, mesh.edges[1]] - mesh.p[:, mesh.edges[0]]
        self.edge_lengths = np.linalg.norm(edges, axis=0)
        self.spacing = float(self.edge_lengths.mean())
        self.locator = PointLocator3D(mesh)
        self._coupling: dict[int, sp.csr_matrix] = {}

        self.rtol = float(rtol)
        self.solver_used = solver if solver != "auto" else ("direct" if self.n_dofs <= DIRECT_MAX_DOFS else "amg-cg")
        self.last_iterations = 0
        self._x0 = None
        t0 = _time.perf_counter()
        if self.solver_used == "none":
            pass
        elif self.solver_used == "direct":
            self.lu = spla.splu(self.operator.tocsc(), permc_spec="MMD_AT_PLUS_A", options=dict(SymmetricMode=True))
        else:
            import pyamg

            B = rigid_body_modes(self.nodes, comp, self.n_dofs)
            interleaved = np.array_equal(comp, 3 * np.arange(len(comp))[:, None] + np.arange(3))
            Am = self.operator.tobsr(blocksize=(3, 3)) if interleaved else self.operator
            # coarse level solved by sparse LU: pyamg's default dense pinv of a few thousand
            # unknowns costs hundreds of MB and most of the cycle
            self._amg = pyamg.smoothed_aggregation_solver(
                Am, B=B, symmetry="symmetric", smooth="jacobi", max_coarse=500, coarse_solver="splu"
            )
            self._M = self._amg.aspreconditioner(cycle="V")
        self.setup_time = _time.perf_counter() - t0

    # -- the interface -------------------------------------------------------------------

    def solve(self, load: np.ndarray) -> np.ndarray:
        b = np.asarray(load, dtype=float)
        if self.solver_used == "none":
            raise RuntimeError("this FEMNetwork3D was built with solver='none': it has no factorisation")
        if self.solver_used == "direct":
            return self.lu.solve(b)
        count = [0]

        def cb(_):
            count[0] += 1

        bn = np.linalg.norm(b)
        if bn == 0:
            return np.zeros_like(b)
        x, info = spla.cg(self.operator, b, x0=self._x0, rtol=self.rtol, atol=0.0, M=self._M, maxiter=1000, callback=cb)
        if info != 0:
            raise RuntimeError(
                f"AMG-preconditioned CG did not converge in {count[0]} iterations "
                f"(relative residual {np.linalg.norm(b - self.operator @ x) / bn:.2e})"
            )
        self.last_iterations = count[0]
        self._x0 = x
        return x

    def coupling_matrix(self, dg_order: int = 0) -> sp.csr_matrix:
        """B (n_dofs × n_m) with B @ m = −∫ m div v, m in P0 (dg_order 0) or P1-DG (1)."""
        if dg_order not in self._coupling:
            mb = Basis(self.mesh, dg_element_3d(dg_order), intorder=self.intorder)
            self._coupling[dg_order] = asm(myosin_form, mb, self.basis).tocsr()
        return self._coupling[dg_order]

    def myosin_load(self, m: np.ndarray) -> np.ndarray:
        """−∫ m div v; m in P0 (one value per tetrahedron) or P1-DG (4 per tetrahedron)."""
        m = np.asarray(m, dtype=float)
        nt = self.mesh.t.shape[1]
        if m.shape == (nt,):
            return self.coupling_matrix(0) @ m
        if m.shape == (4 * nt,):
            return self.coupling_matrix(1) @ m
        raise ValueError(f"bound myosin has {m.shape} values; expected {nt} (P0) or {4 * nt} (P1-DG)")

    def interpolation(self, X: np.ndarray) -> sp.csr_matrix:
        """P (3N × n_dofs): rows 3i, 3i+1, 3i+2 give u_x, u_y, u_z at point i."""
        X = np.atleast_2d(np.asarray(X, dtype=float)).reshape(-1, 3)
        cells, xi = self.locator(X)
        return self._point_matrix(cells, xi)

    def spacing_near(self, X: np.ndarray) -> float:
        """Mean edge length of the tetrahedra containing the points X."""
        cells, _ = self.locator(X)
        return float(self.edge_lengths[self.mesh.t2e[:, np.unique(cells)]].mean())

    # -- helpers for tests and studies -----------------------------------------------------

    def field_dofs(self, f) -> np.ndarray:
        """The nodal interpolant of a field f(x, y, z) -> (3, ...)."""
        u = np.zeros(self.n_dofs)
        v = f(*self.nodes.T)
        for c in range(3):
            u[self.component_dofs[:, c]] = v[c]
        return u

    def load_from(self, body=None, traction=None, facets=None) -> np.ndarray:
        """∫ f·v + ∫_∂Ω g·v for f(x, y, z), g(x, y, z, n) (g on `facets`, default the whole boundary)."""
        b = np.zeros(self.n_dofs)
        if body is not None:
            b += asm(body_force_form_3d(body), Basis(self.mesh, self.basis.elem, intorder=self.intorder + 2))
        if traction is not None:
            fb = FacetBasis(self.mesh, self.basis.elem, facets=facets, intorder=self.intorder + 2)
            b += asm(traction_form_3d(traction), fb)
        return b

    def errors(self, u: np.ndarray, exact, grad_exact) -> tuple[float, float]:
        """(L2 error, H1-seminorm error) against exact(x, y, z) -> (3, ...) and
        grad_exact(x, y, z) -> (3, 3, ...) (grad[i, j] = ∂u_i/∂x_j)."""
        qb = Basis(self.mesh, self.basis.elem, intorder=self.intorder + 2)
        uh = qb.interpolate(u)
        x = np.asarray(qb.global_coordinates())
        e = np.asarray(uh) - exact(x[0], x[1], x[2])
        ge = uh.grad - grad_exact(x[0], x[1], x[2])
        dx = qb.dx
        return float(np.sqrt(((e**2).sum(axis=0) * dx).sum())), float(np.sqrt(((ge**2).sum(axis=(0, 1)) * dx).sum()))
