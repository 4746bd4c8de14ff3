"""Rheologies of a stress fiber: what its rest lengths do in time (``fiber.rheology``, ``fiber.turnover``).

Each law is a function ``(state, h) -> {field: new array}`` registered by name in :data:`RHEOLOGIES`
(:func:`rheology` adds one). With l_k = |X_{k+1} − X_k| the present length of segment k and τ the
turnover time:

kelvin-voigt (the paper's)
    The rest spacings Δq stay: the spring K_E in parallel with the dashpot ξ (and the myosin's
    F_s/v0). Nothing evolves.

maxwell
    dΔq_k/dt = (l_k − Δq_k)/τ: each segment's rest length relaxes towards its present length, as
    filaments renewed at the length they find would make it. The elastic tension
    T_e = K_E (l/Δq − 1) then flows: the spring K_E is in series with a dashpot of viscosity K_E τ
    (per unit strain rate), and with ξ in parallel to both the fiber is a Jeffreys fluid. A held
    fiber loses its elastic tension, T_e(t) = K_E (l/Δq(t) − 1) with
    Δq(t) = l + (Δq(0) − l) e^{−t/τ}. An isolated contractile fiber (no load: T_e + F_s + the
    dashpot's tension = 0) keeps shortening: multiplied by Δq its two laws are linear,

        c dl/dt = −K_E l + (K_E − F_s) Δq,      τ dΔq/dt = l − Δq        (c = ξ + F_s/v0),

    whose slow eigenvalue −r, r = [a − √(a² − 4F_s/(cτ))]/2 with a = K_E/c + 1/τ, is the rate at
    which the length decays once the Kelvin–Voigt time c/K_E has passed: l ∝ e^{−rt},
    r = (F_s/K_E)/(τ + c/K_E) + O((c/(K_E τ))²) ≈ (F_s/K_E)/τ. (The issue's "(F_s/K_E)/τ" is this
    rate to first order in c/(K_E τ); segments with other K_E or F_s decay at their own r.)

standard-linear-solid
    K_E keeps its rest spacing Δq; a Maxwell arm in parallel, of modulus K_M and tension
    K_M (l − Δq_M)/Δq (strain measured on Δq, so the arm is linear in l), has its own rest length
    Δq_M, dΔq_M/dt = (l − Δq_M)/τ (``state.dq_arm``). A standard linear (Zener) solid: under a
    strain ε held from t = 0 the tension relaxes, T(t) = K_E ε + K_M ε e^{−t/τ}; under a tension
    T held from t = 0 the strain creeps,

        ε(t) = T/K_E − T K_M/(K_E (K_E + K_M)) e^{−t/τ_c},      τ_c = τ (K_E + K_M)/K_E,

    from T/(K_E + K_M) to T/K_E (:mod:`femfib.reference.remodelling` has both, ξ included).

Time integration: over a step h each law is integrated exactly with the length held at its value
at the step's new positions, Δq ← l + (Δq − l) e^{−h/τ}. This is explicit (the positions were
moved with the previous rest lengths, so the coupling lags one step, first order like the position
update itself) and stable and positive whatever h/τ: the new rest length lies between the old one
and the present length. It is exact for a held length.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from femfib.fibers.state import FiberState, segment_lengths

__all__ = ["RHEOLOGIES", "rheology", "relax_towards", "advance_rheology"]

#: name -> law (state, h) -> {state field: new per-segment array}
RHEOLOGIES: dict[str, Callable[[FiberState, float], dict]] = {}


def rheology(name: str):
    """Register a rheology law under `name` (the value of ``fiber.rheology``)."""

    def add(law):
        RHEOLOGIES[name] = law
        return law

    return add


def relax_towards(rest: np.ndarray, length: np.ndarray, h: float, tau: float) -> np.ndarray:
    """The exact solution of d(rest)/dt = (length − rest)/τ after h, the length held: l + (rest − l) e^{−h/τ}."""
    return length + (rest - length) * math.exp(-h / tau)


@rheology("kelvin-voigt")
def kelvin_voigt(state: FiberState, h: float) -> dict:
    """The paper's fiber: the rest spacings stay."""
    return {}


def _turnover(state: FiberState, h: float, rest: str) -> dict:
    """The rest lengths `rest` (a state field) after h of d(rest)/dt = (|ΔX| − rest)/τ."""
    if state.n_segments == 0:
        return {}
    length = segment_lengths(state.X, state.closed)
    return {rest: relax_towards(getattr(state, rest), length, h, state.params.turnover)}


@rheology("maxwell")
def maxwell(state: FiberState, h: float) -> dict:
    """Turnover of the rest spacings: dΔq/dt = (|ΔX| − Δq)/τ."""
    return _turnover(state, h, "dq")


@rheology("standard-linear-solid")
def standard_linear_solid(state: FiberState, h: float) -> dict:
    """Turnover of the Maxwell arm's rest lengths: dΔq_M/dt = (|ΔX| − Δq_M)/τ; Δq stays."""
    return _turnover(state, h, "dq_arm")


def advance_rheology(state: FiberState, h: float) -> dict:
    """The new rest lengths of the fiber's rheology after a step h (see the module docstring)."""
    return RHEOLOGIES[state.params.law](state, h)
