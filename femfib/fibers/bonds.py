"""Adhesion bonds that let go (``adhesion.rupture_force``) and reform (``adhesion.rebinding_rate``).

Each adhered node j has a bond of occupancy b_j (1 as the scene makes it, ``state.bonds``) pulling
it towards its target Z_j with the force F_j = −b_j k_adh s_j (X_j − Z_j) (s_j = 1/Δq_j along the
length, 1 otherwise; :func:`femfib.fibers.forces.adhesion_force`).

Rupture: a bond whose force exceeds the rupture force, |F_j| > F_r, breaks at once (b_j = 0).

Rebinding: a deterministic expected-value law. A node stands for a patch of many molecular bonds;
a broken patch rebinds at the rate k_on, so that the expected fraction bound a time t after it
broke is 1 − e^{−k_on t}, each new bond anchored where the node is when it forms:

    db/dt = k_on (1 − b),     d(b Z)/dt = k_on (1 − b) X.

So the target is the occupancy-weighted mean of the positions where the bond's parts formed, and a
bond reformed at a node at rest pulls on nothing. A step h integrates it with X held at the step's
new positions: b ← 1 − (1 − b) e^{−k_on h}, Z ← (b_old Z + (b − b_old) X)/b. Deterministic rather
than a seeded random draw per bond: a run is a function of its scene alone (restarts, rejected
adaptive steps and tests are exact), and it is the mean of the random law over the patch. A bond
that broke in a step starts rebinding in the next.

The peeling of a cut fiber (:mod:`femfib.reference.remodelling`): a straight fiber at rest length
with tension T_0 (= F_s at rest), adhered at every node (spring κ = k_adh/Δq each), cut: the free
end's bond carries F_0 = T_0 k_adh/(k_adh + K_E (1 − r)), r = 1 + a/2 − √(a + a²/4), a = k_adh/K_E,
the most of any bond (bond j carries F_0 rʲ). Below F_0 no bond breaks; above it the end's bond
breaks, the next node becomes the free end with the same load, and the front runs the fiber.
"""

from __future__ import annotations

import math

import numpy as np

from femfib.fibers.forces import adhesion_dq, adhesion_scale
from femfib.fibers.state import FiberState

__all__ = ["bond_forces", "rupture_and_rebind"]


def bond_forces(state: FiberState) -> np.ndarray:
    """|F_j| of each adhesion bond (k_adh b_j s_j |X_j − Z_j|), one per adhered node."""
    if not state.adhesion_nodes:
        return np.zeros(0)
    nodes = np.asarray(state.adhesion_nodes, dtype=int)
    s = adhesion_scale(state.n, nodes, adhesion_dq(state), state.closed)
    stretch = np.linalg.norm(state.X[nodes] - state.Z, axis=1)
    return state.adhesion_k * state.bonds * s * stretch


def rupture_and_rebind(state: FiberState, h: float) -> dict:
    """The bonds' occupancies (and targets, where they rebind) after a step h (module docstring)."""
    a = state.params.adhesion
    if not state.adhesion_nodes:
        return {}
    b_old = state.bonds
    breaks = (b_old > 0) & (bond_forces(state) > a.rupture_force)
    b = np.where(breaks, 0.0, b_old)
    out = {}
    if a.rebinding_rate is not None:
        rebinds = ~breaks & (b_old < 1.0)
        if np.any(rebinds):
            nodes = np.asarray(state.adhesion_nodes, dtype=int)
            b_new = np.where(rebinds, 1.0 - (1.0 - b_old) * math.exp(-a.rebinding_rate * h), b)
            anchored = b_old[:, None] * state.Z + (b_new - b_old)[:, None] * state.X[nodes]
            out["Z"] = np.where(rebinds[:, None], anchored / np.where(b_new > 0, b_new, 1.0)[:, None], state.Z)
            b = b_new
    if np.any(b != b_old):
        out["bonds"] = b
    return out
