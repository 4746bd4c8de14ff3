"""Stress fibers: state (nodes, rest spacings, adhesions, ablation) and discrete force laws.

Pure functions on arrays; the time loop and the network couplings are built on top of them.
Holds: :mod:`~femfib.fibers.state`, :mod:`~femfib.fibers.forces` (one function per force law),
:mod:`~femfib.fibers.assembly` (all live fibers at once on sparsity patterns built once), the slip
law and hydrodynamic radius (:mod:`~femfib.fibers.slip`), the analytic drag of an immersed disk
(:mod:`~femfib.fibers.drag`), and remodelling (:mod:`~femfib.fibers.remodel`, one step of
:mod:`~femfib.fibers.rheology`, :mod:`~femfib.fibers.reinforcement` and :mod:`~femfib.fibers.bonds`).

May import: :mod:`femfib.scene` and the small shared helpers of :mod:`femfib.network`'s package
module (the index dtype of sparse patterns).
"""

from femfib.fibers import forces as _forces
from femfib.fibers import state as _state
from femfib.fibers.assembly import FiberSet
from femfib.fibers.bonds import bond_forces
from femfib.fibers.forces import (
    adhesion_energy,
    adhesion_force,
    adhesion_stiffness,
    arm_energy,
    arm_force,
    bending_energy,
    bending_force,
    bending_stiffness,
    dashpot,
    dashpot_coefficient,
    dashpot_matrix,
    elastic_energy,
    elastic_force,
    myosin_force,
    myosin_stall_energy,
    myosin_stall_force,
    myosin_velocity_force,
    position_energy,
    position_force_jacobian,
    position_forces,
    segment_constants,
    segment_dashpot,
    segment_jacobian_blocks,
    segments,
    tension,
    total_forces,
    velocity_dependent,
    velocity_forces,
    viscous_force,
)
from femfib.fibers.reinforcement import load_per_factor, segment_tension
from femfib.fibers.remodel import evolve
from femfib.fibers.rheology import RHEOLOGIES
from femfib.fibers.state import (
    SEGMENT_ARRAYS,
    SEGMENT_CONSTANTS,
    FiberState,
    ablate,
    dimension,
    dof_slices,
    initial_state,
    length,
    node_spacing,
    resample_polyline,
    segment_lengths,
    split_nodes,
    stack_positions,
    velocity_slices,
    with_arrays,
    with_positions,
)

__all__ = list(_state.__all__) + list(_forces.__all__)
__all__ += ["FiberSet", "evolve", "RHEOLOGIES", "bond_forces", "load_per_factor", "segment_tension"]
