"""Upwind P1-DG advection of bound myosin on triangles and tetrahedra (one code for 2D and 3D).

The semi-discrete scheme for −div(u m), m in P1-DG (k = d + 1 vertex values per cell, dof k·e + i
at vertex ``t[i, e]``), tested with the cell's basis φ_i:

    Σ_j M_ij dm_j/dt = ∫_K m u·∇φ_i − ∫_∂K (u·n_K) m_up φ_i,

m_up the trace from the upwind side at each facet quadrature point (0 on inflow boundary facets).
The facet integrals use a quadrature exact for u·n (quadratic for P2 velocity) times m times φ
(linear each): 3 Gauss points per edge in 2D, the 6-point degree-4 rule with positive weights on a
triangular face in 3D. Tested with φ = 1 the volume term vanishes: the cell mean changes by the
facet fluxes alone, the same numbers leaving one cell and entering the next, so ∫ m is conserved to
round-off (up to what leaves through the boundary).

Positivity of the cell means (the ground of the Zhang–Shu limiter, :mod:`femfib.network.dg_limiter`):
after one forward Euler step of length dt, with all vertex values ≥ 0, the mean of K is

    m̄_K − (dt/|K|) Σ_i m_i Σ_{facets f ∋ i} ∫_f (u·n_K)⁺ λ_i + (inflow ≥ 0),

linear in the vertex values m_i, whose own weight in m̄_K is 1/k. So m̄_K stays ≥ 0 for every
such field exactly when

    dt ≤ (|K| / k) / Σ_{f ∋ i} ∫_f (u·n_K)⁺ λ_i        for every cell K and vertex i,

and the hat function of the vertex attaining the minimum goes negative in the mean above it: the
bound (:meth:`UpwindDG1.mean_positivity_dt`) is sharp for one forward Euler stage, and SSP Runge–Kutta
schemes (convex combinations of such stages) keep it.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = [
    "TRIANGLE_FACE_RULE",
    "EDGE_GAUSS_RULE",
    "facet_vertex_slots",
    "local_mass_inverse",
    "UpwindDG1",
    "volume_entries",
    "volume_map",
]

#: 3-point Gauss rule on an edge: (barycentric coordinates of the two ends per point (nq, 2), weights (nq,))
_S = 0.5 + 0.5 * np.array([-np.sqrt(3 / 5), 0.0, np.sqrt(3 / 5)])
EDGE_GAUSS_RULE = (np.stack([1 - _S, _S], axis=1), np.array([5 / 18, 8 / 18, 5 / 18]))

#: Dunavant's 6-point rule on a triangle, degree 4, positive weights (summing to 1)
_A, _B = 0.445948490915965, 0.091576213509771
TRIANGLE_FACE_RULE = (
    np.array(
        [
            [1 - 2 * _A, _A, _A],
            [_A, 1 - 2 * _A, _A],
            [_A, _A, 1 - 2 * _A],
            [1 - 2 * _B, _B, _B],
            [_B, 1 - 2 * _B, _B],
            [_B, _B, 1 - 2 * _B],
        ]
    ),
    np.array([0.223381589678011] * 3 + [0.109951743655322] * 3),
)


def facet_vertex_slots(t: np.ndarray, facets: np.ndarray, f2t: np.ndarray) -> np.ndarray:
    """slot[side, a, f]: the local index in cell f2t[side, f] of the facet's vertex facets[a, f]
    (−1 where there is no second cell)."""
    slots = np.full((2, facets.shape[0], facets.shape[1]), -1, dtype=np.int64)
    for side in range(2):
        e = f2t[side]
        ok = e >= 0
        for a in range(facets.shape[0]):
            slots[side, a, ok] = np.argmax(t[:, e[ok]] == facets[a, ok], axis=0)
    return slots


def local_mass_inverse(measure: np.ndarray, k: int) -> np.ndarray:
    """The inverse of the P1 mass matrix |K| (1 + δ_ij) / (k (k + 1)) on every cell: (cells, k, k)."""
    inv = np.eye(k) - np.ones((k, k)) / (k + 1)
    return k * (k + 1) * inv[None] / measure[:, None, None]


def volume_entries(uq, phi, dphi, dx):
    """The cells' blocks V_e[i, j] = ∫_K φ_j u·∇φ_i: (cells, k, k); uq (dim, cells, nq) the velocity
    at the quadrature points, phi (k, cells, nq), dphi (k, dim, cells, nq), dx (cells, nq)."""
    udphi = np.einsum("ceq,iceq->ieq", uq, dphi)
    return np.einsum("ieq,jeq,eq->eij", udphi, phi, dx)


def volume_map(velocity_basis, phi, dphi, dx) -> sp.csr_matrix:
    """The sparse map u ↦ the cells' volume blocks V_e[i, j] = ∫_K φ_j u·∇φ_i, flattened (e, i, j):
    u a dof vector of ``velocity_basis`` (a vector skfem Basis on the DG quadrature points)."""
    k, nt = phi.shape[0], phi.shape[1]
    rows, cols, vals = [], [], []
    block = np.arange(nt)[:, None] * k * k + np.arange(k * k)[None, :]
    for loc in range(velocity_basis.element_dofs.shape[0]):
        psi = np.asarray(velocity_basis.basis[loc][0])  # (dim, nt, nq)
        rows.append(block.ravel())
        cols.append(np.repeat(velocity_basis.element_dofs[loc], k * k))
        vals.append(volume_entries(psi, phi, dphi, dx).ravel())
    return sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(nt * k * k, velocity_basis.N)
    )


class UpwindDG1:
    """G(u) with M dm/dt = G m, on one sparsity pattern built once: the cells' volume blocks and,
    for every facet, the couplings of its vertices' dofs in both cells (upwind from either side).

    ``matrix(V, un, wq)``: V the volume blocks (cells·k·k, flattened (e, i, j)), un (nf, nq) the
    normal velocity at the facet quadrature points (n out of f2t[0]), wq (nf, nq) the weights times
    the facet measure. ``lam`` (nq, k − 1): the barycentric coordinates of the facet's vertices at
    those points; ``slots``: :func:`facet_vertex_slots`."""

    def __init__(self, lam, f2t, interior, slots, n_cells: int):
        self.lam, self.f2t, self.interior, self.slots = lam, f2t, interior, slots
        nend = lam.shape[1]
        k = self.k = nend + 1
        n = self.n = k * n_cells
        e = np.arange(n_cells)
        local = k * e[:, None] + np.arange(k)[None, :]
        rows = [np.repeat(local, k, axis=1).ravel()]
        cols = [np.tile(local, (1, k)).ravel()]
        self._facet_sets = []  # (up side, sign, facet mask) in the order of the entries
        for up_side in (0, 1):
            ok = np.ones_like(interior) if up_side == 0 else interior
            for test_side, sign in ((0, -1.0), (1, 1.0)):
                okk = ok & (interior if test_side == 1 else True)
                self._facet_sets.append((up_side, sign, okk))
                eu, et = f2t[up_side][okk], f2t[test_side][okk]
                for a in range(nend):  # test vertex
                    for b in range(nend):  # trial vertex
                        rows.append(k * et + slots[test_side, a, okk])
                        cols.append(k * eu + slots[up_side, b, okk])
        keys = np.concatenate(rows).astype(np.int64) * n + np.concatenate(cols)
        unique, self._position = np.unique(keys, return_inverse=True)
        itype = np.int32 if max(n, unique.size) < np.iinfo(np.int32).max else np.int64
        self._indices = (unique % n).astype(itype)
        self._indptr = np.r_[0, np.cumsum(np.bincount(unique // n, minlength=n))].astype(itype)
        self._outflow_dofs = None  # the dof of each facet vertex in its cells, on first use
        self._pairs = (lam[:, :, None] * lam[:, None, :]).reshape(lam.shape[0], nend * nend)  # (nq, a·b)

    def mean_positivity_dt(self, un, wq, measure) -> float:
        """The largest forward Euler step that keeps every cell mean ≥ 0 for every P1-DG field ≥ 0
        (sharp; see the module docstring): the smallest of :meth:`vertex_positivity_dt`."""
        return float(self.vertex_positivity_dt(un, wq, measure).min())

    def vertex_positivity_dt(self, un, wq, measure) -> np.ndarray:
        """Per dof (cell K, vertex i): (|K|/k) / Σ_{f ∋ i} ∫_f (u·n_K)⁺ λ_i, the step at which the
        hat function of that vertex reaches a zero mean in K (inf without outflow)."""
        if self._outflow_dofs is None:
            inner = self.interior
            self._outflow_dofs = np.concatenate(
                [
                    (self.k * self.f2t[0] + self.slots[0]).ravel(),
                    (self.k * self.f2t[1][inner] + self.slots[1][:, inner]).ravel(),
                ]
            )
        out0 = (np.maximum(un, 0.0) * wq) @ self.lam  # (nf, k − 1): out of the first cell, per vertex
        out1 = (np.maximum(-un[self.interior], 0.0) * wq[self.interior]) @ self.lam
        out = np.bincount(self._outflow_dofs, np.concatenate([out0.T.ravel(), out1.T.ravel()]), minlength=self.n)
        cap = np.repeat(measure / self.k, self.k)
        return np.divide(cap, out, out=np.full(self.n, np.inf), where=out > 0)

    def matrix(self, V, un, wq) -> sp.csr_matrix:
        vals = [np.asarray(V).ravel()]
        weights = [(np.where(un > 0, un, 0.0) * wq) @ self._pairs, (np.where(un < 0, un, 0.0) * wq) @ self._pairs]
        for up_side, sign, okk in self._facet_sets:
            vals.append((sign * weights[up_side][okk]).T.ravel())  # (a·b, facets), as the pattern
        data = np.bincount(self._position, np.concatenate(vals), minlength=self._indices.size)
        return sp.csr_matrix((data, self._indices, self._indptr), shape=(self.n, self.n))
