"""Coupling of the fibers to the network: one solve of the fiber velocity per time step.

The force a fiber exerts on the network splits into a part that depends on positions only,
F_pos(X) (elastic, bending, myosin stall part, adhesion), and a part linear in the fiber
velocity U, F_vel = −C(X) U (Kelvin–Voigt and the force–velocity term; C is the symmetric
positive semidefinite dashpot matrix). With P = P(Xⁿ) the interpolation matrix, the network
velocity solves

    A u = b_m + Pᵀ (F_pos − C U),      U = P u,

where b_m is the myosin load. The schemes differ in how they treat U:

explicit   U lagged from the previous step: one network solve (the traditional IBM when C = 0).
fpi        the paper's fixed-point iteration U⁽ᵏ⁺¹⁾ = P A⁻¹ (b_m + Pᵀ(F_pos − C U⁽ᵏ⁾)), stopped when
           the relative change of Xⁿ⁺¹ = Xⁿ + dt U is below tol. It converges only when the
           spectral radius of P A⁻¹ Pᵀ C (mobility × dashpot) is below one.
implicit   the linear system solved to a tight tolerance: (I + M C) U = P A⁻¹ b_m + M F_pos with
           the mobility M = P A⁻¹ Pᵀ, then u = A⁻¹(b_m + Pᵀ(F_pos − C U)). No condition on ξ/μ.
           Two solvers (``solver.implicit_solver``): "direct", Newton on a stored dense mobility
           (:class:`Implicit`); "krylov", matrix-free GMRES in fiber space, one network solve per
           product (:class:`femfib.krylov.Krylov`); "auto" (default) tries both on the first
           steps and keeps the cheaper by measured wall time (:class:`AutoImplicit`).

Isolated fibers (no network) have a linear drag ν per node instead: (ν I + C) U = F_pos,
solved directly.

Every scheme takes an optional ``slip`` (1/γ per dof): the paper's modified IBM,
U = P u + F/γ, for fibers thinner than the discretisation's hydrodynamic radius
(:mod:`femfib.slip`). The implicit scheme then uses the mobility M + diag(1/γ).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .krylov import Krylov

__all__ = ["CouplingError", "Coupled", "Implicit", "AutoImplicit", "FPI", "coupler", "solve_isolated",
           "solve_coupled", "COUPLING_SCHEMES", "IMPLICIT_SOLVERS", "TOL_MEASURES"]


class CouplingError(RuntimeError):
    """The velocity of the coupled fiber–network system could not be found (e.g. FPI diverged)."""


@dataclass
class Coupled:
    u: np.ndarray | None  # network velocity dofs (None for isolated fibers)
    U: np.ndarray  # fiber node velocities, flat (2N,) in X.ravel() order
    iterations: int


def _no_dashpot(C) -> bool:
    """The fibers' velocity does not enter their forces: no dashpot, or one whose entries are all
    zero (passive fibers keep the pattern with zeros in it). Then one network solve is exact, and
    the iterative schemes have nothing to iterate on (the Krylov preconditioner's load-shape block
    P A Pᵀ may even be singular, when nodes crowd closer than the grid resolves)."""
    return C is None or C.nnz == 0 or not np.any(C.data)


def solve_isolated(F_pos: np.ndarray, C: sp.spmatrix, drag: np.ndarray) -> Coupled:
    """(ν I + C) U = F_pos for fibers with linear drag ν per node (drag: (2N,) array)."""
    if _no_dashpot(C):
        return Coupled(None, F_pos / drag, 0)
    U = spla.spsolve((sp.diags(drag) + C).tocsc(), F_pos)
    return Coupled(None, np.asarray(U), 1)


def _explicit(network, base, P, F_pos, C, U_prev, slip=None, **_):
    F = F_pos - (C @ U_prev if C is not None else 0.0)
    u = network.solve(base + P.T @ F)
    return Coupled(u, _fiber_velocity(P, u, F, slip), 1)


def _fiber_velocity(P, u, F, slip):
    """No slip: U = P u. Slip law (paper's modified IBM): U = P u + F/γ, slip = 1/γ per dof."""
    return P @ u if slip is None else P @ u + slip * F


TOL_MEASURES = ("position", "velocity")


def _fpi(network, base, P, F_pos, C, U_prev, X=None, dt=1.0, tol=1e-5, max_iterations=200, slip=None,
         tol_measure="position", **_):
    if tol_measure not in TOL_MEASURES:
        raise ValueError(f"unknown tol_measure '{tol_measure}'; known: {', '.join(TOL_MEASURES)}")
    if _no_dashpot(C):
        return _explicit(network, base, P, F_pos, C, U_prev, slip=slip)
    U = U_prev.copy()
    scale = None
    change = np.inf
    for k in range(1, max_iterations + 1):
        F = F_pos - C @ U
        u = network.solve(base + P.T @ F)
        U_new = _fiber_velocity(P, u, F, slip)
        X_new = X + dt * U_new
        X_old = X + dt * U
        if tol_measure == "position":
            change = np.linalg.norm(X_new - X_old) / max(np.linalg.norm(X_old), 1e-300)
        else:  # the authors' code: |U⁽ᵏ⁾ − U⁽ᵏ⁻¹⁾| / |U⁽ᵏ⁾|
            change = np.linalg.norm(U_new - U) / max(np.linalg.norm(U_new), 1e-300)
        U = U_new
        if not np.isfinite(change):
            break
        if change < tol:
            return Coupled(u, U, k)
        scale = change if scale is None else scale
        if k > 5 and change > 1e6 * scale:
            break
    extra = " (the slip law adds 1/γ to the mobility, which makes this worse)" if slip is not None else ""
    raise CouplingError(
        f"fixed-point iteration did not converge: relative change {change:.3g} after {k} iterations "
        f"(tol {tol:g}). FPI converges only when the spectral radius of mobility × dashpot "
        f"(P A⁻¹ Pᵀ C) is below 1, which large ξ + Fs/v0 relative to μ breaks{extra}; "
        f"use coupling = \"implicit\"")


def mobility(network, P: sp.spmatrix) -> tuple[np.ndarray, np.ndarray]:
    """Z = A⁻¹ Pᵀ (n × 2N) and the mobility M = P Z (2N × 2N): 2N solves with the factored A."""
    Z = network.solve(P.T.toarray())
    return Z, np.asarray(P @ Z)


class Implicit:
    """Solution of (A + Pᵀ C P) u = b_m + Pᵀ F_pos without refactoring A, whatever ξ/μ.

    In fiber space the system is (I + M C) U = P A⁻¹(b_m + Pᵀ F_pos) with the mobility
    M = P A⁻¹ Pᵀ. It is solved by a Newton iteration whose Jacobian uses a mobility M̃ computed
    (2N solves) at positions X̃ and reused while the nodes stay within ``refresh`` grid spacings
    of X̃:  Uᵏ⁺¹ = Uᵏ − (I + M̃ C)⁻¹ rᵏ,  rᵏ = Uᵏ − P A⁻¹(b_m + Pᵀ(F_pos − C Uᵏ)), one network
    solve per iteration. With M̃ = M (a refresh step) the solution is direct (Woodbury) and exact
    to round-off; with a slightly stale M̃ the residual shrinks by about ‖(M − M̃) C‖ per
    iteration, independently of ξ/μ. The mobility is computed lazily: only when the first iterate
    misses the tolerance and M̃ is missing or stale. The iteration starts from the last fiber
    velocity (its linear extrapolation when tol ≤ 1e-7) and stops when dt ‖rᵏ‖ / ‖Xⁿ⁺¹‖ < tol — the same measure of the
    change in Xⁿ⁺¹ as the paper's FPI criterion, so that both schemes at one tol are equally
    accurate; the returned state is always consistent (U = P u). Slow convergence (more than
    ``max_newton`` iterations) triggers a refresh.
    """

    method_used = "direct"

    def __init__(self, tol: float = 1e-5, refresh: float = 4.0, max_newton: int = 4):
        self.tol, self.refresh, self.max_newton = tol, refresh, max_newton
        self._M = None
        self._X = None
        self._J = None  # LU of I + M̃ C, reused while the Newton iteration converges fast
        self._U_older = None
        self.refreshes = 0

    def _newton_matrix(self, C, slip):
        """I + (M̃ + diag(slip)) C, with the sparse C applied from the right."""
        M = self._M if slip is None else self._M + np.diag(slip)
        return np.eye(M.shape[0]) + (C.T @ M.T).T

    def _stale(self, X, h):
        return (self._M is None or self._X is None or self._X.shape != X.shape
                or np.abs(X - self._X).max() > self.refresh * h)

    def __call__(self, network, base, P, F_pos, C, U_prev, X=None, dt=1.0, tol=None, slip=None, **_):
        if _no_dashpot(C):
            return _explicit(network, base, P, F_pos, C, U_prev, slip=slip)
        tol = self.tol if tol is None else tol
        h = getattr(network, "spacing", 1.0)
        import scipy.linalg as sla

        # start: the last velocity, or its linear extrapolation when the tolerance is tight enough
        # for the extrapolation's O(dt²) gain to matter (at a loose tol the accepted iterates carry
        # errors of order tol that extrapolation would amplify: measured, 1.0 vs 1.3 solves/step)
        extrapolate = tol <= 1e-7 and self._U_older is not None and self._U_older.shape == U_prev.shape
        U = 2 * U_prev - self._U_older if extrapolate else U_prev
        for k in range(1, self.max_newton + 1):
            F = F_pos - C @ U
            u = network.solve(base + P.T @ F)
            G = _fiber_velocity(P, u, F, slip)
            res = U - G
            if dt * np.linalg.norm(res) <= tol * max(np.linalg.norm(X + dt * G), 1e-300):
                self._remember(G)
                if k > 2:
                    self._J = None  # slow convergence: refactor the Newton matrix next step
                return Coupled(u, G, k)
            if k == 1 and self._stale(X, h):
                # the mobility is needed only now, and it is missing or stale: the exact solution
                out = self._direct(network, base, P, F_pos, C, X, slip)
                out.iterations += 1
                return out
            if self._J is None:
                self._J = sla.lu_factor(self._newton_matrix(C, slip))
            U = U - sla.lu_solve(self._J, res)
            if k == 2:
                self._J = None  # the stored Jacobian is getting stale
        # the stored mobility is too stale for this step: start afresh from the exact solution
        out = self._direct(network, base, P, F_pos, C, X, slip)
        out.iterations += self.max_newton
        return out

    def _direct(self, network, base, P, F_pos, C, X, slip=None):
        """Fresh mobility and the direct (Woodbury) solution, exact to round-off: 2N + 1 solves."""
        n2 = len(F_pos)
        Z, M = mobility(network, P)
        self._M, self._X, self.refreshes = M, X.copy(), self.refreshes + 1
        self._J = None
        Ms = M if slip is None else M + np.diag(slip)
        u_b = network.solve(base)
        U = np.linalg.solve(self._newton_matrix(C, slip), P @ u_b + Ms @ F_pos)
        F = F_pos - C @ U
        u = u_b + Z @ F
        G = _fiber_velocity(P, u, F, slip)
        self._remember(G)
        return Coupled(u, G, n2 + 1)

    def _remember(self, U):
        self._U_older = getattr(self, "_U_last", None)
        self._U_last = U.copy()


#: dense linear algebra (LAPACK/BLAS) runs this many times more flops per second than the sparse
#: triangular solves of a network solve (measured here: 1.6–2.9 GFlop/s for dense LU of 256–1024
#: unknowns against 0.16–0.19 GFlop/s for SuperLU solves on FD 64²–128², both single-threaded)
DENSE_SPEEDUP = 10.0


def _solve_flops(network) -> float:
    """Flops of one network solve: 2 nnz(L + U) of A's factor (40 nnz(A) without a factor)."""
    lu = getattr(network, "_lu", None)
    if lu is not None and hasattr(lu, "L"):
        return 2.0 * float(lu.L.nnz + lu.U.nnz)
    op = getattr(network, "operator", None)
    return 40.0 * float(op.nnz) if op is not None else 1e6


class AutoImplicit:
    """The implicit coupling by whichever of the Krylov and the direct solver costs less here.

    The Krylov solver takes the set-up at t = 0 (a few solves, against 2N + 1 for the direct
    one) and the first ``trial`` steps. The direct solver then takes the next ``trial`` steps,
    its mobility set-up included, unless that set-up alone would cost more than ``horizon``
    times the Krylov trial. The solver with the lower cost per step over its window runs to the
    end. ``method_used`` says which: "krylov" or "direct" (during the direct trial, "direct").
    Both meet the same tolerance on the change of Xⁿ⁺¹, so the choice is one of cost, not of
    accuracy.

    Cost is measured as work, in units of one network solve: the solves each step counted, plus
    the dense linear algebra the solver did (its factorisations, mobility products, Newton or
    GMRES vectors, counted as they happen) converted by their flop counts, the flops of one
    network solve (:func:`_solve_flops`) and :data:`DENSE_SPEEDUP`. Not wall time: two runs of
    one scene choose alike whatever the machine's load, so results are reproducible and a run
    restarted from a checkpoint continues exactly as it would have.
    """

    def __init__(self, tol: float = 1e-5, trial: int = 20, horizon: float = 5.0):
        self.krylov, self.direct = Krylov(tol), Implicit(tol)
        self.trial, self.horizon = trial, horizon
        self.cost = {"krylov": [0.0, 0, 0], "direct": [0.0, 0, 0]}  # work (solves), calls, solves (after t = 0)
        self.method_used = "krylov"
        self.decided = False
        self.solve_flops = None  # flops of one network solve
        self.n_unknowns = 0
        self._calls = 0
        self.expected_calls = None  # calls the run will make, when known (a fixed-step run sets it)

    def _dense_work(self, method, n: int, before, out, nnz_P: int) -> float:
        """Dense flops of the call just made (n = 2N fiber unknowns), from what changed in `method`."""
        if method is self.direct:
            refreshes, lu, _ = before
            w = out.iterations * 2.0 * n * n  # Newton corrections / matrix–vector work per solve
            if self.direct.refreshes > refreshes:  # a fresh mobility: M = P Z and a dense solve
                w += 2.0 * nnz_P * n + (2.0 / 3.0) * n**3
            if self.direct._J is not None and self.direct._J is not lu:  # a new LU of the Newton matrix
                w += (2.0 / 3.0) * n**3
            return w
        k = self.krylov.kept
        # per call: the kept columns at the nodes (P Y); per GMRES vector: the preconditioner's
        # Schur correction and the Arnoldi step; per preconditioner build: its Schur complement
        # (two n × k × k products) and LU
        w = 2.0 * nnz_P * k + out.iterations * (4.0 * n * k + 2.0 * n * min(out.iterations, self.krylov.restart))
        if self.krylov.builds > before[2]:
            w += 4.0 * n * k * k + (2.0 / 3.0) * k**3
        return w

    def __call__(self, network, base, P, F_pos, C, U_prev, **options):
        if self.solve_flops is None:
            self.solve_flops = _solve_flops(network)
        name = self.method_used
        method = self.krylov if name == "krylov" else self.direct
        before = (self.direct.refreshes, self.direct._J, self.krylov.builds)
        out = method(network, base, P, F_pos, C, U_prev, **options)
        n = len(F_pos)
        work = out.iterations + self._dense_work(method, n, before, out, P.nnz) / (DENSE_SPEEDUP * self.solve_flops)
        other = self.direct if method is self.krylov else self.krylov
        # the other solver extrapolates from the same history when it takes over
        other._U_older, other._U_last = getattr(method, "_U_older", None), getattr(method, "_U_last", None)
        self.n_unknowns = n
        self._calls += 1
        if self._calls > 1 and not self.decided:  # t = 0 is set-up: not part of the comparison
            c = self.cost[name]
            c[0] += work; c[1] += 1; c[2] += out.iterations
            self._decide()
        return out

    def _decide(self):
        k, d = self.cost["krylov"], self.cost["direct"]
        if self.method_used == "krylov" and k[1] >= self.trial:
            n = self.n_unknowns
            direct_setup = (n + 1) + (2.0 / 3.0) * n**3 / (DENSE_SPEEDUP * (self.solve_flops or np.inf))
            # the direct solver could at best take one solve a step: what it could win back over the
            # calls left (when the run says how many), or over `horizon` trials' worth of work
            left = None if self.expected_calls is None else self.expected_calls - self._calls
            gain = self.horizon * k[0] if left is None else left * max(k[0] / k[1] - 1.0, 0.0)
            if direct_setup > gain:
                self.decided = True  # the direct solver's set-up alone would cost more than it could win back
            else:
                self.method_used = "direct"
        elif self.method_used == "direct" and d[1] >= self.trial:
            self.method_used = "krylov" if k[0] / k[1] <= d[0] / d[1] else "direct"
            self.decided = True


IMPLICIT_SOLVERS = {"auto": AutoImplicit, "direct": Implicit, "krylov": Krylov}


class FPI:
    """The paper's fixed-point iteration with a chosen stopping measure (see ``_fpi``)."""

    method_used = "fpi"

    def __init__(self, tol_measure: str = "position"):
        if tol_measure not in TOL_MEASURES:
            raise ValueError(f"unknown tol_measure '{tol_measure}'; known: {', '.join(TOL_MEASURES)}")
        self.tol_measure = tol_measure

    def __call__(self, *args, **options):
        options.setdefault("tol_measure", self.tol_measure)
        return _fpi(*args, **options)


COUPLING_SCHEMES = {"explicit": lambda: _explicit, "fpi": lambda: _fpi, "implicit": AutoImplicit}


def coupler(scheme, implicit_solver: str | None = None, tol_measure: str | None = None):
    """A fresh coupling object for one run (the implicit solvers keep stored state).

    ``scheme`` is a coupling name or a scene's :class:`femfib.scene.Solver`, whose ``coupling``,
    ``implicit_solver``, ``tol_measure`` and ``tol`` it then uses. With a bare name, the implicit
    coupling is "auto" and FPI's stopping measure "position" unless given here.
    """
    tol = None
    if not isinstance(scheme, str):
        solver = scheme
        scheme = solver.coupling
        implicit_solver = implicit_solver or getattr(solver, "implicit_solver", None)
        tol_measure = tol_measure or getattr(solver, "tol_measure", None)
        tol = getattr(solver, "tol", None)
    if scheme not in COUPLING_SCHEMES:
        raise ValueError(f"unknown coupling scheme '{scheme}'; known: {', '.join(COUPLING_SCHEMES)}")
    if scheme == "implicit":
        name = implicit_solver or "auto"
        if name not in IMPLICIT_SOLVERS:
            raise ValueError(f"unknown implicit solver '{name}'; known: {', '.join(IMPLICIT_SOLVERS)}")
        return IMPLICIT_SOLVERS[name](tol) if tol is not None else IMPLICIT_SOLVERS[name]()
    if scheme == "fpi" and tol_measure not in (None, "position"):
        return FPI(tol_measure)
    return COUPLING_SCHEMES[scheme]()


def solve_coupled(scheme, network, base, P, F_pos, C, U_prev, **options) -> Coupled:
    """Network and fiber velocities at one time level by a coupling scheme (a name or a coupler)."""
    method = coupler(scheme) if isinstance(scheme, str) else scheme
    return method(network, base, P, F_pos, C, U_prev, **options)
