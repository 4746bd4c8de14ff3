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

Preconditioner: a Galerkin approximation of the network's inverse, recycled from step to step.
Every product gives an exact pair (ℓ, y = A⁻¹ ℓ) in the *network* space, with the load
ℓ = Pᵀ f spread from the nodes where they were then. The network operator A does not change as
the fibers move, so these pairs never go stale (and an ablation, which changes P and the number
of nodes but not A, keeps them). The mobility at the nodes' *present* positions is approximated
by the Galerkin (energy-optimal) one on the union of two subspaces: the present load shapes Pᵀ
(local, and exact in where each node sits in its element, which changes M quickly as the nodes
move) and the kept velocities Y (the long-range part, from the solves so far):

    M̃ = [E, Q] Gz⁻¹ [E, Q]ᵀ,   E = P Pᵀ,  Q = P Y,   Gz = [[P A Pᵀ, P A Y], [Yᵀ A Pᵀ, Yᵀ A Y]].

Measured on the issue's 188-node ring: the kept velocities alone need 3.9 solves a step late in
the run, the load shapes alone 5.0, their Galerkin union 2.4–3.0 (a sum of the two separate
approximations 4.4; the fiber-space pairs (f, M f) of an earlier version, which go stale as the
nodes move, 6.9). (I + (M̃ + S) C)⁻¹ is applied through a sparse 2N × 2N block for the load
shapes (:func:`_shape_block`) and a Schur complement for the k kept columns (:class:`_Preconditioner`):
no dense 2N × 2N matrix, O(2N k²) per build. The Gram entries come at no cost:
yᵢᵀ ℓⱼ = (P yᵢ) · fⱼ, and P yᵢ is a column the preconditioner needs anyway; columns that depend
on others are left out by a pivoted Cholesky factorisation of Yᵀ A Y; when the store is full
the oldest column is overwritten. A preconditioner is reused over calls until its extra GMRES
steps add up to about a build (see :meth:`Krylov._reused_preconditioner`).

The iteration starts from the last fiber velocity, or its extrapolation when tol ≤ 1e-7
(:class:`femfib.coupling.base.VelocityHistory`, as :class:`femfib.coupling.Implicit` does); at
tol ≤ 1e-6, where it has been closer, from the velocity of the recycled Galerkin model instead: the
kept velocities Y give M̃ = P Y (Yᵀ A Y)⁻¹ Yᵀ Pᵀ at the nodes' present positions, and the model's
defect, extrapolated from the last three levels, the rest (:class:`RecycledStart`; Fig 5 at tol
1e-9: 160 of 200 steps without a GMRES step, 1.75 → 1.22 solves a step; at 1e-6, where nothing
was extrapolated, 2.00 → 1.19). The levels those starts are made from are one preconditioned
Newton step past each accepted iterate (:meth:`Krylov._newton_estimate`; Fig 5 at 1e-9: 169 of
200 steps at one solve, 1.175 a step). At those tolerances the initial residual's solve is kept in
the store too, where no myosin loads the network (:meth:`Krylov._first_solve_is_a_pair`; Fig 5 at
1e-9: 186 of 200 steps at one solve, 1.085 a step), and the model takes the most recent kept
columns its cost allows (``Krylov.MODEL_WORK``). It stops when dt ‖r‖ / ‖Xⁿ⁺¹‖ < tol, the same
measure of the change of Xⁿ⁺¹ as FPI and the direct scheme use, so that one tol means the same
accuracy in each. ``iterations`` counts network solves (1 for the initial residual plus one per
GMRES step).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.linalg.lapack as lapack
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from femfib.coupling.base import DataState, VelocityHistory, explicit, fiber_velocity, no_dashpot

__all__ = ["Krylov", "RecycledStart"]


def _relative_change_ok(dt, res_norm, X_next_norm, tol):
    return dt * res_norm <= tol * max(X_next_norm, 1e-300)


def _independent(G, drop=1e-10):
    """Indices of a well-conditioned subset of the columns behind the Gram matrix G (pivoted
    Cholesky of the unit-diagonal G; columns whose remainder falls below drop go)."""
    d = np.sqrt(np.maximum(np.diag(G), 1e-300))
    _, piv, rank, _ = lapack.dpstrf(G / np.outer(d, d), tol=drop, lower=1)
    return np.sort(piv[:rank] - 1)


#: the load-shape block's F is shifted by this fraction of its largest diagonal entry (see _shape_block)
SHAPE_SHIFT = 1e-12


def _shifted(F):
    """F + ε I, ε = SHAPE_SHIFT max |diag F| (see :func:`_shape_block`)."""
    eps = SHAPE_SHIFT * max(float(np.abs(F.diagonal()).max()), 1e-300)
    return F + eps * sp.identity(F.shape[0], format="csr")


def _shape_block(E, F, C, slip):
    """Solver of the load-shape block of the preconditioner,

        [ I + S C    E ] [x]   [a]
        [  −E C      F ] [w] = [b],      E = P Pᵀ,  F = P A Pᵀ  (both sparse, 2N × 2N),

    returning (x, w) for a (and b, default 0), vectors or matrices. Without slip x is eliminated:
    (F + E C E) w = b + E C a, x = a − E w; with slip the whole 4N × 4N block is factored.

    F and E share the null space of Pᵀ, which is not empty when nodes crowd closer than the network
    resolves (more nodes than the unknowns their kernels reach). w is then fixed only up to that
    null space, which E maps to zero, so x does not depend on it; but a factor of the singular block
    is wrong in x too (1e-4 when two fibers lie on each other). F is therefore shifted by
    ``SHAPE_SHIFT`` (1e-12) of its largest diagonal entry, which leaves a resolved block unchanged to
    that order and keeps the null space's components of w at round-off over the shift."""
    EC = (E @ C).tocsr()
    F = _shifted(F)
    if slip is None:
        lu = spla.splu((F + EC @ E).tocsc())

        def solve(a, b=None):
            w = lu.solve(np.asarray(EC @ a if b is None else b + EC @ a, dtype=float))
            return a - E @ w, w

        return solve
    n2 = C.shape[0]
    Bs = sp.identity(n2, format="csr") + sp.diags(np.broadcast_to(slip, n2)) @ C
    lu = spla.splu(sp.bmat([[Bs, E], [-EC, F]], format="csc"))

    def solve_full(a, b=None):
        rhs = np.concatenate([a, np.zeros_like(a) if b is None else b])
        out = lu.solve(np.asarray(rhs, dtype=float))
        return out[:n2], out[n2:]

    return solve_full


class _Preconditioner:
    """x ↦ (I + (M̃ + S) C)⁻¹ x, M̃ = [E, Q] Gz⁻¹ [E, Q]ᵀ the Galerkin mobility on the load
    shapes Pᵀ and the kept velocities Y at the nodes' positions when it was built (E = P Pᵀ,
    Q = P Y, H = P A Y, Gz = [[F, H], [Hᵀ, G]] the energy Gram, F = P A Pᵀ): the sparse
    load-shape block (:func:`_shape_block`) and a Schur complement for the kept columns.
    It is saved as its ingredients (:meth:`state_arrays`) and factored again, identically, when
    loaded (:meth:`from_state`, or unpickled)."""

    def __init__(self, E, F, C, slip, Q, H, G):
        self.E, self.F, self.C, self.slip, self.Q, self.H, self.G = E, F, C, slip, Q, H, G
        self._factor()

    def _factor(self):
        self._block = _shape_block(self.E, self.F, self.C, self.slip)
        if self.Q.shape[1]:
            self._CtQ = np.asarray(self.C.T @ self.Q)
            self._Xx, Xw = self._block(self.Q, self.H)
            self._S_lu = sla.lu_factor(self.G + self._CtQ.T @ self._Xx - self.H.T @ Xw)

    def __call__(self, x):
        x0, w0 = self._block(x)
        if not self.Q.shape[1]:
            return x0
        return x0 - self._Xx @ sla.lu_solve(self._S_lu, self._CtQ.T @ x0 - self.H.T @ w0, check_finite=False)

    INGREDIENTS = ("E", "F", "C", "slip", "Q", "H", "G")

    def state_arrays(self) -> dict:
        return {k: getattr(self, k) for k in self.INGREDIENTS}

    @classmethod
    def from_state(cls, state: dict) -> _Preconditioner:
        return cls(**{k: state[k] for k in cls.INGREDIENTS})

    def __getstate__(self):
        return {k: v for k, v in self.__dict__.items() if not k.startswith("_")}

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._factor()


#: the recycled start is tried at tolerances at least this tight (its defects come from consistent
#: pairs of force and velocity, so a loose tol's accepted iterates do not spoil it as they do the
#: extrapolation, base.EXTRAPOLATE_TOL)
RECYCLED_TOL = 1e-6


class RecycledStart(DataState):
    """The start a tight solve takes from the recycled Galerkin mobility: the velocity of the
    model U = (M̃ + S)(F_pos − C U) + d, with M̃ = Q G⁻¹ Qᵀ the Galerkin mobility of the kept
    network velocities Y at the nodes' *present* positions (Q = P Y, G = Yᵀ A Y) and d the
    model's defect, extrapolated from the last three levels solved.

    Why: the extrapolated velocity (:class:`femfib.coupling.base.VelocityHistory`) misses where the
    mobility changes fast, i.e. where nodes cross the network's grid lines or elements (measured on
    the Fig 5 run from the exact velocities: the mobility's change makes all of the quadratic
    extrapolation's misses, the forces' and dashpot's change a fifth of a tolerance). The model
    follows the nodes through their present interpolation P, and what it leaves out, the defect
    d = U − (M̃ + S) f of each solved level (f its fiber force), changes smoothly; both are
    recomputed with the present model for each of the three levels, so a model that gains columns
    stays consistent. Measured there: 81–100 % of the steps need no GMRES step from this start,
    against 35–93 % from the quadratic extrapolation of the same exact velocities.

    The defect is extrapolated two ways, quadratically and linearly (one Woodbury solve for both),
    and of the three starts (the extrapolated velocity and the two models') the one taken is the
    closest to the velocities solved over the last ``WINDOW`` levels (as VelocityHistory chooses
    its extrapolation): a myosin load, which the model does not follow, or a store whose columns
    do not reach the present loads, fall back to the extrapolation by themselves, and where nodes
    of many fibers cross grid lines at different steps the defect's jumps favour the linear
    extrapolation (measured at tol 1e-9 over 100 steps, ``bench_coupling.py --part 5`` scenes:
    16 open fibers on FD 1.49 → 1.35 solves a step, Fig 5 at tol 1e-7 1.13 → 1.03, the 188-node
    ring 3.04 → 2.89; Fig 5 at 1e-9 unchanged, 1.175). A closer start saves solves only
    near the tolerance: where the model's start has been more than ``NEAR`` tolerances from the
    solution at each of the last ``WINDOW`` levels, it is computed (its cost: Qᵀ C Q and two
    k × k factors) only after ``WINDOW`` calls, then after twice as many, up to 16 ``WINDOW``
    while it stays far (measured: on the 188-node ring,
    whose steps take three GMRES steps from either start, it came 0.6–1 times as far as the
    extrapolation and saved nothing, at 0.18 solves' worth a step; on Fig 5 0.1–0.6 times, at
    about a tolerance). Plain arrays: it is saved with the coupler (:meth:`state_arrays`)."""

    #: the levels over which the starts are compared
    WINDOW = 4

    #: the model is computed only while its start came within this many tolerances (in velocity,
    #: tol ‖Xⁿ⁺¹‖ / dt) of the solution at one of the last WINDOW levels (else at probes, to see
    #: whether it comes so close again)
    NEAR = 4.0

    skipped, probe, radii = 0, WINDOW, ()  # (class defaults for states pickled without them)

    def __init__(self):
        self.levels: tuple = ()  # (P as at_nodes takes it, f, U, slip, dt) of the levels solved, newest first
        self.misses: tuple = ()  # (extrapolation, model, linear model) distance from each of the last levels solved
        self.radii: tuple = ()  # the tolerance in velocity at each of them
        self._starts = None  # (extrapolated, model, linear model) starts of the call under way
        self.skipped = 0  # calls since the model was last computed, while its start was far
        self.probe = self.WINDOW  # calls to skip before it is computed again (doubled by each far probe)

    def wanted(self, n2: int, dt) -> bool:
        """Whether to compute the model this call: three levels of n2 velocities solved for this
        step dt (a quadratic extrapolation), and the model's start near the solution at one of the
        last levels, or a probe where it was not (see the class docstring; skipped calls counted)."""
        self._starts = None
        if len(self.levels) < 3 or dt is None:
            return False
        if any(lev[2].shape != (n2,) or lev[4] is None or abs(lev[4] - dt) > 1e-12 * abs(dt) for lev in self.levels):
            return False
        near = any(min(miss[1:]) <= self.NEAR * r for miss, r in zip(self.misses, self.radii))
        if near or len(self.misses) < self.WINDOW:
            self.skipped, self.probe = 0, self.WINDOW
            return True
        if self.skipped < self.probe:
            self.skipped += 1  # the model's start has been far from the solution lately: tried again later
            return False
        self.skipped, self.probe = 0, min(2 * self.probe, 16 * self.WINDOW)  # each probe that misses waits longer
        return True

    def start(self, at_nodes, G, Q, F_pos, C, slip, U_ext) -> np.ndarray:
        """The first iterate (where :meth:`wanted`): of ``U_ext`` (the extrapolated velocity) and
        the model's velocity with its defect extrapolated quadratically or linearly, the one that
        has been the closest over the last levels (summed); before they have been compared, the
        quadratic model's. ``at_nodes(P)`` gives P Y for the kept columns whose energy Gram is
        ``G`` (P as a level keeps it); Q = P Y at the present nodes."""
        models = self._model_start(at_nodes, G, Q, F_pos, C, slip)
        if models is None:
            self._starts = None
            return U_ext
        self._starts = (U_ext, models[:, 0], models[:, 1])
        if not self.misses:
            return models[:, 0]
        # summed misses of (extrapolation, quadratic, linear); a level kept before the linear
        # model was compared has none for it
        ext, quad, lin = (sum(m[i] if i < len(m) else np.inf for m in self.misses) for i in range(3))
        if quad < ext and quad <= lin:
            return models[:, 0]
        return models[:, 1] if lin < ext else U_ext

    def remember(self, P, f, U, slip, dt, radius: float = np.inf) -> None:
        """Keep the level just solved (velocity U from force f, interpolation P in the form ``at_nodes``
        takes) and how far each start was from it; ``radius``: the tolerance in velocity there."""
        if self._starts is not None and self._starts[0].shape == U.shape:
            miss = tuple(float(np.linalg.norm(start - U)) for start in self._starts)
            self.misses = (miss,) + self.misses[: self.WINDOW - 1]
            self.radii = (float(radius),) + self.radii[: self.WINDOW - 1]
        self._starts = None
        level = (P, np.array(f, dtype=float), np.array(U, dtype=float), slip, dt)
        self.levels = (level,) + self.levels[:2]

    def _model_start(self, at_nodes, G, Q, F_pos, C, slip):
        if not G.shape[0]:
            return None
        try:
            np.linalg.cholesky(G)
        except np.linalg.LinAlgError:  # the kept columns' Gram not definite to round-off: no model this call
            return None
        # the model's velocities (M̃ + S) f at the three levels and for F_pos now: one Cholesky solve
        Qs = [at_nodes(Pk) for Pk, *_ in self.levels] + [Q]
        fs = [lev[1] for lev in self.levels] + [F_pos]
        w = np.linalg.solve(G, np.column_stack([Qk.T @ f for Qk, f in zip(Qs, fs)]))
        slips = [lev[3] for lev in self.levels] + [slip]
        v = [Qk @ w[:, i] + (0.0 if s is None else s * f) for i, (Qk, f, s) in enumerate(zip(Qs, fs, slips))]
        d = [lev[2] - vi for lev, vi in zip(self.levels, v)]
        # the defect extrapolated quadratically and linearly: one Woodbury solve for both
        rhs = np.column_stack([v[3] + 3.0 * d[0] - 3.0 * d[1] + d[2], v[3] + 2.0 * d[0] - d[1]])
        return _model_solve(Q, G, C, slip, rhs)


def _model_solve(Q, G, C, slip, rhs):
    """U with (I + (Q G⁻¹ Qᵀ + S) C) U = rhs, by Woodbury on the rank of Q (k × k dense solves): with B = I + S C
    (the identity without slip), U = B⁻¹ rhs − B⁻¹ Q (G + Qᵀ C B⁻¹ Q)⁻¹ Qᵀ C B⁻¹ rhs."""
    CQ = np.asarray(C @ Q)  # = Cᵀ Q, C symmetric
    if slip is None:  # G + Qᵀ C Q: not definite where implicit stiff forces make C indefinite
        return rhs - Q @ np.linalg.solve(G + Q.T @ CQ, CQ.T @ rhs)
    B = spla.splu((sp.identity(C.shape[0], format="csr") + sp.diags(np.broadcast_to(slip, C.shape[0])) @ C).tocsc())
    x, BQ = B.solve(np.asarray(rhs, dtype=float)), B.solve(np.asarray(Q, dtype=float))
    return x - BQ @ np.linalg.solve(G + CQ.T @ BQ, CQ.T @ x)


class Krylov(DataState):
    """The implicit coupling by GMRES in fiber space, preconditioned by a recycled Galerkin
    approximation of the network's inverse.

    ``rank``: most network velocities kept (the preconditioner's rank), further limited so the
    store takes at most ``memory`` bytes; ``restart``: most GMRES steps before a restart. The
    stored state is plain arrays (:meth:`state_arrays`, which restart files hold).
    """

    method_used = "krylov"
    NESTED = ("history", "recycled")

    def __init__(
        self,
        tol: float = 1e-5,
        rank: int = 200,
        restart: int = 60,
        memory: float = 4e8,
        reuse: int = 50,
        rebuild_cost: float = 3.0,
        recycled_start: bool = True,
    ):
        self.tol, self.rank, self.restart, self.memory = tol, rank, restart, memory
        self.reuse, self.rebuild_cost = reuse, rebuild_cost
        self._cache = None  # the last preconditioner built, and when
        self._Y = None  # (n_dofs, capacity): kept network velocities y = A⁻¹ ℓ (slot order)
        self._L = None  # (n_dofs, capacity): their loads ℓ = A y
        self._G = None  # (capacity, capacity): their energy Gram yᵢᵀ A yⱼ
        self._filled = 0  # slots in use
        self._harvested = 0  # columns harvested, all calls together
        self.builds = 0  # preconditioners built, all calls together
        self._pending = []  # (slot, buffer column) harvested, not yet written into _Y, _L (_flush)
        self._next = 0  # the slot the next pair goes to (the oldest once full)
        self.history = VelocityHistory()
        self.recycled = RecycledStart() if recycled_start else None
        self.model_starts = 0  # starts computed from the recycled model, all calls together
        self.solves = 0  # network solves, all calls together
        self.calls = 0

    @property
    def kept(self) -> int:
        """Number of network velocities kept for the preconditioner."""
        return self._filled

    def __getstate__(self):
        self._flush()
        state = dict(self.__dict__)
        if self._Y is not None:  # only the filled slots (the store is preallocated; full: no copy)
            k, full = self._filled, self._filled == self._Y.shape[1]
            state["_Y"] = self._Y if full else self._Y[:, :k].copy()
            state["_L"] = self._L if full else self._L[:, :k].copy()
            state["_G"] = self._G[:k, :k].copy()
            state["_buf_Y"] = state["_buf_L"] = None  # empty after the flush
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self.history = VelocityHistory.of_state(state)
        self.__dict__.setdefault("recycled", None)  # pickled before the recycled start: none
        self.__dict__.setdefault("model_starts", 0)
        self._restore_store()

    def state_arrays(self) -> dict:
        """As pickled (the store's filled slots), with the parts as data: the velocity history, the
        recycled start, the preconditioner in use as its ingredients."""
        state = self.__getstate__()
        for name in self.NESTED:
            if state[name] is not None:
                state[name] = state[name].state_arrays()
        if self._cache is not None:
            state["_cache"] = {**self._cache, "apply": self._cache["apply"].state_arrays()}
        return state

    def load_state(self, state: dict) -> None:
        state = dict(state)
        cache = state.pop("_cache", None)
        super().load_state(state)
        self._cache = None if cache is None else {**cache, "apply": _Preconditioner.from_state(cache["apply"])}
        self._restore_store()

    def _restore_store(self) -> None:
        """The store preallocated again around the filled slots it was saved with."""
        if self._Y is not None:
            Y, L, G, filled, nxt = self._Y, self._L, self._G, self._filled, self._next
            self._Y = None
            self._store(Y.shape[0], filled)
            self._Y[:, :filled], self._L[:, :filled], self._G[:filled, :filled] = Y, L, G
            self._filled, self._next = filled, nxt

    # -- the recycled Galerkin inverse ------------------------------------------------------------
    def _forget(self):
        """Drop the kept velocities, the preconditioner built from them and the recycled start's
        levels (their P Y were of these velocities)."""
        self._Y = self._L = self._G = None
        self._cache, self._pending, self._filled, self._next = None, [], 0, 0
        if getattr(self, "recycled", None) is not None:
            self.recycled.levels = ()

    def _capacity(self, n_dofs) -> int:
        """Most columns kept: ``rank``, and at most ``memory`` bytes for the two stores."""
        return int(max(1, min(self.rank, self.memory // (16 * n_dofs))))

    #: the stores start this many columns wide and double as they fill (up to the capacity): the
    #: kept columns at the nodes, P Y, cost as many columns as the store is wide
    FIRST_WIDTH = 32

    def _store(self, n_dofs, columns: int = 0):
        """The store of kept velocities for n_dofs network unknowns (a fresh one for another
        n_dofs), at least `columns` wide: it grows by doubling, up to the capacity."""
        cap = self._capacity(n_dofs)
        if self._Y is None or self._Y.shape[0] != n_dofs:
            if self._Y is not None and getattr(self, "recycled", None) is not None:
                self.recycled.levels = ()  # their P Y were of the store this one replaces
            width = min(cap, max(self.FIRST_WIDTH, columns))
            self._Y = np.zeros((n_dofs, width))
            self._L = np.zeros((n_dofs, width))
            self._G = np.zeros((cap, cap))
            # pending columns as rows (a harvest writes contiguous memory)
            self._buf_Y, self._buf_L = np.zeros((self.FLUSH, n_dofs)), np.zeros((self.FLUSH, n_dofs))
            self._filled, self._next, self._pending = 0, 0, []
        elif self._Y.shape[1] < min(cap, columns):
            width = min(cap, max(columns, 2 * self._Y.shape[1]))
            for name in ("_Y", "_L"):
                old = getattr(self, name)
                new = np.zeros((n_dofs, width))
                new[:, : old.shape[1]] = old
                setattr(self, name, new)
        return self._Y

    def _harvest(self, Q, new_F, new_L, new_Y, new_MF, whole: bool = False):
        """Store the new pairs (load ℓ = Pᵀ f, velocity y = A⁻¹ ℓ): their Gram entries against the
        kept columns are fⱼ · (P yᵢ), with P yᵢ = Q (the kept columns at the present nodes).
        ``whole``: the store is made as wide as its capacity at once (where a column comes every
        call, growing by doubling would copy it three times over on its way to the capacity)."""
        if not new_F:
            return
        F, MF = np.column_stack(new_F), np.column_stack(new_MF)
        n_dofs = len(new_Y[0])
        self._store(n_dofs)
        cap, k = self._capacity(n_dofs), self._filled
        m = min(F.shape[1], cap)
        self._store(n_dofs, cap if whole else min(cap, k + m))  # wide enough for the slots written now
        F, MF, new_L, new_Y = F[:, -m:], MF[:, -m:], new_L[-m:], new_Y[-m:]
        slots = (self._next + np.arange(m)) % cap
        if k:
            cross = F.T @ Q[:, :k]  # (m, k)
            self._G[slots, :k] = cross
            self._G[:k, slots] = cross.T
        nn = F.T @ MF
        self._G[np.ix_(slots, slots)] = 0.5 * (nn + nn.T)
        for s_, y, l in zip(slots.tolist(), new_Y, new_L):
            if len(self._pending) == self.FLUSH:
                self._flush()
            c = len(self._pending)
            self._buf_Y[c], self._buf_L[c] = y, l
            self._pending.append((s_, c))
        self._filled, self._next = min(cap, k + m), int((self._next + m) % cap)
        self._harvested += m

    #: harvested columns are written into the (n_dofs × rank) store this many at a time: a write
    #: touches every row of the store, whatever the number of columns
    FLUSH = 16

    #: a preconditioner is rebuilt once this many columns are kept that it does not use
    FRESH = 16

    def _flush(self):
        """Write the pending columns into the store: runs of consecutive slots as blocks."""
        i, pend = 0, self._pending
        while i < len(pend):
            j = i + 1
            while j < len(pend) and pend[j][0] == pend[j - 1][0] + 1 and pend[j][1] == pend[j - 1][1] + 1:
                j += 1
            (s0, c0), r = pend[i], j - i
            for store, buf in ((self._Y, self._buf_Y), (self._L, self._buf_L)):
                for a in range(0, store.shape[0], 2048):  # in row blocks: a transposed copy stays in cache
                    store[a : a + 2048, s0 : s0 + r] = buf[c0 : c0 + r, a : a + 2048].T
            i = j
        self._pending = []

    def _at_nodes(self, P, store, buf):
        """P times the kept columns of `store` (_Y or _L), the pending ones (in `buf`, its
        buffer) included."""
        out = np.asarray(P @ store)[:, : self._filled]
        if self._pending:
            last = {s: c for s, c in self._pending}  # a slot reused while pending: the newest
            out[:, list(last)] = np.column_stack([P @ buf[c] for c in last.values()])
        return out

    def _kept_at_level(self, level: dict) -> np.ndarray:
        """P Y for a level's interpolation (``level["P"]``), kept in ``level`` and brought up to
        date with the columns harvested since: a level's P does not change, only the store does."""
        k, cap = self._filled, self._capacity(self._Y.shape[0])
        new = self._harvested - level.get("harvested", -cap)
        Q = level.get("Q")
        if Q is not None and new == 0 and Q.shape[1] == k:
            return Q
        P = level["P"]
        if Q is None or new >= cap or Q.shape[1] > k:
            Q = self._at_nodes(P, self._Y, self._buf_Y)
        else:
            slots = (self._next - new + np.arange(new)) % cap  # the slots written since
            Q = np.concatenate([Q, np.zeros((Q.shape[0], k - Q.shape[1]))], axis=1)
            pending = {s: c for s, c in self._pending}
            for j in slots:
                Q[:, j] = P @ (self._buf_Y[pending[j]] if j in pending else self._Y[:, j])
        level["Q"], level["harvested"] = Q, self._harvested
        return Q

    def _independent_columns(self) -> np.ndarray:
        """The kept columns the Galerkin models use (:func:`_independent` of their Gram), found
        again only once columns have been harvested since."""
        key = (self._harvested, self._filled)
        cached = getattr(self, "_sel", None)
        if cached is None or cached[0] != key:
            self._sel = (key, _independent(self._G[: self._filled, : self._filled]))
        return self._sel[1]

    #: the recycled start's model uses the m most recent kept columns with 2N m² ≤ MODEL_WORK (its
    #: Gram Qᵀ C Q at the present nodes, 2N m² multiply-adds a call): 182 of 200 for Fig 5's
    #: fiber, 103 for the 188-node ring, 44 for 1024 nodes (measured on the 188-node ring and on
    #: part 5's scenes of 1024 nodes: the 32 most recent columns start as well as all of them)
    MODEL_WORK = 4e6

    def _model_columns(self, n2: int) -> np.ndarray:
        """The kept columns the recycled start's model uses: a well-conditioned subset
        (:func:`_independent`) of the most recent m, 2N m² ≤ ``MODEL_WORK`` (n2 = 2N)."""
        k = self._filled
        m = int(min(k, max(1.0, np.sqrt(self.MODEL_WORK / max(n2, 1)))))
        if m == k:
            return self._independent_columns()
        key = (self._harvested, k, m)
        cached = getattr(self, "_model_sel", None)
        if cached is None or cached[0] != key:
            cap = self._capacity(self._Y.shape[0])
            recent = np.sort((self._next - m + np.arange(m)) % cap) if k == cap else np.arange(k - m, k)
            self._model_sel = (key, recent[_independent(self._G[np.ix_(recent, recent)])])
        return self._model_sel[1]

    def _preconditioner(self, network, P, C, slip, Q=None):
        """A fresh :class:`_Preconditioner` at the present nodes, and Q = P Y (all kept columns
        there; None when none are kept) for the harvest."""
        self.builds += 1
        PT = P.T.tocsc()
        E = (P @ PT).tocsr()
        F = ((P @ network.operator) @ PT).tocsr()  # P A first: A @ Pᵀ walks every row of A
        k = self._filled
        if not k:
            none = np.zeros((P.shape[0], 0))
            return _Preconditioner(E, F, C, slip, none, none, np.zeros((0, 0))), None
        Q = self._at_nodes(P, self._Y, self._buf_Y) if Q is None else Q
        H = self._at_nodes(P, self._L, self._buf_L)  # the shapes against the kept velocities: P A Y
        sel = self._independent_columns()
        return _Preconditioner(E, F, C, slip, Q[:, sel], H[:, sel], self._G[np.ix_(sel, sel)]), Q

    def _reused_preconditioner(self, network, P, C, slip, n2, dt, Q=None):
        """The preconditioner built at an earlier call, or a fresh one. A build costs about
        ``rebuild_cost`` network solves' worth (O(2N k²)); an old preconditioner costs the GMRES
        steps its calls take beyond the fewest any of them took. It is rebuilt once those extra
        steps add up to a build (so neither cost can exceed the other by more than one build),
        once ``FRESH`` new columns are kept that it does not use, when dt has changed by more
        than 2× (the dashpot may depend on dt), when the slip law comes or goes, or after
        ``reuse`` calls. ``Q``: P Y at the present nodes, where the caller has it."""
        c = self._cache
        if (
            c is not None
            and c["n2"] == n2
            and 0.5 <= dt / c["dt"] <= 2.0
            and (slip is None) == (c["apply"].slip is None)
            and self.calls - c["call"] < self.reuse
            and c["extra"] < self.rebuild_cost
            and self._harvested - c["harvested"] < self.FRESH
        ):
            if Q is None and self._filled:
                Q = self._at_nodes(P, self._Y, self._buf_Y)
            return c["apply"], Q
        apply, Q = self._preconditioner(network, P, C, slip, Q)
        self._cache = {
            "apply": apply,
            "call": self.calls,
            "n2": n2,
            "dt": dt,
            "gmres": None,
            "extra": 0,
            "harvested": self._harvested,
        }
        return apply, Q

    # -- the coupling --------------------------------------------------------------------------
    def __call__(
        self, network, base, P, F_pos, C, U_prev, X=None, dt=1.0, tol=None, slip=None, max_iterations=200, **_
    ):
        from femfib.coupling.base import Coupled, CouplingError

        if no_dashpot(C):
            return explicit(network, base, P, F_pos, C, U_prev, slip=slip)
        self.calls += 1
        tol = self.tol if tol is None else tol
        C = C if C.format == "csr" else C.tocsr()
        P = P if P.format == "csr" else P.tocsr()
        if self._Y is not None and self._Y.shape[0] != P.shape[1]:
            self._forget()  # a network of another size (a free outline's remesh): its velocities do not apply
        n2 = len(F_pos)
        X = np.zeros(n2) if X is None else np.asarray(X, dtype=float).ravel()
        U = self.history.start(U_prev, tol, dt)
        tight = self.recycled is not None and tol <= RECYCLED_TOL
        kept_at_nodes, harvested = None, self._harvested
        if tight and self._filled and self.recycled.wanted(n2, dt):
            self.model_starts += 1
            kept_at_nodes = self._at_nodes(P, self._Y, self._buf_Y)
            sel = self._model_columns(n2)
            U = self.recycled.start(
                lambda level: self._kept_at_level(level)[:, sel],
                self._G[np.ix_(sel, sel)],
                kept_at_nodes[:, sel],
                F_pos,
                C,
                slip,
                U,
            )

        # initial residual: one solve
        F = F_pos - C @ U
        load = P.T @ F
        u = network.solve(base + load)
        solves = 1
        G = fiber_velocity(P, u, F, slip)
        r = G - U
        X_next = np.linalg.norm(X + dt * G)
        new_F, new_L, new_Y, new_MF = [], [], [], []
        first_pair = tight and self._first_solve_is_a_pair(base, F)
        if first_pair:
            new_F.append(F)
            new_L.append(load)
            new_Y.append(u)
            new_MF.append(P @ u)
        precond, Q = None, kept_at_nodes
        gmres_steps = 0
        while not _relative_change_ok(dt, np.linalg.norm(r), X_next, tol):
            if solves >= max_iterations:
                self._harvest(Q, new_F, new_L, new_Y, new_MF)
                raise CouplingError(
                    f"Krylov coupling did not converge: relative change {dt * np.linalg.norm(r) / X_next:.3g} "
                    f"after {solves} network solves (tol {tol:g}); raise solver.max_iterations or use "
                    f'implicit_solver = "direct"'
                )
            if precond is None:
                precond, Q = self._reused_preconditioner(network, P, C, slip, n2, dt, kept_at_nodes)
            target = tol * X_next / dt
            m = min(self.restart, max_iterations - solves)
            delta, du, n_it = self._gmres(network, P, C, slip, precond, r, target, m, new_F, new_L, new_Y, new_MF)
            solves += n_it
            gmres_steps += n_it
            U = U + delta
            u = u - du
            F = F_pos - C @ U
            G = fiber_velocity(P, u, F, slip)
            r = G - U
            X_next = np.linalg.norm(X + dt * G)
        if new_F and Q is None and self._filled:
            Q = self._at_nodes(P, self._Y, self._buf_Y)  # the harvest's Gram entries need P Y
        self._harvest(Q, new_F, new_L, new_Y, new_MF, whole=first_pair)
        if precond is not None:
            c = self._cache
            c["gmres"] = gmres_steps if c["gmres"] is None else min(c["gmres"], gmres_steps)
            c["extra"] += gmres_steps - c["gmres"]
        if tight:
            # the levels the next starts are made from: one preconditioned Newton step past the
            # accepted iterate (see _newton_estimate), with the force it gives
            U_best = self._newton_estimate(U, r, n2, precond)
            U_level, F_level = (G, F) if U_best is None else (U_best, F_pos - C @ U_best)
            self.history.remember(U_level, dt)
            # the level's P Y as it was at the start of this call: brought up to date when next used
            level = {"P": P} if kept_at_nodes is None else {"P": P, "Q": kept_at_nodes, "harvested": harvested}
            self.recycled.remember(level, F_level, U_level, slip, dt, tol * X_next / dt)
        else:
            self.history.remember(G, dt)
        self.solves += solves
        return Coupled(u, G, solves)

    @staticmethod
    def _first_solve_is_a_pair(base, F) -> bool:
        """Whether the initial residual's solve u = A⁻¹ (b_m + Pᵀ F) is a pair (ℓ = Pᵀ F, y = u) for the
        store: where the network carries no myosin load (b_m = 0) and the force is not zero.

        At a tight tolerance most steps take no GMRES step once the recycled start is near, and
        then harvested nothing: the store, and with it the model of the start, learnt only from
        the steps that missed. The initial residual's solve is the velocity of the step's own
        load, the column the model most needs (counts, 100 steps at tol 1e-9, ``bench_coupling.py
        --part 5`` scenes, N = 64 / 256 / 1024: FEM rings 2.81 / 3.01 / 3.24 → 2.68 / 2.83 / 2.73
        solves a step, FEM open fibers 1.37 / 1.48 / 1.54 → 1.08 / 1.14 / 1.18, FD open fibers
        1.07 / 1.12 / 1.35 → 1.05 / 1.05 / 1.21, FD rings 1.62 / 1.57 / 1.39 → 1.52 / 1.44 / 1.26;
        Fig 5 at tol 1e-9 1.175 → 1.085, at dt = 8e-3 and tol 1e-6 1.80 → 1.40). Its cost is the
        store's bookkeeping, about 0.8 ms a step on Fig 5 (its wall time within 3 % of before) and
        1.5–2 ms on the 188-node ring (2.89 solves a step either way: 0.2–0.3 solves' worth more).
        With a myosin load the pair's Gram entries against the kept velocities would need yᵢᵀ b_m,
        a pass over the whole store, and it is not kept."""
        return (base is None or not np.any(base)) and bool(np.any(F))

    def _newton_estimate(self, U, r, n2, precond):
        """U + J̃⁻¹ r, J̃ = I + (M̃ + S) C the preconditioner (this call's, or the last one built
        for as many nodes); None where there is none yet (the level kept is then G(U) with the
        force F(U) it answers, an exact pair).

        The accepted iterate's Picard image G(U) = U + r, which the coupling returns (with its
        network velocity, consistent), is off the exact solution by (M + S) C (U* − U): the
        dashpot amplifies the start's error, and the next starts, extrapolated from the levels
        kept, would carry it forward (on Fig 5, where ρ(M C) ≫ 1, the start's miss grew by a
        sixth a step until a GMRES step reset it). One Newton step with the preconditioner's
        Jacobian leaves ‖(M − M̃) C‖ of that error, at no network solve: Fig 5 at tol 1e-9 in
        1.175 solves a step, against 1.22 from G(U) (1e-8: 1.15 against 1.20; 1e-7: 1.13
        against 1.18; 1e-6: 1.16 against 1.19; measured before the recycled start's linear
        defect, which took 1e-8 and 1e-7 to 1.06 and 1.03)."""
        if precond is None:
            c = self._cache
            if c is None or c["n2"] != n2:
                return None
            precond = c["apply"]
        return U + precond(r)

    def _gmres(self, network, P, C, slip, precond, r0, target, m, new_F, new_L, new_Y, new_MF):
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
            load = P.T @ f
            y = network.solve(load)
            Mf = P @ y
            new_F.append(f)
            new_L.append(load)
            new_Y.append(y)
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
