"""Numbers the loop and the series read off a state: speeds of the network and the fibers."""

from __future__ import annotations

import numpy as np

from femfib import fibers as fib
from femfib.model import Model
from femfib.stepping.stepper import State


def max_speed(model: Model, state: State) -> float:
    if model.network is not None:
        return model.network.max_speed(state.u)
    if not state.U:
        return 0.0
    return float(max(np.linalg.norm(U, axis=1).max() for U in state.U))


#: the network speed series excludes velocity unknowns closer than this many local grid or mesh
#: spacings to a fiber: next to a point load the velocity at a node depends on where the node sits
#: (on FEM it jumps from frame to frame), so the maximum over all nodes says little there
FIBER_EXCLUSION = 4.0


def network_speed(model: Model, state: State, speeds=None) -> float:
    """Largest network speed farther than FIBER_EXCLUSION local spacings from every fiber (the
    network's own flow, a smooth series on FEM as on FD); max_speed when there are no fibers.
    ``speeds``: the network's ``node_speeds(state.u)`` when the caller has them already."""
    net = model.network
    if net is None:
        return np.nan
    if not state.fibers:
        return net.max_speed(state.u)
    X = np.vstack([f.X for f in state.fibers])
    h = float(net.spacing_near(X)) if hasattr(net, "spacing_near") else float(net.spacing)
    d = FIBER_EXCLUSION * h
    # the fibers as points no farther apart than d/2, so that "within d of a node" covers segments
    pts = [X]
    for f in state.fibers:
        i, j, D = fib.segments(f.X, f.closed)
        L = np.linalg.norm(D, axis=1)
        k = np.maximum(1, np.ceil(2 * L / d).astype(int))
        for s in range(1, int(k.max())):
            sel = k > s
            pts.append(f.X[i[sel]] + (s / k[sel])[:, None] * D[sel])
    pts = np.vstack(pts)
    xy, speed = net.node_speeds(state.u) if speeds is None else speeds
    if hasattr(net, "near"):  # FD: index arithmetic on the grid
        return fastest_where(speed, lambda top: ~net.near(pts, d, top))
    return fastest_away(xy, speed, pts, d)


def fastest_where(speed: np.ndarray, far) -> float:
    """The largest of `speed` over the unknowns for which ``far(indices)`` is true, NaN when there
    is none. The fastest unknowns are looked at first, in blocks that grow fourfold until one holds
    a far unknown: any unknown outside the block is slower than all in it, so the answer is the
    maximum over all far unknowns, exactly."""
    n = len(speed)
    if n == 0:
        return np.nan
    k = min(n, 256)
    while True:
        top = np.argpartition(speed, n - k)[n - k :] if k < n else np.arange(n)
        hit = far(top)
        if hit.any():
            return float(speed[top[hit]].max())
        if k == n:
            return np.nan
        k = min(n, 4 * k)


def fastest_away(xy: np.ndarray, speed: np.ndarray, points: np.ndarray, d: float) -> float:
    """The largest of `speed` over the unknowns at `xy` farther than d from every one of `points`,
    NaN when there is none: :func:`fastest_where`, the distance to the nearest point read off a
    k-d tree of the points. (A ball around every point on a tree of the unknowns took 8–10 ms a
    frame on FEM P2 at mesh 0.0216; this takes under 1 ms; on FD the grid's ``near`` does the same
    by index arithmetic, 0.6 → 0.1 ms a row on Fig 5's FD 101².)"""
    from scipy.spatial import cKDTree

    tree = cKDTree(points)
    return fastest_where(speed, lambda top: tree.query(xy[top])[0] > d)


def fiber_speed(state: State) -> float:
    """Largest fiber node speed |U|."""
    if not state.U:
        return np.nan
    return float(max(np.linalg.norm(U, axis=1).max() if len(U) else 0.0 for U in state.U))
