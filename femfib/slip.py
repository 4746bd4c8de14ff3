"""The paper's modified IBM (appendix "Modified IBM for 3D networks"), in 2D: U = P u + F/γ.

To be completed: the 2D drag law of a cylinder of radius a in the compressible, drag-screened
network, and γ from the true radius a and the discretisation's hydrodynamic radius r_h.
"""

from __future__ import annotations


def node_slip(fiber_state, network, solver) -> float:
    """1/γ for the nodes of a fiber whose motion law is "slip"."""
    raise NotImplementedError("the slip motion law is not implemented yet")
