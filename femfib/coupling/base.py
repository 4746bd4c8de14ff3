"""What every coupling scheme shares: its result, its error, the lagged explicit step, the slip law's
fiber velocity and the stored mobility."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["CouplingError", "Coupled", "solve_isolated", "TOL_MEASURES", "VelocityHistory", "DataState"]


class CouplingError(RuntimeError):
    """The velocity of the coupled fiber–network system could not be found (e.g. FPI diverged)."""


@dataclass
class Coupled:
    u: np.ndarray | None  # network velocity dofs (None for isolated fibers)
    U: np.ndarray  # fiber node velocities, flat (2N,) in X.ravel() order
    iterations: int


def no_dashpot(C) -> bool:
    """The fibers' velocity does not enter their forces: no dashpot, or one whose entries are all
    zero (passive fibers keep the pattern with zeros in it). Then one network solve is exact, and
    the iterative schemes have nothing to iterate on (the Krylov preconditioner's load-shape block
    P A Pᵀ may even be singular, when nodes crowd closer than the grid resolves)."""
    return C is None or C.nnz == 0 or not np.any(C.data)


def solve_isolated(F_pos: np.ndarray, C: sp.spmatrix, drag: np.ndarray) -> Coupled:
    """(ν I + C) U = F_pos for fibers with linear drag ν per node (drag: (2N,) array)."""
    if no_dashpot(C):
        return Coupled(None, F_pos / drag, 0)
    U = spla.spsolve((sp.diags(drag) + C).tocsc(), F_pos)
    return Coupled(None, np.asarray(U), 1)


def explicit(network, base, P, F_pos, C, U_prev, slip=None, **_):
    F = F_pos - (C @ U_prev if C is not None else 0.0)
    u = network.solve(base + P.T @ F)
    return Coupled(u, fiber_velocity(P, u, F, slip), 1)


def fiber_velocity(P, u, F, slip):
    """No slip: U = P u. Slip law (paper's modified IBM): U = P u + F/γ, slip = 1/γ per dof."""
    return P @ u if slip is None else P @ u + slip * F


TOL_MEASURES = ("position", "velocity")


class DataState:
    """A coupler's state (or a part's) as data, for restart files that hold no code.

    :meth:`state_arrays` gives the instance's attributes as they are: arrays, sparse matrices,
    numbers, strings, None, and tuples, lists and dicts of those; an attribute named in ``NESTED``
    holds a part with its own ``state_arrays()``, given as that part's dict. :meth:`load_state` puts
    such a dict back on an instance built from the same scene (its parts already built), so that
    the run continues bit for bit. A name that is a method or a property of the class, or a dunder,
    is refused: the data sets attributes, never behaviour."""

    NESTED: tuple[str, ...] = ()

    def state_arrays(self) -> dict:
        return {k: (v.state_arrays() if k in self.NESTED and v is not None else v) for k, v in self.__dict__.items()}

    def load_state(self, state: dict) -> None:
        for k, v in state.items():
            member = getattr(type(self), k, None)
            if k.startswith("__") or callable(member) or isinstance(member, property):
                raise ValueError(f"{type(self).__name__} has no state attribute '{k}'")
            part = getattr(self, k, None) if k in self.NESTED else None
            if part is not None and v is not None:
                part.load_state(v)
            elif k in self.NESTED and v is not None:
                raise ValueError(f"{type(self).__name__}.{k}: state given for a part this coupler does not have")
            else:
                setattr(self, k, v)


def mobility(network, P: sp.spmatrix) -> tuple[np.ndarray, np.ndarray]:
    """Z = A⁻¹ Pᵀ (n × 2N) and the mobility M = P Z (2N × 2N): one solve of 2N right-hand sides with the factored A."""
    Z = network.solve(P.T.toarray())
    return Z, np.asarray(P @ Z)


#: a right-hand side of a solve with many (here 120 on FD 101²) costs this fraction of a solve of
#: its own: SuperLU's triangular solves run on all columns at once (measured here: 120 columns in
#: 55–63 single solves' wall time, 2 in 1.35–1.44, 8 in 3.5–4.1)
MULTI_RHS_COLUMN = 0.5


def mobility_with(network, P: sp.spmatrix, load: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Z, M, A⁻¹ load) as :func:`mobility` gives Z and M, with the network's response to `load`
    (the myosin's) solved as one more column of the same multi-right-hand-side solve; no column
    where `load` is absent or zero (its response is zero)."""
    if load is None or not np.any(load):
        Z, M = mobility(network, P)
        return Z, M, np.zeros(Z.shape[0])
    n2 = P.shape[0]
    Zb = network.solve(np.column_stack([P.T.toarray(), load]))
    return Zb[:, :n2], np.asarray(P @ Zb[:, :n2]), Zb[:, n2]


#: the iterative implicit solvers start from an extrapolation of the last velocities only when the
#: tolerance is at least this tight: at a loose tol the accepted iterates carry errors of order tol
#: that extrapolation amplifies (measured: 1.0 vs 1.3 solves a step at tol 1e-5)
EXTRAPOLATE_TOL = 1e-7


class VelocityHistory(DataState):
    """The fiber velocities of the last three solved levels, newest first, and the start they give
    the next solve: the last velocity at a loose tolerance; at a tight one (tol ≤ EXTRAPOLATE_TOL)
    its linear extrapolation 2U⁰ − U¹ (as before this class), or the quadratic 3U⁰ − 3U¹ + U²
    where that has been the closer of the two to the velocities solved over the last ``WINDOW``
    levels (it needs three levels of the same shape, solved for the step at hand: equally spaced).

    Which one is closer depends on the tolerance: the accepted velocities carry errors of order tol,
    which the quadratic weights amplify more (√19 against √5), and on the step. Measured on the
    Fig 5 run (FD 101², dt = 1e-3): from the exact velocities, the quadratic start's residual is a
    median 1.3 tolerances of 1e-9 against 21 for the linear one; with the quadratic start always,
    1.75 solves a step at tol 1e-9 (2.04 linear) and 1.63 at 1e-8 (1.78), but 1.62 at 1e-7 (1.41).
    Plain arrays and floats: it is saved with the coupler (:meth:`DataState.state_arrays`)."""

    #: the levels over which the two extrapolations are compared
    WINDOW = 4

    def __init__(self):
        self.levels: tuple = ()  # velocities, newest first
        self.steps: tuple = ()  # the step each was solved for (the coupler's dt)
        self.misses: tuple = ()  # (linear, quadratic) distance from each of the last levels solved

    @classmethod
    def of_state(cls, state: dict) -> VelocityHistory:
        """The history in a coupler's pickled state; one from before this class (U_last, U_older) too."""
        if "history" in state:
            return state["history"]
        history = cls()
        history.levels = tuple(U.copy() for U in (state.get("U_last"), state.get("U_older")) if U is not None)
        return history

    def extrapolations(self, U_prev: np.ndarray, dt: float | None) -> tuple:
        """(linear, quadratic) extrapolations to the level after U_prev, None where the kept levels
        do not give one (too few, another node count, unequal steps)."""
        if not self.levels or self.levels[0].shape != U_prev.shape:
            return None, None
        older = []
        for U in self.levels[1:]:
            if U.shape != U_prev.shape:
                break
            older.append(U)
        if not older:
            return None, None
        even = len(self.steps) == 3 and all(
            h is not None and dt is not None and abs(h - dt) <= 1e-12 * abs(dt) for h in self.steps
        )
        quadratic = 3.0 * U_prev - 3.0 * older[0] + older[1] if len(older) == 2 and even else None
        return 2.0 * U_prev - older[0], quadratic

    def remember(self, U: np.ndarray, dt: float | None = None) -> None:
        """Keep U, the velocity of the level just solved for a step dt, and how far each
        extrapolation from the levels before it was."""
        if self.levels and self.levels[0].shape == U.shape:
            linear, quadratic = self.extrapolations(self.levels[0], dt)
            if quadratic is not None:
                miss = (float(np.linalg.norm(linear - U)), float(np.linalg.norm(quadratic - U)))
                self.misses = (miss,) + self.misses[: self.WINDOW - 1]
        self.levels = (U.copy(),) + self.levels[:2]
        self.steps = (dt,) + self.steps[:2]

    def start(self, U_prev: np.ndarray, tol: float, dt: float | None = None) -> np.ndarray:
        """The first iterate for the level after the newest kept one."""
        U_prev = np.asarray(U_prev, dtype=float)
        if tol > EXTRAPOLATE_TOL:
            return U_prev.copy()
        linear, quadratic = self.extrapolations(U_prev, dt)
        if (
            quadratic is not None
            and self.misses
            and sum(q for _, q in self.misses) < sum(lin for lin, _ in self.misses)
        ):
            return quadratic
        return U_prev.copy() if linear is None else linear
