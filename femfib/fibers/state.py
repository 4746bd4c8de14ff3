"""Fiber state: the Lagrangian nodes of one stress fiber, its rest spacings and its adhesions.

A :class:`FiberState` is immutable; the time loop makes a new one each step with
:func:`with_positions`. The physical constants (KE, KB, xi, Fs, v0, drag, ...) are read from
``state.params`` (the scene's :class:`femfib.scene.Fiber`); the geometry (nodes, rest spacings,
open/closed) and the adhesions (nodes, targets, stiffness) live in the state itself, because an
ablation changes them while the constants stay. ``state.params.n_points`` and
``state.params.adhesion`` describe the fiber *as the scene gave it*, not a piece of it.

Conventions: X has shape (N, 2), or (N, 3) in a 3D scene; an open fiber has N − 1 segments, a closed loop N (segment k
joins nodes k and k + 1 mod N); ``dq[k]`` is the rest length of segment k ("Δq_{k+1/2}").

The constants that may vary along the fiber (K_E, K_B, ξ, F_s, v0 and the Maxwell arm's K_M) are
held per segment in the state too (``state.KE`` ...), filled from the scene's numbers or lists, so
that each piece of a cut keeps its own segments' values. What evolves besides the nodes — the rest
spacings (turnover), the Maxwell arm's rest lengths ``dq_arm``, the reinforcement factor ``factor``
of each segment and the occupancy ``bonds`` of each adhesion — are arrays of the state as well
(:mod:`femfib.fibers.remodel` advances them); every field is an array, a number, a bool or a tuple.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from femfib.scene.data import Fiber

#: the per-segment constants of a fiber, as the scene names them
SEGMENT_CONSTANTS = ("KE", "KB", "xi", "Fs", "v0", "KM")

__all__ = [
    "FiberState",
    "initial_state",
    "with_positions",
    "with_arrays",
    "length",
    "segment_lengths",
    "node_spacing",
    "ablate",
    "resample_polyline",
    "velocity_slices",
    "dof_slices",
    "stack_positions",
    "split_nodes",
    "dimension",
    "SEGMENT_CONSTANTS",
    "SEGMENT_ARRAYS",
]


def _frozen(a, shape_tail=None, dtype=float) -> np.ndarray:
    arr = np.array(a, dtype=dtype, copy=True)
    if shape_tail is not None and arr.size == 0:
        arr = arr.reshape((0,) + shape_tail)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class FiberState:
    """One fiber at one time.

    name                  the fiber's name (``<name>.0`` / ``<name>.1`` after an ablation)
    X                     (N, 2) node positions
    dq                    (N − 1,) rest spacings, (N,) for a closed loop
    params                the scene's Fiber (constants KE, KB, xi, Fs, v0, drag, motion, ...)
    adhesion_nodes        indices of the adhered nodes (into X)
    Z                     (k, 2) adhesion targets, one row per adhered node
    adhesion_k            adhesion spring constant k_adh
    adhesion_along_length True when the adhesion runs along the whole fiber (scene nodes = "all"):
                          the force is then divided by the rest spacing at the node
    closed                True for a closed loop
    KE, KB, xi, Fs, v0    (M,) the constants of each of the M segments (None: params' numbers or lists)
    KM                    (M,) the Maxwell arm's modulus (standard-linear-solid; None: params.KM or 0)
    dq_arm                (M,) the Maxwell arm's rest lengths (None: dq; used only where KM > 0)
    factor                (M,) the reinforcement factor φ of each segment (None: 1)
    bonds                 (k,) the occupancy of each adhesion bond, 1 bound and 0 broken (None: 1)
    """

    name: str
    X: np.ndarray
    dq: np.ndarray
    params: Fiber
    adhesion_nodes: tuple[int, ...] = ()
    Z: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 2)))
    adhesion_k: float = 0.0
    adhesion_along_length: bool = False
    closed: bool = False
    KE: np.ndarray | None = None
    KB: np.ndarray | None = None
    xi: np.ndarray | None = None
    Fs: np.ndarray | None = None
    v0: np.ndarray | None = None
    KM: np.ndarray | None = None
    dq_arm: np.ndarray | None = None
    factor: np.ndarray | None = None
    bonds: np.ndarray | None = None

    def __post_init__(self):
        X = _frozen(self.X, (2,))
        dq = _frozen(self.dq, ())
        if X.ndim != 2 or X.shape[1] not in (2, 3) or X.shape[0] < 1:
            raise ValueError(f"fiber '{self.name}': X must have shape (N, 2) or (N, 3), got {X.shape}")
        Z = _frozen(self.Z, (X.shape[1],))
        if Z.size == 0:  # no adhesion: the (0, 2) default fits a fiber of any dimension
            Z = _frozen(np.zeros((0, X.shape[1])))
        n = X.shape[0]
        n_seg = n if self.closed else n - 1
        if dq.shape != (n_seg,):
            raise ValueError(
                f"fiber '{self.name}': dq must have shape ({n_seg},) for "
                f"{'a closed' if self.closed else 'an open'} fiber of {n} nodes, got {dq.shape}"
            )
        if np.any(dq <= 0):
            raise ValueError(f"fiber '{self.name}': rest spacings must be > 0")
        nodes = tuple(int(i) for i in self.adhesion_nodes)
        if any(not 0 <= i < n for i in nodes):
            raise ValueError(f"fiber '{self.name}': adhesion node outside 0..{n - 1}: {nodes}")
        if Z.shape != (len(nodes), X.shape[1]):
            raise ValueError(f"fiber '{self.name}': Z must have shape ({len(nodes)}, {X.shape[1]}), got {Z.shape}")
        for key in SEGMENT_CONSTANTS:
            given = getattr(self, key)
            if given is None:  # the scene's number (for however many segments this state has) or list
                given = getattr(self.params, key)
                given = np.full(n_seg, 0.0 if given is None else float(given)) if np.ndim(given) == 0 else given
            values = _frozen(given, ())
            if values.shape != (n_seg,):
                raise ValueError(
                    f"fiber '{self.name}': {key} must have one value per segment ({n_seg}), got {values.shape}"
                )
            object.__setattr__(self, key, values)
        for key, fill in (("dq_arm", dq), ("factor", np.ones(n_seg))):
            values = _frozen(fill if getattr(self, key) is None else getattr(self, key), ())
            if values.shape != (n_seg,):
                raise ValueError(f"fiber '{self.name}': {key} must have shape ({n_seg},), got {values.shape}")
            object.__setattr__(self, key, values)
        bonds = _frozen(np.ones(len(nodes)) if self.bonds is None else self.bonds, ())
        if bonds.shape != (len(nodes),):
            raise ValueError(
                f"fiber '{self.name}': bonds must have one entry per adhered node ({len(nodes)}), got {bonds.shape}"
            )
        object.__setattr__(self, "bonds", bonds)
        object.__setattr__(self, "X", X)
        object.__setattr__(self, "dq", dq)
        object.__setattr__(self, "Z", Z)
        object.__setattr__(self, "adhesion_nodes", nodes)
        object.__setattr__(self, "adhesion_k", float(self.adhesion_k))
        object.__setattr__(self, "adhesion_along_length", bool(self.adhesion_along_length))
        object.__setattr__(self, "closed", bool(self.closed))

    @property
    def n(self) -> int:
        """Number of nodes N."""
        return self.X.shape[0]

    @property
    def has_adhesion(self) -> bool:
        return len(self.adhesion_nodes) > 0 and self.adhesion_k > 0

    @property
    def n_segments(self) -> int:
        """M: N − 1 for an open fiber, N for a closed loop."""
        return self.dq.size

    @property
    def bond_count(self) -> float:
        """The number of adhesion bonds holding (fractional while broken bonds rebind)."""
        return float(self.bonds.sum())

    @property
    def rest_length(self) -> float:
        return float(self.dq.sum())

    def __repr__(self) -> str:
        kind = "closed" if self.closed else "open"
        return (
            f"FiberState({self.name!r}, {kind}, N={self.n}, length={length(self):.6g}, "
            f"rest_length={self.rest_length:.6g}, adhesions={len(self.adhesion_nodes)})"
        )


# ----------------------------------------------------------------------------- geometry


def resample_polyline(points, n: int, closed: bool = False) -> np.ndarray:
    """n points equally spaced in arc length along the polyline `points` (shape (m, 2)).

    Open: the first and last points are kept. Closed: the polyline is closed back to its first
    point and the n nodes are spaced by L/n, starting at the first point.
    """
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[1] not in (2, 3) or P.shape[0] < 2:
        raise ValueError(f"points must have shape (m >= 2, 2) or (m >= 2, 3), got {P.shape}")
    if closed:
        P = np.vstack([P, P[:1]])
    seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 0])  # drop repeated points
    P, seg = P[keep], seg[seg > 0]
    if seg.size == 0:
        raise ValueError("the polyline has zero length")
    s = np.concatenate([[0.0], np.cumsum(seg)])
    L = s[-1]
    t = np.linspace(0.0, L, n, endpoint=not closed)
    return np.column_stack([np.interp(t, s, P[:, c]) for c in range(P.shape[1])])


def segment_lengths(X: np.ndarray, closed: bool = False) -> np.ndarray:
    """|X_{k+1} − X_k| for each segment (closed: including the one from the last node to the first)."""
    X = np.asarray(X, dtype=float)
    D = (np.roll(X, -1, axis=0) - X) if closed else np.diff(X, axis=0)
    return np.linalg.norm(D, axis=1)


def length(state: FiberState) -> float:
    """Current polyline length of the fiber (a closed loop includes its closing segment)."""
    return float(segment_lengths(state.X, state.closed).sum())


def node_spacing(dq: np.ndarray, closed: bool = False) -> np.ndarray:
    """Rest spacing attributed to each node: the mean of its adjacent rest spacings (an end node of
    an open fiber has one adjacent spacing and takes it). Shape (N,)."""
    dq = np.asarray(dq, dtype=float)
    if closed:
        return 0.5 * (dq + np.roll(dq, 1))
    if dq.size == 0:
        return np.ones(1)  # a single node: no spacing; use 1 (no division)
    out = np.empty(dq.size + 1)
    out[0], out[-1] = dq[0], dq[-1]
    out[1:-1] = 0.5 * (dq[:-1] + dq[1:])
    return out


def initial_state(fiber: Fiber) -> FiberState:
    """The fiber at t = 0: `fiber.points` resampled to `fiber.n_points` nodes equally spaced in arc
    length (a closed loop if `fiber.closed`); rest spacings rest_length/(N − 1) (closed:
    rest_length/N) with rest_length defaulting to the length of the resampled node polyline (so a
    fiber given without rest_length starts at rest); adhesion targets = the initial positions of
    the adhered nodes."""
    n = fiber.n_points
    X = resample_polyline(fiber.points, n, fiber.closed)
    n_seg = n if fiber.closed else n - 1
    L0 = float(segment_lengths(X, fiber.closed).sum()) if fiber.rest_length is None else float(fiber.rest_length)
    dq = np.full(n_seg, L0 / n_seg)
    nodes: tuple[int, ...] = ()
    k, along = 0.0, False
    if fiber.adhesion is not None:
        nodes = tuple(sorted(set(fiber.adhesion.node_indices(n))))
        k = fiber.adhesion.k
        along = fiber.adhesion.nodes == "all"
    return FiberState(
        name=fiber.name,
        X=X,
        dq=dq,
        params=fiber,
        adhesion_nodes=nodes,
        Z=X[list(nodes)] if nodes else np.zeros((0, X.shape[1])),
        adhesion_k=k,
        adhesion_along_length=along,
        closed=fiber.closed,
    )


def with_positions(state: FiberState, X) -> FiberState:
    """A copy of `state` with node positions X (same shape); everything else kept."""
    X = np.asarray(X, dtype=float)
    if X.shape != state.X.shape:
        raise ValueError(f"fiber '{state.name}': new positions have shape {X.shape}, expected {state.X.shape}")
    # everything but X was validated when `state` was made: copy it as it is (dataclasses.replace
    # would check it all again, on every fiber at every step)
    new = object.__new__(type(state))
    new.__dict__.update(state.__dict__)
    object.__setattr__(new, "X", _frozen(X))
    return new


def with_arrays(state: FiberState, **arrays) -> FiberState:
    """A copy of `state` with some of its arrays replaced (rest spacings, the arm's rest lengths, the
    reinforcement factors, the bonds and their targets: what remodelling evolves), each of the
    shape it had; everything else kept."""
    new = object.__new__(type(state))
    new.__dict__.update(state.__dict__)
    for key, value in arrays.items():
        value = np.asarray(value, dtype=float)
        if value.shape != getattr(state, key).shape:
            raise ValueError(
                f"fiber '{state.name}': new {key} has shape {value.shape}, expected {getattr(state, key).shape}"
            )
        if key == "dq" and np.any(value <= 0):
            raise ValueError(f"fiber '{state.name}': rest spacings must be > 0")
        object.__setattr__(new, key, _frozen(value))
    return new


# ----------------------------------------------------------------------------- ablation


#: the per-segment arrays of a state, which a piece of a cut takes for its own segments
SEGMENT_ARRAYS = ("dq",) + SEGMENT_CONSTANTS + ("dq_arm", "factor")


def _piece(state: FiberState, name: str, node_map: np.ndarray, X, segments) -> FiberState:
    """A piece keeping the adhesions whose old node index maps into it (node_map[old] = new or −1)
    and the per-segment arrays of its segments (`segments`: their indices in the old fiber)."""
    keep = [(int(node_map[j]), z, b) for j, z, b in zip(state.adhesion_nodes, state.Z, state.bonds) if node_map[j] >= 0]
    nodes = tuple(j for j, _, _ in keep)
    Z = np.array([z for _, z, _ in keep]).reshape(-1, state.X.shape[1])
    params = state.params
    for change in ({"name": name, "closed": False}, {"name": name}):
        try:
            params = dataclasses.replace(params, **change)
            break
        except Exception:  # the scene's own checks refused it (a closed fiber's lists): try less
            pass
    return FiberState(
        name=name,
        X=X,
        params=params,
        adhesion_nodes=nodes,
        Z=Z,
        adhesion_k=state.adhesion_k,
        adhesion_along_length=state.adhesion_along_length,
        closed=False,
        bonds=np.array([b for _, _, b in keep], dtype=float),
        **{key: getattr(state, key)[segments] for key in SEGMENT_ARRAYS},
    )


def ablate(state: FiberState, after_node: int, remove: int = 0) -> tuple[FiberState, ...]:
    """Cut the fiber between nodes `after_node` and `after_node + 1` (0-based), removing `remove`
    more nodes after after_node with the cut (a gap of remove + 1 segments).

    Open fiber: returns two pieces ``(piece0, piece1)`` named ``<name>.0`` (nodes 0..after_node)
    and ``<name>.1`` (nodes after_node+1+remove..N−1), each with its own nodes, rest spacings and
    adhesions (indices remapped, the other piece's and the removed nodes' dropped). after_node must
    be in 0..N−2−remove; a piece may have a single node.
    Closed loop: the cut opens the loop, so it returns one piece ``(piece0,)`` named
    ``<name>.0``: an open fiber of the N − remove nodes left, rotated to start at node
    after_node+1+remove (mod N) and end at node after_node, keeping every rest spacing but those of
    the cut segments. after_node may be 0..N−1 (N−1 cuts the closing segment), remove ≤ N − 1.
    """
    n = state.n
    a, r = int(after_node), int(remove)
    if r < 0:
        raise ValueError(f"fiber '{state.name}': remove must be >= 0, got {remove}")
    if state.closed:
        if not 0 <= a <= n - 1:
            raise ValueError(f"fiber '{state.name}': after_node must be in 0..{n - 1}, got {after_node}")
        if r > n - 1:
            raise ValueError(f"fiber '{state.name}': at most {n - 1} nodes can be removed, got {remove}")
        shift = (a + 1 + r) % n
        X = np.roll(state.X, -shift, axis=0)[: n - r]
        segments = (np.arange(n - r - 1) + shift) % n  # the cut segments a -> a+1 -> ... -> a+1+r go
        node_map = (np.arange(n) - shift) % n
        node_map = np.where(node_map < n - r, node_map, -1)
        return (_piece(state, f"{state.name}.0", node_map, X, segments),)
    if not 0 <= a <= n - 2 - r:
        raise ValueError(
            f"fiber '{state.name}': after_node must be in 0..{n - 2 - r}"
            + (f" with remove = {r}" if r else "")
            + f", got {after_node}"
        )
    idx = np.arange(n)
    b = a + 1 + r  # the first node of the second piece
    map0 = np.where(idx <= a, idx, -1)
    map1 = np.where(idx >= b, idx - b, -1)
    p0 = _piece(state, f"{state.name}.0", map0, state.X[: a + 1], np.arange(a))
    p1 = _piece(state, f"{state.name}.1", map1, state.X[b:], np.arange(b, n - 1))
    return (p0, p1)


# ----------------------------------------------------------------------------- several fibers


def velocity_slices(states: Sequence[FiberState]) -> list[slice]:
    """Node slices of each fiber in the stacked (ΣN, 2) arrays of all fibers (see stack_positions)."""
    out, start = [], 0
    for s in states:
        out.append(slice(start, start + s.n))
        start += s.n
    return out


def dof_slices(states: Sequence[FiberState]) -> list[slice]:
    """Slices of each fiber in the stacked, raveled (dΣN,) vectors (x0, y0, [z0,] x1, y1, ...)."""
    d = dimension(states)
    return [slice(d * sl.start, d * sl.stop) for sl in velocity_slices(states)]


def dimension(states: Iterable[FiberState], default: int = 2) -> int:
    """The space dimension of the fibers' nodes (2 or 3); `default` when there are none."""
    for s in states:
        return s.X.shape[1]
    return default


def stack_positions(states: Iterable[FiberState]) -> np.ndarray:
    """All fibers' nodes stacked, shape (ΣN, 2), in the order given."""
    arrs = [s.X for s in states]
    return np.vstack(arrs) if arrs else np.zeros((0, 2))


def split_nodes(A, states: Sequence[FiberState]) -> list[np.ndarray]:
    """Split a stacked (ΣN, 2) array (or raveled (2ΣN,)) into one (N, 2) array per fiber."""
    A = np.asarray(A, dtype=float).reshape(-1, dimension(states))
    total = sum(s.n for s in states)
    if A.shape[0] != total:
        raise ValueError(f"expected {total} nodes in the stacked array, got {A.shape[0]}")
    return [A[sl] for sl in velocity_slices(states)]
