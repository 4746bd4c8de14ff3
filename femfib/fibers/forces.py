"""Discrete stress-fiber forces (paper, section 3 and appendix "Spatial discretization of fiber forces").

Every function returns the *force on each node* F_k (not a force density), shape (N, d), as
vectorised NumPy on arrays. Sign: F_k is the force the fiber exerts on the network at node k
(= the fiber's internal force), so a contractile fiber pulls its nodes together.

Conventions:
  X   (N, d) node positions;  U (N, d) node velocities; d = 2 (plane) or 3 (space curves: the
      same laws, bending by the discrete curvature vector C_k, blocks d × d, bending K ⊗ I_d)
  dq  rest spacings Δq_{k+1/2}: (N − 1,) for an open fiber, (N,) for a closed loop, where the
      extra segment joins node N − 1 back to node 0.
  closed  None (the default where dq is given) infers the topology from len(dq): N → closed,
      N − 1 → open. An explicit bool is checked against len(dq).
  τ_{k+1/2} = (X_{k+1} − X_k)/|X_{k+1} − X_k|, taken as 0 on a zero-length segment.
  Sparse matrices act on raveled vectors X.ravel() = (x0, y0, [z0,] x1, y1, ...), shape (dN, dN).

Velocity-independent forces (elastic, bending, myosin stall part, adhesion) are all conservative:
F = −∂E/∂X for the energies given here, so their Jacobian is the symmetric −Hessian. The
velocity-dependent forces (Kelvin–Voigt ξ and the force–velocity part of the myosin force) are
linear in U: F_vel = −C U with C the symmetric positive semidefinite dashpot matrix.

Constants along the fiber: K_E, ξ, F_s, v0 (and the Maxwell arm's K_M) may be one number or one
per segment (an (M,) array) wherever a law takes them; K_B one number or one per segment, a node's
curvature weighted by the mean of its two segments'. A whole fiber's laws (:func:`position_forces`
...) take the state's per-segment arrays, scaled by its reinforcement factor
(:func:`segment_constants`), and weigh each adhesion bond by its occupancy.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import scipy.sparse as sp

from femfib.fibers.state import FiberState, node_spacing

__all__ = [
    "segments",
    "segment_constants",
    "tension",
    "arm_force",
    "arm_energy",
    "elastic_force",
    "elastic_energy",
    "bending_force",
    "bending_energy",
    "bending_stiffness",
    "myosin_stall_force",
    "myosin_stall_energy",
    "dashpot_matrix",
    "viscous_force",
    "myosin_velocity_force",
    "myosin_force",
    "adhesion_force",
    "adhesion_energy",
    "position_forces",
    "position_energy",
    "position_force_jacobian",
    "velocity_dependent",
    "segment_dashpot",
    "segment_jacobian_blocks",
    "adhesion_stiffness",
    "dashpot_coefficient",
    "dashpot",
    "velocity_forces",
    "total_forces",
]


# ----------------------------------------------------------------------------- helpers


def _closed(n: int, dq, closed) -> bool:
    m = np.size(dq)
    if closed is None:
        if m == n:
            return True
        if m == n - 1:
            return False
        raise ValueError(f"dq has {m} entries: expected {n - 1} (open fiber) or {n} (closed loop) for {n} nodes")
    want = n if closed else n - 1
    if m != want:
        raise ValueError(f"dq has {m} entries: a{' closed' if closed else 'n open'} fiber of {n} nodes needs {want}")
    return bool(closed)


def segments(X, closed: bool = False):
    """Segment end indices and vectors: (i, j, D) with D[s] = X[j[s]] − X[i[s]] and j = i + 1
    (closed: also the segment from node N − 1 to node 0)."""
    X = np.asarray(X, dtype=float)
    n = X.shape[0]
    i = np.arange(n if closed else max(n - 1, 0))
    j = (i + 1) % n if n else i
    return i, j, X[j] - X[i]


def _unit(D):
    L = np.linalg.norm(D, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        tau = np.where(L[:, None] > 0, D / np.where(L > 0, L, 1.0)[:, None], 0.0)
    return L, tau


def _scatter(n: int, i, j, f):
    """Node forces from segment forces f (M, d) (on node i; node j gets −f)."""
    F = np.zeros((n, f.shape[1]))
    np.add.at(F, i, f)
    np.subtract.at(F, j, f)
    return F


def _pair_matrix(n: int, i, j, B) -> sp.csr_matrix:
    """Sparse (dN, dN) matrix Σ_s [e_i − e_j][e_i − e_j]ᵀ ⊗ B_s for d×d blocks B (shape (m, d, d)):
    blocks (i, i) and (j, j) get +B, (i, j) and (j, i) get −B."""
    m = len(i)
    d = B.shape[1] if np.ndim(B) == 3 else 2
    if m == 0:
        return sp.csr_matrix((d * n, d * n))
    r = np.arange(d)
    rows_blk = np.stack([i, i, j, j], axis=1)  # (m, 4)
    cols_blk = np.stack([i, j, i, j], axis=1)
    sign = np.array([1.0, -1.0, -1.0, 1.0])
    rows = d * rows_blk[:, :, None, None] + r[None, None, :, None]  # (m, 4, d, d)
    cols = d * cols_blk[:, :, None, None] + r[None, None, None, :]
    vals = sign[None, :, None, None] * B[:, None, :, :]
    rows, cols, vals = np.broadcast_arrays(rows, cols, vals)
    return sp.csr_matrix((vals.ravel(), (rows.ravel(), cols.ravel())), shape=(d * n, d * n))


def _uniform_dq(dq) -> float | None:
    """The common rest spacing when the spacings agree to 1e-9 (relative), else None."""
    dq = np.asarray(dq, dtype=float)
    if dq.size == 0:
        return 1.0
    mean = float(dq.mean())
    if float(np.max(np.abs(dq - mean))) > 1e-9 * mean:
        return None
    return mean


def _uniform_value(v) -> float | None:
    """A constant given as a number or as equal per-segment values: the number, else None."""
    a = np.asarray(v, dtype=float)
    if a.ndim == 0:
        return float(a)
    if a.size == 0:
        return 0.0
    return float(a[0]) if np.all(a == a[0]) else None


# ----------------------------------------------------------------------------- elastic


def tension(X, dq, KE, closed=None):
    """Tension and unit tangent of each segment:

        T_{k+1/2} = K_E (|X_{k+1} − X_k| / Δq_{k+1/2} − 1),   τ_{k+1/2} = (X_{k+1} − X_k)/|X_{k+1} − X_k|

    Returns (T, tau) of shapes (M,) and (M, 2), M the number of segments."""
    X = np.asarray(X, dtype=float)
    closed = _closed(X.shape[0], dq, closed)
    _, _, D = segments(X, closed)
    L, tau = _unit(D)
    return KE * (L / np.asarray(dq, dtype=float) - 1.0), tau


def elastic_force(X, dq, KE, closed=None):
    """Elastic force on each node (paper eq. FiberForceElasticDiscrete):

        F^e_k = −∂E_e/∂X_k = T_{k+1/2} τ_{k+1/2} − T_{k−1/2} τ_{k−1/2}

    with the missing term dropped at the ends of an open fiber (no tension balance there);
    non-uniform Δq allowed; a closed loop includes the segment from the last node to the first."""
    X = np.asarray(X, dtype=float)
    closed = _closed(X.shape[0], dq, closed)
    i, j, _ = segments(X, closed)
    T, tau = tension(X, dq, KE, closed)
    return _scatter(X.shape[0], i, j, T[:, None] * tau)


def elastic_energy(X, dq, KE, closed=None) -> float:
    """E_e = Σ_k K_E/2 (|X_{k+1} − X_k|/Δq_{k+1/2} − 1)² Δq_{k+1/2} (K_E a number or one per segment)."""
    X = np.asarray(X, dtype=float)
    closed = _closed(X.shape[0], dq, closed)
    _, _, D = segments(X, closed)
    dq = np.asarray(dq, dtype=float)
    return float(0.5 * np.sum(KE * (np.linalg.norm(D, axis=1) / dq - 1.0) ** 2 * dq))


# ----------------------------------------------------------------------------- bending


def _second_difference(n: int, h: float, closed: bool) -> sp.csr_matrix:
    """D with (D X)_k = C_k = (X_{k+1} − 2X_k + X_{k−1})/h² at interior nodes (closed: all nodes)."""
    if closed:
        k = np.arange(n)
        rows = np.repeat(k, 3)
        cols = np.stack([(k - 1) % n, k, (k + 1) % n], axis=1).ravel()
        vals = np.tile([1.0, -2.0, 1.0], n)
        return sp.csr_matrix((vals, (rows, cols)), shape=(n, n)) / h**2
    m = max(n - 2, 0)
    k = np.arange(m)
    rows = np.repeat(k, 3)
    cols = np.stack([k, k + 1, k + 2], axis=1).ravel()
    vals = np.tile([1.0, -2.0, 1.0], m)
    return sp.csr_matrix((vals, (rows, cols)), shape=(m, n)) / h**2


def _curvature(n: int, dq, closed: bool) -> tuple[sp.csr_matrix, np.ndarray, np.ndarray]:
    """(D, h, nodes) for any rest spacings: (D X)_k = C_k at the nodes where the curvature is defined,

        C_k = [(X_{k+1} − X_k)/Δq_{k+1/2} − (X_k − X_{k−1})/Δq_{k−1/2}] / h_k,   h_k = (Δq_{k−1/2} + Δq_{k+1/2})/2,

    the interior nodes of an open fiber, every node of a closed loop (segment k joins k and k + 1).
    With equal spacings C_k = (X_{k+1} − 2X_k + X_{k−1})/Δq², the paper's."""
    dq = np.asarray(dq, dtype=float)
    k = np.arange(n) if closed else np.arange(1, max(n - 1, 1))
    if not closed and n < 3:
        k = np.zeros(0, dtype=int)
    before, after = (k - 1) % max(n, 1), k  # the segments k − 1/2 and k + 1/2
    h = 0.5 * (dq[before] + dq[after])
    rows = np.repeat(np.arange(len(k)), 3)
    cols = np.stack([(k - 1) % max(n, 1), k, (k + 1) % max(n, 1)], axis=1).ravel()
    vals = np.stack([1.0 / dq[before], -1.0 / dq[before] - 1.0 / dq[after], 1.0 / dq[after]], axis=1) / h[:, None]
    D = sp.csr_matrix((vals.ravel(), (rows, cols)), shape=(len(k), n))
    return D, h, k


def _node_bending_modulus(KB, k, closed: bool, n: int) -> np.ndarray:
    """K_B at the nodes k: the mean of the two adjacent segments' (a number: itself)."""
    KB = np.asarray(KB, dtype=float)
    if KB.ndim == 0:
        return np.full(len(k), float(KB))
    return 0.5 * (KB[(k - 1) % max(n, 1)] + KB[k])


def bending_stiffness(n: int, dq, KB, closed=None) -> sp.csr_matrix:
    """Constant (N, N) matrix K = Dᵀ diag(K_B,k h_k) D (D the discrete curvature operator, see
    :func:`_curvature`), so that the bending force is F^b = −K X (per component) and
    E_b = ½ Σ_c X[:, c]ᵀ K X[:, c] = Σ_k K_B,k/2 |C_k|² h_k. With equal spacings and one K_B it is
    the paper's K_B Δq DᵀD (D the second difference over Δq²). K_B a number or one per segment.
    Cached: it depends only on (N, Δq, K_B, closed), which a fiber without turnover keeps."""
    closed = _closed(n, dq, closed)
    h, kb = _uniform_dq(dq), _uniform_value(KB)
    if h is not None and kb is not None:
        return _bending_stiffness(int(n), h, kb, bool(closed))
    dq = np.asarray(dq, dtype=float)
    KB = np.broadcast_to(np.asarray(KB, dtype=float), dq.shape)
    return _bending_general(int(n), dq.tobytes(), np.ascontiguousarray(KB).tobytes(), bool(closed))


@functools.lru_cache(maxsize=64)
def _bending_general(n: int, dq_bytes: bytes, KB_bytes: bytes, closed: bool) -> sp.csr_matrix:
    dq, KB = np.frombuffer(dq_bytes), np.frombuffer(KB_bytes)
    D, h, k = _curvature(n, dq, closed)
    w = _node_bending_modulus(KB, k, closed, n) * h
    K = (D.T @ sp.diags(w) @ D).tocsr()
    K.data.setflags(write=False)
    return K


@functools.lru_cache(maxsize=64)
def _bending_stiffness(n: int, h: float, KB: float, closed: bool) -> sp.csr_matrix:
    D = _second_difference(n, h, closed)
    K = (KB * h * (D.T @ D)).tocsr()
    K.data.setflags(write=False)
    return K


def bending_force(X, dq, KB, closed=None):
    """Bending force on each node (paper eq. FiberForceBendingDiscrete), for equal Δq and one K_B:

        C_k = (X_{k+1} − 2X_k + X_{k−1})/Δq²   at interior nodes k = 1..N−2 (closed: every node),
        F^b_k = −K_B (C_{k−1} − 2C_k + C_{k+1}) / Δq,

    with C taken as 0 where it is not defined (free ends), which makes F^b = −∂E_b/∂X exactly
    (spacings equal to 1e-9 are averaged). Unequal spacings (turnover) or K_B per segment: the
    same F^b = −∂E_b/∂X for E_b = Σ_k K_B,k/2 |C_k|² h_k, C_k the curvature of :func:`_curvature`."""
    X = np.asarray(X, dtype=float)
    return -(bending_stiffness(X.shape[0], dq, KB, closed) @ X)


def bending_energy(X, dq, KB, closed=None) -> float:
    """E_b = Σ_k K_B,k/2 |C_k|² h_k over the nodes where C_k is defined (equal spacings: h_k = Δq)."""
    X = np.asarray(X, dtype=float)
    closed = _closed(X.shape[0], dq, closed)
    h, kb = _uniform_dq(dq), _uniform_value(KB)
    if h is not None and kb is not None:
        C = _second_difference(X.shape[0], h, closed) @ X
        return float(0.5 * kb * h * np.sum(C**2))
    D, hk, k = _curvature(X.shape[0], dq, closed)
    w = _node_bending_modulus(KB, k, closed, X.shape[0]) * hk
    return float(0.5 * np.sum(w[:, None] * (D @ X) ** 2))


# ----------------------------------------------------------------------------- myosin, viscous


def myosin_stall_force(X, Fs, closed: bool = False):
    """Velocity-independent (stall) part of the myosin force (paper eq. FiberForceMyosinDiscrete):

        F_k = F_s (τ_{k+1/2} − τ_{k−1/2})

    (missing terms dropped at open ends). It is −∂/∂X of F_s × (current length)."""
    X = np.asarray(X, dtype=float)
    i, j, D = segments(X, closed)
    _, tau = _unit(D)
    return _scatter(X.shape[0], i, j, np.asarray(Fs, dtype=float)[..., None] * tau)


def myosin_stall_energy(X, Fs, closed: bool = False) -> float:
    """E = F_s Σ_k |X_{k+1} − X_k|: the potential of the stall part of the myosin force."""
    _, _, D = segments(X, closed)
    return float(np.sum(Fs * np.linalg.norm(D, axis=1)))


def dashpot_coefficient(xi, Fs, v0):
    """ξ + F_s/v0 (the numerator of the per-element dashpot constant); F_s/v0 = 0 when v0 = ∞.
    Numbers give a number; one value per segment (arrays) an array of them."""
    if np.ndim(xi) or np.ndim(Fs) or np.ndim(v0):
        xi, Fs, v0 = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (xi, Fs, v0)))
        bad = (Fs > 0) & ~(v0 > 0)
        if np.any(bad):
            raise ValueError(f"the myosin free velocity v0 must be > 0 where Fs > 0, got {v0[bad][0]}")
        active = (Fs > 0) & np.isfinite(v0)
        return xi + np.where(active, Fs / np.where(active, v0, 1.0), 0.0)
    if Fs > 0 and not (v0 > 0):
        raise ValueError(f"the myosin free velocity v0 must be > 0 when Fs > 0, got {v0}")
    return float(xi) + (float(Fs) / float(v0) if Fs > 0 and math.isfinite(v0) else 0.0)


def _element_velocity_force(X, U, dq, c_num, closed):
    X = np.asarray(X, dtype=float)
    U = np.asarray(U, dtype=float).reshape(X.shape)
    closed = _closed(X.shape[0], dq, closed)
    i, j, D = segments(X, closed)
    _, tau = _unit(D)
    c = c_num / np.asarray(dq, dtype=float)
    rate = np.einsum("sd,sd->s", U[j] - U[i], tau)  # d|X_{k+1} − X_k|/dt
    return _scatter(X.shape[0], i, j, (c * rate)[:, None] * tau)


def viscous_force(X, U, dq, xi, closed=None):
    """Kelvin–Voigt viscous force (paper eq. FiberForceViscousDiscrete): per element,

    F^v_k += ξ/Δq_{k+1/2} [(U_{k+1} − U_k)·τ_{k+1/2}] τ_{k+1/2},   F^v_{k+1} −= the same."""
    return _element_velocity_force(X, U, dq, float(xi), closed)


def myosin_velocity_force(X, U, dq, Fs, v0, closed=None):
    """Force–velocity part of the myosin force: per element,

    F_k += F_s/(v0 Δq_{k+1/2}) [(U_{k+1} − U_k)·τ_{k+1/2}] τ_{k+1/2},   F_{k+1} −= the same."""
    return _element_velocity_force(X, U, dq, dashpot_coefficient(0.0, Fs, v0), closed)


def myosin_force(X, U, dq, Fs, v0, closed=None):
    """Myosin force (paper eq. FiberForceMyosinDiscrete): per element the tension
    F_s (1 + (1/(v0 Δq_{k+1/2})) d|X_{k+1} − X_k|/dt) along τ_{k+1/2}, i.e.

        F^m_k = F_s (τ_{k+1/2} − τ_{k−1/2}) + Σ_elements F_s/(v0 Δq) [(ΔU)·τ] τ  (± at the two ends)."""
    X = np.asarray(X, dtype=float)
    closed = _closed(X.shape[0], dq, closed)
    return myosin_stall_force(X, Fs, closed) + myosin_velocity_force(X, U, dq, Fs, v0, closed)


def dashpot_matrix(X, dq, xi, Fs, v0, closed=None) -> sp.csr_matrix:
    """Dashpot matrix C, shape (2N, 2N) on raveled velocities, with

        viscous_force + myosin_velocity_force = −C @ U.ravel(),
        C = Σ_elements c_{k+1/2} (e_k − e_{k+1})(e_k − e_{k+1})ᵀ ⊗ τ τᵀ,   c = (ξ + F_s/v0)/Δq_{k+1/2}.

    Symmetric positive semidefinite (a sum of rank-one PSD terms)."""
    X = np.asarray(X, dtype=float)
    n = X.shape[0]
    closed = _closed(n, dq, closed)
    i, j, D = segments(X, closed)
    _, tau = _unit(D)
    c = dashpot_coefficient(xi, Fs, v0) / np.asarray(dq, dtype=float)
    B = c[:, None, None] * tau[:, :, None] * tau[:, None, :]
    return _pair_matrix(n, i, j, B)


# ----------------------------------------------------------------------------- Maxwell arm


def arm_force(X, dq, dq_arm, KM, closed=None):
    """Force of a Maxwell arm in parallel with the elastic spring (rheology standard-linear-solid):
    per segment the tension

        T^M_{k+1/2} = K_M (|X_{k+1} − X_k| − Δq^M_{k+1/2}) / Δq_{k+1/2}

    along τ_{k+1/2} (node k gets +T^M τ, node k+1 −T^M τ), Δq^M the arm's own rest length, which
    relaxes (:mod:`femfib.fibers.rheology`); its strain is measured on the fiber's rest spacing Δq,
    so that the arm is linear in the length, as a standard linear solid is. −∂/∂X of arm_energy."""
    X = np.asarray(X, dtype=float)
    closed = _closed(X.shape[0], dq, closed)
    i, j, D = segments(X, closed)
    L, tau = _unit(D)
    T = np.asarray(KM, dtype=float) * (L - np.asarray(dq_arm, dtype=float)) / np.asarray(dq, dtype=float)
    return _scatter(X.shape[0], i, j, T[:, None] * tau)


def arm_energy(X, dq, dq_arm, KM, closed=None) -> float:
    """E_M = Σ_k K_M/(2 Δq_{k+1/2}) (|X_{k+1} − X_k| − Δq^M_{k+1/2})²."""
    X = np.asarray(X, dtype=float)
    closed = _closed(X.shape[0], dq, closed)
    _, _, D = segments(X, closed)
    e = np.linalg.norm(D, axis=1) - np.asarray(dq_arm, dtype=float)
    return float(np.sum(0.5 * np.asarray(KM, dtype=float) * e**2 / np.asarray(dq, dtype=float)))


# ----------------------------------------------------------------------------- adhesion


def adhesion_scale(n, nodes, dq, closed):
    if dq is None:
        return np.ones(len(nodes))
    closed = _closed(n, dq, closed)
    return 1.0 / node_spacing(dq, closed)[np.asarray(nodes, dtype=int)]


def adhesion_force(X, nodes, Z, k, dq=None, closed=None):
    """Adhesion force (paper eqs. FiberForceAdhesion, FiberForceAdhesionAlongLength): springs of
    rest length zero from the adhered nodes j to their targets Z_j (k a number or one per node),

        F^a_j = −k_adh (X_j − Z_j)            (dq None: adhesions at given nodes, e.g. the ends)
        F^a_j = −k_adh (X_j − Z_j) / Δq_j     (dq given: adhesion along the whole length),

    Δq_j the mean of the rest spacings adjacent to node j. Shape (N, 2), zero at other nodes."""
    X = np.asarray(X, dtype=float)
    F = np.zeros_like(X)
    if len(nodes) == 0 or not np.any(k):
        return F
    nodes = np.asarray(nodes, dtype=int)
    s = adhesion_scale(X.shape[0], nodes, dq, closed)
    k = np.broadcast_to(np.asarray(k, dtype=float), s.shape)  # a number, or one per adhered node
    np.add.at(F, nodes, (-k * s)[:, None] * (X[nodes] - np.asarray(Z, dtype=float)))
    return F


def adhesion_energy(X, nodes, Z, k, dq=None, closed=None) -> float:
    """E_a = k_adh/2 Σ_j |X_j − Z_j|² (divided by Δq_j along the length)."""
    X = np.asarray(X, dtype=float)
    if len(nodes) == 0:
        return 0.0
    nodes = np.asarray(nodes, dtype=int)
    s = adhesion_scale(X.shape[0], nodes, dq, closed)
    return float(0.5 * np.sum(k * s * np.sum((X[nodes] - np.asarray(Z, dtype=float)) ** 2, axis=1)))


# ----------------------------------------------------------------------------- a whole fiber


def segment_constants(state: FiberState):
    """(K_E, K_M, ξ, F_s, v0) of each segment, shape (M,) each, as the fiber now has them: the
    state's per-segment constants times its reinforcement factor φ — K_E, K_M, ξ and F_s for a
    reinforced cross-section, F_s alone for a reinforced stall force (v0, a velocity per length,
    stays)."""
    KE, KM, xi, Fs, v0 = state.KE, state.KM, state.xi, state.Fs, state.v0
    r = state.params.reinforcement
    if r is not None:
        phi = state.factor
        Fs = Fs * phi
        if r.scales == "cross-section":
            KE, KM, xi = KE * phi, KM * phi, xi * phi
    return KE, KM, xi, Fs, v0


def adhesion_dq(state: FiberState):
    return state.dq if state.adhesion_along_length else None


def adhesion_stiffness(state: FiberState) -> np.ndarray:
    """k_adh times each bond's occupancy (1 bound, 0 broken), one per adhered node."""
    return state.adhesion_k * state.bonds


def _position_laws(state: FiberState):
    """(force law, energy law, their arguments) of each velocity-independent force the fiber has:
    elastic, Maxwell arm, bending, myosin stall part, adhesion (in that order)."""
    X, dq, closed = state.X, state.dq, state.closed
    KE, KM, _, Fs, _ = segment_constants(state)
    if np.any(KE > 0):
        yield elastic_force, elastic_energy, (X, dq, KE, closed)
    if np.any(KM > 0):
        yield arm_force, arm_energy, (X, dq, state.dq_arm, KM, closed)
    if np.any(state.KB > 0):
        yield bending_force, bending_energy, (X, dq, state.KB, closed)
    if np.any(Fs > 0):
        yield myosin_stall_force, myosin_stall_energy, (X, Fs, closed)
    if state.has_adhesion:
        k = adhesion_stiffness(state)
        yield adhesion_force, adhesion_energy, (X, state.adhesion_nodes, state.Z, k, adhesion_dq(state), closed)


def position_forces(state: FiberState) -> np.ndarray:
    """Every force that does not depend on velocity, shape (N, 2): elastic + Maxwell arm (if any) +
    bending (if KB > 0) + myosin stall part (if Fs > 0) + adhesion (if any)."""
    F = np.zeros_like(state.X)
    for force, _, args in _position_laws(state):
        F += force(*args)
    return F


def position_energy(state: FiberState) -> float:
    """The potential of position_forces: elastic + arm + bending + F_s × length + adhesion energies."""
    return sum((energy(*args) for _, energy, args in _position_laws(state)), 0.0)


def segment_jacobian_blocks(L, tau, a, b) -> np.ndarray:
    """∂f/∂d of segment forces f = T τ with a tension affine in the length, T = a |d| + b:
    a I + b P/|d| (P = I − ττᵀ), shape (M, d, d); 0 on zero-length segments' P part."""
    d = tau.shape[1]
    P = np.eye(d)[None] - tau[:, :, None] * tau[:, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        invL = np.where(L > 0, 1.0 / np.where(L > 0, L, 1.0), 0.0)
    return np.asarray(a)[:, None, None] * np.eye(d)[None] + (np.asarray(b) * invL)[:, None, None] * P


def position_force_jacobian(state: FiberState) -> sp.csr_matrix:
    """J = ∂(position_forces)/∂X, shape (2N, 2N) on raveled positions; symmetric (−Hessian).

    Per segment with d = X_{k+1} − X_k, P = I − ττᵀ, the elastic + arm + stall segment force
    f = T τ has a tension affine in |d|, T = a|d| + b with a = (K_E + K_M)/Δq and
    b = F_s − K_E − K_M Δq^M/Δq, so ∂f/∂d = a I + b P/|d| (no arm: (K_E/Δq) I + (F_s − K_E) P/|d|);
    node k gets +f, node k+1 gets −f. Bending adds −K ⊗ I₂ (constant); adhesion adds −k_adh (/Δq_j) I₂
    on the adhered nodes (times their bonds' occupancy)."""
    X, dq, closed = state.X, state.dq, state.closed
    KE, KM, _, Fs, _ = segment_constants(state)
    n, d = state.n, X.shape[1]
    J = sp.csr_matrix((d * n, d * n))
    arm = np.any(KM > 0)
    if np.any(KE > 0) or np.any(Fs > 0) or arm:
        i, j, D = segments(X, closed)
        L, tau = _unit(D)
        if arm:
            B = segment_jacobian_blocks(L, tau, (KE + KM) / dq, Fs - KE - KM * state.dq_arm / dq)
        else:
            B = segment_jacobian_blocks(L, tau, KE / dq, Fs - KE)
        J = J - _pair_matrix(n, i, j, B)
    if np.any(state.KB > 0):
        J = J - sp.kron(bending_stiffness(n, dq, state.KB, closed), sp.eye(d), format="csr")
    if state.has_adhesion:
        nodes = np.asarray(state.adhesion_nodes, dtype=int)
        s = adhesion_scale(n, nodes, adhesion_dq(state), closed)
        diag = np.zeros((n, d))
        np.add.at(diag, nodes, (adhesion_stiffness(state) * s)[:, None])
        J = J - sp.diags(diag.ravel())
    return sp.csr_matrix(J)


def segment_dashpot(state: FiberState) -> np.ndarray:
    """ξ + F_s/v0 of each segment (the numerator of its dashpot constant), reinforcement included."""
    _, _, xi, Fs, v0 = segment_constants(state)
    return dashpot_coefficient(xi, Fs, v0)


def velocity_dependent(state: FiberState) -> bool:
    """True when the fiber's force depends on its velocity (ξ > 0 or F_s/v0 > 0 on some segment)."""
    return bool(np.any(segment_dashpot(state) > 0))


def dashpot(state: FiberState) -> sp.csr_matrix:
    """The dashpot matrix C of the fiber (see dashpot_matrix): F_vel = −C @ U.ravel()."""
    _, _, xi, Fs, v0 = segment_constants(state)
    return dashpot_matrix(state.X, state.dq, xi, Fs, v0, state.closed)


def velocity_forces(state: FiberState, U) -> np.ndarray:
    """Viscous + myosin force–velocity forces at node velocities U (N, 2): −C U."""
    U = np.asarray(U, dtype=float)
    if not velocity_dependent(state):
        return np.zeros_like(state.X)
    return -(dashpot(state) @ U.ravel()).reshape(state.X.shape)


def total_forces(state: FiberState, U=None) -> np.ndarray:
    """position_forces + velocity_forces (U None: the fiber at rest, velocity part 0)."""
    F = position_forces(state)
    if U is not None:
        F = F + velocity_forces(state, U)
    return F
