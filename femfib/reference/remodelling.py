"""Closed forms for fibers that remodel: turnover, standard linear solid, reinforcement, peeling.

Independent of femfib (a reference must not share code with what it checks): each law is
restated here from its equations and solved in closed form, by a matrix exponential, an ODE
integrated by ``scipy.integrate.solve_ivp`` or a small linear solve.

Notation: a segment of rest spacing Δq and length l; c = ξ + F_s/v0 the dashpot numerator (the
segment's dashpot tension is (c/Δq) dl/dt); τ the turnover time; ν the drag of an isolated
fiber's node.

Maxwell (turnover): dΔq/dt = (l − Δq)/τ. An unloaded contractile segment (its whole tension
K_E (l/Δq − 1) + F_s + (c/Δq) dl/dt zero), multiplied by Δq, obeys the *linear* system

    c l' = −K_E l + (K_E − F_s) Δq,     τ Δq' = l − Δq,

with eigenvalues λ² + (K_E/c + 1/τ) λ + F_s/(c τ) = 0: a fast one (≈ −K_E/c, the Kelvin–Voigt
contraction) and the slow −r of :func:`maxwell_contraction_rate`, with which l and Δq then decay
together (their ratio stays 1 − F_s/K_E to first order).

Standard linear solid: T = K_E ε + K_M e_M, e_M = (l − Δq_M)/Δq the arm's strain, τ dΔq_M/dt = l − Δq_M
(all strains on the fixed Δq): :func:`sls_relaxation` under a held strain, :func:`sls_creep` under
a held tension.

The symmetric three-node isolated fiber (:func:`three_node_fiber`): the middle node stays, each
end moves with the segment's length x, (ν + c/Δq) x' = −T_static, a system of two ODEs with the
rheology's rest length.

Reinforcement: see :func:`reinforced_between_springs` (the derivation in its docstring).

Peeling: :func:`free_end_bond_force` (a semi-infinite adhered chain), :func:`chain_equilibrium`
(any straight chain at rest) and :func:`quasi_static_peel` (its bonds breaking one by one).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "maxwell_contraction_rate",
    "maxwell_held_tension",
    "sls_relaxation",
    "sls_creep",
    "three_node_fiber",
    "reinforced_between_springs",
    "reinforcement_held_force",
    "free_end_bond_force",
    "chain_equilibrium",
    "along_length_springs",
    "quasi_static_peel",
]


def maxwell_contraction_rate(KE: float, Fs: float, c: float, tau: float) -> float:
    """r, the slow rate of an unloaded Maxwell segment's contraction (l ∝ e^{−rt} once c/K_E has passed):

    r = [a − √(a² − 4F_s/(cτ))]/2,  a = K_E/c + 1/τ;  r → (F_s/K_E)/(τ + c/K_E) for c/(K_E τ) → 0,
    and r = F_s/(K_E τ) at c = 0."""
    if c == 0:
        return Fs / (KE * tau)
    a = KE / c + 1.0 / tau
    disc = a * a - 4.0 * Fs / (c * tau)
    return 2.0 * Fs / (c * tau) / (a + math.sqrt(disc))  # = (a − √disc)/2 without the cancellation


def maxwell_held_tension(t, length: float, dq0: float, KE: float, tau: float):
    """The elastic tension of a Maxwell segment held at `length` from t = 0 (rest spacing dq0 then):
    K_E (l/Δq(t) − 1), Δq(t) = l + (dq0 − l) e^{−t/τ}."""
    dq = length + (dq0 - length) * np.exp(-np.asarray(t, dtype=float) / tau)
    return KE * (length / dq - 1.0)


def sls_relaxation(t, strain: float, KE: float, KM: float, tau: float):
    """T(t) of a standard linear solid held at `strain` from t = 0 (the arm relaxed before):
    K_E ε + K_M ε e^{−t/τ}."""
    return KE * strain + KM * strain * np.exp(-np.asarray(t, dtype=float) / tau)


def sls_creep(t, tension: float, KE: float, KM: float, tau: float):
    """ε(t) of a standard linear solid under a tension T applied at t = 0 (no dashpot in parallel):
    T/K_E − T K_M/(K_E (K_E + K_M)) e^{−t/τ_c}, τ_c = τ (K_E + K_M)/K_E: from T/(K_E + K_M) to T/K_E."""
    tc = tau * (KE + KM) / KE
    return tension / KE - tension * KM / (KE * (KE + KM)) * np.exp(-np.asarray(t, dtype=float) / tc)


def three_node_fiber(
    t,
    rheology: str,
    dq: float,
    KE: float,
    Fs: float,
    c: float,
    drag: float,
    tau: float | None = None,
    KM: float = 0.0,
):
    """The segment length x(t) of the symmetric three-node isolated fiber starting at rest length
    (x = Δq), its ends moving with (ν + c/Δq_now) x' = −[K_E (x/Δq_now − 1) + K_M (x − q)/Δq + F_s],
    with q the arm's rest length (standard-linear-solid, τ q' = x − q, Δq fixed) or Δq_now itself
    relaxing (maxwell, τ Δq' = x − Δq); kelvin-voigt: both fixed. Integrated by solve_ivp
    (rtol 1e-11); for the standard linear solid, a linear system, also in closed form."""
    from scipy.integrate import solve_ivp

    t = np.asarray(t, dtype=float)

    def rhs(_, y):
        x, r = y  # r: Δq_now (maxwell) or the arm's rest length q (standard-linear-solid)
        rest = r if rheology == "maxwell" else dq
        T = KE * (x / rest - 1.0) + Fs
        if rheology == "standard-linear-solid":
            T += KM * (x - r) / dq
        dx = -T / (drag + c / rest)
        dr = 0.0 if rheology == "kelvin-voigt" else (x - r) / tau
        return [dx, dr]

    sol = solve_ivp(rhs, (0.0, float(t.max())), [dq, dq], t_eval=t, rtol=1e-11, atol=1e-14, method="LSODA")
    return sol.y[0]


def reinforced_between_springs(
    KE: float, Fs: float, threshold: float, k: float, L_target: float, L_rest: float, scales: str
) -> tuple[float, float]:
    """(φ*, L*): the steady reinforcement factor and length of a straight fiber whose two ends are
    tied by adhesion springs k to points L_target apart (rest length L_rest).

    At rest the tension is uniform, T = k (L_target − L)/2 (each spring stretched by half the
    shortfall), and the fiber's strain ε = L/L_rest − 1 obeys T = φ_E K_E ε + φ F_s; steady
    reinforcement needs σ = T/φ = σ*:

    - cross-section (φ_E = φ): σ = K_E ε + F_s = σ*, so ε* = (σ* − F_s)/K_E, L* = L_rest (1 + ε*),
      φ* = k (L_target − L*)/(2σ*);
    - stall force (φ_E = 1): K_E ε = φ(σ* − F_s) and φσ* = k (L_target − L_rest − L_rest ε)/2, so
      φ* = k (L_target − L_rest)/2 / (σ* + k L_rest (σ* − F_s)/(2K_E)), L* = L_rest (1 + φ*(σ* − F_s)/K_E).
    """
    if scales == "cross-section":
        L = L_rest * (1.0 + (threshold - Fs) / KE)
        return k * (L_target - L) / (2.0 * threshold), L
    phi = 0.5 * k * (L_target - L_rest) / (threshold + 0.5 * k * L_rest * (threshold - Fs) / KE)
    return phi, L_rest * (1.0 + phi * (threshold - Fs) / KE)


def reinforcement_held_force(t, force: float, threshold: float, rate: float, phi0: float = 1.0):
    """φ(t) under a held force F (σ = F/φ): dφ/dt = rate (F/σ* − φ), so φ = φ* + (φ0 − φ*) e^{−rate t},
    φ* = F/σ* (rate = growth while φ < φ*, decay while φ > φ*)."""
    target = force / threshold
    return target + (phi0 - target) * np.exp(-rate * np.asarray(t, dtype=float))


def free_end_bond_force(T0: float, KE: float, k: float) -> tuple[float, float]:
    """(F_0, r): the load on the bond at the free end of a straight, semi-infinite chain of
    segments (modulus K_E, tension T0 far away) adhered at every node by springs κ = k/Δq, and
    the ratio r by which the load falls from one bond to the next.

    Node displacements u_j along the chain (0 at the free end): the end's balance T_0 = κ u_0, the
    interior's (K_E/Δq)(u_{j+1} − 2u_j + u_{j−1}) = κ u_j, so u_j = A rʲ with r + 1/r = 2 + k/K_E,
    r = 1 + a/2 − √(a + a²/4) (a = k/K_E), and κA = T0 k/(k + K_E (1 − r)) — independent of Δq."""
    a = k / KE
    r = 1.0 + 0.5 * a - math.sqrt(a + 0.25 * a * a)
    return T0 * k / (k + KE * (1.0 - r)), r


def chain_equilibrium(KE, Fs, dq, kappa, joined=None) -> np.ndarray:
    """Displacements u (along the line) of a straight chain of nodes at equilibrium, starting from
    rest length with its bonds' anchors where the nodes were.

    Segment s (nodes s, s+1, rest spacing Δq_s) has the tension T_s = F_s,s + K_E,s (u_{s+1} − u_s)/Δq_s
    where ``joined[s]`` (a cut segment carries nothing); node j feels +T_s from the segment after
    it, −T_s from the one before and −κ_j u_j from its bond (κ_j = 0: no bond). A node with neither
    bond nor segment (one taken out with a cut) stays at 0; a piece with no bond at all is placed by
    least squares (its shape is determined, not where it floats)."""
    KE, Fs, dq, kappa = (np.asarray(a, dtype=float) for a in (KE, Fs, dq, kappa))
    n = len(kappa)
    joined = np.ones(n - 1, dtype=bool) if joined is None else np.asarray(joined, dtype=bool)
    A = np.zeros((n, n))
    f = np.zeros(n)
    for s in np.flatnonzero(joined):
        g = KE[s] / dq[s]
        A[s, s] -= g
        A[s, s + 1] += g
        A[s + 1, s + 1] -= g
        A[s + 1, s] += g
        f[s] -= Fs[s]
        f[s + 1] += Fs[s]
    A[np.arange(n), np.arange(n)] -= kappa
    loose = np.abs(A).sum(axis=1) == 0
    A[loose, loose] = 1.0
    f[loose] = 0.0
    try:
        return np.linalg.solve(A, f)
    except np.linalg.LinAlgError:  # a piece without any bond floats: its position is not fixed, only its shape
        return np.linalg.lstsq(A, f, rcond=None)[0]


def along_length_springs(dq, k: float) -> np.ndarray:
    """κ_j = k/Δq_j of a chain adhered at every node (Δq_j the mean of the node's adjacent rest spacings)."""
    dq = np.asarray(dq, dtype=float)
    spacing = np.empty(len(dq) + 1)
    spacing[0], spacing[-1] = dq[0], dq[-1]
    spacing[1:-1] = 0.5 * (dq[:-1] + dq[1:])
    return k / spacing


def quasi_static_peel(KE, Fs, dq, k: float, rupture_force: float, cut_after: int | None = None, remove: int = 0):
    """Quasi-static rupture of a straight chain adhered at every node (bond κ_j = k/Δq_j), per-segment
    K_E and F_s, at rest length at first.

    The chain settles; bonds above `rupture_force` break, the most loaded first, each break followed
    by a new equilibrium, until none is above it. Then the segments after node `cut_after` (and
    `remove` more, whose nodes go) are cut and the same is done again. Returns (bonds holding before
    the cut, bonds holding at the end, the loads before the cut, the loads just after the cut),
    boolean and float arrays per node (a removed node's entries are those of a node without bond)."""
    KE, Fs, dq = (np.asarray(a, dtype=float) for a in (KE, Fs, dq))
    kappa = along_length_springs(dq, k)
    bound = np.ones(len(kappa), dtype=bool)
    joined = np.ones(len(dq), dtype=bool)

    def loads():
        return kappa * bound * np.abs(chain_equilibrium(KE, Fs, dq, kappa * bound, joined))

    def settle():
        while True:
            now = loads()
            j = int(np.argmax(now))
            if now[j] <= rupture_force:
                return
            bound[j] = False

    first = loads()
    settle()
    before = bound.copy()
    if cut_after is not None:
        joined[cut_after : cut_after + remove + 1] = False
        bound[cut_after + 1 : cut_after + remove + 1] = False
    cut = loads()
    settle()
    return before, bound.copy(), first, cut
