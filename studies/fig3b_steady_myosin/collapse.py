"""What Fig 3b's collapse is: a blow-up of the continuum model or an artefact of the schemes?

The Fig 3b (top) scene — α = β = 0.5623, d0 = 0.00178, μ = 0.6, λ = 0.4, ζ = 1, m = b = the unit
spot of width 0.1 — compacts in femfib (FD and FEM) and in the authors' code. Three pieces of
evidence, each computed here:

1. Linear stability of a uniform state m = b = m₀ (α = β keeps them equal). A longitudinal mode
   e^{ikx} of the force balance gives div u = −k² m̂ / (ζ + η k²), η = λ + 4μ/3 (the 2D
   longitudinal viscosity of femfib's stress), so

       d/dt (m̂, b̂) = [[g(k) − α, β], [α, −β − d0 k²]] (m̂, b̂),    g(k) = m₀ k² / (ζ + η k²).

   A mode grows iff m₀ (β + d0 k²) > α d0 (ζ + η k²). For m₀ > α η every wavenumber grows, and the
   growth rate tends to m₀/η − α > 0 as k → ∞: bound myosin has no diffusion of its own, the free
   myosin's d0 decouples from the short waves, and nothing selects a width. The spot's peak
   (m = 1) is above α η = 0.675 at t = 0.
2. A scaling argument for the peak: at the centre of a narrow spot (width ≪ the viscous length
   √(η/ζ) ≈ 1.1) the flow is set by the viscosity, div u ≈ −(m − m_∞)/η, so along the centre

       dm/dt ≈ m (m − m_∞)/η − α m + β b,

   a Riccati equation that blows up in finite time once m > α η: a continuum collapse, not a
   relaxation to a steady peak.
3. A 1D radial computation of the full model (disk of radius 0.5, the same spot) with donor-cell
   bound myosin and implicit free myosin on up to 16 000 cells: if the continuum solution stays
   smooth, the peak at a fixed time converges as Δr → 0; if it blows up at t*, the times at which
   the peak first passes given levels converge (to values approaching t*) while the peak at any
   time after t* grows without bound with the resolution.

The 2D refinement (FD 32²–256², FEM P0 and limited P1-DG down to mesh 0.01) is run by
``refinement`` and tabulated beside these.

    OMP_NUM_THREADS=1 python -m studies.fig3b_steady_myosin.collapse [--quick]
"""

from __future__ import annotations

import argparse
import json
import sys
import time as _time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.linalg as sla

OUT = Path(__file__).resolve().parent / "output" / "collapse"


@dataclass(frozen=True)
class Parameters:
    alpha: float = 0.5623
    beta: float = 0.5623
    d0: float = 0.00178
    mu: float = 0.6
    lam: float = 0.4
    zeta: float = 1.0
    width: float = 0.1  # the spot: m = b = exp(−r²/width²)

    @property
    def eta(self) -> float:
        """The longitudinal viscosity λ + 4μ/3 of a compression mode (2D, femfib's stress)."""
        return self.lam + 4 * self.mu / 3


FIG3B = Parameters()
LEVELS = (2.0, 5.0, 10.0, 20.0, 50.0, 100.0)  # peak levels whose first passage times are recorded


# ----------------------------------------------------------------------------- 1. linear stability


def growth_rate(k, m0: float, p: Parameters = FIG3B) -> np.ndarray:
    """The larger eigenvalue of the linearised (m, b) system about m = b = m₀ at wavenumber k."""
    k2 = np.asarray(k, dtype=float) ** 2
    g = m0 * k2 / (p.zeta + p.eta * k2)
    a11, a12, a21, a22 = g - p.alpha, p.beta, p.alpha, -p.beta - p.d0 * k2
    tr, det = a11 + a22, a11 * a22 - a12 * a21
    return 0.5 * tr + np.sqrt(0.25 * tr**2 - det + 0j).real


def unstable_band(m0: float, p: Parameters = FIG3B) -> tuple[float, float]:
    """(k_low, k_high): the wavenumbers that grow about m = b = m₀ (k_high = inf when all short
    waves grow, m₀ > α η; k_low = 0 when the longest do)."""
    # m₀ (β + d0 k²) − α d0 (ζ + η k²) > 0  ⇔  (m₀β − α d0 ζ) + k² d0 (m₀ − α η) > 0
    c0, c2 = m0 * p.beta - p.alpha * p.d0 * p.zeta, p.d0 * (m0 - p.alpha * p.eta)
    if c2 >= 0:
        return (0.0 if c0 > 0 else float(np.sqrt(-c0 / c2)) if c2 > 0 else np.inf), np.inf
    return (0.0, float(np.sqrt(c0 / -c2))) if c0 > 0 else (np.nan, np.nan)


# ----------------------------------------------------------------------------- 3. 1D radial model


class RadialModel:
    """The full model in radial symmetry on a disk of radius R, n cells of width Δr = R/n.

    Velocity u(r) at the cell faces from the force balance η (div u)' + m' = ζ u (u(0) = 0,
    σ_rr(R) = 0), with div u = (r u)'/r: one tridiagonal solve per step. Bound myosin m at the
    cell centres, donor-cell fluxes (first order, conservative; m = 0 flows in at R), explicit;
    free myosin b: diffusion, exchange and the advected m's source by backward Euler (implicit,
    positive, conservative). The step keeps the donor cell's positivity bound."""

    def __init__(self, n: int, R: float = 0.5, p: Parameters = FIG3B):
        self.n, self.R, self.p = n, R, p
        self.dr = R / n
        self.rc = (np.arange(n) + 0.5) * self.dr  # centres
        self.rf = np.arange(n + 1) * self.dr  # faces: u[0] = 0 at r = 0
        self.area = np.pi * (self.rf[1:] ** 2 - self.rf[:-1] ** 2)  # the annuli
        self.m = np.exp(-(self.rc**2) / p.width**2)
        self.b = self.m.copy()
        self.t = 0.0
        self._b_factor = None
        self._u_matrix = None

    def total(self) -> float:
        return float(self.area @ (self.m + self.b))

    def velocity(self) -> np.ndarray:
        """u at the faces 0..n (u = 0 at r = 0): between cells j−1 and j,
        η (D_j − D_{j−1})/Δr − ζ u_j = −(m_j − m_{j−1})/Δr with D_i = (r_{i+½} u_{i+½} − r_{i−½} u_{i−½}) / (r_i Δr);
        at r = R the no-stress condition m + (λ − 2μ/3) D + 2μ u' = 0, u' from the last two faces."""
        if self._u_matrix is None:
            self._u_matrix = self._velocity_matrix()
        rhs = np.empty(self.n)
        rhs[:-1] = -(self.m[1:] - self.m[:-1]) / self.dr
        rhs[-1] = -self.m[-1]
        return np.r_[0.0, sla.solve_banded((1, 1), self._u_matrix, rhs)]

    def _velocity_matrix(self) -> np.ndarray:
        """The banded (upper, diagonal, lower) matrix on the unknowns u_1..u_n (constant in time)."""
        p, n, dr, rc, rf = self.p, self.n, self.dr, self.rc, self.rf
        c = p.eta / dr**2
        A = np.zeros((3, n))
        j = np.arange(1, n)  # interior faces; unknown index j − 1
        A[1, j - 1] = -c * rf[j] / rc[j] - c * rf[j] / rc[j - 1] - p.zeta
        A[0, j] = c * rf[j + 1] / rc[j]  # coefficient of u_{j+1} in row j − 1 (upper band at column j)
        jj = j[j >= 2]
        A[2, jj - 2] = c * rf[jj - 1] / rc[jj - 1]  # coefficient of u_{j−1} (lower band at column j − 2)
        lam2 = p.lam - 2 * p.mu / 3
        A[1, n - 1] = lam2 * rf[n] / (rc[n - 1] * dr) + 2 * p.mu / dr
        if n >= 2:
            A[2, n - 2] = -lam2 * rf[n - 1] / (rc[n - 1] * dr) - 2 * p.mu / dr
        return A

    def stable_dt(self, u) -> float:
        out = np.maximum(u[1:], 0) * 2 * np.pi * self.rf[1:] + np.maximum(-u[:-1], 0) * 2 * np.pi * self.rf[:-1]
        pos = out > 0
        return float((self.area[pos] / out[pos]).min()) if pos.any() else np.inf

    def _b_solve(self, dt):
        """(I·area + dt (β area + d0 L)) b⁺ = area b + dt α area m: the backward Euler free myosin."""
        if self._b_factor is None or self._b_factor[0] != dt:
            p, n = self.p, self.n
            flux = 2 * np.pi * self.rf[1:-1] / self.dr  # conductances between cells
            ab = np.zeros((3, n))
            diag = self.area * (1 + dt * p.beta)
            diag[:-1] += dt * p.d0 * flux
            diag[1:] += dt * p.d0 * flux
            ab[1] = diag
            ab[0, 1:] = -dt * p.d0 * flux
            ab[2, :-1] = -dt * p.d0 * flux
            self._b_factor = (dt, ab)
        return self._b_factor[1]

    def step(self, dt_max: float) -> float:
        u = self.velocity()
        dt = min(dt_max, 0.9 * self.stable_dt(u))
        p = self.p
        # donor-cell fluxes through the faces (inflow at R carries m = 0)
        face_m = np.where(u[1:-1] > 0, self.m[:-1], self.m[1:])
        F = np.r_[0.0, 2 * np.pi * self.rf[1:-1] * u[1:-1] * face_m, 2 * np.pi * self.R * max(u[-1], 0) * self.m[-1]]
        m_adv = self.m - dt * (F[1:] - F[:-1]) / self.area
        # exchange: m by backward Euler coupled through b (α = β symmetric split, implicit on both)
        a, be = dt * p.alpha, dt * p.beta
        # m⁺ = (m_adv + be b⁺)/(1 + a); b: area b⁺ (1 + be) − dt d0 L b⁺ = area (b + a m⁺)
        # eliminate m⁺: area b⁺ (1 + be − a be/(1 + a)) − dt d0 L b⁺ = area (b + a m_adv/(1 + a))
        ab = self._b_solve(dt).copy()
        ab[1] -= self.area * (dt * p.beta) * (a / (1 + a))
        rhs = self.area * (self.b + a * m_adv / (1 + a))
        self.b = sla.solve_banded((1, 1), ab, rhs)
        self.m = (m_adv + be * self.b) / (1 + a)
        self.t += dt
        return dt


def radial_run(
    n: int, t_end: float, levels=LEVELS, sample=(1.0, 2.0, 3.0), cap: float = 1e6, dt_max: float = 1e-3
) -> dict:
    """Run the radial model on n cells to t_end (or until the peak passes `cap`) with steps of at
    most dt_max (the 2D runs' dt); the first times the peak passes each level, the peak and
    half-maximum width at the sample times, and t* of the Riccati blow-up m ≈ C/(t* − t) through
    the last two levels passed."""
    model = RadialModel(n)
    total0 = model.total()
    first = {lv: np.nan for lv in levels}
    at = {}
    samples = sorted(sample)
    wall = _time.perf_counter()
    steps = 0
    while model.t < t_end - 1e-12:
        nxt = min([s for s in samples if s > model.t + 1e-12] + [t_end])
        model.step(min(dt_max, nxt - model.t))
        steps += 1
        peak = float(model.m.max())
        for lv in levels:
            if np.isnan(first[lv]) and peak > lv:
                first[lv] = model.t
        for s in samples:
            if s not in at and model.t >= s - 1e-12:
                at[s] = (peak, radial_half_width(model))
        if peak > cap:
            break
    passed = [(lv, t) for lv, t in first.items() if np.isfinite(t)]
    t_star = np.nan
    if len(passed) >= 2:
        (l1, t1), (l2, t2) = passed[-2], passed[-1]
        t_star = t2 + (t2 - t1) * l1 / (l2 - l1)  # C/(t* − t1) = l1, C/(t* − t2) = l2
    return {
        "cells": n,
        "dr": model.dr,
        "t_star": t_star,
        "t_final": model.t,
        "steps": steps,
        "first_passage": first,
        "at": at,
        "total_drift": model.total() / total0 - 1,
        "wall": _time.perf_counter() - wall,
    }


def radial_half_width(model: RadialModel) -> float:
    """The radius where m falls to half its central peak (linear interpolation), doubled: a FWHM."""
    m = model.m
    i = int(np.argmax(m))
    half = 0.5 * m[i]
    below = np.flatnonzero(m[i:] < half)
    if not below.size:
        return 2 * model.R
    j = i + below[0]
    r0, r1, m0, m1 = model.rc[j - 1], model.rc[j], m[j - 1], m[j]
    return 2 * float(r0 + (half - m0) * (r1 - r0) / (m1 - m0))


# ----------------------------------------------------------------------------- 2D refinement

#: the 2D cases: (label, method, resolution: FD grid or FEM mesh size, FEM bound-myosin order)
CASES = [(f"FD {g}²", "fd", g, 0) for g in (32, 64, 128, 256)] + [
    (f"FEM P{o} h={h:g}", "fem", h, o) for o in (0, 1) for h in (0.04, 0.02, 0.01)
]
SAMPLE_TIMES = (0.5, 1.0, 1.5, 2.0)


def case_scene_2d(method: str, resolution, order: int, end: float):
    """The Fig 3b top scene (the study's toml: m = b = the spot, dt = 1e-3) on FD or FEM."""
    import dataclasses

    from studies.fig3b_steady_myosin.fig3b_steady_myosin import case_scene

    scene = case_scene(FIG3B.d0, int(resolution) if method == "fd" else 64, 1e-3, end, "spot")
    if method == "fem":
        solver = dataclasses.replace(scene.solver, method="fem", mesh_size=float(resolution), myosin_order=order)
        scene = dataclasses.replace(scene, solver=solver, name=f"{scene.name}-fem-P{order}-{resolution:g}")
    return scene


def peak_and_width(model, m) -> tuple[float, float]:
    """(max m over its values, the diameter 2 √(A/π) of the area A where the cell values exceed half of it)."""
    tr = model.transport
    if model.kind == "fd":
        values, area = np.asarray(m).ravel(), np.full(np.size(m), model.grid.hx * model.grid.hy)
    else:
        values, area = tr.cell_values(m), tr.areas
    peak = float(np.max(m))
    return peak, float(2 * np.sqrt(area[values > 0.5 * peak].sum() / np.pi))


def refinement_case(label, method, resolution, order, end=2.0, cap=1e3, levels=LEVELS) -> dict:
    """One 2D run to `end` (or until the peak passes `cap`): the first passage times of the peak
    through the levels, and (peak, width, wall time since the start) at SAMPLE_TIMES."""
    from femfib.model import build_model
    from femfib.stepping.stepper import SimulationError, steps

    scene = case_scene_2d(method, resolution, order, end)
    first = {lv: None for lv in levels}
    at, low, total0, drift, status = {}, np.inf, None, 0.0, "end"
    wall = _time.perf_counter()
    model = build_model(scene)  # the build is part of the cost
    try:
        for s in steps(scene, model):
            peak = float(np.max(s.m))
            low = min(low, float(np.min(s.m)))
            tot = model.transport.total(s.m, s.b)
            total0 = tot if total0 is None else total0
            drift = max(drift, abs(tot / total0 - 1))
            for lv in levels:
                if first[lv] is None and peak > lv:
                    first[lv] = s.t
            for ts in SAMPLE_TIMES:
                if ts not in at and s.t >= ts - 1e-9:
                    at[ts] = (*peak_and_width(model, s.m), _time.perf_counter() - wall)
            if peak > cap:
                status = f"peak > {cap:g} at t = {s.t:.3f}"
                break
    except SimulationError as e:
        status = f"failed: {e}"
    return {
        "label": label,
        "method": method,
        "resolution": resolution,
        "order": order,
        "first_passage": first,
        "at": {str(k): v for k, v in at.items()},
        "min_m": low,
        "total_drift": drift,
        "status": status,
        "wall": _time.perf_counter() - wall,
    }


def _fmt(x, spec=".3f"):
    return "—" if x is None or (isinstance(x, float) and not np.isfinite(x)) else format(x, spec)


def report(radial_rows: list[dict], refinement_rows: list[dict]) -> str:
    """The refinement tables (markdown): radial and 2D, peak and width at fixed times and the first
    passage times of the peak through the levels."""
    lv = [str(float(x)) for x in LEVELS]
    lines = ["### 1D radial model (disk R = 0.5, dt ≤ 1e-3)", ""]
    lines.append(
        "| cells | Δr | peak m, t = 0.5 | FWHM, t = 0.5 | peak m, t = 1 | FWHM, t = 1 | "
        + " | ".join(f"t(m > {float(x):g})" for x in LEVELS)
        + " | Riccati t* | ∫(m+b) drift |"
    )
    lines.append("|" + "---|" * (7 + len(LEVELS) + 1))
    for r in radial_rows:
        at, fp = r["at"], {str(float(k)): v for k, v in r["first_passage"].items()}
        a05, a1 = at.get("0.5", at.get(0.5)), at.get("1.0", at.get(1.0))
        lines.append(
            f"| {r['cells']} | {r['dr']:.3g} | {a05[0]:.4f} | {a05[1]:.4f} | {a1[0]:.4f} | {a1[1]:.4f} | "
            + " | ".join(_fmt(fp.get(k)) for k in lv)
            + f" | {_fmt(r['t_star'])} | {r['total_drift']:.0e} |"
        )
    lines += ["", "### 2D, the unit square (dt = 1e-3; FWHM: diameter of the area above half the peak)", ""]
    lines.append(
        "| case | peak, t = 0.5 | FWHM | peak, t = 1 | FWHM | peak, t = 1.5 | FWHM | "
        + " | ".join(f"t(m > {float(x):g})" for x in LEVELS)
        + " | min m | ∫(m+b) drift | wall to t = 1 (s) | status |"
    )
    lines.append("|" + "---|" * (7 + len(LEVELS) + 4))
    for r in refinement_rows:
        at, fp = r["at"], r["first_passage"]
        cell = lambda t, i: _fmt(at[t][i], ".4g") if t in at else "—"
        lines.append(
            f"| {r['label']} | {cell('0.5', 0)} | {cell('0.5', 1)} | {cell('1.0', 0)} | {cell('1.0', 1)} | "
            f"{cell('1.5', 0)} | {cell('1.5', 1)} | "
            + " | ".join(_fmt(fp.get(k)) for k in lv)
            + f" | {r['min_m']:.1e} | {r['total_drift']:.0e} | {cell('1.0', 2)} | {r['status']} |"
        )
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--case", type=int, default=None, help="run one 2D case (index into CASES) and print its JSON")
    ap.add_argument("--radial", action="store_true", help="the radial runs only")
    ap.add_argument("--end", type=float, default=2.0, help="--case: the run's end time")
    ap.add_argument("--report", action="store_true", help="write collapse.md from radial.json and refinement.json")
    args = ap.parse_args(argv)
    if args.report:
        radial = json.loads((OUT / "radial.json").read_text())
        refinement = json.loads((OUT / "refinement.json").read_text())
        (OUT / "collapse.md").write_text(report(radial, refinement))
        print((OUT / "collapse.md").read_text())
        return
    if args.case is not None:
        print(json.dumps(refinement_case(*CASES[args.case], end=args.end)))
        return
    OUT.mkdir(parents=True, exist_ok=True)
    p = FIG3B
    print(f"η = λ + 4μ/3 = {p.eta:.4g}; every wavenumber grows where m > α η = {p.alpha * p.eta:.4g}")
    for m0 in (0.0314, 0.3, 1.0):
        lo, hi = unstable_band(m0)
        print(f"  m₀ = {m0}: unstable band k ∈ ({lo:.3g}, {hi:.3g}); rate at k = 1e4: {growth_rate(1e4, m0):.4f}")
    rows = []
    for n in (250, 500, 1000) if args.quick else (250, 500, 1000, 2000, 4000, 8000, 16000):
        r = radial_run(n, 2.0, sample=(0.5, 1.0, 1.5, 2.0), cap=200.0)
        rows.append(r)
        print(json.dumps({k: v for k, v in r.items()}, default=str), file=sys.stderr, flush=True)
    (OUT / ("radial_quick.json" if args.quick else "radial.json")).write_text(json.dumps(rows, indent=1, default=str))


if __name__ == "__main__":
    main()
