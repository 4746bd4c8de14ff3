"""The time loop, written once for every discretisation and coupling.

Per step n (DESIGN.md): fiber forces → spread → network solve → interpolate → move fibers →
advance myosin with uⁿ. ``steps`` is a generator yielding the state at every time level, the
initial one included (its velocity solved from the initial myosin and fibers); saving,
checkpoints, progress and plots wrap it from outside (:mod:`femfib.output`,
:func:`femfib.simulate`). The loop knows nothing of files.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterator

import numpy as np
import scipy.sparse as sp

from . import fibers as fib
from .coupling import CouplingError, coupler, solve_coupled, solve_isolated
from .model import Model, build_model
from .network import CFLError, OutsideDomainError
from .scene import Scene

__all__ = ["State", "SimulationError", "steps", "fiber_names"]


class SimulationError(RuntimeError):
    """A run stopped early (fiber left the domain, FPI diverged, CFL, non-finite values).

    ``state`` is the last good state; everything saved up to it is kept.
    """

    def __init__(self, message: str, state: "State | None" = None):
        super().__init__(message)
        self.state = state


@dataclass
class State:
    t: float
    step: int
    u: np.ndarray | None  # network velocity dofs
    m: np.ndarray | None  # bound myosin
    b: np.ndarray | None  # free myosin
    fibers: tuple  # FiberState per live fiber
    U: tuple  # node velocities (N, 2) per live fiber
    iterations: int = 0
    steady: bool = False
    events: tuple = field(default_factory=tuple)  # descriptions of events applied at this step

    def fiber(self, name: str):
        for f in self.fibers:
            if f.name == name:
                return f
        raise KeyError(name)


def fiber_names(scene: Scene) -> list[str]:
    """Every fiber name a run can have: the scene's and the pieces its ablations will make."""
    names = [f.name for f in scene.fibers]
    for ev in scene.events:
        if ev.ablate is not None:
            parent = ev.ablate.fiber
            for piece in (f"{parent}.0", f"{parent}.1"):
                if piece not in names:
                    names.append(piece)
    return names


# θ of the linearised θ-method for the position-dependent fiber forces (0: explicit)
STIFF_THETA = {"explicit": 0.0, "implicit": 1.0, "trapezoidal": 0.5}


def _drag_vector(states) -> np.ndarray:
    return np.concatenate([np.full(2 * s.n, s.params.drag) for s in states])


def _velocity(model: Model, scene: Scene, m, fibers, U_prev, dt, scheme):
    """Solve the coupled velocity at one time level: (u, [U per fiber], iterations)."""
    network = model.network
    base = None
    if network is not None:
        base = network.myosin_load(m) if m is not None else np.zeros(network.n_dofs)
    if not fibers:
        return network.solve(base), (), 0
    X = fib.stack_positions(fibers).ravel()
    F_pos = np.concatenate([fib.position_forces(f) for f in fibers]).ravel()
    dashpots = [fib.dashpot(f) if fib.velocity_dependent(f) else sp.csr_matrix((2 * f.n, 2 * f.n)) for f in fibers]
    theta = STIFF_THETA[scene.solver.stiff_forces]
    if theta:
        # linearised θ-method: F_pos(Xⁿ + θ dt U) ≈ F_pos(Xⁿ) + θ dt J U acts as a dashpot −θ dt J
        dashpots = [d - theta * dt * fib.position_force_jacobian(f) for d, f in zip(dashpots, fibers)]
    C = sp.block_diag(dashpots, format="csr") if any(d.nnz for d in dashpots) else None
    U0 = np.concatenate([U.ravel() for U in U_prev])
    if network is None:
        res = solve_isolated(F_pos, C, _drag_vector(fibers))
    else:
        try:
            P = network.interpolation(X.reshape(-1, 2))
        except OutsideDomainError as e:
            k = e.index
            for f in fibers:
                if k < f.n:
                    raise OutsideDomainError(k, e.point, f"node {k} of fiber '{f.name}' at ({e.point[0]:.6g}, "
                                             f"{e.point[1]:.6g}) is outside the domain") from None
                k -= f.n
            raise
        slip = None
        if any(f.params.motion == "slip" for f in fibers):
            from .slip import node_slip

            slip = np.concatenate([np.full(2 * f.n, node_slip(f, scene.network, network) if f.params.motion == "slip"
                                           else 0.0) for f in fibers])
        res = solve_coupled(scheme, network, base, P, F_pos, C, U0, X=X, dt=dt, slip=slip,
                            tol=scene.solver.tol, max_iterations=scene.solver.max_iterations)
    Us = tuple(fib.split_nodes(res.U, fibers))
    return res.u, Us, res.iterations


def _apply_events(scene: Scene, t: float, dt: float, applied: set, fibers, U):
    fibers, U, done = list(fibers), list(U), []
    for i, ev in enumerate(scene.events):
        if i in applied or ev.time > t + 1e-9 * dt:
            continue
        applied.add(i)
        if ev.ablate is not None:
            names = [f.name for f in fibers]
            if ev.ablate.fiber not in names:
                raise SimulationError(f"event at t = {ev.time:g}: fiber '{ev.ablate.fiber}' does not exist any more")
            j = names.index(ev.ablate.fiber)
            parent, Up = fibers[j], U[j]
            pieces = fib.ablate(parent, ev.ablate.after_node)
            cut = ev.ablate.after_node + 1
            Ups = (Up[:cut], Up[cut:]) if len(pieces) == 2 else (np.roll(Up, -cut, axis=0),)
            fibers[j:j + 1] = list(pieces)
            U[j:j + 1] = [u.copy() for u in Ups]
            done.append(f"ablate {parent.name} after node {ev.ablate.after_node}")
    return tuple(fibers), tuple(U), tuple(done)


def _check_finite(state: State):
    for name, arr in (("network velocity", state.u), ("bound myosin", state.m), ("free myosin", state.b)):
        if arr is not None and not np.all(np.isfinite(arr)):
            raise SimulationError(f"non-finite {name} at t = {state.t:.6g} (step {state.step})")
    for f, U in zip(state.fibers, state.U):
        if not (np.all(np.isfinite(f.X)) and np.all(np.isfinite(U))):
            raise SimulationError(f"non-finite position or velocity of fiber '{f.name}' at t = {state.t:.6g} "
                                  f"(step {state.step}); the time step may be above the stability limit")


def steps(scene: Scene, model: Model | None = None) -> Iterator[State]:
    """Yield the state at t = 0, dt, 2 dt, ... up to time.end (or an earlier steady state).

    Raises :class:`SimulationError` (with the last good state attached) when the run cannot go on.
    """
    model = model or build_model(scene)
    dt, n_steps = scene.time.dt, scene.time.n_steps
    transport = model.transport
    m = b = None
    if transport is not None:
        m, b = transport.initial(scene.myosin)
    fibers = tuple(fib.initial_state(f) for f in scene.fibers)
    U = tuple(np.zeros_like(f.X) for f in fibers)
    applied: set[int] = set()
    fibers, U, done = _apply_events(scene, 0.0, dt, applied, fibers, U)
    scheme = coupler(scene.solver.coupling)
    last = None
    try:
        u, U, it = _velocity(model, scene, m, fibers, U, dt, scheme)
        state = State(0.0, 0, u, m, b, fibers, U, it, events=done)
        _check_finite(state)
    except (OutsideDomainError, CouplingError) as e:
        raise SimulationError(f"at t = 0: {e}") from e
    yield state
    last = state
    # steady-state test: relative L∞ change of m over steady_window
    tol = scene.time.steady_tol
    window = max(1, int(round(scene.time.steady_window / dt)))
    m_ref = m.copy() if (tol is not None and m is not None) else None
    static_load = model.network is not None and transport is None and not fibers
    for n in range(1, n_steps + 1):
        t = n * dt
        try:
            fibers = tuple(fib.with_positions(f, f.X + dt * Uf) for f, Uf in zip(fibers, U))
            if transport is not None:
                m, b = transport.step(m, b, u, dt)
            fibers, U, done = _apply_events(scene, t, dt, applied, fibers, U)
            if static_load:
                it = 0
            else:
                u, U, it = _velocity(model, scene, m, fibers, U, dt, scheme)
            state = State(t, n, u, m, b, fibers, U, it, events=done)
            _check_finite(state)
        except (OutsideDomainError, CouplingError, CFLError) as e:
            raise SimulationError(f"at t = {t:.6g} (step {n}): {e}", last) from e
        except SimulationError as e:
            e.state = e.state or last
            raise
        if m_ref is not None and n % window == 0:
            change = np.abs(m - m_ref).max() / max(np.abs(m).max(), 1e-300)
            m_ref = m.copy()
            if change < tol:
                state.steady = True
                yield state
                return
        yield state
        last = state


def max_speed(model: Model, state: State) -> float:
    if model.network is not None:
        return model.network.max_speed(state.u)
    if not state.U:
        return 0.0
    return float(max(np.linalg.norm(U, axis=1).max() for U in state.U))
