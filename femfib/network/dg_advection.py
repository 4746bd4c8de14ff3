"""Limited P1-DG advection of bound myosin: the part the 2D and 3D FEM transports share.

One substep of length dt is SSP-RK2 (Heun) on the upwind scheme of :mod:`femfib.network.dg_upwind`,
limited after each stage (:class:`femfib.network.dg_limiter.VertexLimiter`):

    m¹ = L(m + dt M⁻¹G m),    m⁺ = L(½ m + ½ (m¹ + dt M⁻¹G m¹)),

L keeping every cell mean (∫ m exactly) and making every vertex value ≥ 0. Each stage is a forward
Euler step, so below the sharp mean-positivity bound of one such step
(:meth:`femfib.network.dg_upwind.UpwindDG1.mean_positivity_dt`) every mean stays ≥ 0 and the limiter can
restore m ≥ 0 everywhere.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from femfib.network.dg_limiter import VertexLimiter
from femfib.network.dg_upwind import (
    UpwindDG1,
    facet_vertex_slots,
    local_mass_inverse,
    volume_map,
)

__all__ = ["LIMITERS", "DG1Advection"]

#: P1-DG limiters: "vertex" (vertex-based slope limiter and Zhang–Shu positivity scaling, the default),
#: "positivity" (the scaling alone), "none" (unlimited: no positivity)
LIMITERS = ("vertex", "positivity", "none")


class DG1Advection:
    """Mixin: limited upwind P1-DG advection on a simplicial mesh.

    The transport calls ``setup_dg1`` once and provides ``facet_rule(u)`` → (u·n at the facet
    quadrature points (nf, nq), weights times facet measure (nf, nq))."""

    def setup_dg1(self, mesh, measure, lam, velocity_quadrature, dg_quadrature, limiter: str):
        """``lam``: the barycentric coordinates (nq, k − 1) of a facet's vertices at its quadrature
        points; ``velocity_quadrature`` and ``dg_quadrature``: the velocity's and the DG space's
        skfem Basis on one cell quadrature exact for u·∇φ φ."""
        if limiter not in LIMITERS:
            raise ValueError(f"P1-DG limiter must be one of {', '.join(LIMITERS)}, got {limiter!r}")
        k = mesh.t.shape[0]
        if not np.array_equal(dg_quadrature.element_dofs, np.arange(k * mesh.t.shape[1]).reshape(-1, k).T):
            raise RuntimeError("P1-DG dofs are not cell by cell, vertex by vertex")
        self.limiter = limiter
        self.dg1_k = k
        self.dg1_measure = measure
        self.local_mass_inverses = local_mass_inverse(measure, k)
        self._dg1_scale = k * (k + 1) / measure
        self.vertex_limiter = VertexLimiter(mesh.t)
        self.facet_lam = lam
        self.facet_slots = facet_vertex_slots(mesh.t, mesh.facets, mesh.f2t)
        self._dg1_f2t, self._dg1_interior = mesh.f2t, mesh.f2t[1] >= 0
        self._dg1_quadratures = (velocity_quadrature, dg_quadrature)
        self._dg1_upwind = self._dg1_volume = None  # built on first use
        self._dg1_cache = []  # per velocity (the last three): its facet values and G

    def apply_mass_inverse(self, r) -> np.ndarray:
        """M⁻¹ r cell by cell (M the P1-DG mass matrix, block diagonal: M_K⁻¹ = k(k + 1)/|K| (I − J/(k + 1)),
        J the matrix of ones)."""
        k = self.dg1_k
        r = np.asarray(r).reshape(-1, k)
        return (self._dg1_scale[:, None] * (r - r.sum(axis=1, keepdims=True) / (k + 1))).ravel()

    def mass_inverse_matrix(self) -> sp.csr_matrix:
        k, nt = self.dg1_k, self.dg1_measure.size
        idx = k * np.arange(nt)[:, None] + np.arange(k)[None, :]
        rows, cols = np.repeat(idx, k, axis=1).ravel(), np.tile(idx, (1, k)).ravel()
        return sp.csr_matrix((self.local_mass_inverses.ravel(), (rows, cols)), shape=(k * nt, k * nt))

    def advection_matrix(self, u) -> sp.csr_matrix:
        """G with M dm/dt = G m, the upwind discretisation of −div(u m) (dg_upwind.UpwindDG1)."""
        if self._dg1_volume is None:
            vq, mq = self._dg1_quadratures
            phi = np.array([np.asarray(mq.basis[i][0]) for i in range(self.dg1_k)])
            dphi = np.array([mq.basis[i][0].grad for i in range(self.dg1_k)])
            self._dg1_volume = volume_map(vq, phi, dphi, mq.dx)
        u = np.asarray(u, dtype=float)
        return self._upwind_operator().matrix(self._dg1_volume @ u, *self._facet_values(u))

    def _upwind_operator(self) -> UpwindDG1:
        if self._dg1_upwind is None:
            self._dg1_upwind = UpwindDG1(
                self.facet_lam, self._dg1_f2t, self._dg1_interior, self.facet_slots, self.dg1_measure.size
            )
        return self._dg1_upwind

    def _velocity_entry(self, u) -> dict:
        """The cache entry of velocity u (the last three kept: a step's substeps, the adaptive
        estimate's two levels)."""
        u = np.asarray(u, dtype=float)
        for entry in self._dg1_cache:
            if entry["u"].shape == u.shape and np.array_equal(entry["u"], u):
                return entry
        entry = {"u": u.copy()}
        self._dg1_cache = [entry] + self._dg1_cache[:2]
        return entry

    def _facet_values(self, u):
        entry = self._velocity_entry(u)
        if "facet" not in entry:
            entry["facet"] = self.facet_rule(u)
        return entry["facet"]

    def advection_operator(self, u) -> sp.csr_matrix:
        """G for velocity u (cached per velocity)."""
        entry = self._velocity_entry(u)
        if "G" not in entry:
            entry["G"] = self.advection_matrix(u)
        return entry["G"]

    def mean_positivity_dt(self, u) -> float:
        """The sharp forward Euler step that keeps every cell mean ≥ 0 (dg_upwind.UpwindDG1.mean_positivity_dt)."""
        un, wq = self._facet_values(u)
        return self._upwind_operator().mean_positivity_dt(un, wq, self.dg1_measure)

    def vertex_positivity_dt(self, u) -> np.ndarray:
        """Per dof, the forward Euler step at which its vertex's hat function reaches a zero cell mean."""
        un, wq = self._facet_values(u)
        return self._upwind_operator().vertex_positivity_dt(un, wq, self.dg1_measure)

    def limit(self, m, slopes: bool | None = None) -> np.ndarray:
        """m limited (the transport's limiter; ``slopes=False``: the positivity scaling alone)."""
        if self.limiter == "none" and slopes is None:
            return np.asarray(m, dtype=float)
        return self.vertex_limiter.limit(m, slopes=self.limiter == "vertex" if slopes is None else slopes)

    def bound_positive(self, m) -> np.ndarray:
        """Limited P1-DG: m after the positivity scaling (each cell's mean kept); otherwise m. The
        exchange brings the free myosin's vertex values into m, and the continuous P1 free myosin of
        the CN step can dip below 0 where its spot is steep; P0 takes cell means of it, which stay ≥ 0."""
        if self.dg_order == 1 and self.limiter != "none":
            return self.limit(m, slopes=False)
        return m

    def dg1_rate(self, m, u) -> np.ndarray:
        """M⁻¹ G(u) m: the unlimited semi-discrete rate of change."""
        return self.apply_mass_inverse(self.advection_operator(u) @ np.asarray(m, dtype=float))

    def dg1_outflow(self, m, u) -> float:
        """The rate at which myosin leaves through the boundary under the semi-discrete scheme:
        −1ᵀ G(u) m (the test functions sum to one, so the interior facet fluxes cancel and only the
        boundary's outgoing upwind fluxes remain)."""
        entry = self._velocity_entry(u)
        if "outflow" not in entry:
            entry["outflow"] = -np.asarray(self.advection_operator(u).sum(axis=0)).ravel()
        return float(entry["outflow"] @ np.asarray(m, dtype=float))

    def ssp_rk2_step(self, m, u, dt) -> np.ndarray:
        """One SSP-RK2 (Heun) substep, limited after each stage."""
        return self.ssp_rk2_step_outflow(m, u, dt)[0]

    def ssp_rk2_step_outflow(self, m, u, dt) -> tuple[np.ndarray, float]:
        """(m after one SSP-RK2 substep, the amount that left through the boundary in it): the
        limiter keeps each cell's mean, so the amount lost is dt/2 times the two stages' outflows."""
        m = np.asarray(m, dtype=float)
        m1 = self.limit(m + dt * self.dg1_rate(m, u))
        out = 0.5 * dt * (self.dg1_outflow(m, u) + self.dg1_outflow(m1, u))
        return self.limit(0.5 * m + 0.5 * (m1 + dt * self.dg1_rate(m1, u))), out
