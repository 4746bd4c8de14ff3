"""Independent references the discretisations are validated against (analytic or 1D solutions).

Holds: :mod:`~femfib.reference.radial` (the radially symmetric flow of a myosin spot on a disk or
ball). The analytic drag laws of an immersed disk are in :mod:`femfib.fibers.drag`.

May import: nothing of femfib (a reference must not share code with what it checks).
"""
