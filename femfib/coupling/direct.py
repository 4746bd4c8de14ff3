"""The implicit coupling by Newton's method on a stored dense mobility (``implicit_solver = "direct"``)."""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from femfib.coupling.base import (
    EXTRAPOLATE_TOL,
    Coupled,
    DataState,
    VelocityHistory,
    explicit,
    fiber_velocity,
    mobility_with,
    no_dashpot,
)

__all__ = ["Implicit"]


class Implicit(DataState):
    """Solution of (A + Pᵀ C P) u = b_m + Pᵀ F_pos without refactoring A, whatever ξ/μ.

    In fiber space the system is (I + M C) U = P A⁻¹(b_m + Pᵀ F_pos) with the mobility
    M = P A⁻¹ Pᵀ. It is solved by a Newton iteration whose Jacobian uses a mobility M̃ computed
    (one solve of 2N right-hand sides) at positions X̃ and reused while the nodes stay within
    ``refresh`` grid spacings of X̃:  Uᵏ⁺¹ = Uᵏ − (I + M̃ C)⁻¹ rᵏ,  rᵏ = Uᵏ − P A⁻¹(b_m + Pᵀ(F_pos − C Uᵏ)), one network
    solve per iteration. With M̃ = M (a refresh step) the solution is direct (Woodbury) and exact
    to round-off; with a slightly stale M̃ the residual shrinks by about ‖(M − M̃) C‖ per
    iteration, independently of ξ/μ. The mobility is computed lazily: only when the first iterate
    misses the tolerance and M̃ is missing or stale. The iteration starts from the last fiber
    velocity (its extrapolation when tol ≤ 1e-7, :class:`VelocityHistory`) and stops when
    dt ‖rᵏ‖ / ‖Xⁿ⁺¹‖ < tol — the same measure of the change in Xⁿ⁺¹ as the paper's FPI criterion,
    so that both schemes at one tol are equally accurate; the returned state is always consistent
    (U = P u). Slow convergence (more than ``max_newton`` iterations) triggers a refresh.
    """

    method_used = "direct"
    NESTED = ("history",)

    def __init__(self, tol: float = 1e-5, refresh: float = 4.0, max_newton: int = 4):
        self.tol, self.refresh, self.max_newton = tol, refresh, max_newton
        self._M = None
        self._X = None
        self.newton_lu = None  # LU of I + M̃ C, reused while the Newton iteration converges fast
        self.history = VelocityHistory()
        self.refreshes = 0

    def __setstate__(self, state):
        self.__dict__.update(state)
        self.history = VelocityHistory.of_state(state)

    def _newton_matrix(self, C, slip):
        """I + (M̃ + diag(slip)) C, with the sparse C applied from the right."""
        M = self._M if slip is None else self._M + np.diag(slip)
        return np.eye(M.shape[0]) + (C.T @ M.T).T

    def _stale(self, X, h):
        return (
            self._M is None
            or self._X is None
            or self._X.shape != X.shape
            or np.abs(X - self._X).max() > self.refresh * h
        )

    def __call__(self, network, base, P, F_pos, C, U_prev, X=None, dt=1.0, tol=None, slip=None, **_):
        if no_dashpot(C):
            return explicit(network, base, P, F_pos, C, U_prev, slip=slip)
        tol = self.tol if tol is None else tol
        h = getattr(network, "spacing", 1.0)
        U = self.history.start(U_prev, tol, dt)  # the last velocity, or its extrapolation at a tight tol
        for k in range(1, self.max_newton + 1):
            F = F_pos - C @ U
            u = network.solve(base + P.T @ F)
            G = fiber_velocity(P, u, F, slip)
            res = U - G
            if dt * np.linalg.norm(res) <= tol * max(np.linalg.norm(X + dt * G), 1e-300):
                self.history.remember(self._newton_estimate(U, G, res, tol), dt)
                if k > 2:
                    self.newton_lu = None  # slow convergence: refactor the Newton matrix next step
                return Coupled(u, G, k)
            if k == 1 and self._stale(X, h):
                # the mobility is needed only now, and it is missing or stale: the exact solution
                out = self._direct(network, base, P, F_pos, C, X, slip, dt)
                out.iterations += 1
                return out
            if self.newton_lu is None:
                self.newton_lu = sla.lu_factor(self._newton_matrix(C, slip))
            U = U - sla.lu_solve(self.newton_lu, res)
            if k == 2:
                self.newton_lu = None  # the stored Jacobian is getting stale
        # the stored mobility is too stale for this step: start afresh from the exact solution
        out = self._direct(network, base, P, F_pos, C, X, slip, dt)
        out.iterations += self.max_newton
        return out

    def _newton_estimate(self, U, G, res, tol):
        """The velocity the next starts are extrapolated from: at a tight tolerance (where they
        are extrapolated, base.EXTRAPOLATE_TOL) one more Newton step from the accepted iterate
        with the factored Jacobian, where there is one, U − (I + M̃ C)⁻¹ (U − G), no network solve;
        else G = G(U), which the coupling returns. G(U) is off the solution by the dashpot's
        amplification of U's error, (M + S) C (U* − U), which extrapolation would carry forward
        (see :meth:`femfib.coupling.Krylov._newton_estimate`)."""
        if tol > EXTRAPOLATE_TOL or self.newton_lu is None:
            return G
        return U - sla.lu_solve(self.newton_lu, res)

    def _direct(self, network, base, P, F_pos, C, X, slip=None, dt=None):
        """Fresh mobility and the direct (Woodbury) solution, exact to round-off: one solve of
        2N right-hand sides, and the myosin load's response as one more column where there is one
        (:func:`femfib.coupling.base.mobility_with`); the network velocity is their combination."""
        Z, M, u_b = mobility_with(network, P, base)
        self._M, self._X, self.refreshes = M, X.copy(), self.refreshes + 1
        self.newton_lu = None
        Ms = M if slip is None else M + np.diag(slip)
        U = np.linalg.solve(self._newton_matrix(C, slip), P @ u_b + Ms @ F_pos)
        F = F_pos - C @ U
        u = u_b + Z @ F
        G = fiber_velocity(P, u, F, slip)
        self.history.remember(G, dt)
        return Coupled(u, G, Z.shape[1] + (0 if base is None or not np.any(base) else 1))
