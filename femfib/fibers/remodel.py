"""Remodelling: everything of a fiber that evolves besides its nodes, advanced once per time step.

:func:`evolve` is the one function the time loop calls, right after it moves the nodes: a pure
function of the fiber's state (at its new positions) and the step h, returning the new state with

- its rest lengths after its rheology (:mod:`femfib.fibers.rheology`: turnover of Δq for a Maxwell
  fiber, of the arm's Δq_M for a standard linear solid),
- its reinforcement factors (:mod:`femfib.fibers.reinforcement`),
- its adhesion bonds after rupture and rebinding (:mod:`femfib.fibers.bonds`),

each law evaluated on the state it is given (explicit, so the order of the three does not matter).
A fiber that remodels in no way comes back as the very same object.
"""

from __future__ import annotations

from femfib.fibers.bonds import rupture_and_rebind
from femfib.fibers.reinforcement import reinforce
from femfib.fibers.rheology import advance_rheology
from femfib.fibers.state import FiberState, with_arrays

__all__ = ["evolve"]


def evolve(state: FiberState, h: float) -> FiberState:
    """The fiber after a step h of its remodelling laws (module docstring); `state` unchanged."""
    p = state.params
    if not p.remodels:
        return state
    changes = advance_rheology(state, h)
    if p.reinforcement is not None:
        changes.update(reinforce(state, h))
    if p.adhesion is not None and p.adhesion.breaks:
        changes.update(rupture_and_rebind(state, h))
    return with_arrays(state, **changes) if changes else state
