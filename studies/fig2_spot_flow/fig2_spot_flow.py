"""Fig 2: network flow around a centered bound-myosin spot, swept over the viscosity μ (λ = 2μ/3).

One steady network solve per μ (no transport: the spot m = exp(−|x − x0|²/0.1²) is held fixed):

    div σ = u,   σ = [m + (λ − 2μ/3) div u] I + μ(∇u + ∇uᵀ),   σ·n = 0 on ∂[0, 1]².

Read off each flow: the max speed, the max flow gradient and the profile u(x, y0) along the
horizontal line through the spot. The paper does not define "max flow gradient" and the authors'
public MATLAB code holds no analysis script, so it is taken here as max over cells of the
Frobenius norm |∇u| (``FDNetwork.gradient_max``); the max compression rate −min div u is kept
beside it. Power-law exponents are least-squares slopes in log-log over the whole sweep.

The helpers (``spot_flow``, ``mu_sweep``, ``plot_mu_sweep``) are shared with Fig S1 (corner spot)
and Fig S2 (λ sweep).

    python -m studies.fig2_spot_flow.fig2_spot_flow --preset paper
"""

from __future__ import annotations

import numpy as np

from femfib.network.fd import FDNetwork, StaggeredGrid
from femfib.scene import Network, Spot, density
from femfib.tools.analysis import power_law_exponent
from studies.common import fd_study_main, paper_numbers, write_csv

PRESETS = {
    "coarse": dict(grid=32, n_mu=4),
    "paper": dict(grid=128, n_mu=9),
}
CENTER = (0.5, 0.5)


# ----------------------------------------------------------------------------- computation


def spot_flow(center, mu: float, lam: float, grid: int, keep_field: bool = False) -> dict:
    """Solve the flow driven by the unit spot at `center`; its scalar measures and midline profile."""
    g = StaggeredGrid((0.0, 0.0), (1.0, 1.0), grid)
    net = FDNetwork(g, Network(mu=mu, lam=lam, zeta=1.0))
    x, y = np.meshgrid(*g.cell_centres(), indexing="ij")
    m = density((Spot(center=tuple(center)),), x, y)
    w = net.solve(net.myosin_load(m))
    xs = g.u_faces()[0]  # profile at the x-faces, boundaries included
    profile = net.sample(w, np.column_stack([xs, np.full_like(xs, center[1])]))[:, 0]
    out = dict(
        mu=mu,
        lam=lam,
        max_speed=net.max_speed(w),
        max_gradient=net.gradient_max(w),
        max_compression=float(-net.divergence(w).min()),
        profile_x=xs,
        profile_u=profile,
    )
    if keep_field:
        out.update(cell_x=x, cell_y=y, velocity=net.velocity_at_cells(w))
    return out


def points_toward(x, u, x0: float) -> bool:
    """True when the profile u(x) points toward x0 everywhere (u > 0 left of x0, u < 0 right of it)."""
    x, u = np.asarray(x), np.asarray(u)
    left, right = x < x0 - 1e-9, x > x0 + 1e-9
    return bool(np.all(u[left] > 0) and np.all(u[right] < 0))


def stagnation_x(x, u, x0: float) -> float:
    """The zero of u(x) (crossing from + to −) nearest x0: where the line's flow converges."""
    x, u = np.asarray(x), np.asarray(u)
    k = np.flatnonzero((u[:-1] > 0) & (u[1:] <= 0))
    if len(k) == 0:
        return float("nan")
    k = k[np.argmin(np.abs(x[k] - x0))]
    return float(x[k] + u[k] * (x[k + 1] - x[k]) / (u[k] - u[k + 1]))


def mu_sweep(center, grid: int, n_mu: int, mu_range=(0.006, 0.4143), quiver_mu: float | None = None) -> dict:
    """Flows for log-spaced μ with λ = 2μ/3: arrays of the measures, profiles, fitted exponents."""
    mus = np.geomspace(*mu_range, n_mu)
    quiver_mu = mus[0] if quiver_mu is None else quiver_mu  # the fastest flow draws the clearest arrows
    flows = [spot_flow(center, mu, 2.0 * mu / 3.0, grid, keep_field=np.isclose(mu, quiver_mu)) for mu in mus]
    res = {k: np.array([f[k] for f in flows]) for k in ("mu", "lam", "max_speed", "max_gradient", "max_compression")}
    res["grid"] = grid
    res["center"] = tuple(center)
    res["profile_x"] = flows[0]["profile_x"]
    res["profile_u"] = np.array([f["profile_u"] for f in flows])
    res["speed_exponent"] = power_law_exponent(mus, res["max_speed"])
    res["gradient_exponent"] = power_law_exponent(mus, res["max_gradient"])
    res["stagnation_x"] = np.array([stagnation_x(res["profile_x"], p, center[0]) for p in res["profile_u"]])
    res["centripetal"] = all(points_toward(res["profile_x"], p, center[0]) for p in res["profile_u"])
    q = next((f for f in flows if "velocity" in f), None)
    if q is not None:
        res["quiver"] = dict(mu=q["mu"], x=q["cell_x"], y=q["cell_y"], velocity=q["velocity"])
    return res


def run(preset: str = "coarse") -> dict:
    p = PRESETS[preset]
    return {"paper": paper_numbers(__file__), "femfib-fd": mu_sweep(CENTER, p["grid"], p["n_mu"])}


# ----------------------------------------------------------------------------- output


def sweep_rows(res: dict, source: str = "femfib-fd") -> list[dict]:
    keys = ("mu", "lam", "max_speed", "max_gradient", "max_compression", "stagnation_x")
    return [dict(source=source, grid=res["grid"], **{k: float(res[k][i]) for k in keys}) for i in range(len(res["mu"]))]


def profile_rows(res: dict, swept: str = "mu") -> list[dict]:
    rows = []
    for i, value in enumerate(res[swept]):
        for x, u in zip(res["profile_x"], res["profile_u"][i]):
            rows.append({swept: float(value), "x": float(x), "u": float(u)})
    return rows


def plot_mu_sweep(res: dict, paper: dict, title: str, path, profile_label: str):
    """Log-log speed and gradient vs μ with fitted slopes, midline profiles, one quiver."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, 4, figsize=(17, 4.2))
    mu = res["mu"]
    for ax, key, exp_key, label in (
        (axs[0], "max_speed", "speed_exponent", "max flow speed"),
        (axs[1], "max_gradient", "gradient_exponent", "max flow gradient |∇u|"),
    ):
        ax.loglog(mu, res[key], "o-", label="femfib-fd")
        ref = res[key][0] * (mu / mu[0]) ** paper[exp_key]
        ax.loglog(mu, ref, "k--", lw=1, label=f"paper slope {paper[exp_key]:+.2f}")
        ax.set_title(f"{label}\nfitted slope {res[exp_key]:+.3f} (paper ≈ {paper[exp_key]:+.2f})", fontsize=9)
        ax.set_xlabel("μ  (λ = 2μ/3)")
        ax.legend(fontsize=8)
    colors = plt.cm.viridis(np.linspace(0.0, 0.9, len(mu)))  # lighter = larger μ
    for i, c in enumerate(colors):
        axs[2].plot(res["profile_x"], res["profile_u"][i], color=c, label=f"μ = {mu[i]:.3g}")
    axs[2].axhline(0, color="k", lw=0.5)
    axs[2].axvline(res["center"][0], color="k", lw=0.5, ls=":")
    axs[2].set_xlabel("x")
    axs[2].set_ylabel(profile_label)
    xs = res["stagnation_x"]
    axs[2].set_title(
        f"u ≷ 0 on either side of x0 = {res['center'][0]:g}: {res['centripetal']}\n"
        f"flow converges at x = {np.nanmin(xs):.4f}–{np.nanmax(xs):.4f}",
        fontsize=9,
    )
    axs[2].legend(fontsize=6)
    q = res.get("quiver")
    if q is not None:
        stride = max(1, q["x"].shape[0] // 16)
        s = (slice(stride // 2, None, stride), slice(stride // 2, None, stride))
        axs[3].quiver(
            q["x"][s],
            q["y"][s],
            q["velocity"][..., 0][s],
            q["velocity"][..., 1][s],
            angles="xy",
            scale_units="xy",
            scale=1 / 0.07,
        )  # speed 1 ↦ arrow 0.07, as in the paper
        axs[3].set_aspect("equal")
        axs[3].set_xlim(0, 1)
        axs[3].set_ylim(0, 1)
        axs[3].set_title(f"flow at μ = {q['mu']:.3g} (speed 1 ↦ 0.07)", fontsize=9)
    fig.suptitle(f"{title}, {res['grid']}² grid")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write(results: dict, out):
    res, paper = results["femfib-fd"], results["paper"]
    write_csv(out / "sweep.csv", sweep_rows(res))
    write_csv(out / "profiles.csv", profile_rows(res))
    plot_mu_sweep(res, paper, "Fig 2: centered spot", out / "fig2_spot_flow.png", "u(x, y = 0.5)")


def summary(results: dict) -> str:
    res, paper = results["femfib-fd"], results["paper"]
    return (
        f"Fig 2 ({res['grid']}²): speed exponent {res['speed_exponent']:+.3f} (paper ≈ {paper['speed_exponent']:+.2f}), "
        f"gradient exponent {res['gradient_exponent']:+.3f} (paper ≈ {paper['gradient_exponent']:+.2f}), "
        f"centripetal along y = 0.5: {res['centripetal']}"
    )


def main(argv=None):
    return fd_study_main(__file__, __doc__, PRESETS, run, write, summary, argv)


if __name__ == "__main__":
    main()
