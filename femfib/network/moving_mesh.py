"""Closed-form reassembly on a triangle mesh whose vertices move (a free outline's,
:mod:`femfib.network.free_outline`): the network operator, the myosin's coupling to it, the P1 matrices
of the free myosin, the mesh-motion term of the ALE free-myosin step, and the solvers that serve a
moved mesh without refactoring it every step.

A moved mesh keeps its triangles; only the vertex positions p change. Each triangle K is the affine
image x = p₀ + J x̂ of the reference triangle, so every local matrix is a reference integral mapped by
|det J| and J⁻¹: with ∂_x φ = Σ_c J⁻¹[c, x] ∂̂_c φ̂,

    ∫_K ∂_x φ_i ∂_y φ_j = |det J| Σ_cd J⁻¹[c, x] J⁻¹[d, y] ∫ ∂̂_c φ̂_i ∂̂_d φ̂_j,
    ∫_K ψ_k ∂_x φ_i = |det J| Σ_c J⁻¹[c, x] ∫ ψ̂_k ∂̂_c φ̂_i,     ∫_K φ_i φ_j = |det J| ∫ φ̂_i φ̂_j,

and for P1 in closed form (λ_i the barycentric coordinates, constant gradients): ∫_K ∇λ_i·∇λ_j =
|K| ∇λ_i·∇λ_j, ∫_K λ_i λ_j = |K| (1 + δ_ij)/12. The values are scattered onto a sparsity pattern found
once per set of triangles (a remesh finds a new one). The results are scikit-fem's assembly to
round-off (tests) at a fraction of its cost, which is most of a moved step's.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from skfem import Basis, ElementTriP1, ElementTriP2, MeshTri

__all__ = [
    "ElementGeometry",
    "MovingOperator",
    "MovingP1",
    "WarmFactor",
    "HarmonicExtension",
]


class ElementGeometry:
    """The affine map of each triangle at vertex positions p (2, nv): ``det`` (ne,) = |det J| (twice the
    area), ``Jinv`` (ne, 2, 2) with Jinv[e, c, x] = ∂x̂_c/∂x, ``grads`` (ne, 3, 2) the gradients of the
    barycentric coordinates λ_0, λ_1, λ_2 (vertex order of t)."""

    def __init__(self, p: np.ndarray, t: np.ndarray):
        e1, e2 = p[:, t[1]] - p[:, t[0]], p[:, t[2]] - p[:, t[0]]  # (2, ne)
        det = e1[0] * e2[1] - e1[1] * e2[0]
        inv = 1.0 / det
        # J = [e1 e2] (columns); J⁻¹ = [[e2y, −e2x], [−e1y, e1x]] / det
        Jinv = np.empty((len(det), 2, 2))
        Jinv[:, 0, 0], Jinv[:, 0, 1] = e2[1] * inv, -e2[0] * inv
        Jinv[:, 1, 0], Jinv[:, 1, 1] = -e1[1] * inv, e1[0] * inv
        self.det = np.abs(det)
        self.area = 0.5 * self.det
        self.Jinv = Jinv
        g = np.empty((len(det), 3, 2))
        g[:, 1], g[:, 2] = Jinv[:, 0], Jinv[:, 1]
        g[:, 0] = -g[:, 1] - g[:, 2]
        self.grads = g


def _pattern(rows: np.ndarray, cols: np.ndarray, n_rows: int, n_cols: int):
    """(indptr, indices, inverse): the CSR pattern of the entries (rows, cols) (duplicates summed) and,
    for each entry, its position in the pattern's data."""
    keys = rows.astype(np.int64) * n_cols + cols
    uniq, inverse = np.unique(keys, return_inverse=True)
    r, c = np.divmod(uniq, n_cols)
    indptr = np.concatenate([[0], np.cumsum(np.bincount(r, minlength=n_rows))])
    return indptr, c, inverse.ravel()


class _Scatter:
    """Local entries summed onto a fixed CSR pattern: ``matrix(values)``, values in the order of the
    (rows, cols) the pattern was made from."""

    def __init__(self, rows, cols, shape):
        self.shape = shape
        self.indptr, self.indices, self.inverse = _pattern(np.ravel(rows), np.ravel(cols), *shape)
        self.nnz = len(self.indices)

    def data(self, values) -> np.ndarray:
        return np.bincount(self.inverse, np.ravel(values), minlength=self.nnz)

    def matrix(self, values) -> sp.csr_matrix:
        return sp.csr_matrix((self.data(values), self.indices, self.indptr), shape=self.shape)


class MovingOperator:
    """The network operator A (viscous + bulk + drag, :class:`femfib.network.fem.FEMNetwork`) and the
    myosin's coupling B (B m = −∫ m div v) on moved vertex positions of one mesh (same triangles). For
    the local pair (test φ_i e_b, trial φ_j e_a), with D[x, i, y, j] = ∫_K ∂_x φ_i ∂_y φ_j and
    c = λ − 2μ/3:

        A: μ (δ_ab Σ_x D[x, i, x, j] + D[a, i, b, j]) + c D[b, i, a, j] + ζ δ_ab ∫_K φ_i φ_j,
        B: −∫_K ψ_k ∂_b φ_i    (ψ_k the bound myosin's P0 or P1-DG basis).

    The same matrices as scikit-fem's assembly to round-off (tests), in a tenth of its time."""

    def __init__(self, network):
        self.mesh, self.order = network.mesh, network.order
        nw = network.network
        self.mu, self.c, self.zeta = nw.mu, nw.lam - 2.0 * nw.mu / 3.0, nw.zeta
        ref = MeshTri(np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]), np.array([[0], [1], [2]]))
        elem = ElementTriP2() if self.order == 2 else ElementTriP1()
        rb = Basis(ref, elem, intorder=2 * self.order)
        nloc = rb.element_dofs.shape[0]
        phi = np.array([np.asarray(rb.basis[k][0])[0] for k in range(nloc)])  # (nloc, nq)
        dphi = np.array([np.asarray(rb.basis[k][0].grad)[:, 0] for k in range(nloc)])  # (nloc, 2, nq)
        wq = np.asarray(rb.dx)[0]  # quadrature weights × |det J| of the reference (1)
        xq = np.asarray(rb.mapping.F(rb.quadrature[0]))[:, 0]  # (2, nq) on the reference triangle itself
        R = np.einsum("icq,jdq,q->cdij", dphi, dphi, wq)  # (2, 2, nloc, nloc): ∫ ∂_c φ̂_i ∂_d φ̂_j
        self.R = R.reshape(4, nloc * nloc)
        self.Mhat = np.einsum("iq,jq,q->ij", phi, phi, wq)
        # ∫ ψ̂_k ∂̂_c φ̂_i for P0 (ψ̂ = 1) and P1-DG (ψ̂_k = λ_k, the vertex order of t): (k, i, c)
        lam = np.stack([1.0 - xq[0] - xq[1], xq[0], xq[1]])
        self.H = {0: np.einsum("icq,q->ic", dphi, wq)[None], 1: np.einsum("kq,icq,q->kic", lam, dphi, wq)}
        vd = network.element_dofs  # (2 nloc, ne), rows 2k + component
        ne = vd.shape[1]
        self.nloc, self.element_dofs = nloc, vd
        n = network.n_dofs
        rows = np.broadcast_to(vd[:, None, :], (2 * nloc, 2 * nloc, ne)).transpose(2, 0, 1)
        cols = np.broadcast_to(vd[None, :, :], (2 * nloc, 2 * nloc, ne)).transpose(2, 0, 1)
        self._A = _Scatter(rows, cols, (n, n))
        self._B: dict[int, _Scatter] = {}
        self.n_dofs, self.n_elements = n, ne

    def __call__(self, p: np.ndarray, geometry: ElementGeometry | None = None) -> sp.csr_matrix:
        """A (CSR) on the vertex positions p (2, nv) of the same triangles."""
        g = ElementGeometry(p, self.mesh.t) if geometry is None else geometry
        det, Jinv = g.det, g.Jinv  # Jinv[e, c, x]: ∂_x = Σ_c Jinv[c, x] ∂̂_c
        nl, ne = self.nloc, len(det)
        # B[e, (x, y), (c, d)] = |det J| Jinv[c, x] Jinv[d, y]; D[e, x, y, i, j] = B R
        B = det[:, None, None, None, None] * Jinv[:, :, :, None, None] * Jinv[:, None, None, :, :]  # e c x d y
        B = B.transpose(0, 2, 4, 1, 3).reshape(-1, 4)
        D = (B @ self.R).reshape(ne, 2, 2, nl, nl)  # D[e, x, y, i, j] = ∫ ∂_x φ_i ∂_y φ_j (one product)
        # local (test i, b; trial j, a): μ D[a, b, i, j] + c D[b, a, i, j] + δ_ab (μ Σ_x D[x, x, i, j] + ζ M)
        K = self.mu * D.transpose(0, 3, 2, 4, 1) + self.c * D.transpose(0, 3, 1, 4, 2)
        diag = self.mu * (D[:, 0, 0] + D[:, 1, 1]) + self.zeta * det[:, None, None] * self.Mhat[None]
        K[:, :, 0, :, 0] += diag
        K[:, :, 1, :, 1] += diag
        return self._A.matrix(K)

    def myosin_coupling(self, p: np.ndarray, dg_order: int, geometry: ElementGeometry | None = None):
        """B (n_dofs × bound-myosin dofs, CSR) with B m = −∫ m div v, m P0 (dg_order 0) or P1-DG (1), on
        the vertex positions p."""
        g = ElementGeometry(p, self.mesh.t) if geometry is None else geometry
        H = self.H[dg_order]  # (k, i, c)
        nk, ne, nl = H.shape[0], self.n_elements, self.nloc
        # ∫_K ψ_k ∂_x φ_i = |det J| Σ_c H[k, i, c] Jinv[c, x]: (e, k, i, x), one batched product
        vals = (-g.det)[:, None, None] * np.matmul(H.reshape(nk * nl, 2)[None], g.Jinv)
        if dg_order not in self._B:
            vd = self.element_dofs.reshape(nl, 2, ne)  # (i, x, e)
            rows = np.broadcast_to(vd.transpose(2, 0, 1)[:, None], (ne, nk, nl, 2))
            cols = np.broadcast_to((nk * np.arange(ne)[:, None] + np.arange(nk))[:, :, None, None], (ne, nk, nl, 2))
            self._B[dg_order] = _Scatter(rows, cols, (self.n_dofs, nk * ne))
        return self._B[dg_order].matrix(vals)


class MovingP1:
    """The P1 matrices of one mesh on moved vertices, on the pattern of the vertex pairs that share a
    triangle: the mass M, the stiffness K, the P0 bound myosin's coupling C (rows: triangles, columns:
    vertices; C[K, j] = |K|/3) and Q = Cᵀ Mm⁻¹ C (Mm the P0 mass: Q_ij = Σ_K∋i,j |K|/9), and the mesh
    advection A_w[i, j] = ∫ φ_j w·∇φ_i = ∇λ_i · |K| (Σ_k w_k + w_j)/12 of the ALE free-myosin step."""

    def __init__(self, t: np.ndarray, n_vertices: int):
        self.t = t
        ne = t.shape[1]
        rows = np.broadcast_to(t[:, None, :], (3, 3, ne)).transpose(2, 0, 1)  # (e, i, j)
        cols = np.broadcast_to(t[None, :, :], (3, 3, ne)).transpose(2, 0, 1)
        self._pairs = _Scatter(rows, cols, (n_vertices, n_vertices))
        pat = self.pattern = sp.csr_matrix(
            (np.ones(self._pairs.nnz), self._pairs.indices, self._pairs.indptr), shape=self._pairs.shape
        )
        n = n_vertices
        keys = np.repeat(np.arange(n), np.diff(pat.indptr)) * n + pat.indices
        row_of = keys // n
        self.diagonal = np.searchsorted(keys, np.arange(n) * n + np.arange(n))
        self.transpose = np.searchsorted(keys, pat.indices * n + row_of)  # data position of (j, i)
        self._off = pat.indices != row_of
        self._rows = row_of
        self._coupling = _Scatter(np.broadcast_to(np.arange(ne)[None], (3, ne)), t, (ne, n))
        self._ones3 = (np.ones((3, 3)) + np.eye(3)) / 12.0

    def matrix(self, data) -> sp.csr_matrix:
        return sp.csr_matrix((data, self.pattern.indices, self.pattern.indptr), shape=self.pattern.shape)

    def mass(self, g: ElementGeometry) -> np.ndarray:
        return self._pairs.data(g.area[:, None, None] * self._ones3[None])

    def stiffness(self, g: ElementGeometry) -> np.ndarray:
        return self._pairs.data(g.area[:, None, None] * np.matmul(g.grads, g.grads.transpose(0, 2, 1)))

    def p0_schur(self, g: ElementGeometry) -> np.ndarray:
        return self._pairs.data(np.broadcast_to((g.area / 9.0)[:, None, None], (len(g.area), 3, 3)))

    def p0_coupling(self, g: ElementGeometry) -> sp.csr_matrix:
        return self._coupling.matrix(np.broadcast_to(g.area / 3.0, (3, len(g.area))))

    def mesh_advection(self, g: ElementGeometry, w: np.ndarray) -> np.ndarray:
        """The data of A_w (w (nv, 2) at the vertices) at the geometry g."""
        wk = w[self.t]  # (3, ne, 2)
        s = wk.sum(axis=0)  # (ne, 2)
        # ∫_K φ_j w = |K| (s + w_j)/12: (e, j, 2); A_w[i, j] = ∇λ_i · that
        iw = (g.area[:, None, None] / 12.0) * (s[:, None, :] + wk.transpose(1, 0, 2))
        return self._pairs.data(np.matmul(g.grads, iw.transpose(0, 2, 1)))

    def discrete_upwinding(self, data: np.ndarray) -> np.ndarray:
        """The data of Kuzmin's D for the matrix with `data`: D_ij = max(A_ij, A_ji, 0) off the diagonal,
        its rows summing to zero (symmetric, on this symmetric pattern)."""
        D = np.where(self._off, np.maximum(np.maximum(data, data[self.transpose]), 0.0), 0.0)
        D[self.diagonal] = -np.bincount(self._rows, D, minlength=len(self.diagonal))
        return D


class WarmFactor:
    """Solves with an operator A through conjugate gradients preconditioned by the factorisation of an
    earlier one (the same mesh a few steps of motion ago): a few iterations while the mesh has moved
    little; refactored once CG needs more than ``max_iterations``. ``rtol``: CG's relative residual,
    near the direct solve's own round-off. ``stats`` counts the CG iterations and the refactors, shared
    by the solvers made from this one (:meth:`with_operator`)."""

    def __init__(self, A, lu=None, rtol: float = 1e-12, max_iterations: int = 12, stats: dict | None = None):
        self.A = A.tocsr()
        self.rtol, self.max_iterations = rtol, max_iterations
        self.stats = {"CG iterations": 0, "refactors": 0} if stats is None else stats
        self.lu = lu if lu is not None else self._factor()

    @property
    def refactors(self) -> int:
        return self.stats["refactors"]

    @property
    def iterations(self) -> int:
        return self.stats["CG iterations"]

    def _factor(self):
        self.stats["refactors"] += 1
        return spla.splu(self.A.tocsc(), permc_spec="MMD_AT_PLUS_A", options=dict(SymmetricMode=True))

    def with_operator(self, A) -> WarmFactor:
        """The solver of a new operator A, preconditioned by this one's factorisation."""
        return WarmFactor(A, lu=self.lu, rtol=self.rtol, max_iterations=self.max_iterations, stats=self.stats)

    def solve(self, b):
        b = np.asarray(b, dtype=float)
        if b.ndim == 2:
            return np.column_stack([self.solve(b[:, k]) for k in range(b.shape[1])])
        x = self.lu.solve(b)
        r = b - self.A @ x
        target = self.rtol * np.linalg.norm(b)
        if np.linalg.norm(r) <= target:
            return x
        z = self.lu.solve(r)
        d = z.copy()
        rz = r @ z
        for _ in range(self.max_iterations):
            q = self.A @ d
            step = rz / (d @ q)
            x += step * d
            r -= step * q
            self.stats["CG iterations"] += 1
            if np.linalg.norm(r) <= target:
                return x
            z = self.lu.solve(r)
            rz, rz_old = r @ z, rz
            d = z + (rz / rz_old) * d
        self.lu = self._factor()  # the mesh has moved too far from the factored one
        return self.lu.solve(b)


class HarmonicExtension:
    """Extends values on the vertices `boundary` of a mesh to every vertex, each component P1-harmonic
    for the Laplacian of the mesh at its positions when made (factored once): w_I = −L_II⁻¹ L_IB w_B.
    Any such extension reproduces an affine field exactly (the P1 Laplacian of a linear function
    vanishes at every interior vertex, whatever the triangles' shapes)."""

    def __init__(self, p: np.ndarray, t: np.ndarray, boundary: np.ndarray):
        nv = p.shape[1]
        P1 = MovingP1(t, nv)
        L = P1.matrix(P1.stiffness(ElementGeometry(p, t)))
        self.boundary = np.asarray(boundary, dtype=np.int64)
        self.interior = np.setdiff1d(np.arange(nv), self.boundary)
        self.n_vertices = nv
        self._LIB = L[self.interior][:, self.boundary].tocsr()
        self._lu = (
            spla.splu(
                L[self.interior][:, self.interior].tocsc(), permc_spec="MMD_AT_PLUS_A", options=dict(SymmetricMode=True)
            )
            if len(self.interior)
            else None
        )

    def __call__(self, values: np.ndarray) -> np.ndarray:
        w = np.zeros((self.n_vertices, 2))
        w[self.boundary] = values
        if self._lu is not None and np.any(values):
            w[self.interior] = self._lu.solve(np.ascontiguousarray(-(self._LIB @ values)))
        return w
