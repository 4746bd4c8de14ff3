"""Fig S2: the centered spot at fixed μ (0.006 and 0.06), expansion viscosity λ raised from 2μ/3.

Same equations and measures as Fig 2 (see ``studies.fig2_spot_flow``); λ is log-spaced from
2μ/3 to `lam_factor` × 2μ/3. The paper: flows get slower as λ grows, but not as a clean power law.
"No clean power law" is quantified by the local log-log slope d log(speed)/d log λ between
neighbouring λ (its spread over the sweep) beside the single least-squares slope.

    python -m studies.figS2_lambda_sweep.figS2_lambda_sweep --preset paper
"""

from __future__ import annotations

import numpy as np

from femfib.tools.analysis import power_law_exponent
from studies.common import fd_study_main, paper_numbers, write_csv
from studies.fig2_spot_flow.fig2_spot_flow import profile_rows, spot_flow, stagnation_x, sweep_rows

PRESETS = {
    "coarse": dict(grid=32, n_lam=4, lam_factor=100.0),
    "paper": dict(grid=128, n_lam=9, lam_factor=100.0),
}
CENTER = (0.5, 0.5)
MUS = (0.006, 0.06)


def local_slopes(x, y) -> np.ndarray:
    return np.diff(np.log(y)) / np.diff(np.log(x))


def lam_sweep(mu: float, grid: int, n_lam: int, lam_factor: float) -> dict:
    lams = np.geomspace(2.0 * mu / 3.0, lam_factor * 2.0 * mu / 3.0, n_lam)
    flows = [spot_flow(CENTER, mu, lam, grid) for lam in lams]
    res = {k: np.array([f[k] for f in flows]) for k in ("mu", "lam", "max_speed", "max_gradient", "max_compression")}
    res.update(
        grid=grid, center=CENTER, profile_x=flows[0]["profile_x"], profile_u=np.array([f["profile_u"] for f in flows])
    )
    res["stagnation_x"] = np.array([stagnation_x(res["profile_x"], p, CENTER[0]) for p in res["profile_u"]])
    for key in ("max_speed", "max_gradient"):
        res[f"{key}_exponent"] = power_law_exponent(lams, res[key])
        res[f"{key}_local_slopes"] = local_slopes(lams, res[key])
    res["slower_as_lambda_grows"] = bool(
        np.all(np.diff(res["max_speed"]) < 0) and np.all(np.diff(res["max_gradient"]) < 0)
    )
    return res


def run(preset: str = "coarse") -> dict:
    p = PRESETS[preset]
    return {"paper": paper_numbers(__file__), "femfib-fd": {mu: lam_sweep(mu, **p) for mu in MUS}}


def write(results: dict, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sweeps = results["femfib-fd"]
    write_csv(out / "sweep.csv", [r for res in sweeps.values() for r in sweep_rows(res)])
    write_csv(out / "profiles.csv", [dict(mu=mu, **r) for mu, res in sweeps.items() for r in profile_rows(res, "lam")])
    fig, axs = plt.subplots(len(sweeps), 3, figsize=(13, 3.8 * len(sweeps)), squeeze=False)
    for row, (mu, res) in zip(axs, sweeps.items()):
        lam = res["lam"]
        for ax, key, label in (
            (row[0], "max_speed", "max flow speed"),
            (row[1], "max_gradient", "max flow gradient |∇u|"),
        ):
            ax.loglog(lam, res[key], "o-")
            s = res[f"{key}_local_slopes"]
            ax.set_title(
                f"μ = {mu:g}: {label}\nfit slope {res[f'{key}_exponent']:+.3f}, local slopes "
                f"{s[0]:+.2f} → {s[-1]:+.2f}",
                fontsize=9,
            )
            ax.set_xlabel("λ")
        colors = plt.cm.viridis(np.linspace(0.0, 0.9, len(lam)))  # lighter = larger λ
        for i, c in enumerate(colors):
            row[2].plot(res["profile_x"], res["profile_u"][i], color=c, label=f"λ = {lam[i]:.3g}")
        row[2].axhline(0, color="k", lw=0.5)
        row[2].set_xlabel("x")
        row[2].set_ylabel("u(x, y = 0.5)")
        row[2].legend(fontsize=6)
    fig.suptitle(f"Fig S2: centered spot, λ sweep at fixed μ, {next(iter(sweeps.values()))['grid']}² grid")
    fig.tight_layout()
    fig.savefig(out / "figS2_lambda_sweep.png", dpi=120)
    plt.close(fig)


def summary(results: dict) -> str:
    lines = []
    for mu, res in results["femfib-fd"].items():
        s, g = res["max_speed_local_slopes"], res["max_gradient_local_slopes"]
        lines.append(
            f"Fig S2 μ = {mu:g} ({res['grid']}², λ {res['lam'][0]:.3g} → {res['lam'][-1]:.3g}): "
            f"speed {res['max_speed'][0]:.4g} → {res['max_speed'][-1]:.4g} (fit slope {res['max_speed_exponent']:+.3f}, "
            f"local {s.max():+.2f} … {s.min():+.2f}); gradient {res['max_gradient'][0]:.4g} → {res['max_gradient'][-1]:.4g} "
            f"(fit slope {res['max_gradient_exponent']:+.3f}, local {g.max():+.2f} … {g.min():+.2f}); "
            f"monotonically slower: {res['slower_as_lambda_grows']}"
        )
    return "\n".join(lines)


def main(argv=None):
    return fd_study_main(__file__, __doc__, PRESETS, run, write, summary, argv)


if __name__ == "__main__":
    main()
