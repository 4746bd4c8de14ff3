"""The implicit coupling solved by a matrix-free Krylov method in fiber space.

The implicit coupling (:mod:`femfib.coupling`) solves, for the fiber velocity U,

    (I + (M + S) C) U = P A⁻¹ b_m + (M + S) F_pos,      M = P A⁻¹ Pᵀ  (the mobility),

with C the dashpot (Kelvin–Voigt and force–velocity terms, minus θ dt J with stiff forces) and
S = diag(1/γ) the slip mobility (zero without the slip law). Written as a fixed point,
U = G(U) with G(U) = P A⁻¹(b_m + Pᵀ(F_pos − C U)) + S(F_pos − C U), the residual is
r(U) = G(U) − U. This module solves it by right-preconditioned GMRES. Every matrix–vector
product (I + (M + S) C) z costs one network solve, y = A⁻¹ Pᵀ (C z), so M is never formed.
The network velocity is kept up to date as a linear combination of those solves, u = u⁽⁰⁾ − Σ cⱼ yⱼ:
the answer comes out consistent (U = P u + S F) without an extra solve.

Preconditioner: each product gives the exact mobility image M f of a vector f = C z. These
pairs are kept, newest first, in an orthonormal basis V with images W ≈ M V. They carry over
from step to step (the fibers move little per step, so the images go stale only slowly), and
M̃ = W Vᵀ stands in for M in the preconditioner (I + (M̃ + S) C)⁻¹. The inverse is applied
through the Woodbury identity on the sparse I + S C, so there is no dense 2N × 2N matrix. Only
(I + M C) restricted to the range of C matters, and that is where the kept vectors lie. Once they
span the directions in which the solution changes, the preconditioned operator is close to the
identity. The oldest pairs go when the basis is full (``rank``). An ablation, which changes
the number of nodes, starts the basis afresh.

The iteration starts from the last fiber velocity, or its linear extrapolation when tol ≤ 1e-7
(as :class:`femfib.coupling.Implicit` does). It stops when dt ‖r‖ / ‖Xⁿ⁺¹‖ < tol, the same
measure of the change of Xⁿ⁺¹ as FPI and the direct scheme use, so that one tol means the same
accuracy in each. ``iterations`` counts network solves (1 for the initial residual plus one per
GMRES step).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["Krylov"]


def _orthonormal(F, MF, drop=1e-10, ref=None):
    """An orthonormal basis of the columns of F, in their order, with the images MF transformed
    alike (F = Q R → Q, MF R⁻¹); columns that depend on earlier ones go: those whose part
    orthogonal to the earlier ones is below drop × (their norm, or ``ref`` when given)."""
    keep = np.arange(min(F.shape[1], F.shape[0]))  # at most as many independent columns as rows
    for _ in range(3):
        if not len(keep):
            break
        Q, R = np.linalg.qr(F[:, keep])
        d = np.abs(np.diag(R))
        norms = np.linalg.norm(F[:, keep], axis=0) if ref is None else ref
        ok = d > drop * np.maximum(norms, 1e-300)
        if ok.all():
            return Q, sla.solve_triangular(R, MF[:, keep].T, trans="T").T, keep
        keep = keep[ok]
    return F[:, :0], MF[:, :0], keep[:0]


def _relative_change_ok(dt, res_norm, X_next_norm, tol):
    return dt * res_norm <= tol * max(X_next_norm, 1e-300)


class Krylov:
    """The implicit coupling by GMRES in fiber space, preconditioned by a recycled low-rank mobility.

    ``rank``: most mobility pairs kept (the preconditioner's rank); ``restart``: most GMRES steps
    before a restart; ``refresh``: pairs are forgotten once the nodes have moved more than
    ``refresh`` grid spacings since they were computed; ``fill``: a multiple of the mean stored
    mobility used for M̃ outside the kept directions (0: none; measured on the 188-node ring, 0.1
    helps the first steps and hurts later ones). The stored state is plain arrays (the coupler
    is pickled in checkpoints).
    """

    method_used = "krylov"

    def __init__(self, tol: float = 1e-5, rank: int = 200, restart: int = 60, fill: float = 0.0,
                 refresh: float = 1.0):
        self.tol, self.rank, self.restart, self.fill, self.refresh = tol, rank, restart, fill, refresh
        self._V = None  # (2N, k) orthonormal directions f in the range of C
        self._W = None  # (2N, k) their mobility images M f (possibly from earlier steps)
        self._stamp = None  # (k,) the call at which each column was harvested
        self._X_at = {}  # call -> fiber positions then, for the calls that still own a column
        self._U_last = None
        self._U_older = None
        self.solves = 0  # network solves, all calls together
        self.calls = 0

    # -- the recycled mobility ---------------------------------------------------------------
    def _basis(self, n2):
        if self._V is None or self._V.shape[0] != n2:
            self._V = np.zeros((n2, 0))
            self._W = np.zeros((n2, 0))
            self._stamp = np.zeros(0, dtype=int)
            self._X_at = {}
        return self._V, self._W

    def _recycle(self, F_new, MF_new):
        """Put new pairs (f, M f) first and keep at most ``rank`` orthonormal columns.

        The old directions are projected off the new ones (their images with the new, fresh
        images), so where a new direction repeats an old one the fresh image wins; old columns
        that become dependent are dropped, and the oldest go first when the basis is full."""
        Vn, Wn, _ = _orthonormal(F_new, MF_new)
        V, W = self._V, self._W
        if V.shape[1] and Vn.shape[1]:
            for _ in range(2):  # twice is enough (Gram–Schmidt loses orthogonality in one pass)
                coef = Vn.T @ V
                V, W = V - Vn @ coef, W - Wn @ coef
        # one QR over new and old (newest first, at most rank): old columns left with less than
        # 1e-3 of their length outside the new span go, so no image is divided by a small remainder
        V, W, kept = _orthonormal(np.hstack([Vn, V])[:, : self.rank], np.hstack([Wn, W])[:, : self.rank],
                                  drop=1e-3, ref=1.0)
        stamp = np.concatenate([np.full(Vn.shape[1], self.calls), self._stamp])[: self.rank]
        self._V, self._W, self._stamp = np.ascontiguousarray(V), np.ascontiguousarray(W), stamp[kept]

    def _forget_stale(self, X, h):
        """Drop the pairs harvested where the nodes have since moved more than ``refresh`` h."""
        if self._V is None or not self._V.shape[1]:
            return
        stale = [c for c, Xc in self._X_at.items()
                 if Xc.shape != X.shape or np.abs(X - Xc).max() > self.refresh * h]
        if stale:
            keep = ~np.isin(self._stamp, stale)
            self._V, self._W, self._stamp = self._V[:, keep], self._W[:, keep], self._stamp[keep]
        live = set(self._stamp.tolist())
        self._X_at = {c: Xc for c, Xc in self._X_at.items() if c in live}

    def _preconditioner(self, C, slip):
        """x ↦ (I + (W Vᵀ + S) C)⁻¹ x by Woodbury on B = I + S C."""
        n2 = C.shape[0]
        V, W = self._basis(n2)
        sigma = self.fill * np.trace(V.T @ W) / V.shape[1] if V.shape[1] else 0.0
        if slip is not None or sigma:
            s = sigma + (slip if slip is not None else 0.0)
            lu = spla.splu((sp.identity(n2, format="csc") + sp.diags(np.broadcast_to(s, n2)) @ C).tocsc())
            B_solve = lambda x: lu.solve(np.asarray(x, dtype=float))
        else:
            B_solve = lambda x: x
        if V.shape[1] == 0:
            return B_solve
        W = W - sigma * V
        CtV = np.asarray(C.T @ V)
        BiW = B_solve(W)
        K = np.eye(V.shape[1]) + CtV.T @ BiW
        K_lu = sla.lu_factor(K)

        def apply(x):
            t = B_solve(x)
            return t - BiW @ sla.lu_solve(K_lu, CtV.T @ t)
        return apply

    # -- the coupling --------------------------------------------------------------------------
    def __call__(self, network, base, P, F_pos, C, U_prev, X=None, dt=1.0, tol=None, slip=None,
                 max_iterations=200, **_):
        from .coupling import Coupled, CouplingError, _explicit, _fiber_velocity

        if C is None or C.nnz == 0:
            return _explicit(network, base, P, F_pos, C, U_prev, slip=slip)
        self.calls += 1
        tol = self.tol if tol is None else tol
        C = sp.csr_matrix(C)
        n2 = len(F_pos)
        X = np.zeros(n2) if X is None else np.asarray(X, dtype=float).ravel()
        self._basis(n2)
        self._forget_stale(X, getattr(network, "spacing", 1.0))
        extrapolate = (tol <= 1e-7 and self._U_older is not None and self._U_older.shape == U_prev.shape
                       and self._U_last is not None and self._U_last.shape == U_prev.shape)
        U = 2 * U_prev - self._U_older if extrapolate else np.array(U_prev, dtype=float)

        # initial residual: one solve
        F = F_pos - C @ U
        u = network.solve(base + P.T @ F)
        solves = 1
        G = _fiber_velocity(P, u, F, slip)
        r = G - U
        X_next = np.linalg.norm(X + dt * G)
        new_F, new_MF = [], []
        precond = None
        while not _relative_change_ok(dt, np.linalg.norm(r), X_next, tol):
            if solves >= max_iterations:
                self._harvest(new_F, new_MF)
                raise CouplingError(
                    f"Krylov coupling did not converge: relative change {dt * np.linalg.norm(r) / X_next:.3g} "
                    f"after {solves} network solves (tol {tol:g}); raise solver.max_iterations or use "
                    f"implicit_solver = \"direct\"")
            if precond is None:
                precond = self._preconditioner(C, slip)
            target = tol * X_next / dt
            m = min(self.restart, max_iterations - solves)
            delta, du, n_it = self._gmres(network, P, C, slip, precond, r, target, m, new_F, new_MF)
            solves += n_it
            U = U + delta
            u = u - du
            F = F_pos - C @ U
            G = _fiber_velocity(P, u, F, slip)
            r = G - U
            X_next = np.linalg.norm(X + dt * G)
        self._harvest(new_F, new_MF)
        if new_F:
            self._X_at[self.calls] = X.copy()
        self._U_older, self._U_last = self._U_last, G.copy()
        self.solves += solves
        return Coupled(u, G, solves)

    def _harvest(self, new_F, new_MF):
        if new_F:
            self._recycle(np.column_stack(new_F), np.column_stack(new_MF))

    def _gmres(self, network, P, C, slip, precond, r0, target, m, new_F, new_MF):
        """Right-preconditioned GMRES on (I + (M + S) C) δ = r0 until ‖r0 − J δ‖ ≤ target.

        Returns δ, the matching change of the network velocity Σ cⱼ yⱼ, and the number of solves."""
        n2 = len(r0)
        beta = np.linalg.norm(r0)
        Q = np.zeros((m + 1, n2))
        Z = np.zeros((m, n2))
        Y = []
        H = np.zeros((m + 1, m))
        cs, sn = np.zeros(m), np.zeros(m)
        g = np.zeros(m + 1)
        g[0] = beta
        Q[0] = r0 / beta
        j = 0
        for j in range(m):
            z = precond(Q[j])
            f = C @ z
            y = network.solve(P.T @ f)
            Mf = P @ y
            new_F.append(f)
            new_MF.append(Mf)
            w = z + Mf + (slip * f if slip is not None else 0.0)
            Z[j] = z
            Y.append(y)
            # Arnoldi, classical Gram–Schmidt twice
            for _ in range(2):
                h = Q[: j + 1] @ w
                w = w - h @ Q[: j + 1]
                H[: j + 1, j] += h
            H[j + 1, j] = np.linalg.norm(w)
            breakdown = H[j + 1, j] <= 1e-14 * beta
            if not breakdown:
                Q[j + 1] = w / H[j + 1, j]
            for i in range(j):  # apply the earlier rotations
                a, b = H[i, j], H[i + 1, j]
                H[i, j], H[i + 1, j] = cs[i] * a + sn[i] * b, -sn[i] * a + cs[i] * b
            a, b = H[j, j], H[j + 1, j]
            rho = np.hypot(a, b)
            cs[j], sn[j] = (a / rho, b / rho) if rho > 0 else (1.0, 0.0)
            H[j, j], H[j + 1, j] = rho, 0.0
            g[j + 1] = -sn[j] * g[j]
            g[j] = cs[j] * g[j]
            if abs(g[j + 1]) <= target or breakdown:
                break
        k = j + 1
        c = sla.solve_triangular(H[:k, :k], g[:k])
        return c @ Z[:k], sum(ci * yi for ci, yi in zip(c, Y)), k
