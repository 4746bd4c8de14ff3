"""An exact solution of bound-myosin transport in a linear flow (2D or 3D), for order tests.

In the velocity u(x) = A (x − c) the characteristics are x(t) = c + e^{At} (x₀ − c), and
∂m/∂t + div(u m) = 0 has the solution

    m(x, t) = e^{−tr(A) t} m₀(c + e^{−At} (x − c)).

A = [[−κ, −ω], [ω, −κ]] (3D: with −κ on z as well) rotates and compacts: m grows as e^{dκt} on a
support shrinking by e^{−κt}, the div u term and the rotation both exercised. u is linear, so the
P1 and P2 velocity spaces hold it exactly. m₀ is a C³ bump of compact support, kept away from the
boundary (the inflow there carries m = 0, as the scheme's boundary condition says).
"""

import numpy as np
import scipy.linalg as sla


def flow_matrix(dim: int, kappa: float, omega: float) -> np.ndarray:
    A = -kappa * np.eye(dim)
    A[0, 1], A[1, 0] = -omega, omega
    return A


def velocity(A, c):
    """u(x) = A (x − c) on coordinates x of shape (dim, ...)."""

    def u(*x):
        d = np.array([xi - ci for xi, ci in zip(x, c)])
        return np.einsum("ij,j...->i...", A, d)

    return u


def bump(centre, width):
    """cos⁴(π r / 2w) for r < w (a C³ bump of compact support)."""

    def m0(*x):
        r = np.sqrt(sum((xi - ci) ** 2 for xi, ci in zip(x, centre)))
        return np.where(r < width, np.cos(np.pi * np.minimum(r, width) / (2 * width)) ** 4, 0.0)

    return m0


def exact(A, c, m0, t):
    """m(x, t) for the linear flow u = A (x − c) from m₀."""
    back = sla.expm(-A * t)
    growth = np.exp(-np.trace(A) * t)

    def m(*x):
        d = np.array([xi - ci for xi, ci in zip(x, c)])
        x0 = np.einsum("ij,j...->i...", back, d)
        return growth * m0(*[x0[i] + c[i] for i in range(len(c))])

    return m
