"""Independent references the discretisations are validated against (analytic or 1D solutions).

Holds: :mod:`~femfib.reference.radial` (the radially symmetric flow of a myosin spot on a disk or
ball) and :mod:`~femfib.reference.free_disk` (a radially symmetric spot on a free disk whose outline
moves with the network: bound myosin on a Lagrangian grid, free myosin by conservative finite volumes,
second order in space and time) and :mod:`~femfib.reference.ring` (a closed Kelvin–Voigt ring
contracting in a free disk: the line's mobility from I₁, K₁ and the ring's radius by an ODE). The
analytic drag laws of an immersed disk are in :mod:`femfib.fibers.drag`.

May import: nothing of femfib (a reference must not share code with what it checks).
"""

from femfib.reference.free_disk import FreeDiskSolution, free_disk, uniform_myosin_edge_speed
from femfib.reference.ring import line_mobility, ring_contraction

__all__ = ["free_disk", "FreeDiskSolution", "uniform_myosin_edge_speed", "line_mobility", "ring_contraction"]
