"""The time loop, written once for every discretisation and coupling.

Per step n (DESIGN.md): fiber forces → spread → network solve → interpolate → move fibers →
advance myosin with uⁿ. A :class:`Stepper` iterates over the states at every time level, the
initial one included (its velocity solved from the initial myosin and fibers); saving,
checkpoints, progress and plots wrap it from outside (:mod:`femfib.io`,
:func:`femfib.simulate`). The loop knows nothing of files. ``steps(scene)`` is the same
iteration as a plain generator.

Time steps
    Fixed (the paper's scheme): tⁿ = n dt.
    Adaptive (``time.adaptive``): a step of size h moves the fibers by h Uⁿ and the myosin with
    uⁿ held fixed — first order, like the fixed scheme — and its local error is estimated, once
    the velocity at the new level is known, by the difference from the second-order
    (trapezoidal/Heun) step that the same two velocities give:

        e_X = h/2 ‖Uⁿ⁺¹ − Uⁿ‖_∞                      (fiber nodes; length)
        e_m = h/2 ‖R(mⁿ⁺¹, uⁿ⁺¹) − R(mⁿ⁺¹, uⁿ)‖_∞     (bound myosin; R the advection rate)

    err = max(e_X/(tol ℓ), e_m/(tol max m)) with ℓ the domain size. A step with err > 1 is
    rejected and retried smaller; the next step is h (0.9/√err), clipped to [¼ h, 4 h] and to
    [dt_min, dt_max], changed only when the change is worth a re-solve (with the θ-method stiff
    forces the velocity depends on the step size: it is solved for the step before any shortening
    to land on a time, and serves any step from half to all of that one — a landing, the even split
    before it, a mild retry —; only a longer step, or one less than half as long, solves it again).
    The estimate costs no extra network solve: the velocity at the new level is needed for the next
    step anyway. The myosin term reads the transport's semi-discrete rate where it has one
    (``advection_rate``: FD, FEM P0 and P1-DG, the latter on its cells' means, with max m theirs too)
    and the rate of a short explicit step otherwise. Steps land
    exactly on saved frames, events and the end; the step after an event (an ablation changes the
    forces at once) restarts from ``time.dt``. Under adaptive stepping the coupling is solved to a
    fiftieth of the step tolerance (per node), so its own error does not pollute the estimate.

Free outlines (``domain.boundary = "free"``)
    The outline moves by second-order Adams–Bashforth (:mod:`femfib.network.free_outline`), the
    myosin with it on the moving mesh; a remesh happens after a step is accepted (the velocity solved
    again on the new mesh), never inside an attempt. Under adaptive steps the error adds the outline's,

        e_Γ = h/2 ‖Vⁿ⁺¹ − Vⁿ − r (Vⁿ − Vⁿ⁻¹)‖_∞     (r = h/hₙ₋₁; Adams–Bashforth against the trapezoid)

    against tol ℓ, and e_m is taken on the cells' means with no flux through the outline; a rejected
    attempt puts the model back on the level's mesh, and steps stay below 0.8 of the line tension's
    explicit limit. At fixed steps a tension that stiffens past that limit is taken implicitly from
    then on (``solver.tension_scheme = "auto"``).
"""

from __future__ import annotations

import copy
import dataclasses
import math
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from femfib import fibers as fib
from femfib.coupling import coupler, solve_coupled
from femfib.coupling.base import CouplingError, solve_isolated
from femfib.coupling.spectral import drag_mobility, mobility_times, spectral_radius
from femfib.fibers import FiberSet
from femfib.model import Model, build_model
from femfib.network import CFLError, OutsideDomainError, PhaseTimes
from femfib.network.free_outline import MeshMotionError
from femfib.scene.data import Scene
from femfib.stepping.threads import blas_threads

__all__ = ["State", "SimulationError", "Stepper", "Snapshot", "steps", "fiber_names", "scene_coupler", "STIFF_THETA"]


class SimulationError(RuntimeError):
    """A run stopped early (fiber left the domain, FPI diverged, CFL, non-finite values).

    ``state`` is the last good state; everything saved up to it is kept.
    """

    def __init__(self, message: str, state: State | None = None):
        super().__init__(message)
        self.state = state


@dataclass
class State:
    """One time level of a run: the time and step, the network velocity ``u``, the bound and free
    myosin ``m`` and ``b`` (None where the scene has none), the live fibers and their node
    velocities ``U``, and what the step that led here cost (``iterations``, ``dt``, ``substeps``,
    ``rejected``)."""

    t: float
    step: int
    u: np.ndarray | None  # network velocity dofs
    m: np.ndarray | None  # bound myosin
    b: np.ndarray | None  # free myosin
    fibers: tuple  # FiberState per live fiber
    U: tuple  # node velocities (N, 2) per live fiber
    iterations: int = 0  # network solves spent on this time level (coupling; re-solves included)
    steady: bool = False
    events: tuple = field(default_factory=tuple)  # descriptions of events applied at this step
    dt: float = 0.0  # the step that led here (at t = 0: the first step)
    substeps: int = 0  # bound-myosin advection substeps in that step
    save: bool = True  # a saved frame (fixed dt: every save_stride steps; adaptive: on save times)
    rejected: int = 0  # adaptive steps rejected before this one was accepted
    outflow: float = 0.0  # bound myosin that has left through the boundary since t = 0
    dt_solved: float | None = None  # the step the θ-method dashpot in U was taken for (None: dt)
    mesh: object = None  # a free outline: the skfem mesh of this level (None: the model's fixed mesh)
    outline: dict | None = None  # a free outline: its remeshing record at this level (FreeOutline.record)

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


#: under adaptive steps, the coupling's own error in the fiber positions (per node, rms) is held
#: to this fraction of the step's error tolerance, so that it does not pollute the estimate. The
#: myosin term of the estimate sees that error too, through the network velocity next to the point
#: loads (in the max norm): at 0.1 it set off 208 rejections in 1447 steps on the FEM flagship
#: (P2, mesh 0.0216, to t = 36) and 32 in 1207 on FD 128²; at 0.02, 21 in 1104 and none in 1178,
#: for 23 % and 3 % fewer network solves
COUPLING_FRACTION = 0.02
#: after a rejected adaptive step the coupling tolerance is multiplied by COUPLING_BOOST_STEP (down to
#: COUPLING_BOOST_MIN of its value), and doubled back after each accepted one: a step whose estimate
#: is dominated by the coupling's error (concentrated on a few nodes) is then not retried forever
COUPLING_BOOST_STEP = 0.3
COUPLING_BOOST_MIN = 1e-4

# θ of the linearised θ-method for the position-dependent fiber forces (0: explicit)
STIFF_THETA = {"explicit": 0.0, "implicit": 1.0, "trapezoidal": 0.5}
#: stiff_forces = "auto": explicit while dt λ_max(M̃ K) stays below this, implicit (θ = 1) above it
#: and in adaptive runs, whose steps grow past any explicit limit. Forward Euler is stable up to
#: dt λ = 2; λ_max(M̃ K) bounds the rate of the stiffest fiber mode from above (the dashpot, solved
#: with the velocity, only slows it) and its Lanczos estimate approaches it from below to 1e-3, so
#: 1.8 leaves 10 % for both. Measured: the flagship's four adhered fibers at the paper's dt = 1e-3
#: have dt λ_max(M K) = 1.55 (FD 128² and FEM) and run explicitly, as in the paper; at 1.0 auto
#: took them implicitly, 1.2-1.4x slower (studies/bench_auto_choice.py)
STIFF_EXPLICIT_LIMIT = 1.8

#: an adaptive step reuses the velocity solved for a step up to this many times longer (θ-method
#: stiff forces; see Stepper._adaptive)
REUSE_VELOCITY_RATIO = 2.0
#: adaptive steps on a free outline with a line tension stay below this fraction of its explicit limit
#: (femfib.network.free_outline.FreeOutline.stable_dt)
TENSION_STEP_FRACTION = 0.8


def scene_coupler(scene: Scene):
    """The coupler a run of `scene` starts with (a restart builds it so, then loads its state)."""
    # 3D: the implicit coupling is matrix-free (Krylov) unless the scene asks for "direct": the
    # dense mobility of 3N fiber unknowns costs 3N + 1 network solves to set up
    auto3d = scene.dimension == 3 and scene.solver.implicit_solver == "auto"
    scheme = coupler(scene.solver, implicit_solver="krylov" if auto3d else None)
    if hasattr(scheme, "expected_calls") and scene.time.adaptive is None:
        scheme.expected_calls = scene.time.n_steps + 1  # the set-up at t = 0 and one per step
    return scheme


@dataclass
class Snapshot:
    """Everything a :class:`Stepper` needs to continue exactly after ``state`` (data only: a restart
    file holds it, :mod:`femfib.io.checkpoint`)."""

    state: State
    scheme: object  # the coupler, with its stored mobility
    applied: set
    h: float  # the next step size (adaptive)
    m_ref: np.ndarray | None  # steady-state reference myosin and its time
    t_ref: float
    accepted: int = 0
    rejected: int = 0
    coupling_boost: float = 1.0  # the adaptive loop's present tightening of the coupling tolerance
    theta: float | None = None  # the stiff forces' θ (chosen at t = 0 for stiff_forces = "auto")
    stiff_choice: dict | None = None  # what stiff_forces = "auto" chose, and from which estimate


def _outside(e: OutsideDomainError, fibers) -> OutsideDomainError:
    """The error of a stacked node index restated with its fiber and node."""
    k = e.index
    for f in fibers:
        if k < f.n:
            at = ", ".join(f"{c:.6g}" for c in e.point)
            return OutsideDomainError(k, e.point, f"node {k} of fiber '{f.name}' at ({at}) is outside the domain")
        k -= f.n
    return e


def _check_finite(state: State):
    for name, arr in (("network velocity", state.u), ("bound myosin", state.m), ("free myosin", state.b)):
        if arr is not None and not np.all(np.isfinite(arr)):
            raise SimulationError(f"non-finite {name} at t = {state.t:.6g} (step {state.step})")
    for f, U in zip(state.fibers, state.U):
        if not (np.all(np.isfinite(f.X)) and np.all(np.isfinite(U))):
            raise SimulationError(
                f"non-finite position or velocity of fiber '{f.name}' at t = {state.t:.6g} "
                f"(step {state.step}); the time step may be above the stability limit"
            )


#: what the console says of coupling = "auto"'s choice (Stepper.choices(plain=True))
_PLAIN_COUPLING = {
    "fpi": "fiber–network coupling: the paper's fixed-point iteration (it converges quickly for these fibers)",
    "implicit": "fiber–network coupling: implicit (the paper's fixed-point iteration would converge slowly "
    "or not at all for these fibers)",
}


def _plain_choices(estimates, switched, stiff) -> list[str]:
    """Stepper.choices(plain=True): each decision once, in words, in the order made (the start's
    coupling and stiff forces, a later change of the coupling, a switch)."""
    coupling, last = [], None
    for e in estimates:
        if e["choice"] != last:
            coupling.append(_PLAIN_COUPLING.get(e["choice"], f"fiber–network coupling: {e['choice']}"))
            last = e["choice"]
    if switched:
        coupling.append(
            "fiber–network coupling: FPI did not converge at this step; the implicit coupling takes the rest"
        )
    stiff_line = []
    if stiff is not None:
        basis = stiff.get("basis")  # (a checkpoint written before it was recorded: from the reason)
        if basis is None:
            r = stiff["reason"]
            forced = r.startswith(("no fibers", "coupling = fpi"))
            basis = "forced" if forced else "adaptive" if "adaptive" in r else "estimate"
        if basis != "forced":  # a choice made, not one the scene's coupling left
            why = {
                "adaptive": "the adaptive steps grow past what they allow explicitly",
                "remodelling": "remodelling fibers stiffen as they go",
                "estimate": "this time step is too long for them explicitly"
                if stiff["choice"] == "implicit"
                else "this time step keeps them stable explicitly",
            }[basis]
            stiff_line = [f"elastic, bending and adhesion forces: {stiff['choice']} ({why})"]
    return coupling[:1] + stiff_line + coupling[1:]


class Stepper:
    """Iterate over the states of a scene's run; resumable from :meth:`snapshot`.

    ``timings`` accumulates the wall time of each phase (fibers, interpolation, coupling, myosin,
    control); ``accepted`` and ``rejected`` count the adaptive steps.
    """

    def __init__(self, scene: Scene, model: Model | None = None, resume: Snapshot | None = None):
        self.scene = scene
        self.model = model or build_model(scene)
        self.timings = PhaseTimes()
        # stiff_forces = "auto": θ is chosen at t = 0 (:meth:`_choose_stiff_forces`)
        self.theta = STIFF_THETA.get(scene.solver.stiff_forces)
        self.stiff_choice: dict | None = None
        self.tension_choices: list[str] = []  # a free outline's line tension: explicit or implicit, and why
        self.adaptive = scene.time.adaptive
        self._fiberset: FiberSet | None = None
        self._length = self._domain_size()
        if resume is None:
            self.state: State | None = None
            self.scheme = scene_coupler(scene)
            self.applied: set[int] = set()
            self.h = scene.time.dt
            self.m_ref, self.t_ref = None, 0.0
            self.accepted = self.rejected = 0
            self.coupling_boost = 1.0
        else:
            snap = copy.deepcopy(resume)
            self.state, self.scheme, self.applied = snap.state, snap.scheme, snap.applied
            self.h, self.m_ref, self.t_ref = snap.h, snap.m_ref, snap.t_ref
            self.accepted, self.rejected = snap.accepted, snap.rejected
            self.coupling_boost = getattr(snap, "coupling_boost", 1.0)
            if self.model.motion is not None:  # a free outline: the mesh the run had reached
                self.model.motion.use(self.state.mesh)
                self.model.motion.restore(self.state.outline)
            if self.theta is None:
                self.theta, self.stiff_choice = snap.theta, snap.stiff_choice

    # -- resumption --------------------------------------------------------------------------

    def snapshot(self, copy_state: bool = True) -> Snapshot:
        """A deep copy of the loop's state after the last state yielded. ``copy_state=False``: the
        live objects, for a caller that serialises them at once (a checkpoint), which copies anyway."""
        if self.state is None:
            raise RuntimeError("no state yet: iterate the stepper first")
        snap = Snapshot(
            self.state,
            self.scheme,
            set(self.applied),
            self.h,
            self.m_ref,
            self.t_ref,
            self.accepted,
            self.rejected,
            self.coupling_boost,
            self.theta,
            self.stiff_choice,
        )
        return copy.deepcopy(snap) if copy_state else snap

    # -- pieces of one step ------------------------------------------------------------------

    def _domain_size(self) -> float:
        d = self.scene.domain
        if d.shape == "rectangle":
            return float(max(d.size))
        if d.shape == "disk":
            return 2.0 * float(d.radius)
        if d.shape == "ellipse":
            return 2.0 * float(max(d.semi_axes))
        pts = np.asarray(d.points, float).reshape(-1, 2)
        if len(pts):
            return float(max(np.ptp(pts[:, 0]), np.ptp(pts[:, 1])))
        mesh = getattr(self.model, "grid", None)
        if mesh is not None and hasattr(mesh, "p"):
            return float(max(np.ptp(mesh.p[0]), np.ptp(mesh.p[1])))
        return 1.0

    def _fibers_of(self, fibers) -> FiberSet:
        if self._fiberset is None or not self._fiberset.matches(fibers):
            self._fiberset = FiberSet(fibers)
        return self._fiberset

    def _coupling_tol(self, X) -> float:
        tol = self.scene.solver.tol
        if self.adaptive is not None:
            # the coupling's error in Xⁿ⁺¹ per node (root mean square; its test is on ‖ΔX‖₂/‖X‖₂)
            # at most COUPLING_FRACTION of the step's tolerance tol·ℓ
            rms = float(np.linalg.norm(X)) / math.sqrt(max(X.size, 1))
            tol = min(
                tol, self.coupling_boost * COUPLING_FRACTION * self.adaptive.tol * self._length / max(rms, 1e-300)
            )
        return tol

    def choices(self, plain: bool = False) -> list[str]:
        """What ``coupling = "auto"`` and ``stiff_forces = "auto"`` chose so far, one line each (a
        switch from FPI to the implicit coupling in mid-run included), with the estimates behind
        them: ``run.choices`` and the comments of a run's scene.toml.

        ``plain``: the same in words for the console, each decision once: the coupling at the start
        and whenever it changes, the stiff forces where they were chosen (not where the scene's
        coupling left no choice), a mid-run switch."""
        sc = self.scheme
        estimates = list(getattr(sc, "estimates", ()))
        stiff = self.stiff_choice
        if plain:
            return _plain_choices(estimates, getattr(sc, "switched", None), stiff) + self.tension_choices
        out, counts = [], {"fibers": 0, "mesh": 0}
        for k, e in enumerate(estimates):
            reason = e.get("reason", "start" if k == 0 else "fibers")  # (estimates pickled before reasons)
            if reason in counts:
                counts[reason] += 1
            when = {
                "start": "at the first step",
                "fibers": f"after fiber change {counts['fibers']} (a cut)",
                "mesh": f"after remesh {counts['mesh']}",
            }[reason]
            bound = "≥" if e["rho"] >= sc.rho_fpi else "≈"  # the estimate stops once past the threshold
            out.append(
                f"coupling = auto chose {e['choice']} {when}: ρ(M C) {bound} {e['rho']:.3g} "
                f"(FPI below {sc.rho_fpi:g}; {e['solves']} network solves to estimate)"
            )
        if getattr(sc, "switched", None):
            out.append(f"coupling = auto: {sc.switched}")
        if stiff is not None:
            out.append(f"stiff_forces = auto chose {stiff['choice']}: {stiff['reason']}")
        return out + self.tension_choices

    def _slip(self, fibers) -> np.ndarray | None:
        """1/γ per fiber dof (the slip law's mobility), or None when every fiber moves with the network."""
        if not any(f.params.motion == "slip" for f in fibers):
            return None
        from femfib.fibers.slip import node_slip

        network = self.model.network
        return np.concatenate(
            [
                np.full(f.X.size, node_slip(f, self.scene.network, network) if f.params.motion == "slip" else 0.0)
                for f in fibers
            ]
        )

    def _choose_stiff_forces(self, fibers) -> float:
        """θ for stiff_forces = "auto", recorded in :attr:`stiff_choice` (see STIFF_EXPLICIT_LIMIT)."""
        dt, solves = self.scene.time.dt, 0
        if not fibers or self.scene.solver.coupling == "fpi":
            name, rate, basis = "explicit", 0.0, "forced"  # nothing to choose
            why = "no fibers" if not fibers else "coupling = fpi, which diverges on implicit stiff forces"
        elif self.adaptive is not None:
            name, rate, basis, why = "implicit", math.nan, "adaptive", "adaptive steps grow past any explicit limit"
        elif any(f.params.stiffens for f in fibers):
            name, rate, basis = "implicit", math.nan, "remodelling"
            why = "remodelling fibers (turnover, reinforcement) stiffen as they go: no limit at t = 0 holds later"
        else:
            basis = "estimate"
            limit = STIFF_EXPLICIT_LIMIT / dt
            rate, solves = self._stiffness_rate(fibers, stop_above=limit, stop_below=0.5 * limit)
            name = "implicit" if dt * rate > STIFF_EXPLICIT_LIMIT else "explicit"
            bound = "≥" if dt * rate > STIFF_EXPLICIT_LIMIT else "≈"
            why = (
                f"dt λ_max(M K) {bound} {dt * rate:.3g} (explicit up to {STIFF_EXPLICIT_LIMIT:g}; "
                f"{solves} network solve{'s' * (solves != 1)} to estimate)"
            )
        self.stiff_choice = {"choice": name, "rate": rate, "reason": why, "solves": solves, "basis": basis}
        return STIFF_THETA[name]

    def _stiffness_rate(self, fibers, stop_above: float = math.inf, stop_below: float = 0.0) -> tuple[float, int]:
        """(λ_max(M̃ K), the network solves it took): the rate of the stiffest fiber mode, K = −∂F_pos/∂X."""
        network = self.model.network
        fs = self._fibers_of(fibers)
        Xs = fs.positions(fibers)
        if network is None:
            mobility = drag_mobility(np.concatenate([np.full(f.X.size, f.params.drag) for f in fibers]))
        else:
            try:
                P = network.interpolation(Xs)
            except OutsideDomainError as e:
                raise _outside(e, fibers) from None
            mobility = mobility_times(network, P, self._slip(fibers))
        return spectral_radius(mobility, -fs.jacobian(Xs), stop_above=stop_above, stop_below=stop_below)

    def _velocity(self, m, fibers, U_prev, dt):
        """Solve the coupled velocity at one time level: (u, [U per fiber], network solves)."""
        network, times = self.model.network, self.timings
        base = None
        if network is not None:
            base = network.myosin_load(m) if m is not None else np.zeros(network.n_dofs)
            motion = self.model.motion
            extra = None if motion is None else motion.outline_load()  # a free outline's line tension
            if extra is not None:
                base = base + extra
        if not fibers:
            with times("coupling"):
                u = network.solve(base)
            return u, (), 1
        with times("fibers"):
            fs = self._fibers_of(fibers)
            Xs = fs.positions(fibers)
            X = Xs.ravel()
            F_pos = fs.position_forces(Xs)
            C = fs.dashpot(Xs, self.theta * dt)
        U0 = np.concatenate([U.ravel() for U in U_prev])
        if network is None:
            with times("coupling"):
                res = solve_isolated(F_pos, C, np.concatenate([np.full(f.X.size, f.params.drag) for f in fibers]))
        else:
            with times("interpolation"):
                try:
                    P = network.interpolation(Xs)
                except OutsideDomainError as e:
                    raise _outside(e, fibers) from None
            slip = self._slip(fibers)
            with times("coupling"):
                res = solve_coupled(
                    self.scheme,
                    network,
                    base,
                    P,
                    F_pos,
                    C,
                    U0,
                    X=X,
                    dt=dt,
                    slip=slip,
                    tol=self._coupling_tol(X),
                    max_iterations=self.scene.solver.max_iterations,
                )
        return res.u, tuple(fs.split(res.U)), res.iterations

    def _apply_events(self, t: float, dt: float, fibers, U):
        fibers, U, done = list(fibers), list(U), []
        for i, ev in enumerate(self.scene.events):
            if i in self.applied or ev.time > t + 1e-9 * dt:
                continue
            self.applied.add(i)
            if ev.ablate is not None:
                names = [f.name for f in fibers]
                if ev.ablate.fiber not in names:
                    raise SimulationError(
                        f"event at t = {ev.time:g}: fiber '{ev.ablate.fiber}' does not exist any more"
                    )
                j = names.index(ev.ablate.fiber)
                parent, Up = fibers[j], U[j]
                a, r = ev.ablate.after_node, ev.ablate.remove
                pieces = fib.ablate(parent, a, r)
                cut = a + 1
                _warn_unresolved_cut(self.model.network, parent, a, ev.time, r)
                Ups = (
                    (Up[:cut], Up[cut + r :]) if len(pieces) == 2 else (np.roll(Up, -(cut + r), axis=0)[: len(Up) - r],)
                )
                fibers[j : j + 1] = list(pieces)
                U[j : j + 1] = [u.copy() for u in Ups]
                done.append(f"ablate {parent.name} after node {a}" + (f", removing {r} node(s)" if r else ""))
        return tuple(fibers), tuple(U), tuple(done)

    def _advance(self, state: State, h: float):
        """(fibers, m, b, advection substeps, bound myosin lost through the boundary since t = 0) at
        t + h from the velocities of `state` (no velocity solve); the fibers' remodelling (rest
        lengths, reinforcement, bonds) advanced at their new positions (femfib.fibers.remodel)."""
        fibers = tuple(fib.evolve(fib.with_positions(f, f.X + h * Uf), h) for f, Uf in zip(state.fibers, state.U))
        m, b, sub = state.m, state.b, 0
        transport, motion = self.model.transport, self.model.motion
        outflow = state.outflow
        if motion is not None:  # a free outline: the mesh moves, the myosin with it (nothing leaves)
            with self.timings("mesh motion"):
                m, b, sub = motion.advance(state.m, state.b, state.u, h, record=state.outline)
        elif transport is not None:
            with self.timings("myosin"):
                m, b = transport.step(state.m, state.b, state.u, h)
            sub = int(getattr(transport, "last_substeps", 1))
            outflow += float(getattr(transport, "last_outflow", 0.0))
        return fibers, m, b, sub, outflow

    def _start(self) -> State:
        if self.model.motion is not None:  # a free outline starts on its initial mesh, whatever ran before
            self.model.motion.reset()
            note = self.model.motion.prepare(self.scene.time.dt, adaptive=self.adaptive is not None)
            self.tension_choices = [note] if note else []
        scene, transport = self.scene, self.model.transport
        m = b = None
        if transport is not None:
            m, b = transport.initial(scene.myosin)
        fibers = tuple(fib.initial_state(f) for f in scene.fibers)
        U = tuple(np.zeros_like(f.X) for f in fibers)
        fibers, U, done = self._apply_events(0.0, scene.time.dt, fibers, U)
        estimate = 0
        if self.theta is None:
            self.theta = self._choose_stiff_forces(fibers)
            estimate = self.stiff_choice["solves"]  # counted with the first level's solves
        try:
            u, U, it = self._velocity(m, fibers, U, self.h)
        except (OutsideDomainError, CouplingError) as e:
            raise SimulationError(f"at t = 0: {e}") from e
        it += estimate
        state = State(
            0.0, 0, u, m, b, fibers, U, it, events=done, dt=self.h, mesh=self._mesh(), outline=self._outline_record()
        )
        _check_finite(state)
        if scene.time.steady_tol is not None and m is not None:
            self.m_ref, self.t_ref = m.copy(), 0.0
        return state

    def _mesh(self):
        """The present mesh of a free outline (None for a fixed one)."""
        motion = self.model.motion
        return None if motion is None else motion.mesh

    def _outline_record(self):
        motion = self.model.motion
        return None if motion is None else motion.record()

    def _steady(self, state: State) -> bool:
        """The paper's steady-state test: relative L∞ change of m over steady_window below steady_tol."""
        if self.m_ref is None:
            return False
        if self.m_ref.shape != state.m.shape:  # remeshed since: start the window again
            self.m_ref, self.t_ref = state.m.copy(), state.t
            return False
        change = np.abs(state.m - self.m_ref).max() / max(np.abs(state.m).max(), 1e-300)
        self.m_ref, self.t_ref = state.m.copy(), state.t
        return change < self.scene.time.steady_tol

    # -- the loops -----------------------------------------------------------------------------

    def __iter__(self) -> Iterator[State]:
        """The states from the present one on. Each is computed with ``solver.blas_threads`` BLAS
        threads (:mod:`femfib.threads`); between them the caller's code runs with its own."""
        states = self._states()
        while True:
            with blas_threads(self.scene.solver.blas_threads):
                state = next(states, None)
            if state is None:
                return
            yield state

    def _states(self) -> Iterator[State]:
        if self.state is None:
            self.state = self._start()
            yield self.state
        if self.adaptive is None:
            yield from self._fixed()
        else:
            yield from self._adaptive()

    def _fixed(self) -> Iterator[State]:
        scene = self.scene
        dt, n_steps, stride = scene.time.dt, scene.time.n_steps, scene.time.save_stride
        window = max(1, int(round(scene.time.steady_window / dt)))
        static_load = (
            self.model.network is not None
            and self.model.transport is None
            and not scene.fibers
            and self.model.motion is None
        )
        last = self.state
        for n in range(last.step + 1, n_steps + 1):
            t = n * dt
            try:
                fibers, m, b, sub, outflow = self._advance(last, dt)
                fibers, U, done = self._apply_events(t, dt, fibers, last.U)
                if static_load:
                    u, it = last.u, 0
                else:
                    u, U, it = self._velocity(m, fibers, U, dt)
                state = State(
                    t,
                    n,
                    u,
                    m,
                    b,
                    fibers,
                    U,
                    it,
                    events=done,
                    dt=dt,
                    substeps=sub,
                    save=n % stride == 0 or n == n_steps,
                    outflow=outflow,
                    mesh=self._mesh(),
                    outline=self._outline_record(),
                )
                _check_finite(state)
                state = self._remeshed(state, dt)
                if self.model.motion is not None:  # a line tension past its explicit limit: implicit now
                    note = self.model.motion.stiffened(dt)
                    if note:
                        self.tension_choices.append(f"at t = {t:.6g}: {note}")
            except (OutsideDomainError, CouplingError, CFLError, MeshMotionError) as e:
                self._back_to(last)
                raise SimulationError(f"at t = {t:.6g} (step {n}): {e}", last) from e
            except SimulationError as e:
                self._back_to(last)
                e.state = e.state or last
                raise
            self.accepted += 1
            if n % window == 0 and self._steady(state):
                state.steady = state.save = True
                self.state = state
                yield state
                return
            self.state = last = state
            yield state

    def _remeshed(self, state: State, dt: float, next_dt: float | None = None) -> State:
        """`state` on a new mesh of its outline when the moved mesh has degraded for a next step of
        next_dt (default dt; a free outline's
        :meth:`~femfib.network.free_outline.FreeOutline.remesh_due`): the myosin carried over, the
        velocity solved afresh on the new mesh (with the stiff forces' step dt); else `state` itself."""
        motion = self.model.motion
        if motion is None or not motion.remesh_due(dt if next_dt is None else next_dt):
            return state
        with self.timings("remesh"):
            m, b = motion.remesh(state.m, state.b, fibers=state.fibers)
        u, U, it = self._velocity(m, state.fibers, state.U, dt)
        out = dataclasses.replace(
            state, m=m, b=b, u=u, U=U, iterations=state.iterations + it, mesh=motion.mesh, outline=motion.record()
        )
        _check_finite(out)
        return out

    def _back_to(self, state: State) -> None:
        """A free outline's model back on the mesh of `state` (the last good level) after a failed step."""
        if self.model.motion is not None and state is not None:
            self.model.motion.use(state.mesh)

    def _landings(self):
        """(times the adaptive step must land on — saves, events, steady windows, the end —, the save
        times, the steady-window times), the last two as sets rounded to 12 digits."""
        tm = self.scene.time
        multiples = lambda step: list(np.arange(1, int(math.floor(tm.end / step + 1e-9)) + 1) * step)
        saves = [
            t for t in [tm.end] + (multiples(tm.save_every) if tm.save_every is not None else []) if t <= tm.end + 1e-12
        ]
        windows = multiples(tm.steady_window) if self.m_ref is not None else []
        out = saves + windows + [ev.time for ev in self.scene.events if ev.time > 0]
        landings = np.unique(np.array([t for t in out if t <= tm.end + 1e-12]))
        return landings, set(np.round(saves, 12)), set(np.round(windows, 12))

    def _advection_rate_change(self, m, u_old, u_new, h) -> float:
        """‖R(m, u_new) − R(m, u_old)‖_∞ · h/2, R the bound-myosin advection rate (e_m above), on the
        cells' means (P1-DG: the conserved amounts, not the limited slopes; P0 and FD: the values)."""
        tr = self.model.transport
        if hasattr(tr, "advection_rate"):  # the semi-discrete rate itself (FD, FEM P0 and P1-DG)
            change = tr.advection_rate(m, u_new) - tr.advection_rate(m, u_old)
            if hasattr(tr, "cell_values"):  # P1-DG: the cells' amounts, as P0 measures them (P0: itself)
                change = tr.cell_values(change)
            return 0.5 * h * float(np.abs(change).max())
        # otherwise the rate of one short explicit step (exact for P0 upwinding, which is linear in dt)
        delta = 0.5 * min(h, tr.stable_dt(u_old), tr.stable_dt(u_new))
        if not np.isfinite(delta) or delta <= 0:
            return 0.0
        return 0.5 * h * float(np.abs(tr.advect(m, u_new, delta) - tr.advect(m, u_old, delta)).max()) / delta

    def _moving_rate_change(self, m, u_old, u_new, h) -> float:
        """e_m on a free outline: the P0 upwind rates of the cells' means with the fluxes through the
        outline left out (no bound myosin crosses a free outline)."""
        from femfib.network.fem_myosin import upwind_p0_rate

        tr = self.model.transport
        mc = tr.cell_values(m)

        def rate(u):
            phi = tr.facet_fluxes(u)
            phi[~tr.interior] = 0.0
            return upwind_p0_rate(mc, phi, tr.f2t, tr.interior, tr.areas)

        return 0.5 * h * float(np.abs(rate(u_new) - rate(u_old)).max())

    def _error(self, old: State, new_fibers, U_new, m_new, u_new, h) -> float:
        """The step's local error estimate in units of the tolerance (module docstring); a free outline
        adds its vertices' (:meth:`~femfib.network.free_outline.FreeOutline.outline_error`, against
        tol ℓ)."""
        tol = self.adaptive.tol
        err = 0.0
        if old.U and len(old.U) == len(U_new):
            dU = max(float(np.abs(a - b).max()) if a.size else 0.0 for a, b in zip(U_new, old.U))
            err = 0.5 * h * dU / (tol * self._length)
        motion = self.model.motion
        if motion is not None:
            err = max(err, motion.outline_error(old.outline, u_new, h) / (tol * self._length))
        if m_new is not None and self.model.network is not None:
            cells = getattr(self.model.transport, "cell_values", None)
            scale = max(float(np.abs(m_new if cells is None else cells(m_new)).max()), 1e-300)
            change = (
                self._moving_rate_change(m_new, old.u, u_new, h)
                if motion is not None
                else self._advection_rate_change(m_new, old.u, u_new, h)
            )
            err = max(err, change / (tol * scale))
        return err

    def _adaptive(self) -> Iterator[State]:
        scene, tm = self.scene, self.scene.time
        dt_min, dt_max = tm.dt_min, tm.dt_max
        transport = self.model.transport
        subcycles = transport is None or hasattr(transport, "last_substeps")
        landings, save_times, window_times = self._landings()
        event_times = [ev.time for ev in scene.events]
        last = self.state
        # the step the velocity of `last` was solved for (matters when θ > 0)
        h_solved = last.dt if last.dt_solved is None else last.dt_solved
        wasted = 0  # network solves of rejected attempts, charged to the next accepted step
        eps = 1e-9
        while last.t < tm.end - eps * max(tm.end, 1.0):
            h = min(max(self.h, dt_min), dt_max)
            if not subcycles and last.u is not None:
                h = min(h, 0.999 * transport.stable_dt(last.u))
            if self.model.motion is not None:  # a line tension's explicit limit
                h = min(h, TENSION_STEP_FRACTION * self.model.motion.stable_dt())
            h_free = h  # the step before it is shortened to land on a time
            nxt = landings[landings > last.t + eps * max(abs(last.t), 1.0)]
            target = float(nxt[0]) if len(nxt) else tm.end
            lands = last.t + h >= target - eps * max(target, 1.0)
            if lands:
                h = target - last.t
            elif last.t + 2 * h > target:  # no sliver before a landing: split the rest evenly
                h = 0.5 * (target - last.t)
            t_new = target if lands else last.t + h
            n = last.step + 1
            solves = 0
            try:
                reusable = h_solved / REUSE_VELOCITY_RATIO <= h <= h_solved * (1 + 1e-12)
                if self.theta and last.fibers and not reusable:
                    # θ-method stiff forces: the velocity of `last` depends on the step size. One solved
                    # for a step h' serves a shorter step h ≥ h'/REUSE_VELOCITY_RATIO (a landing, the
                    # even split before one, a mild retry): X + h U with the dashpot −θ h' J damps the
                    # stiff modes (the stiff limit of its amplification factor is 1 − h/h' ∈ [0, ½])
                    # and its local error, O(h h'), stays within twice that of h' = h
                    u0, U0, it = self._velocity(last.m, last.fibers, last.U, h)
                    last = State(**{**last.__dict__, "u": u0, "U": U0})
                    solves += it
                    h_solved = h
                fibers, m, b, sub, outflow = self._advance(last, h)
                fibers, U_in, done = self._apply_events(t_new, h, fibers, last.U)
                # the new level's velocity is taken for the step before any shortening, so that
                # the step after a landing does not need it again
                h_vel = max(h, h_free) if self.theta and fibers else h
                u, U, it = self._velocity(m, fibers, U_in, h_vel)
                solves += it
                state = State(
                    t_new,
                    n,
                    u,
                    m,
                    b,
                    fibers,
                    U,
                    solves + wasted,
                    events=done,
                    dt=h,
                    substeps=sub,
                    dt_solved=h_vel,
                    outflow=outflow,
                    save=tm.save_every is None or (lands and round(target, 12) in save_times),
                    mesh=self._mesh(),
                    outline=self._outline_record(),
                )
                _check_finite(state)
            except (OutsideDomainError, CouplingError, CFLError, MeshMotionError) as e:
                self._back_to(last)
                raise SimulationError(f"at t = {t_new:.6g} (step {n}): {e}", self.state) from e
            except SimulationError as e:
                self._back_to(last)
                e.state = e.state or self.state
                raise
            with self.timings("control"):
                at_event = lands and any(abs(target - te) <= eps * max(te, 1.0) for te in event_times)
                err = 0.0 if (done or at_event) else self._error(last, fibers, U, m, u, h)
            if err > 1.0:
                if done:  # pragma: no cover - events are never rejected (err = 0 there)
                    raise RuntimeError("an event step was rejected")
                self.rejected += 1
                wasted += solves
                self._back_to(last)  # a free outline: the mesh the attempt moved goes back
                if h <= dt_min * (1 + 1e-9):
                    raise SimulationError(
                        f"at t = {last.t:.6g}: the adaptive step cannot meet time.adaptive.tol = {self.adaptive.tol:g} "
                        f"even at dt_min = {dt_min:g} (estimated error {err:.3g} × tol); raise tol or lower dt_min",
                        self.state,
                    )
                self.h = max(dt_min, h * max(0.25, 0.9 / math.sqrt(err)))
                # the coupling's error in ΔU does not shrink with h (its test is on dt‖ΔU‖, and the
                # per-node tolerance assumes the error spread over the nodes): tighten it on every
                # rejection, relax it again on acceptance
                self.coupling_boost = max(COUPLING_BOOST_MIN, COUPLING_BOOST_STEP * self.coupling_boost)
                continue
            try:
                state = self._remeshed(state, h_vel, next_dt=tm.dt if done else self._next_step(h, err, lands))
            except (OutsideDomainError, CouplingError, CFLError, MeshMotionError) as e:
                self._back_to(last)
                raise SimulationError(f"at t = {t_new:.6g} (step {n}): {e}", self.state) from e
            self.accepted += 1
            self.coupling_boost = min(1.0, 2.0 * self.coupling_boost)
            state.rejected, wasted = self.rejected, 0
            self.h = tm.dt if done else self._next_step(h, err, lands)
            h_solved = h_vel
            steady = lands and round(target, 12) in window_times and self._steady(state)
            if steady:
                state.steady = state.save = True
            self.state = last = state
            yield state
            if steady:
                return

    def _next_step(self, h: float, err: float, landed: bool) -> float:
        """The step after an accepted one of size h with error estimate err (in units of tol).

        The usual h (0.9/√err) for a first-order step, clipped to [¼, 4] h; kept as it was when
        the change would be small (a change costs a re-solve with the θ-method stiff forces); a
        step shortened to land on a time does not lower the proposal."""
        factor = 4.0 if err <= 0 else min(4.0, max(0.25, 0.9 / math.sqrt(err)))
        if 1 / 1.1 <= factor < 1.5:
            proposal = max(h, self.h) if landed else h
        else:
            proposal = h * factor
            if landed and factor >= 1.5:
                proposal = max(proposal, self.h)
        return float(min(max(proposal, self.scene.time.dt_min), self.scene.time.dt_max))


def steps(scene: Scene, model: Model | None = None) -> Iterator[State]:
    """Yield the state at t = 0, then at every accepted step up to time.end (or an earlier steady
    state): ``iter(Stepper(scene, model))``.

    Raises :class:`SimulationError` (with the last good state attached) when the run cannot go on.
    """
    return iter(Stepper(scene, model))


#: a cut is flagged as unresolved when the network's kernel near it is wider than this many times
#: the gap it leaves (studies/cut_resolution: FD 128² at 2.6 retracts 59 % of FD 256² three time
#: units after the cut, FD 192² at 1.75 90 %; FEM P2 at 1.8 agrees with FD 256² to 0.1 %)
CUT_KERNEL_OVER_GAP = 2.0


def kernel_width(network, X) -> float:
    """How wide a point force at X lands on the network: the 4-point delta's support 4 h on FD,
    the mean edge length of the elements around X on FEM."""
    if hasattr(network, "spacing_near"):
        return float(network.spacing_near(np.atleast_2d(X)))
    return 4.0 * float(network.spacing)


def _warn_unresolved_cut(network, fiber, after_node: int, t: float, remove: int = 0) -> None:
    """Warn when a cut's gap (between the two new ends) is narrower than the network resolves: the two
    new ends' opposite pulls then land on the same unknowns, and the pieces' early retraction depends
    on the grid (studies/cut_resolution)."""
    if network is None:
        return
    X = np.asarray(fiber.X, float)
    a, b = X[after_node], X[(after_node + 1 + remove) % len(X)]
    gap = float(np.linalg.norm(b - a))
    width = kernel_width(network, np.vstack([a, b]))
    if gap > 0 and width > CUT_KERNEL_OVER_GAP * gap:
        warnings.warn(
            f"ablation of fiber '{fiber.name}' at t = {t:g}: the cut leaves a gap of {gap:.3g}, "
            f"narrower than the network resolves there (kernel width {width:.3g} = {width / gap:.1f} "
            f"gaps); the pieces' early retraction will depend on the grid or mesh — refine it near "
            f"the cut (kernel ≤ {CUT_KERNEL_OVER_GAP:g} gaps) or cut wider (ablate.remove); see "
            f"studies/cut_resolution",
            UnresolvedCutWarning,
            stacklevel=2,
        )


class UnresolvedCutWarning(UserWarning):
    """A cut narrower than the network's resolution near it: where the FD kernel (4 h) or the P2
    element is wider than ``CUT_KERNEL_OVER_GAP`` of the cut's gaps, the new ends' pulls cancel and
    the pieces hardly move. Refine near the cut, or cut wider (``ablate.remove``)."""
