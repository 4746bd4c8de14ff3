"""The slip law under its old spelling: ``femfib.slip`` is :mod:`femfib.fibers.slip`.

Kept so that scripts written against femfib 0.1 (``femfib.slip.sphere_drag_3d``, the contract in
DESIGN.md) keep working; new code imports :mod:`femfib.fibers.slip`.
"""

from femfib.fibers.slip import *  # noqa: F403
from femfib.fibers.slip import __all__  # noqa: F401
