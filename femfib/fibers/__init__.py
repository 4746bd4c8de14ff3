"""Stress fibers: state (nodes, rest spacings, adhesions, ablation) and discrete force laws.

Pure functions on arrays; the time loop and the network couplings are built on top of them.
See :mod:`femfib.fibers.state` and :mod:`femfib.fibers.forces`.
"""

from femfib.fibers.state import (  # noqa: F401
    FiberState, initial_state, with_positions, length, segment_lengths, node_spacing, ablate,
    resample_polyline, velocity_slices, dof_slices, stack_positions, split_nodes,
)
from femfib.fibers.forces import (  # noqa: F401
    segments, tension, elastic_force, elastic_energy, bending_force, bending_energy,
    bending_stiffness, myosin_stall_force, myosin_stall_energy, dashpot_matrix, viscous_force,
    myosin_velocity_force, myosin_force, adhesion_force, adhesion_energy, position_forces,
    position_energy, position_force_jacobian, velocity_dependent, dashpot_coefficient, dashpot,
    velocity_forces, total_forces,
)

from femfib.fibers.assembly import FiberSet  # noqa: F401
from femfib.fibers import state as _state, forces as _forces

__all__ = list(_state.__all__) + list(_forces.__all__) + ["FiberSet"]
