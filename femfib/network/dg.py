"""The bound-myosin space: discontinuous elements on triangles and tetrahedra.

Bound myosin is advected by the network velocity with upwind fluxes on the facets, so it lives in
a discontinuous space: P0 (cell means, first order) or DG-P1. Both FEM networks (2D and 3D) and
their myosin transport build it from here.
"""

from __future__ import annotations

import skfem
from skfem import ElementTetP0, ElementTetP1, ElementTriP0, ElementTriP1

__all__ = ["dg_element", "dg_element_3d"]


def dg_element(order: int):
    """The bound-myosin space: P0 (order 0) or discontinuous P1 (order 1)."""
    if order == 0:
        return ElementTriP0()
    if order == 1:
        return skfem.ElementTriDG(ElementTriP1())
    raise ValueError(f"bound-myosin DG order must be 0 or 1, got {order}")


def dg_element_3d(order: int):
    """The bound-myosin space on tetrahedra: P0 (order 0) or discontinuous P1 (order 1)."""
    if order == 0:
        return ElementTetP0()
    if order == 1:
        return skfem.ElementTetDG(ElementTetP1())
    raise ValueError(f"bound-myosin DG order must be 0 or 1, got {order}")
