"""A manufactured solution of the 3D force balance (tests/test_fem3d.py).

u = (sin p, cos q, sin r), p = a·x, q = b·x, r = c·x (plane waves), m = x² + sin y + x z;
f = ζu − div σ(u, m) from the exact Hessians, and the traction g = σ(u, m)·n is added on the
boundary with the discrete normal, so the discrete problem on the polyhedral mesh has u as its
exact solution.
"""

import numpy as np

A = np.array([[2.0, 1.0, -1.0], [1.0, -3.0, 1.0], [1.0, 1.0, 2.0]])  # wave vectors of u1, u2, u3


def _phases(x, y, z):
    return [A[i, 0] * x + A[i, 1] * y + A[i, 2] * z for i in range(3)]


def velocity(x, y, z):
    p, q, r = _phases(x, y, z)
    return np.array([np.sin(p), np.cos(q), np.sin(r)])


def gradient(x, y, z):
    """g[i, j] = ∂u_i/∂x_j."""
    p, q, r = _phases(x, y, z)
    amp = [np.cos(p), -np.sin(q), np.cos(r)]
    return np.array([[amp[i] * A[i, j] for j in range(3)] for i in range(3)])


def hessian(x, y, z):
    """H[i, j, k] = ∂²u_i/∂x_j∂x_k."""
    p, q, r = _phases(x, y, z)
    amp = [-np.sin(p), -np.cos(q), -np.sin(r)]
    return np.array([[[amp[i] * A[i, j] * A[i, k] for k in range(3)] for j in range(3)] for i in range(3)])


def myosin(x, y, z):
    return x**2 + np.sin(y) + x * z


def myosin_gradient(x, y, z):
    return np.array([2 * x + z, np.cos(y), x + 0 * y])


def stress(x, y, z, mu, lam):
    g = gradient(x, y, z)
    d = g[0, 0] + g[1, 1] + g[2, 2]
    s = mu * (g + g.transpose(1, 0, *range(2, g.ndim)))
    for i in range(3):
        s[i, i] = s[i, i] + myosin(x, y, z) + (lam - 2 * mu / 3) * d
    return s


def body_force(mu, lam, zeta):
    """f(x, y, z) = ζu − div σ."""

    def f(x, y, z):
        H = hessian(x, y, z)
        grad_div = np.array([sum(H[l, l, i] for l in range(3)) for i in range(3)])
        lap = np.array([H[i, 0, 0] + H[i, 1, 1] + H[i, 2, 2] for i in range(3)])
        div_sigma = myosin_gradient(x, y, z) + (lam - 2 * mu / 3) * grad_div + mu * (lap + grad_div)
        return zeta * velocity(x, y, z) - div_sigma

    return f


def traction(mu, lam):
    """g(x, y, z, n) = σ n."""

    def g(x, y, z, n):
        s = stress(x, y, z, mu, lam)
        return np.array([sum(s[i, j] * n[j] for j in range(3)) for i in range(3)])

    return g
