"""The implicit coupling by whichever of the Krylov and the direct solver costs less (``implicit_solver = "auto"``)."""

from __future__ import annotations

import numpy as np

from femfib.coupling.base import MULTI_RHS_COLUMN, DataState
from femfib.coupling.direct import Implicit
from femfib.coupling.krylov import Krylov

__all__ = ["AutoImplicit"]


#: dense linear algebra (LAPACK/BLAS) runs this many times more flops per second than the sparse
#: triangular solves of a network solve (measured here: 1.6–2.9 GFlop/s for dense LU of 256–1024
#: unknowns against 0.16–0.19 GFlop/s for SuperLU solves on FD 64²–128², both single-threaded)
DENSE_SPEEDUP = 10.0


def solve_flops(network) -> float:
    """Flops of one network solve: 2 nnz(L + U) of A's factor (40 nnz(A) without a factor)."""
    lu = getattr(network, "lu", None)
    if lu is not None and hasattr(lu, "L"):
        return 2.0 * float(lu.L.nnz + lu.U.nnz)
    op = getattr(network, "operator", None)
    return 40.0 * float(op.nnz) if op is not None else 1e6


class AutoImplicit(DataState):
    """The implicit coupling by whichever of the Krylov and the direct solver costs less here.

    The Krylov solver takes the set-up at t = 0 (a few solves, against one of 2N right-hand
    sides for the direct one, :data:`~femfib.coupling.base.MULTI_RHS_COLUMN` solves' worth a
    column) and the first ``trial`` steps. The direct solver then takes the next ``trial`` steps,
    its mobility set-up included, unless that set-up would cost more than the direct solver could
    win back at best over the steps left (a fixed-step run says how many; otherwise over
    ``horizon`` trials): the set-up counted once more for each time the nodes, moving as fast as
    over the Krylov trial, would make its mobility stale (:meth:`direct_refreshes`), against one
    solve a step where the Krylov solver's first solve met the tolerance, two where it did not
    (both start from the same extrapolated velocity), and no dense work. The solver with the lower
    cost per step over its window runs to the end. ``method_used`` says which: "krylov" or
    "direct" (during the direct trial, "direct"). Both meet the same tolerance on the change of
    Xⁿ⁺¹, so the choice is one of cost, not of accuracy.

    Cost is measured as work, in units of one network solve: the solves each step counted, plus
    the dense linear algebra the solver did (its factorisations, mobility products, Newton or
    GMRES vectors, counted as they happen) converted by their flop counts, the flops of one
    network solve (:func:`solve_flops`) and :data:`DENSE_SPEEDUP`. Not wall time: two runs of
    one scene choose alike whatever the machine's load, so results are reproducible and a run
    restarted from a checkpoint continues exactly as it would have.
    """

    NESTED = ("krylov", "direct")

    def __init__(self, tol: float = 1e-5, trial: int = 20, horizon: float = 5.0):
        self.krylov, self.direct = Krylov(tol), Implicit(tol)
        self.direct.history = self.krylov.history  # one run's velocities: whichever solver takes over extrapolates them
        self.trial, self.horizon = trial, horizon
        self.cost = {"krylov": [0.0, 0, 0], "direct": [0.0, 0, 0]}  # work (solves), calls, solves (after t = 0)
        self.method_used = "krylov"
        self.decided = False
        self.solve_flops = None  # flops of one network solve
        self.n_unknowns = 0
        self._calls = 0
        self.krylov_repeats = 0  # Krylov trial calls whose first solve missed the tolerance
        self.expected_calls = None  # calls the run will make, when known (a fixed-step run sets it)
        self.trial_drift = None  # (positions at the first counted Krylov call, the latest, the network's spacing)

    def load_state(self, state: dict) -> None:
        super().load_state(state)
        self.direct.history = self.krylov.history  # one history, as __init__ shares it

    def _dense_work(self, method, n: int, before, out, nnz_P: int) -> float:
        """Dense flops of the call just made (n = 2N fiber unknowns), from what changed in `method`."""
        if method is self.direct:
            refreshes, lu = before[:2]
            w = out.iterations * 2.0 * n * n  # Newton corrections / matrix–vector work per solve
            if self.direct.refreshes > refreshes:  # a fresh mobility: M = P Z and a dense solve
                w += 2.0 * nnz_P * n + (2.0 / 3.0) * n**3
            if self.direct.newton_lu is not None and self.direct.newton_lu is not lu:  # a new LU of the Newton matrix
                w += (2.0 / 3.0) * n**3
            return w
        k = self.krylov.kept
        # per call: the kept columns at the nodes (P Y); per GMRES vector: the preconditioner's
        # Schur correction and the Arnoldi step; per preconditioner build: its Schur complement
        # (two n × k × k products) and LU; per recycled start: Qᵀ C Q, the Cholesky factors of the
        # Gram and of the Woodbury matrix, and the model's products at the four levels
        w = 2.0 * nnz_P * k + out.iterations * (4.0 * n * k + 2.0 * n * min(out.iterations, self.krylov.restart))
        if self.krylov.builds > before[2]:
            w += 4.0 * n * k * k + (2.0 / 3.0) * k**3
        if self.krylov.model_starts > before[3]:
            w += 2.0 * n * k * k + (2.0 / 3.0) * k**3 + 16.0 * n * k
        return w

    def __call__(self, network, base, P, F_pos, C, U_prev, **options):
        if self.solve_flops is None:
            self.solve_flops = solve_flops(network)
        name = self.method_used
        method = self.krylov if name == "krylov" else self.direct
        before = (self.direct.refreshes, self.direct.newton_lu, self.krylov.builds, self.krylov.model_starts)
        out = method(network, base, P, F_pos, C, U_prev, **options)
        n = len(F_pos)
        work = out.iterations + self._dense_work(method, n, before, out, P.nnz) / (DENSE_SPEEDUP * self.solve_flops)
        if method is self.direct and self.direct.refreshes > before[0]:
            work -= (1.0 - MULTI_RHS_COLUMN) * n  # the mobility's 2N columns came as one solve
        self.n_unknowns = n
        self._calls += 1
        self._track_drift(network, options.get("X"))
        if self._calls > 1 and not self.decided:  # t = 0 is set-up: not part of the comparison
            c = self.cost[name]
            c[0] += work
            c[1] += 1
            c[2] += out.iterations
            self.krylov_repeats += name == "krylov" and out.iterations > 1
            self._decide()
        return out

    def _track_drift(self, network, X) -> None:
        """Keep the fiber positions of the first counted Krylov trial call and of the latest one."""
        if X is None or self.decided or self.method_used != "krylov" or self._calls < 2:
            return
        X = np.asarray(X, dtype=float).ravel()
        drift = getattr(self, "trial_drift", None)  # (None in a state pickled before it)
        if drift is None or drift[0].shape != X.shape:
            self.trial_drift = (X.copy(), X, float(getattr(network, "spacing", 1.0)))
        else:
            self.trial_drift = (drift[0], X, drift[2])

    def direct_refreshes(self, calls_left: float) -> float:
        """The direct solver's mobility set-ups over the calls left: one, and one more each time the
        nodes move ``refresh`` spacings (when :meth:`Implicit._stale` refreshes it), at the fastest
        node's speed over the Krylov trial (a contracting ring: measured, 2 in its 20 trial steps)."""
        if getattr(self, "trial_drift", None) is None:
            return 1.0
        X0, X, h = self.trial_drift
        calls = max(self.cost["krylov"][1] - 1, 1)
        per_call = float(np.abs(X - X0).max()) / calls
        return 1.0 + calls_left * per_call / (self.direct.refresh * h)

    def _decide(self):
        k, d = self.cost["krylov"], self.cost["direct"]
        if self.method_used == "krylov" and k[1] >= self.trial:
            n = self.n_unknowns
            direct_setup = MULTI_RHS_COLUMN * n + (2.0 / 3.0) * n**3 / (DENSE_SPEEDUP * (self.solve_flops or np.inf))
            # what the direct solver could win back over the calls left (when the run says how many),
            # or over `horizon` trials: at best one solve a step where the Krylov solver's first solve
            # met the tolerance and two where it missed (its start, the extrapolated velocity, is
            # never closer than the Krylov solver's, which is that or the recycled model's)
            left = self.horizon * k[1] if self.expected_calls is None else self.expected_calls - self._calls
            best = 1.0 + getattr(self, "krylov_repeats", 0) / k[1]
            gain = left * max(k[0] / k[1] - best, 0.0)
            direct_setup *= self.direct_refreshes(left)  # the set-up recurs as the nodes move
            if direct_setup > gain:
                self.decided = True  # the direct solver's set-up alone would cost more than it could win back
            else:
                self.method_used = "direct"
        elif self.method_used == "direct" and d[1] >= self.trial:
            self.method_used = "krylov" if k[0] / k[1] <= d[0] / d[1] else "direct"
            self.decided = True
