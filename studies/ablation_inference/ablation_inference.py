"""Ablation inference: can the network-corrected fit (femfib.fit) recover fiber parameters from a
recoil, where the experimentalists' isolated Kelvin–Voigt fit is biased?

Synthetic recoils are made by femfib itself with known (true) parameters; the fit sees only the
data (the length of the cut piece at the data times) and a scene whose fitted keys start 50 % off
(K_E × 1.5, F_s × 0.5, ξ × 1.5). Cases:

- ``passive``: one adhered fiber cut in the middle at t = 0 in a passive network (FD, unit square);
  fitted K_E and F_s (ξ known). The cheapest: its 20-draw coverage is made of full nonlinear fits.
- ``flagship``: the flagship's cut piece (studies/fig7_fig8_peripheral_fibers): four peripheral
  fibers in the contractile network, the left one cut at t_cut; the myosin starts from the spot
  itself (not the Fig 3b steady state: shorter runs). Fitted K_E and F_s.
- ``concave-cell``: a fiber lining the concave arc of the cell pinned at four corners
  (studies/cell_outline_fibers, FEM), the left one cut at t = 0, in a *passive* network (shorter
  runs than the active one). Fitted K_E and F_s.
- ``passive-3``: the passive case with K_E, ξ and F_s all fitted: how much the data determine.

Per case: the noise-free fit (recovery of the truth; forward runs, wall time), fits at 1 % and 5 %
noise (Gaussian, sd = level × the piece's retraction L(first datum) − L(last datum)), and the
coverage of the 95 % intervals over `draws` noise draws; the naive isolated fit's τ, apparent
F_s/K_E and implied ξ (anchored on the true K_E) beside the truth.

Coverage. On ``passive`` every draw is a full fit (warm-started at the noise-free optimum). On the
other cases a draw reuses the noise-free case's Jacobian J at the truth: the linearised estimate
θ̂ = θ* + (JᵀJ)⁻¹Jᵀε, s² = |(I − J(JᵀJ)⁻¹Jᵀ)ε|²/(n − p), interval θ̂ ± t_{n−p} s √diag((JᵀJ)⁻¹)
— exact for a model linear over the noise's reach. It is checked against the full fits on
``passive`` (both coverages are reported there).

Forward runs use adaptive time stepping (time.adaptive.tol). Presets: ``coarse`` (coarse grids,
short runs, few draws: what the test runs), ``paper`` (the cases above at moderate resolution, 20
draws; about 9 minutes on the 2 shared cores here, 20–30 before stop 19).

    python -m studies.ablation_inference.ablation_inference --preset paper
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import femfib
from femfib.tools.fit import FitError, fit, model_series, naive_fit, rest_length
from femfib.tools.fit_report import write_fit
from femfib.tools.sweep import dask_client
from studies.common import cli, output_dir, paper_numbers, write_csv

TRUTH = {
    "passive": dict(KE=1.0, xi=0.035, Fs=0.2),
    "flagship": dict(KE=0.25, xi=0.035, Fs=0.05),
    "concave-cell": dict(KE=1.0, xi=0.035, Fs=0.2),
}
START = dict(KE=1.5, xi=1.5, Fs=0.5)  # starting value = truth × this (50 % off)
V0 = 15.0
# the slip law of studies/cell_outline_fibers: node mobility of a fiber of radius a on any grid, so the
# coarse grids here recoil as a fine one would (r_h > a on every grid used)
SLIP = dict(motion="slip", radius=0.003)
CASES = ("passive", "flagship", "concave-cell", "passive-3")
#: relative forward-difference step of the fits (femfib.fit's default 5e-3 unless given here): with three
#: parameters the ξ direction is weak and, at 5e-3, its Jacobian column drowns in the adaptive steps'
#: noise (the fit then stalls 14 % off in K_E: output/paper, passive-3); 2e-2 lifts it above it
REL_STEP: dict = {"passive-3": 2e-2}


@dataclass(frozen=True)
class Preset:
    fd_grid: int = 32
    n_points: int = 24
    tol: float = 3e-4  # time.adaptive.tol of the forward runs
    dt: float = 0.02
    passive_end: float = 4.0
    flagship_cut: float = 1.0
    flagship_after: float = 10.0
    concave_end: float = 4.0
    fem_mesh_size: float = 0.08
    fem_fiber_mesh_size: float = 0.04
    n_data: int = 40
    draws: int = 20
    full_draws: int = 20  # of those, on the passive case, full nonlinear fits
    full_levels: tuple = (0.05,)  # the noise levels whose draws are full fits there
    levels: tuple = (0.01, 0.05)
    cases: tuple = CASES
    workers: int = 2


PRESETS = {
    "coarse": Preset(
        fd_grid=16,
        n_points=12,
        tol=1e-3,
        passive_end=3.0,
        n_data=20,
        draws=5,
        full_draws=1,
        levels=(0.05,),
        cases=("passive",),
    ),
    "paper": Preset(),
}


# ----------------------------------------------------------------------------- scenes (the truth)


def _time(p: Preset, end: float) -> dict:
    return {"dt": p.dt, "end": end, "save_every": end / 80, "adaptive": {"tol": p.tol}}


def _fiber(name, points_or_geometry, n, truth, **extra) -> dict:
    g = {"points": points_or_geometry} if isinstance(points_or_geometry, list) else points_or_geometry
    return {
        "name": name,
        **g,
        "n_points": n,
        "KB": 0.0,
        "v0": V0,
        "adhesion": {"k": 100.0, "nodes": "ends"},
        **SLIP,
        **truth,
        **extra,
    }


def passive_scene(p: Preset) -> tuple[dict, float, str]:
    t = TRUTH["passive"]
    d = {
        "name": "passive-recoil",
        "domain": {"shape": "rectangle", "size": [1.0, 1.0]},
        "network": {"mu": 0.6, "lam": 0.4},
        "fiber": [_fiber("fiber", [[0.2, 0.5], [0.8, 0.5]], p.n_points, t)],
        "event": [{"time": 0.0, "ablate": {"fiber": "fiber", "after_node": p.n_points // 2 - 1}}],
        "time": _time(p, p.passive_end),
        "solver": {"method": "fd", "grid": p.fd_grid, "coupling": "implicit", "stiff_forces": "implicit"},
    }
    return d, 0.0, "fiber.0"


def flagship_scene(p: Preset) -> tuple[dict, float, str]:
    from studies.fig7_fig8_peripheral_fibers import fig7_fig8_peripheral_fibers as flag

    t = TRUTH["flagship"]
    fibers = flag.peripheral_fibers(p.n_points)
    for f in fibers:
        f.update(t, KB=flag.FIBER["KB"], v0=flag.FIBER["v0"], **SLIP)
    end = p.flagship_cut + p.flagship_after
    d = {
        "name": "flagship-recoil",
        "network": dict(flag.NETWORK),
        "myosin": {**flag.MYOSIN, "bound": flag.SPOT, "free": flag.SPOT},
        "fiber": fibers,
        "event": [{"time": p.flagship_cut, "ablate": {"fiber": "left", "after_node": p.n_points // 2 - 1}}],
        "time": _time(p, end),
        "solver": {"method": "fd", "grid": p.fd_grid, "coupling": "implicit", "stiff_forces": "implicit"},
    }
    return d, p.flagship_cut, "left.0"


def concave_scene(p: Preset) -> tuple[dict, float, str]:
    from studies.cell_outline_fibers import cell_outline_fibers as cells

    dom, fibers, cut, after, _ = cells.cell("concave-cell", p.n_points)
    t = TRUTH["concave-cell"]
    for f in fibers:
        f.update(t, KB=0.0)
    d = {
        "name": "concave-cell-recoil",
        "domain": dom,
        "network": {"mu": 0.6, "lam": 0.4},
        "fiber": fibers,
        "event": [{"time": 0.0, "ablate": {"fiber": cut, "after_node": after}}],
        "time": _time(p, p.concave_end),
        "solver": {
            "method": "fem",
            "mesh_size": p.fem_mesh_size,
            "fiber_mesh_size": p.fem_fiber_mesh_size,
            "coupling": "implicit",
            "stiff_forces": "implicit",
        },
    }
    return d, 0.0, f"{cut}.0"


SCENES = {
    "passive": passive_scene,
    "flagship": flagship_scene,
    "concave-cell": concave_scene,
    "passive-3": passive_scene,
}
FITTED = {
    "passive": ("KE", "Fs"),
    "flagship": ("KE", "Fs"),
    "concave-cell": ("KE", "Fs"),
    "passive-3": ("KE", "xi", "Fs"),
}


def truth_of(case: str) -> dict:
    return TRUTH["passive" if case == "passive-3" else case]


# ----------------------------------------------------------------------------- one case


def synthetic(scene: dict, t_cut: float, piece: str, n_data: int) -> tuple[np.ndarray, np.ndarray]:
    """(times from the cut, the piece's length) of the true run at n_data times after the cut."""
    run = femfib.simulate(scene, progress=False)
    end = scene["time"]["end"]
    t = np.linspace(0, end - t_cut, n_data + 1)[1:]
    return t, model_series(run, [f"length:{piece}"], t + t_cut)[f"length:{piece}"]


def started(scene: dict, names) -> dict:
    d = {**scene, "fiber": [dict(f) for f in scene["fiber"]]}
    for f in d["fiber"]:
        for n in names:
            f[n] = f[n] * START[n]
    return d


def _row(case, label, res, truth, wall, draw=None) -> dict:
    row = {
        "case": case,
        "fit": label,
        "draw": draw if draw is not None else "",
        "forward_runs": res.forward_runs,
        "wall_time": wall,
        "residual_norm": res.residual_norm,
    }
    for i, q in enumerate(res.parameters):
        v, tv = res.value[i], truth[q.name]
        row[f"{q.name}"] = v
        row[f"{q.name}_true"] = tv
        row[f"{q.name}_rel_error"] = v / tv - 1
        row[f"{q.name}_determined"] = bool(res.determined[i])
        row[f"{q.name}_stderr"] = res.stderr[i]
        lo, hi = res.ci95[i]
        row[f"{q.name}_covered"] = bool(lo <= tv <= hi) if res.determined[i] else ""
    row["singular_values"] = " ".join(f"{s:.3g}" for s in res.singular_values)
    row["determined_combinations"] = "; ".join(c["name"] for c in res.combinations if c["determined"])
    return row


def _naive_row(case, t, L, scene, piece, truth) -> dict:
    sc = femfib.load_scene(scene)
    nv = naive_fit(t, L, rest_length(sc, piece), V0, {"KE": truth["KE"]})
    tau_iso = (truth["xi"] + truth["Fs"] / V0) / truth["KE"]
    return {
        "case": case,
        "naive_tau": nv.get("tau"),
        "isolated_tau_true_parameters": tau_iso,
        "naive_Fs_over_KE": nv.get("Fs_over_KE"),
        "true_Fs_over_KE": truth["Fs"] / truth["KE"],
        "naive_Fs_anchored_on_true_KE": nv.get("Fs"),
        "true_Fs": truth["Fs"],
        "naive_xi_anchored_on_true_KE": nv.get("xi"),
        "true_xi": truth["xi"],
        "naive_Fs_rel_bias": nv["Fs"] / truth["Fs"] - 1 if "Fs" in nv else math.nan,
        "naive_xi_rel_bias": nv["xi"] / truth["xi"] - 1 if "xi" in nv else math.nan,
    }


def linearised_coverage(J, names, truth, sd, draws, rng) -> dict:
    """Coverage of θ̂ ± t s √diag((JᵀJ)⁻¹) under the linearised model at the truth (J unweighted)."""
    from scipy.stats import t as student

    n, p = J.shape
    Q, R = np.linalg.qr(J)
    JtJ_inv = np.linalg.inv(R.T @ R)
    q = float(student.ppf(0.975, n - p))
    hits = np.zeros(p, int)
    for _ in range(draws):
        eps = rng.normal(0.0, sd, n)
        dx = JtJ_inv @ (J.T @ eps)
        res = eps - J @ dx
        s = math.sqrt(float(res @ res) / (n - p))
        half = q * s * np.sqrt(np.diag(JtJ_inv))
        est = np.array([truth[k] for k in names]) + dx
        hits += np.abs(est - np.array([truth[k] for k in names])) <= half
    return {f"{k}_covered": int(h) for k, h in zip(names, hits)} | {"draws": draws}


def run_case(case: str, p: Preset, client, outdir: Path, rng) -> dict:
    scene, t_cut, piece = SCENES[case](p)
    names = FITTED[case]
    truth = truth_of(case)
    col = f"length:{piece}"
    t, L = synthetic(scene, t_cut, piece, p.n_data)
    retraction = float(L[0] - L[-1])
    rows, covers = [], []
    start = started(scene, names)
    t0 = time.perf_counter()
    step = dict(rel_step=REL_STEP[case]) if case in REL_STEP else {}
    clean = fit(start, {"time": t, col: L}, list(names), client=client, progress=False, **step)
    wall = time.perf_counter() - t0
    rows.append(_row(case, "noise-free", clean, truth, wall))
    write_fit(clean, outdir / case / "noise-free")
    _figure(outdir / f"{case}.png", case, t, L, clean, truth)
    # the Jacobian at the truth (unweighted, absolute): from the noise-free fit's optimum's neighbours
    x = clean.value
    J = _jacobian(start, names, x, t, t_cut, col, client, REL_STEP.get(case, 5e-3))
    lin = {}
    for level in p.levels:
        sd = level * retraction
        for d in range(p.draws):
            y = L + rng.normal(0.0, sd, len(L))
            full = (case == "passive" and level in p.full_levels and d < p.full_draws) or d == 0
            if not full:
                continue
            t1 = time.perf_counter()
            warm = {k: float(v) for k, v in zip(names, x)}
            try:
                r = fit(scene, {"time": t, col: y}, list(names), client=client, progress=False, start=warm, **step)
            except FitError as e:
                rows.append({"case": case, "fit": f"noise {level:g}", "draw": d, "error": str(e)})
                continue
            rows.append(_row(case, f"noise {level:g}", r, truth, time.perf_counter() - t1, d))
            if d == 0:
                write_fit(r, outdir / case / f"noise-{level:g}")
        cov = {
            "case": case,
            "noise": level,
            "method": "linearised (Jacobian at the fit's optimum)",
            **linearised_coverage(J, list(names), truth, sd, p.draws, rng),
        }
        covers.append(cov)
        if case == "passive" and level in p.full_levels:
            fulls = [r for r in rows if r.get("fit") == f"noise {level:g}" and "error" not in r]
            covers.append(
                {
                    "case": case,
                    "noise": level,
                    "method": "full nonlinear fits",
                    "draws": len(fulls),
                    **{f"{k}_covered": sum(bool(r[f"{k}_covered"]) for r in fulls) for k in names},
                }
            )
        lin[level] = cov
    naive = _naive_row(case, t, L, scene, piece, truth)
    return {"rows": rows, "coverage": covers, "naive": naive, "retraction": retraction}


def _jacobian(scene, names, x, t, t_cut, col, client, rel_step=5e-3) -> np.ndarray:
    """Forward-difference Jacobian (unweighted) of the model series at x, p + 1 runs on the sweep engine."""
    from femfib.tools.fit import _Forward, read_data, resolve_parameters

    base = femfib.scene_to_dict(femfib.load_scene(scene))
    params = resolve_parameters(base, list(names))
    data = read_data({"time": t, col: np.zeros(len(t))})
    fw = _Forward(base, params, data, t_cut, client, False)
    h = rel_step * np.abs(x)
    rows = fw.evaluate([x] + [x + h[k] * np.eye(len(x))[k] for k in range(len(x))])
    m0 = rows[0]["values"][col]
    return np.column_stack([(rows[k + 1]["values"][col] - m0) / h[k] for k in range(len(x))])


# ----------------------------------------------------------------------------- the study


def run(preset="coarse", out=None, seed: int = 11) -> dict:
    """Run a preset (a name, or a Preset with `out` given) and write its tables and figures."""

    p = PRESETS[preset] if isinstance(preset, str) else preset
    outdir = output_dir(__file__, out, preset if isinstance(preset, str) else "custom")
    rng = np.random.default_rng(seed)
    client, cluster = dask_client(p.workers, None)
    cases = {}
    try:
        for case in p.cases:
            t0 = time.perf_counter()
            try:
                cases[case] = run_case(case, p, client, outdir, rng)
            except Exception as e:  # one case failing must not lose the others' numbers
                print(f"ablation_inference: {case} failed: {type(e).__name__}: {e}", flush=True)
                cases[case] = {
                    "rows": [{"case": case, "fit": "failed", "error": f"{type(e).__name__}: {e}"}],
                    "coverage": [],
                    "naive": {"case": case},
                }
            cases[case]["wall_time"] = time.perf_counter() - t0
            print(f"ablation_inference: {case} done in {cases[case]['wall_time']:.0f} s", flush=True)
            _write(outdir, cases)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return {"paper": paper_numbers(__file__), "femfib": cases}


def _write(outdir: Path, cases: dict):
    write_csv(outdir / "fits.csv", [r for c in cases.values() for r in c["rows"]])
    write_csv(outdir / "coverage.csv", [r for c in cases.values() for r in c["coverage"]])
    write_csv(outdir / "naive_bias.csv", [c["naive"] for c in cases.values()])
    write_csv(
        outdir / "wall_time.csv",
        [
            {
                "case": k,
                "wall_time_case": c["wall_time"],
                **{
                    f"wall_time_fit_{r['fit']}_{r['draw']}".replace(" ", "_"): r.get("wall_time")
                    for r in c["rows"]
                    if r.get("draw") in ("", 0)
                },
            }
            for k, c in cases.items()
        ],
    )


def _figure(path: Path, case, t, L, res, truth):
    from femfib.tools.plots import fit_figure

    fit_figure(
        res, path, title=f"ablation_inference: {case} (noise-free synthetic recoil; start 50 % off)", truth=truth
    )


def main(argv=None):
    args = cli(__doc__.splitlines()[0], presets=tuple(PRESETS)).parse_args(argv)
    res = run(args.preset, args.out)
    for case, c in res["femfib"].items():
        for r in c["rows"]:
            if r["fit"] == "noise-free":
                print(
                    case, {k: v for k, v in r.items() if k.endswith("rel_error") or k in ("forward_runs", "wall_time")}
                )
        for cv in c["coverage"]:
            print(case, cv)
        print(case, "naive:", c["naive"])


if __name__ == "__main__":
    main()
