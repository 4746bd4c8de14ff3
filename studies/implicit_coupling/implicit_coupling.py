"""What femfib's implicit coupling buys on the Fig 5 scene, measured against the paper's FPI.

The Fig 5 fiber (from (0.125, 0.1) to (0.875, 0.1), rest length 0.75, K_E = 2, F_s = 0.5,
v0 = 15, Nb = 60) in a passive network (μ = 0.6, λ = 0.4), FD grid 100, dt = 1e-3, T = 3.

1. The largest ξ at which the paper's FPI converges, for FD (grid 100) and FEM (P2, fiber mesh
   size matched to the FD hydrodynamic radius): from the spectral radius ρ(M C) of mobility ×
   dashpot at t = 0 (FPI converges iff ρ < 1; ρ is linear in ξ + F_s/v0), checked by a run just
   below and just above it.
2. Implicit coupling at ten times that ξ: it runs, and L(t) stays finite and contracts.
3. Where both run: implicit against FPI (both at tol 1e-10): max relative difference in L(t).
4. FEM + implicit at the paper's parameters (ξ = 0.018, where FEM + FPI diverges): τ_L against
   FD + FPI, with the fiber mesh size matched to the FD hydrodynamic radius.
5. A step ten times the paper's: implicit coupling with implicit stiff forces (backward Euler and
   trapezoidal) at dt = 1e-2
   against a dt = 1e-4 reference: τ_L difference.

    python -m studies.implicit_coupling.implicit_coupling --preset paper
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import femfib
from femfib import fibers as fib
from femfib.coupling.base import mobility
from femfib.stepping.stepper import SimulationError
from femfib.tools.analysis import exponential_fit
from studies.common import cli, output_dir, paper_numbers, write_csv


@dataclass(frozen=True)
class Preset:
    grid: int = 100
    n_points: int = 60
    end: float = 3.0
    dt: float = 1e-3
    dt_ref: float = 1e-4
    dt_big: float = 1e-2
    fem_mesh_size: float = 0.0553  # P2 mesh size whose r_h matches FD grid 100 (studies/fem_fd_fiber_crosscheck)


PRESETS = {
    "coarse": Preset(grid=32, n_points=20, end=0.3, dt=2e-3, dt_ref=5e-4, dt_big=1e-2, fem_mesh_size=0.17),
    "paper": Preset(),
}


def scene(p: Preset, xi, coupling="fpi", method="fd", dt=None, tol=1e-5, stiff="explicit", end=None):
    return {
        "name": "fig5",
        "network": {"mu": 0.6, "lam": 0.4},
        "fiber": [
            {
                "name": "f",
                "points": [[0.125, 0.1], [0.875, 0.1]],
                "n_points": p.n_points,
                "KE": 2.0,
                "xi": xi,
                "Fs": 0.5,
                "v0": 15.0,
            }
        ],
        "time": {"dt": dt or p.dt, "end": p.end if end is None else end, "save_every": 0.01},
        "solver": {
            "method": method,
            "grid": p.grid,
            "mesh_size": p.fem_mesh_size,
            "fiber_mesh_size": p.fem_mesh_size,
            "coupling": coupling,
            "tol": tol,
            "stiff_forces": stiff,
        },
    }


def critical_xi(p: Preset, method: str) -> dict:
    """ξ at which ρ(M C) = 1 for the initial fiber (ρ ∝ ξ + F_s/v0)."""
    s = femfib.load_scene(scene(p, 0.0, method=method))
    model = femfib.build_model(s)
    st = fib.initial_state(s.fibers[0])
    P = model.network.interpolation(st.X)
    _, M = mobility(model.network, P)
    C1 = fib.dashpot_matrix(st.X, st.dq, 1.0, 0.0, 15.0).toarray()  # dashpot for ξ + F_s/v0 = 1
    rho1 = float(np.max(np.abs(np.linalg.eigvals(M @ C1))))
    return {"rho_per_unit_damping": rho1, "xi_critical": 1.0 / rho1 - 0.5 / 15.0}


def _run(d):
    try:
        return femfib.simulate(d, progress=False), ""
    except SimulationError as e:
        return None, str(e)[:120]


def _tau(run):
    return exponential_fit(run.series["time"], run.series["length:f"])[0]


def large_step(p: Preset) -> dict:
    """τ_L at dt ten times the paper's, implicit coupling, for both implicit treatments of the
    stiff forces (backward Euler: first order; trapezoidal: second), against dt = dt_ref."""
    ref, _ = _run(scene(p, 0.018, "implicit", dt=p.dt_ref, stiff="trapezoidal"))
    tau_ref = _tau(ref) if ref else np.nan
    out = {}
    for stiff in ("implicit", "trapezoidal"):
        big, msg = _run(scene(p, 0.018, "implicit", dt=p.dt_big, stiff=stiff))
        tau = _tau(big) if big else np.nan
        out[f"large_step_{stiff}"] = {
            "dt_ref": p.dt_ref,
            "tau_ref": tau_ref,
            "dt": p.dt_big,
            "tau": tau,
            "relative_difference": abs(tau - tau_ref) / tau_ref,
            "message": msg,
        }
    return out


def run(preset: str = "coarse", method: str = "fd", out=None) -> dict:
    p = PRESETS[preset]
    res: dict = {}
    for m in ("fd", "fem"):
        res[f"critical_{m}"] = critical_xi(p, m)
    xc = res["critical_fd"]["xi_critical"]
    probe_end = min(p.end, 0.2)
    if xc > 0:
        below, _ = _run(scene(p, 0.8 * xc, "fpi", end=probe_end))
        above, msg = _run(scene(p, 1.5 * xc, "fpi", end=probe_end))
        res["fpi_check_fd"] = {
            "xi_below": 0.8 * xc,
            "runs_below": below is not None,
            "xi_above": 1.5 * xc,
            "runs_above": above is not None,
            "message_above": msg,
        }
    xi10 = 10 * max(xc, 0.018)
    big, msg = _run(scene(p, xi10, "implicit"))
    res["implicit_at_10x"] = {
        "xi": xi10,
        "ran": big is not None,
        "message": msg,
        "L_end": float(big.series["length:f"][-1]) if big else np.nan,
        "solves_per_step": float(big.series["iterations"][1:].mean()) if big else np.nan,
    }
    xi_both = 0.5 * xc if xc > 0 else 0.0
    a, _ = _run(scene(p, xi_both, "fpi", tol=1e-10))
    b, _ = _run(scene(p, xi_both, "implicit", tol=1e-10))
    if a and b:
        La, Lb = a.series["length:f"], b.series["length:f"]
        res["implicit_vs_fpi"] = {"xi": xi_both, "max_relative_difference_L": float(np.abs(La - Lb).max() / La[0])}
    fd, _ = _run(scene(p, 0.018, "fpi"))
    fem_fpi, fem_msg = _run(scene(p, 0.018, "fpi", method="fem", end=probe_end))
    fem, msg = _run(scene(p, 0.018, "implicit", method="fem"))
    res["fem_implicit_fig5"] = {
        "fd_fpi_tau_L": _tau(fd) if fd else np.nan,
        "fem_fpi_runs": fem_fpi is not None,
        "fem_fpi_message": fem_msg,
        "fem_implicit_tau_L": _tau(fem) if fem else np.nan,
        "message": msg,
    }
    if fd and fem:
        res["fem_implicit_fig5"]["relative_difference"] = abs(_tau(fem) - _tau(fd)) / _tau(fd)
    res.update(large_step(p))
    results = {"paper": paper_numbers(__file__), "femfib": res}
    outdir = output_dir(__file__, out, preset)
    rows = [{"part": k, "quantity": q, "value": v} for k, d in res.items() for q, v in d.items()]
    write_csv(outdir / "implicit_coupling.csv", rows)
    return results


def main(argv=None):
    args = cli(__doc__.splitlines()[0]).parse_args(argv)
    for k, v in run(args.preset, args.method, args.out)["femfib"].items():
        print(k, v)


if __name__ == "__main__":
    main()
