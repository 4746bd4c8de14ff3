"""Reinforcement of a stress fiber under tension (``fiber.reinforcement``).

Each segment carries a factor φ (1 as the fiber is made, ``state.factor``) that multiplies its
stall force alone (``scales = "stall-force"``: motors recruited onto the same filaments) or its
cross-section (``"cross-section"``: K_E, K_M, ξ and F_s together, a thicker bundle; K_B stays, its
scaling with the cross-section depends on how the filaments are coupled). With the segment's
tension at rest T = K_E φ_E (l/Δq − 1) + K_M φ_E (l − Δq_M)/Δq + F_s φ (φ_E = φ for the
cross-section, 1 for the stall force; the dashpot's share left out, so that the law needs positions
only) and its load per unit factor σ = T/φ,

    dφ/dt = φ · growth · (σ/σ* − 1)               where σ > σ* (the threshold),
    dφ/dt = φ · decay  · max(σ/σ* − 1, −1)        where σ < σ*,

clipped to [min_factor, max_factor]: the factor grows while each unit of it bears more than σ*,
and shrinks (the fiber disassembles) while it bears less, at most at the rate `decay` (a segment
under compression, σ ≤ 0, decays at that rate: with a reinforced stall force the elastic part of
σ = K_E ε/φ + F_s would otherwise drive φ to 0 in finite time once the motors let go of a
shortened piece).

Steady states (:mod:`femfib.reference.remodelling`):

- a held force F (T = F): σ = F/φ, so φ → F/σ*, exponentially, dφ/dt = growth (F/σ* − φ) from
  below, decay (F/σ* − φ) from above, for either choice of what scales;
- a held length (strain ε fixed), cross-section: σ = K_E ε + F_s does not depend on φ, so φ grows
  or decays exponentially, at growth (σ/σ* − 1) or decay (σ/σ* − 1), until a bound;
- a fiber between two adhesion springs k (ends held at distance L_t, rest length L_r): the tension
  T = k (L_t − L)/2 falls as the fiber shortens, and σ = σ* at
  cross-section  L* = L_r (1 + (σ* − F_s)/K_E),  φ* = k (L_t − L*)/(2σ*);
  stall-force    φ* = k (L_t − L_r)/2 / (σ* + k L_r (σ* − F_s)/(2 K_E)).

Time integration: φ ← φ exp(h g(σ)), g the bracket above at the step's new positions, clipped:
explicit, first order, and φ stays positive; exact where σ is held.
"""

from __future__ import annotations

import numpy as np

from femfib.fibers.forces import segment_constants
from femfib.fibers.state import FiberState, segment_lengths

__all__ = ["segment_tension", "load_per_factor", "reinforce"]


def segment_tension(state: FiberState) -> np.ndarray:
    """T of each segment at rest (no dashpot part): K_E (l/Δq − 1) + K_M (l − Δq_M)/Δq + F_s, as now scaled."""
    KE, KM, _, Fs, _ = segment_constants(state)
    length = segment_lengths(state.X, state.closed)
    return KE * (length / state.dq - 1.0) + KM * (length - state.dq_arm) / state.dq + Fs


def load_per_factor(state: FiberState) -> np.ndarray:
    """σ = T/φ of each segment: the tension each unit of the reinforcement factor bears."""
    return segment_tension(state) / state.factor


def reinforce(state: FiberState, h: float) -> dict:
    """The new factors φ after a step h (see the module docstring)."""
    r = state.params.reinforcement
    if state.n_segments == 0:
        return {}
    excess = load_per_factor(state) / r.threshold - 1.0
    rate = np.where(excess > 0, r.growth * excess, r.decay * np.maximum(excess, -1.0))
    phi = state.factor * np.exp(h * rate)
    if r.max_factor is not None or r.min_factor is not None:
        phi = np.clip(phi, r.min_factor, r.max_factor)
    return {"factor": phi}
