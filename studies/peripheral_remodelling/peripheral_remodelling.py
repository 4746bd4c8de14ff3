"""The flagship's peripheral fibers (Figs 7/8, S4) with turnover and with reinforcement: what the
cut piece's apparent F_s/K_E becomes, and whether a fit of the recoil alone tells the models apart.

The scene is the flagship's (studies/fig7_fig8_peripheral_fibers: four fibers 0.1 from the edges
of the unit square, 0.75 long, ends adhered with k = 100, K_E = 0.25, K_B = 0.001, ξ = 0.035,
F_s = 0.05, v0 = 15) in a **passive network** (μ = 0.6, λ = 0.4, no myosin): the flagship's own
start, the steady bound myosin of Fig 3b, is being replaced (the model's myosin collapses in finite
time at the paper's parameters), so this study does not depend on it. ``run(myosin=...)`` takes a
``[myosin]`` table (a spot, or ``from_file`` of a converged start) to rerun it on an active network.
The left fiber is cut at t_cut (``remove`` nodes taken out so that the cut is resolved); the piece
``left.0`` retracts. Models of every fiber:

- ``kelvin-voigt``: the paper's fiber;
- ``maxwell``: turnover τ (``fiber.turnover``): the rest length relaxes towards the length, so an
  unloaded piece keeps shortening at (F_s/K_E)/τ after its Kelvin–Voigt retraction;
- ``reinforced stall force`` / ``reinforced cross-section`` (``fiber.reinforcement``): the factor
  φ grows while the held fibers bear more than the threshold per unit of it (F_s = 0.05 against
  0.04) up to max_factor, and decays at ``decay`` once the cut piece bears nothing. A reinforced
  stall force raises F_s/K_E by φ; a reinforced cross-section scales K_E, ξ and F_s together
  (F_s/K_E stays) and so stiffens the fiber against the network's drag.

Measured per model: the piece's exponential fit L(t) = L∞ + (L(t0) − L∞) e^{−(t−t0)/τ_L} from
fit_delay after the cut (the flagship study's S4 fit), its apparent F_s/K_E = 1 − L∞/L_rest, and
the factor φ at the cut. Then the fits (presets with ``fits``): each remodelling model's recoil
(the piece's length at n_data times, with 1 % noise: sd = 0.01 × its retraction) is fitted by
``femfib.tools.fit.fit`` (the network-corrected fit of ``femfib fit``) with the Kelvin–Voigt scene,
K_E and F_s free, and with its own model (K_E and F_s free, its turnover or reinforcement known). A
recoil tells the models apart where the Kelvin–Voigt fit's residual is well above the noise
(χ²/dof ≫ 1) while its own model's is not; where both fit, the recoil does not, and the
Kelvin–Voigt values it gives are those a Kelvin–Voigt reading of the experiment would report.

Written (``output/<preset>/``): ``recoil.csv`` (every model's piece length), ``summary.csv`` and ``.md``,
``fits.csv``, ``recoil.png``.

    OMP_NUM_THREADS=1 .venv/bin/python -m studies.peripheral_remodelling.peripheral_remodelling --preset moderate
    ... --myosin-from START.npz     # on an active network, from a saved myosin start
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import numpy as np

import femfib
from femfib.tools.analysis import exponential_fit
from studies.common import draw_figures, output_dir, paper_numbers, pyplot, write_csv
from studies.fig7_fig8_peripheral_fibers.fig7_fig8_peripheral_fibers import FIBER, MYOSIN, NETWORK, peripheral_fibers

#: the remodelling keys each model adds to every fiber
MODELS = {
    "kelvin-voigt": {},
    "maxwell": {"turnover": 20.0},
    "reinforced stall force": {
        "reinforcement": {"threshold": 0.04, "growth": 0.5, "decay": 0.1, "scales": "stall-force", "max_factor": 2.0}
    },
    "reinforced cross-section": {
        "reinforcement": {"threshold": 0.04, "growth": 0.5, "decay": 0.1, "scales": "cross-section", "max_factor": 2.0}
    },
}


@dataclass(frozen=True)
class Preset:
    grid: int = 32
    n_points: int = 24
    remove: int = 2  # nodes taken out with the cut: a gap of 3 segments, resolved at this grid
    dt: float = 1e-3  # the first step (adaptive steps)
    tol: float = 1e-4
    t_cut: float = 8.0  # the reinforcement saturates before it (φ = 2 at t ≈ 5.5)
    after: float = 20.0
    fit_delay: float = 1.0
    save_every: float = 0.1
    fits: bool = True
    n_data: int = 30
    noise: float = 0.01
    workers: int = 1


PRESETS = {
    "coarse": Preset(grid=16, n_points=16, tol=1e-3, t_cut=6.0, after=6.0, save_every=0.2, fits=False),
    "moderate": Preset(),
    # the coarse runs with the fits (a slow test runs it)
    "coarse-fit": Preset(grid=24, n_points=16, tol=1e-3, t_cut=6.0, after=8.0, save_every=0.2, n_data=20),
}


def rest_length(p: Preset) -> float:
    """The rest length of the cut piece left.0 (its n_points//2 − 1 segments)."""
    return 0.75 * (p.n_points // 2 - 1) / (p.n_points - 1)


def scene(p: Preset, model: str, myosin: dict | None = None, name: str | None = None) -> dict:
    """The four peripheral fibers of `model` in the network (passive unless `myosin` is given), the
    left one cut at t_cut."""
    fibers = peripheral_fibers(p.n_points)
    for f in fibers:
        f.update(MODELS[model])
    d = {
        "name": name or f"peripheral-{model.replace(' ', '-')}",
        "network": NETWORK,
        "fiber": fibers,
        "event": [
            {"time": p.t_cut, "ablate": {"fiber": "left", "after_node": p.n_points // 2 - 1, "remove": p.remove}}
        ],
        "time": {"dt": p.dt, "end": p.t_cut + p.after, "save_every": p.save_every, "adaptive": {"tol": p.tol}},
        "solver": {"method": "fd", "grid": p.grid, "coupling": "implicit", "stiff_forces": "implicit"},
    }
    if myosin is not None:
        d["myosin"] = myosin
    return d


def piece_fit(t, L, p: Preset) -> dict:
    """The flagship's S4 fit of the piece from fit_delay after the cut: τ_L, L∞, apparent F_s/K_E."""
    ok = np.isfinite(L)
    tau, L_inf, L0 = exponential_fit(t[ok], L[ok], t_start=p.t_cut + p.fit_delay)
    rest = rest_length(p)
    window = ok & (t >= p.t_cut + p.fit_delay)  # the points exponential_fit takes
    t0 = float(t[window][0])
    model = L_inf + (L0 - L_inf) * np.exp(-(t[window] - t0) / tau)
    return {
        "tau_L": tau,
        "final_length": L_inf,
        "rest_length": rest,
        "apparent_Fs_over_KE": 1.0 - L_inf / rest,
        "true_Fs_over_KE": FIBER["Fs"] / FIBER["KE"],
        "length_at_end": float(L[ok][-1]),
        "shortest_length": float(L[ok].min()),
        # how well one exponential describes the recoil, relative to the piece's retraction
        "exponential_fit_rms_over_retraction": float(np.sqrt(np.mean((L[window] - model) ** 2)))
        / float(L[ok][0] - L[ok].min()),
    }


def _factor_at_cut(run, p: Preset) -> float:
    before = [s for s in run.states if s.t < p.t_cut - 1e-9]
    return float(np.mean(before[-1].fiber("left").factor)) if before else math.nan


def data_of(run, p: Preset, rng) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(times after the cut, noise-free length, noisy length, noise sd) of the piece at n_data times."""
    from femfib.tools.fit import model_series

    t = np.linspace(0.1, p.after, p.n_data)
    L = model_series(run, ["length:left.0"], t + p.t_cut)["length:left.0"]
    sd = p.noise * float(L[0] - L[-1])
    return t, L, L + rng.normal(0.0, sd, len(L)), sd


def _fit_row(data_model, fit_model, res, sd, n) -> dict:
    dof = n - len(res.parameters)
    row = {
        "data": data_model,
        "fitted_with": fit_model,
        "forward_runs": res.forward_runs,
        "residual_rms": res.residual_norm / math.sqrt(n),
        "noise_sd": sd,
        "chi2_per_dof": (res.residual_norm / sd) ** 2 / dof,
    }
    for i, q in enumerate(res.parameters):
        row[q.name] = float(res.value[i])
        row[f"{q.name}_stderr"] = float(res.stderr[i])
    return row


def fits(p: Preset, runs: dict, myosin: dict | None, seed: int = 36) -> list[dict]:
    """Each remodelling model's noisy recoil fitted with the Kelvin–Voigt scene and with its own."""
    from femfib.tools.fit import fit

    rng = np.random.default_rng(seed)
    rows = []
    start = {"KE": 1.2 * FIBER["KE"], "Fs": 0.8 * FIBER["Fs"]}
    for model, run in runs.items():
        t, _, y, sd = data_of(run, p, rng)
        data = {"time": t, "length:left.0": y}
        for fit_model in dict.fromkeys(("kelvin-voigt", model)):
            base = scene(p, fit_model, myosin)
            res = fit(base, data, ["KE", "Fs"], start=start, workers=p.workers, progress=False)
            rows.append(_fit_row(model, fit_model, res, sd, len(t)))
    return rows


def run(preset: str = "coarse", out=None, myosin: dict | None = None) -> dict:
    """Every model's run and piece fit (and the recoil fits where the preset has them)."""
    p = PRESETS[preset]
    rows, curves, runs = [], {}, {}
    for model in MODELS:
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", femfib.UnresolvedCutWarning)
            r = femfib.simulate(scene(p, model, myosin), progress=False)
        t, L = np.asarray(r.series["time"]), np.asarray(r.series["length:left.0"])
        row = {"model": model, "status": r.status, **piece_fit(t, L, p)}
        row["factor_at_cut"] = _factor_at_cut(r, p)
        row["seconds"] = time.perf_counter() - t0
        rows.append(row)
        curves[model] = (t, L)
        runs[model] = r
    fit_rows = fits(p, runs, myosin) if p.fits else []
    start = "passive network" if myosin is None else "myosin as given"
    res = {
        "paper": paper_numbers(__file__),
        "femfib-fd": {"preset": p, "start": start, "summary": rows, "fits": fit_rows, "curves": curves},
    }
    write(res, output_dir(__file__, out, preset))
    return res


def summary(res) -> str:
    r = res["femfib-fd"]
    lines = [
        f"start: {r['start']}",
        "| model | τ_L | final length | apparent F_s/K_E | exponential fit's rms / retraction | shortest | "
        "at the end | φ at the cut |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s in r["summary"]:
        lines.append(
            f"| {s['model']} | {s['tau_L']:.3f} | {s['final_length']:.4f} | {s['apparent_Fs_over_KE']:.4f} | "
            f"{s['exponential_fit_rms_over_retraction']:.2e} | {s['shortest_length']:.4f} | {s['length_at_end']:.4f} | "
            f"{s['factor_at_cut']:.3f} |"
        )
    if r["fits"]:
        lines += ["", "| data | fitted with | K_E | F_s | χ²/dof | forward runs |", "|---|---|---|---|---|---|"]
        for f in r["fits"]:
            lines.append(
                f"| {f['data']} | {f['fitted_with']} | {f['KE']:.4f} | {f['Fs']:.4f} | {f['chi2_per_dof']:.2f} | "
                f"{f['forward_runs']} |"
            )
    return "\n".join(lines)


def write(res, outdir):
    r = res["femfib-fd"]
    write_csv(outdir / "summary.csv", [{"start": r["start"], **s} for s in r["summary"]])
    (outdir / "summary.md").write_text(summary(res) + "\n")
    if r["fits"]:
        write_csv(outdir / "fits.csv", r["fits"])
    p = r["preset"]
    recoil = []
    for model, (t, L) in r["curves"].items():
        recoil += [
            {"model": model, "time": float(a), "length:left.0": float(b)} for a, b in zip(t, L) if np.isfinite(b)
        ]
    write_csv(outdir / "recoil.csv", recoil)
    draw_figures(_figure, outdir, r, p)


def _figure(outdir, r, p: Preset):
    plt = pyplot()

    fig, ax = plt.subplots(1, 2, figsize=(12, 4.3))
    for i, (model, (t, L)) in enumerate(r["curves"].items()):
        ok = np.isfinite(L)
        ax[0].plot(t[ok] - p.t_cut, L[ok], color=f"C{i}", label=model)
        s = next(x for x in r["summary"] if x["model"] == model)
        ax[0].axhline(s["final_length"], color=f"C{i}", lw=0.6, ls=":")
    ax[0].axhline(rest_length(p) * (1 - FIBER["Fs"] / FIBER["KE"]), color="k", lw=0.6, ls="--", label="isolated L∞")
    ax[0].set_xlabel("time after the cut")
    ax[0].set_ylabel("length of the piece left.0")
    ax[0].set_title(f"the cut piece ({r['start']}); dotted: the fits' L∞", fontsize=9)
    ax[0].legend(fontsize=7)
    models = [s["model"] for s in r["summary"]]
    ax[1].bar(
        range(len(models)),
        [s["apparent_Fs_over_KE"] for s in r["summary"]],
        color=[f"C{i}" for i in range(len(models))],
    )
    ax[1].axhline(FIBER["Fs"] / FIBER["KE"], color="k", ls="--", lw=0.8, label="true F_s/K_E")
    ax[1].set_xticks(range(len(models)), models, rotation=15, fontsize=8)
    ax[1].set_ylabel("apparent F_s/K_E = 1 − L∞/L_rest")
    ax[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(outdir / "recoil.png", dpi=100)
    plt.close(fig)


def main(argv=None):
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", choices=tuple(PRESETS), default="coarse")
    ap.add_argument("--out", default=None, help="output folder (default: studies/<name>/output/<preset>)")
    ap.add_argument(
        "--myosin-from",
        default=None,
        metavar="NPZ",
        help="start the network from this saved myosin (an .npz femfib wrote: the flagship's start) instead of passive",
    )
    args = ap.parse_args(argv)
    myosin = None if args.myosin_from is None else {**MYOSIN, "from_file": str(args.myosin_from)}
    res = run(args.preset, args.out, myosin=myosin)
    print(summary(res))


if __name__ == "__main__":
    main()
