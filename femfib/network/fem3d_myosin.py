"""Myosin transport on tetrahedra, beside :class:`femfib.network.fem3d.FEMNetwork3D`.

    ∂m/∂t = −div(u m) − α m + β b,    ∂b/∂t = d0 Δb + α m − β b,
    m = 0 where u·n < 0 (inflow),      ∂b/∂n = 0.

The 3D counterpart of :mod:`femfib.network.fem_myosin` (read its docstring: the same scheme).

Representation
    ``m`` (bound) is P0, one value per tetrahedron (``dg_order=0``), or P1-DG, four values per
    tetrahedron (``dg_order=1``: ``m[4e + k]`` at vertex ``mesh.t[k, e]``); ``b`` (free) is
    continuous P1, one value per vertex. ``FEMNetwork3D.myosin_load`` takes ``m`` in either.

One step (Lie splitting):
    1. advection of m with u held fixed. P1-DG: the limited upwind scheme with SSP-RK2 of
       :mod:`femfib.network.dg_advection` (face fluxes by the 6-point degree-4 rule, exact for
       u·n m φ; conservative, m ≥ 0 below ``stable_dt``, the sharp mean-positivity bound).
       P0: first-order upwind finite volumes on the tetrahedra,
       forward Euler. The face fluxes are the exact integrals of u·n over each triangular face
       (u·n is quadratic on a face for P2 velocity: the edge-midpoint rule, exact for quadratics,
       weights |f|/3 at the three edge midpoints, the vertices weighing zero; P1: the vertex mean),
       so the scheme is conservative to round-off. ``stable_dt(u)`` = min |K| / Σ outgoing fluxes
       is the positivity bound; a longer dt is taken in n = ⌈dt / stable_dt(u)⌉ equal substeps
       (``last_substeps`` = n).
    2. exchange and diffusion over the whole dt: Crank–Nicolson with consistent mass matrices, the
       bound block Mm = diag |K| eliminated exactly, the free myosin from the SPD Schur complement
       S b⁺ = g, S = (1 + dtβ/2) Mb + (dt d0/2) Kb − c Cᵀ Mm⁻¹ C (Mm diagonal for P0, 4 × 4 blocks
       for P1-DG), by Jacobi-preconditioned CG warm
       started from b (any dt, no factorisation), followed by the correction along the constant
       mode that restores ∫(m + b) to round-off.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from skfem import Basis, ElementTetP1, asm

from femfib.network import substep_count
from femfib.network.dg import dg_element_3d
from femfib.network.dg_advection import LIMITERS, DG1Advection
from femfib.network.dg_upwind import TRIANGLE_FACE_RULE

# the forms and the CG cap are the 2D transport's (the forms do not depend on the dimension)
from femfib.network.fem_myosin import (
    CG_MAX_ITERATIONS,
    jacobi_cg,
    laplace,
    mass,
    schur_cn_operators,
    upwind_p0_outflow,
    upwind_p0_rate,
    upwind_p0_step,
)

__all__ = ["FEMMyosin3D"]


def _edge_index(edges: np.ndarray, a: np.ndarray, b: np.ndarray, nv: int) -> np.ndarray:
    """Index into the mesh's edges (2, ne) of the edges with end vertices a, b (any order)."""
    keys = np.minimum(edges[0], edges[1]) * nv + np.maximum(edges[0], edges[1])
    order = np.argsort(keys)
    q = np.minimum(a, b) * nv + np.maximum(a, b)
    pos = np.searchsorted(keys[order], q)
    idx = order[pos]
    if not np.array_equal(keys[idx], q):
        raise RuntimeError("FEMMyosin3D: a face edge is missing from the mesh's edges")
    return idx


class FEMMyosin3D(DG1Advection):
    """Bound (P0 or limited P1-DG) and free (P1) myosin on a skfem.MeshTet.

    ``velocity_basis``: the network's vector basis or the FEMNetwork3D itself (P1 or P2 Lagrange).
    ``dg_order``: 0 (P0) or 1 (P1-DG, ``limiter`` as in :mod:`femfib.network.dg_advection`).
    ``last_substeps``: advection substeps of the last ``step``; ``last_cg_iterations``: CG
    iterations of its exchange–diffusion solve.
    """

    def __init__(
        self, mesh, myosin, velocity_basis, free_tol: float = 1e-10, dg_order: int = 0, limiter: str = "vertex"
    ):
        if hasattr(mesh, "to_skfem"):
            mesh = mesh.to_skfem()
        if not 0 < free_tol < 1:
            raise ValueError(f"free-myosin solver tolerance must be in (0, 1), got {free_tol!r}")
        if dg_order not in (0, 1):
            raise ValueError(f"bound-myosin DG order must be 0 or 1, got {dg_order}")
        if limiter not in LIMITERS:
            raise ValueError(f"P1-DG limiter must be one of {', '.join(LIMITERS)}, got {limiter!r}")
        vb = getattr(velocity_basis, "basis", velocity_basis)
        self.mesh, self.myosin, self.free_tol = mesh, myosin, float(free_tol)
        self.dg_order, self.limiter = dg_order, limiter
        self.alpha, self.beta, self.d0 = myosin.alpha, myosin.beta, myosin.d0
        self.last_substeps = 1
        self.last_outflow = 0.0  # bound myosin that left through the boundary in the last step
        self.last_cg_iterations = 0
        p, t, f = mesh.p, mesh.t, mesh.facets
        nv, nt, nf = p.shape[1], t.shape[1], f.shape[1]
        self.n_cells = nt

        # face geometry: area-weighted normals out of f2t[0]
        self.f2t = mesh.f2t
        self.interior = self.f2t[1] >= 0
        cross = np.cross((p[:, f[1]] - p[:, f[0]]).T, (p[:, f[2]] - p[:, f[0]]).T).T  # (3, nf)
        area2 = np.linalg.norm(cross, axis=0)
        n = cross / area2
        cen = p[:, t].mean(axis=1)
        fc = p[:, f].mean(axis=1)
        flip = ((fc - cen[:, self.f2t[0]]) * n).sum(axis=0) < 0
        n[:, flip] *= -1
        self.normals, self.face_areas = n, 0.5 * area2
        d1, d2, d3 = (p[:, t[k]] - p[:, t[0]] for k in (1, 2, 3))
        self.volumes = np.abs(np.einsum("ij,ij->j", d1, np.cross(d2.T, d3.T).T)) / 6.0

        # u ↦ face fluxes: Σ over the face's three edge midpoints of |f|/3 (u_mid · n)
        vd = vb.nodal_dofs.T  # (nv, 3)
        ed = vb.edge_dofs.T if vb.edge_dofs.shape[0] == 3 else None  # P2: (ne, 3)
        rows, cols, vals = [], [], []
        for a, b in ((0, 1), (1, 2), (0, 2)):
            if ed is not None:
                e = _edge_index(mesh.edges, f[a], f[b], nv)
                nodes = [(ed[e], 1.0)]
            else:
                nodes = [(vd[f[a]], 0.5), (vd[f[b]], 0.5)]
            for dofs, w in nodes:
                for c in range(3):
                    rows.append(np.arange(nf))
                    cols.append(dofs[:, c])
                    vals.append(w * self.face_areas / 3.0 * n[c])
        self._flux_op = sp.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(nf, vb.N)
        )
        if ed is None and vb.elem.elem.__class__ is not ElementTetP1:
            raise ValueError("FEMMyosin3D needs a P1 or P2 Lagrange vector velocity basis")

        self.m_basis = Basis(mesh, dg_element_3d(dg_order), intorder=2)
        self.b_basis = Basis(mesh, ElementTetP1(), intorder=2)
        self.Mb = asm(mass, self.b_basis).tocsr()
        self.Kb = asm(laplace, self.b_basis).tocsr()
        self.Cmb = asm(mass, self.b_basis, self.m_basis).tocsr()  # rows: m tests, cols: b trials
        self.n_m, self.n_b = self.m_basis.N, self.b_basis.N
        if dg_order == 1:
            self._face_ops = self._face_normal_velocity_operator(vb, ed, nv)
            order3 = dict(intorder=3)  # u·∇φ φ: degree 3 for P2 velocity
            self.setup_dg1(
                mesh,
                self.volumes,
                TRIANGLE_FACE_RULE[0],
                Basis(mesh, vb.elem, **order3),
                Basis(mesh, dg_element_3d(1), **order3),
                limiter,
            )
        self.wm = self.volumes.copy() if dg_order == 0 else np.repeat(self.volumes / 4, 4)
        self.wb = np.asarray(self.Mb.sum(axis=0)).ravel()
        Q = (self.Cmb.T @ self._mm_inverse_matrix() @ self.Cmb).tocsr()
        # one sparsity pattern for Mb, Kb, Q (all have the P1 vertex graph): S is refilled per dt
        pattern = (abs(self.Mb) + abs(self.Kb) + abs(Q)).tocsr()
        pattern.sort_indices()
        self._pattern = pattern
        self._schur_ops = {}  # dt -> (S, T, 1/diag S) of the CN Schur complement
        self._parts = [self._on_pattern(X) for X in (self.Mb, self.Kb, Q)]
        self._diag = self._on_pattern(sp.identity(self.n_b, format="csr")) > 0
        self._lu: dict[float, tuple] = {}

    def _on_pattern(self, X) -> np.ndarray:
        P = self._pattern
        n = P.shape[0]
        keys = np.repeat(np.arange(n), np.diff(P.indptr)) * n + P.indices
        X = sp.csr_matrix(X)
        X.sum_duplicates()
        xk = np.repeat(np.arange(n), np.diff(X.indptr)) * n + X.indices
        d = np.zeros(P.nnz)
        d[np.searchsorted(keys, xk)] = X.data
        return d

    def _mm_inverse_matrix(self) -> sp.csr_matrix:
        return sp.diags(1.0 / self.volumes).tocsr() if self.dg_order == 0 else self.mass_inverse_matrix()

    def _mm_inverse(self, r):
        """Mm⁻¹ r (Mm diagonal for P0, 4 × 4 blocks for P1-DG)."""
        return r / self.volumes if self.dg_order == 0 else self.apply_mass_inverse(r)

    # -- advection ---------------------------------------------------------------------------

    def _face_normal_velocity_operator(self, vb, edge_dofs, nv) -> sp.csr_matrix:
        """Sparse (faces · quadrature points × velocity dofs) u ↦ u·n at the face rule's points
        (P2: the quadratic on the face from its vertex and edge-midpoint values; P1: linear)."""
        f, n = self.mesh.facets, self.normals
        nf = f.shape[1]
        lam = TRIANGLE_FACE_RULE[0]
        nq = lam.shape[0]
        vd = vb.nodal_dofs.T
        rows, cols, vals = [], [], []
        for q in range(nq):
            nodes = []
            for a in range(3):
                w = lam[q, a] * (2 * lam[q, a] - 1) if edge_dofs is not None else lam[q, a]
                nodes.append((vd[f[a]], w))
            if edge_dofs is not None:
                for a, b in ((0, 1), (1, 2), (0, 2)):
                    nodes.append((edge_dofs[_edge_index(self.mesh.edges, f[a], f[b], nv)], 4 * lam[q, a] * lam[q, b]))
            for dofs, w in nodes:
                for c in range(3):
                    rows.append(np.arange(nf) * nq + q)
                    cols.append(dofs[:, c])
                    vals.append(w * n[c])
        return sp.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(nf * nq, vb.N)
        )

    def facet_rule(self, u):
        """P1-DG: (u·n at the 6 points of each face (nf, 6), their weights times the face area)."""
        un = (self._face_ops @ np.asarray(u, dtype=float)).reshape(-1, TRIANGLE_FACE_RULE[1].size)
        return un, self.face_areas[:, None] * TRIANGLE_FACE_RULE[1][None, :]

    def facet_fluxes(self, u) -> np.ndarray:
        """∫_f u·n dS for every face, n pointing out of f2t[0] (exact for P1/P2 velocity)."""
        return self._flux_op @ np.asarray(u, dtype=float)

    def _outflow(self, phi) -> np.ndarray:
        out = np.bincount(self.f2t[0], np.maximum(phi, 0.0), minlength=self.n_cells)
        out += np.bincount(self.f2t[1][self.interior], np.maximum(-phi, 0.0)[self.interior], minlength=self.n_cells)
        return out

    def stable_dt(self, u, phi=None) -> float:
        """P0: min |K| / Σ outgoing face fluxes, the positivity bound of the forward Euler upwind step.
        Limited P1-DG: the sharp mean-positivity bound of one forward Euler stage (dg_upwind);
        unlimited: 0.3 of the P0 bound (as in 2D)."""
        if self.dg_order == 1:
            if self.limiter != "none":
                return self.mean_positivity_dt(u)
            return 0.3 * self.stable_dt_p0(u)
        return self.stable_dt_p0(u, phi)

    def stable_dt_p0(self, u, phi=None) -> float:
        """min |K| / Σ outgoing face fluxes."""
        out = self._outflow(self.facet_fluxes(u) if phi is None else phi)
        pos = out > 0
        return float((self.volumes[pos] / out[pos]).min()) if pos.any() else float("inf")

    def advection_rate(self, m, u) -> np.ndarray:
        """−div(u m): P0 of the upwind face fluxes per unit volume (the forward Euler step's exact
        rate), P1-DG M⁻¹ G(u) m (the unlimited semi-discrete rate)."""
        if self.dg_order == 1:
            return self.dg1_rate(m, u)
        return upwind_p0_rate(np.asarray(m, dtype=float), self.facet_fluxes(u), self.f2t, self.interior, self.volumes)

    def advect(self, m, u, dt, phi=None):
        """m after one explicit step (no stability check): forward Euler upwind (P0) or limited
        SSP-RK2 (P1-DG)."""
        if self.dg_order == 1:
            return self.ssp_rk2_step(m, u, dt)
        phi = self.facet_fluxes(u) if phi is None else phi
        return upwind_p0_step(np.asarray(m, dtype=float), phi, self.f2t, self.interior, self.volumes, dt)

    def advect_subcycled(self, m, u, dt):
        """m after time dt of advection in n = ⌈dt / stable_dt(u)⌉ equal substeps (``last_substeps``)."""
        m = np.asarray(m, dtype=float)
        phi = self.facet_fluxes(u) if self.dg_order == 0 else None
        n = substep_count(dt, self.stable_dt(u, phi), f" (FEM 3D, P{self.dg_order}-DG)")
        self.last_substeps = n
        out = 0.0
        for _ in range(n):
            if self.dg_order == 1:
                m, lost = self.ssp_rk2_step_outflow(m, u, dt / n)
                out += lost
            else:
                out += dt / n * upwind_p0_outflow(m, phi, self.f2t, self.interior)
                m = self.advect(m, u, dt / n, phi)
        self.last_outflow = out
        return m

    # -- exchange and diffusion --------------------------------------------------------------

    def _direct(self, m, b, dt):
        key = float(dt)
        if key not in self._lu:
            a, be, d0 = self.alpha, self.beta, self.d0
            Mm = sp.diags(self.volumes) if self.dg_order == 0 else asm(mass, self.m_basis)
            L = sp.bmat([[-a * Mm, be * self.Cmb], [a * self.Cmb.T, -be * self.Mb - d0 * self.Kb]])
            M = sp.block_diag([Mm, self.Mb])
            if len(self._lu) > 8:
                self._lu.clear()
            self._lu[key] = (spla.splu((M - 0.5 * dt * L).tocsc()), (M + 0.5 * dt * L).tocsr())
        lu, rhs = self._lu[key]
        x = lu.solve(rhs @ np.concatenate([m, b]))
        return x[: self.n_m], x[self.n_m :]

    def react_diffuse(self, m, b, dt):
        """Crank–Nicolson step of the exchange and the free-myosin diffusion (CG on the Schur complement)."""
        if self.alpha == 0 and self.beta == 0 and self.d0 == 0:
            return m, b
        m, b = np.asarray(m, dtype=float), np.asarray(b, dtype=float)
        a, be = 0.5 * dt * self.alpha, 0.5 * dt * self.beta
        S, T, dinv = schur_cn_operators(
            self._schur_ops, self._pattern, *self._parts, self._diag, dt, self.alpha, self.beta, self.d0
        )
        g = T @ b + (2 * a / (1 + a)) * (self.Cmb.T @ m)
        b1, self.last_cg_iterations, ok = jacobi_cg(S, g, b, dinv, self.free_tol, CG_MAX_ITERATIONS)
        if ok:
            m1 = ((1 - a) * m + be * self._mm_inverse(self.Cmb @ (b + b1))) / (1 + a)
        else:
            m1, b1 = self._direct(m, b, dt)
        kappa = be / (1 + a)
        defect = self.total(m, b) - self.total(m1, b1)
        delta = defect / ((1 + kappa) * self.wb.sum())
        return self.bound_positive(m1 + kappa * delta), b1 + delta

    # -- the interface -----------------------------------------------------------------------

    def step(self, m, b, u, dt):
        """(m, b) after dt: advection with u held fixed (subcycled), then one CN step of dt."""
        m = self.advect_subcycled(m, u, dt)
        return self.react_diffuse(m, np.asarray(b, dtype=float), dt)

    def initial(self, myosin=None):
        """(m, b): m the cell averages of the bound spots, b the free spots at the vertices; or
        read from myosin.from_file."""
        from femfib.scene.data import density

        myosin = self.myosin if myosin is None else myosin
        if getattr(myosin, "from_file", None):
            from femfib.network import read_saved_myosin

            return read_saved_myosin(myosin.from_file, (self.n_m,), (self.n_b,))
        m = self.project_bound(lambda x, y, z: density(myosin.bound, x, y, z))
        if self.dg_order == 1 and self.limiter != "none":
            m = self.limit(m, slopes=False)  # the projection of a spot ≥ 0 may dip below 0 at a vertex
        xb = self.b_basis.doflocs
        b = density(myosin.free, xb[0], xb[1], xb[2]).astype(float)
        return m, b

    def project_bound(self, f) -> np.ndarray:
        """The L2 projection of f(x, y, z) onto the bound-myosin space (P0: cell averages)."""
        qb = Basis(self.mesh, dg_element_3d(self.dg_order), intorder=6)
        x = np.asarray(qb.global_coordinates())
        fx = f(x[0], x[1], x[2])
        if self.dg_order == 0:
            return (fx * qb.dx).sum(axis=1) / self.volumes
        phi = np.array([np.asarray(qb.basis[k][0]) for k in range(4)])
        return self.apply_mass_inverse(np.einsum("keq,eq->ek", phi, fx * qb.dx).ravel())

    def total(self, m, b) -> float:
        return float(self.wm @ m + self.wb @ b)

    def maxima(self, m, b) -> tuple[float, float]:
        return float(np.max(m)), float(np.max(b))

    def cell_values(self, m) -> np.ndarray:
        """m averaged per tetrahedron."""
        m = np.asarray(m)
        return m if self.dg_order == 0 else m.reshape(-1, 4).mean(axis=1)

    def values_at_vertices(self, m, b) -> tuple[np.ndarray, np.ndarray]:
        """(m, b) at the vertices: m volume-weighted over the tetrahedra around each vertex."""
        t = self.mesh.t
        nv = self.mesh.p.shape[1]
        w = np.bincount(t.ravel(), np.tile(self.volumes, 4), minlength=nv)
        m = np.asarray(m)
        mv = np.tile(m, 4) if self.dg_order == 0 else m.reshape(-1, 4).T.ravel()
        num = np.bincount(t.ravel(), mv * np.tile(self.volumes, 4), minlength=nv)
        return num / w, np.asarray(b)[self.b_basis.nodal_dofs[0]]
