"""Manufactured solutions of the force balance with the no-stress boundary on the unit square.

The velocity below has zero shear stress on every edge; the myosin field m is built (by a Coons
patch of edge values) so that the normal stresses vanish too, hence σ·n = 0 holds exactly and
no boundary traction term is needed. The body force is f = ζu − div σ, evaluated by
fourth-order central differences of the exact stress (step 1e-3: error ≈ 1e-9).
"""

import numpy as np

pi = np.pi


def velocity(x, y):
    u = np.sin(pi * x) * np.cos(pi * y) + 0.5 * np.sin(pi * x) ** 2 * (np.cos(pi * y) + np.cos(2 * pi * y))
    v = np.cos(pi * x) * np.sin(pi * y) + np.sin(pi * y) ** 2 * (0.4 * np.cos(pi * x) + 0.3 * np.cos(2 * pi * x))
    return u, v


def _d(f, x, y, axis, h=1e-3):
    e = (h, 0.0) if axis == 0 else (0.0, h)
    g = lambda s: f(x + s * e[0], y + s * e[1])
    return (-g(2) + 8 * g(1) - 8 * g(-1) + g(-2)) / (12 * h)


def _ux(x, y):
    return _d(lambda a, b: velocity(a, b)[0], x, y, 0)


def _vy(x, y):
    return _d(lambda a, b: velocity(a, b)[1], x, y, 1)


def _edge_coons(x, y):
    """E with E = u_x on x = 0, 1 and E = v_y on y = 0, 1 (compatible at the corners)."""
    z, o = np.zeros_like(x), np.ones_like(x)
    left, right = _ux(z, y), _ux(o, y)
    bottom, top = _vy(x, z), _vy(x, o)
    c00, c10, c01, c11 = (
        _ux(np.array(0.0), np.array(0.0)),
        _ux(np.array(1.0), np.array(0.0)),
        _ux(np.array(0.0), np.array(1.0)),
        _ux(np.array(1.0), np.array(1.0)),
    )
    return (
        (1 - x) * left
        + x * right
        + (1 - y) * bottom
        + y * top
        - ((1 - x) * (1 - y) * c00 + x * (1 - y) * c10 + (1 - x) * y * c01 + x * y * c11)
    )


def myosin(x, y, mu, lam):
    div = _ux(x, y) + _vy(x, y)
    return -(lam - 2 * mu / 3) * div - 2 * mu * _edge_coons(x, y)


def stress(x, y, mu, lam):
    m = myosin(x, y, mu, lam)
    ux, vy = _ux(x, y), _vy(x, y)
    uy = _d(lambda a, b: velocity(a, b)[0], x, y, 1)
    vx = _d(lambda a, b: velocity(a, b)[1], x, y, 0)
    p = m + (lam - 2 * mu / 3) * (ux + vy)
    return p + 2 * mu * ux, mu * (uy + vx), p + 2 * mu * vy


def body_force(x, y, mu, lam, zeta):
    """f = ζ u − div σ, so that div σ + f = ζ u."""
    sxx = lambda a, b: stress(a, b, mu, lam)[0]
    sxy = lambda a, b: stress(a, b, mu, lam)[1]
    syy = lambda a, b: stress(a, b, mu, lam)[2]
    u, v = velocity(x, y)
    fx = zeta * u - (_d(sxx, x, y, 0) + _d(sxy, x, y, 1))
    fy = zeta * v - (_d(sxy, x, y, 0) + _d(syy, x, y, 1))
    return fx, fy
