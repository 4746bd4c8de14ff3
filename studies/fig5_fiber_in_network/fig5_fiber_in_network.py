"""Fig 5 and Fig S3: a contractile fiber immersed in a passive bulk network (no myosin in bulk).

A straight fiber from (0.125, y0) to (0.875, y0), at rest length 0.75, with the contractile
Kelvin–Voigt law (K_E, ξ = 0.018, F_s = 0.5, v0 = 15, K_B = 0), sits in the network

    μ Δu + (λ + μ/3) ∇(div u) = u + f,   σ·n = 0 on ∂[0, 1]²,   λ = 2μ/3,

with y0 = 0.1 (near the bottom edge, Fig 5) or y0 = 0.5 (centre, Fig S3). Its length L(t) is
fitted from t = 0 to L∞ + (L0 − L∞) exp(−t/τ_L) (``femfib.analysis.exponential_fit``, the
analogue of MATLAB's ``fit``), and τ_L is swept over K_E at fixed μ and over μ at fixed K_E.
The isolated-fiber prediction is τ_L = (ξ + F_s/v0)/K_E; the paper asks whether the network
adds μ to the numerator (τ_L ∝ μ + ξ + F_s/v0) and finds the slope 0.73 at K_E = 1, nearer 1 at
K_E = 6.

Read off each run besides τ_L: the largest distance of a node from the chord through the end
nodes at t = T (bending), the perpendicular network velocity 0.05 above and below the fiber
midpoint at t ≈ 0.1 (inflow toward the interior at the edge, outflow at the centre), and the R²
of a straight-line fit of the tangential node velocity against position along the fiber at an
early time (an isolated fiber is exactly telescopic, R² = 1).

method "fd" is the paper's discretisation (staggered grid, 4-point delta, FPI coupling);
method "fem" uses the P2 network with the implicit coupling, since FEM + FPI diverges at these
parameters (DESIGN.md, "Coupling and time stepping").

    python -m studies.fig5_fiber_in_network.fig5_fiber_in_network --preset paper
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

import femfib
from femfib.io.output import Recorder
from femfib.tools.analysis import exponential_fit, power_law_exponent
from studies.common import cli, output_dir, paper_numbers, public, write_csv
from studies.fig4_isolated_fiber.fig4_isolated_fiber import linear_r2, telescopic_profile

# ----------------------------------------------------------------------------- parameters

L0 = 0.75
X_ENDS = (0.125, 0.875)
XI, FS, V0 = 0.018, 0.5, 15.0
POSITIONS = {"edge": 0.1, "centre": 0.5}  # y0 of Fig 5 and of Fig S3


@dataclass(frozen=True)
class Preset:
    grid: int = 100
    n_points: int = 60
    dt: float = 1e-3
    end: float = 3.0
    save_every: float = 0.01
    KE_sweep: tuple = (1.0, 2.0, 4.0, 6.0)
    # one τ_L(K_E) curve per μ. Cut to μ = 0.6 for wall time: at 100² FD + FPI diverges for
    # μ ≤ 0.19 (and 0.1), and those runs fall back to the slower implicit coupling
    mu_of_KE_sweep: tuple = (0.6,)
    mu_sweep: tuple = (0.19, 0.6, 1.9)  # log-spaced, λ = 2μ/3 (0.06 cut for wall time)
    centre_mu_sweep: tuple | None = (0.6, 1.9)  # the centre's μ sweep (None: mu_sweep); cut for wall time
    KE_of_mu_sweep: tuple = (1.0, 6.0)  # one τ_L(μ) curve per K_E
    positions: tuple = ("edge", "centre")
    snapshot_mu: float = 0.6  # Fig 5c–e / S3: configurations at μ = 0.6 ...
    snapshot_KE: tuple = (1.0, 2.0, 4.0)  # ... for these K_E
    snapshot_times: tuple = (0.0, 0.1, 0.5, 1.0, 3.0)
    profile_KE: float = 2.0  # Fig 5b: K_E = 2, μ = 0.6
    profile_time: float = 0.01  # "early time" of the R² of the tangential profile
    profile_times: tuple = (0.0, 0.01, 0.05, 0.1, 0.3, 1.0)
    flow_time: float = 0.1  # perpendicular flow probes
    flow_offset: float = 0.05
    bend_KE: tuple = (1.0, 4.0)  # straightness compared at T
    quiver_n: int = 15
    # FEM (method = "fem"): P2 with its hydrodynamic radius matched to FD grid 100 (r_h = 1.05 h_FD =
    # 0.19 h_FEM, studies/hydrodynamic_radius): a uniform mesh of size 0.0553
    mesh_size: float = 0.0553
    fiber_mesh_size: float | None = None


PRESETS = {
    "coarse": Preset(
        grid=32,
        n_points=24,
        end=0.5,
        KE_sweep=(1.0, 4.0),
        mu_of_KE_sweep=(0.6,),
        mu_sweep=(0.19, 0.6),
        centre_mu_sweep=None,
        KE_of_mu_sweep=(1.0,),
        snapshot_KE=(1.0, 4.0),
        snapshot_times=(0.0, 0.1, 0.5),
        profile_KE=1.0,
        profile_times=(0.0, 0.01, 0.05, 0.1, 0.3),
        quiver_n=9,
    ),
    "paper": Preset(),
}


def tau_L_isolated(KE, xi=XI, Fs=FS, v0=V0):
    """The isolated-fiber time scale (ξ + F_s/v0)/K_E (paper, eq. tauL)."""
    return (xi + Fs / v0) / KE


# ----------------------------------------------------------------------------- scene


def scene(KE: float, mu: float, y0: float, preset: Preset, method: str = "fd") -> dict:
    if method == "fd":
        solver = {"method": "fd", "grid": preset.grid, "coupling": "fpi"}
    else:
        solver = {"method": "fem", "mesh_size": preset.mesh_size, "coupling": "implicit"}
        if preset.fiber_mesh_size is not None:
            solver["fiber_mesh_size"] = preset.fiber_mesh_size
    return {
        "name": f"fig5-KE{KE:g}-mu{mu:g}-y{y0:g}",
        "network": {"mu": mu, "lam": 2.0 * mu / 3.0},
        "fiber": [
            {
                "name": "fiber",
                "points": [[X_ENDS[0], y0], [X_ENDS[1], y0]],
                "n_points": preset.n_points,
                "rest_length": L0,
                "KE": KE,
                "KB": 0.0,
                "xi": XI,
                "Fs": FS,
                "v0": V0,
            }
        ],
        "time": {"dt": preset.dt, "end": preset.end, "save_every": preset.save_every},
        "solver": solver,
    }


# ----------------------------------------------------------------------------- measures


def chord_deviation(X) -> float:
    """Largest distance of a node from the straight line through the two end nodes."""
    X = np.asarray(X)
    d = X[-1] - X[0]
    n = np.array([-d[1], d[0]]) / np.linalg.norm(d)
    return float(np.abs((X - X[0]) @ n).max())


def _frame(times, t) -> int:
    return int(np.argmin(np.abs(np.asarray(times) - t)))


def perpendicular_flow(run, frame: int, offset: float) -> tuple[float, float]:
    """Velocity normal to the chord (positive = +y for a fiber along +x), `offset` above and below
    the fiber's middle node, at a saved frame."""
    X = run.states[frame].fibers[0].X
    mid = X[len(X) // 2] if len(X) % 2 else 0.5 * (X[len(X) // 2 - 1] + X[len(X) // 2])
    d = X[-1] - X[0]
    n = np.array([-d[1], d[0]]) / np.linalg.norm(d)
    V = run.velocity(np.array([mid + offset * n, mid - offset * n]), frame)
    return float(V[0] @ n), float(V[1] @ n)


def quiver_field(run, frame: int, n: int):
    g = np.linspace(0.04, 0.96, n)
    X, Y = np.meshgrid(g, g, indexing="xy")
    V = run.velocity(np.column_stack([X.ravel(), Y.ravel()]), frame)
    return X, Y, V[:, 0].reshape(X.shape), V[:, 1].reshape(X.shape)


def simulate_counting(scene_data) -> tuple:
    """``femfib.simulate`` (no output folder) that also keeps the network solves of *every* step.

    Run.series["iterations"] holds the saved steps only (one in save_every/dt); the per-step
    counts are read from the same ``femfib.steps`` generator. Returns (run, iterations per step,
    status, message); a failed run returns what it computed before the failure.
    """
    sc = femfib.load_scene(scene_data)
    model = femfib.build_model(sc)
    rec = Recorder(sc, model, None)
    stride, its, last = sc.time.save_stride, [], None
    status, message = "completed", ""
    try:
        for state in femfib.steps(sc, model):
            its.append(state.iterations)
            if state.step % stride == 0:
                rec.save(state)
            last = state
        rec.finish(last, "completed")
    except femfib.SimulationError as e:
        status, message = "failed", str(e)
        rec.finish(e.state or last, "failed", message)
    return rec.run, np.array(its), status, message


def contract(KE: float, mu: float, position: str, preset: Preset, method: str = "fd") -> dict:
    """One run; the numbers read off it and a few small arrays for the figures (keys with '_')."""
    y0 = POSITIONS[position]
    t0 = time.perf_counter()
    data = scene(KE, mu, y0, preset, method)
    run, its, status, message = simulate_counting(data)
    coupling = data["solver"]["coupling"]
    fpi_failure = ""
    if status == "failed" and coupling == "fpi" and "fixed-point iteration did not converge" in message:
        # FD + FPI diverges at the paper's grid for μ below about 0.6 (measured): the implicit
        # coupling solves the same coupled system without the ξ/μ limit
        fpi_failure = message
        data["solver"]["coupling"] = coupling = "implicit"
        run, its, status, message = simulate_counting(data)
    wall = time.perf_counter() - t0
    s = run.series
    t, L = s["time"], s["length:fiber"]
    tau, L_inf, L0_fit = exponential_fit(t, L) if len(t) > 5 else (np.nan, np.nan, np.nan)
    frames = run.fibers["fiber"]
    kf = _frame(t, preset.flow_time)
    above, below = perpendicular_flow(run, kf, preset.flow_offset)
    kp = _frame(t, preset.profile_time)
    sp_, vp = telescopic_profile(run.states[kp].fibers[0].X, run.states[kp].U[0])
    out = {
        "position": position,
        "y0": y0,
        "KE": KE,
        "mu": mu,
        "lam": 2 * mu / 3,
        "method": method,
        "coupling": coupling,
        "fpi_diverged": bool(fpi_failure),
        "status": status,
        "t_end": float(t[-1]),
        "tau_L": tau,
        "L_inf_fit": L_inf,
        "L0_fit": L0_fit,
        "L_final": float(L[-1]),
        "tau_L_isolated": tau_L_isolated(KE),
        "mu_xi_eff": mu + XI + FS / V0,
        "chord_deviation_T": chord_deviation(frames[-1]),
        "flow_time": float(t[kf]),
        "perp_flow_above": above,
        "perp_flow_below": below,
        "profile_time": float(t[kp]),
        "profile_r2": linear_r2(sp_, vp),
        # network solves per step over every step after t = 0 (step 0 starts from U = 0)
        "iterations_step0": int(its[0]),
        "iterations_mean": float(its[1:].mean()) if len(its) > 1 else np.nan,
        "iterations_max": int(its[1:].max()) if len(its) > 1 else 0,
        "wall_s": wall,
        "message": message[:200],
        "_t": t,
        "_L": L,
    }
    if position in preset.positions and np.isclose(mu, preset.snapshot_mu) and any(np.isclose(KE, preset.snapshot_KE)):
        snaps = []
        for ts in preset.snapshot_times:
            k = _frame(t, ts)
            snaps.append({"t": float(t[k]), "X": frames[k], "quiver": quiver_field(run, k, preset.quiver_n)})
        out["_snapshots"] = snaps
    if np.isclose(mu, preset.snapshot_mu) and np.isclose(KE, preset.profile_KE):
        out["_profiles"] = [
            (float(t[k]), *telescopic_profile(run.states[k].fibers[0].X, run.states[k].U[0]))
            for k in (_frame(t, tp) for tp in preset.profile_times)
        ]
    return out


def sweep(position: str, preset: Preset, method: str = "fd") -> dict:
    """τ_L over K_E (one curve per μ) and over μ (one curve per K_E), runs shared between them."""
    cache: dict = {}

    def get(KE, mu):
        key = (float(KE), float(mu))
        if key not in cache:
            cache[key] = contract(KE, mu, position, preset, method)
            r = cache[key]
            print(
                f"  {position} KE={KE:g} mu={mu:g}: tau_L={r['tau_L']:.4f} L(T)={r['L_final']:.4f} "
                f"solves/step {r['iterations_mean']:.2f} (max {r['iterations_max']}) {r['coupling']} "
                f"[{r['wall_s']:.1f} s] {r['status']}",
                flush=True,
            )
        return cache[key]

    by_KE = {mu: [get(KE, mu) for KE in preset.KE_sweep] for mu in preset.mu_of_KE_sweep}
    mus = preset.centre_mu_sweep if position == "centre" and preset.centre_mu_sweep else preset.mu_sweep
    by_mu = {KE: [get(KE, mu) for mu in mus] for KE in preset.KE_of_mu_sweep}
    res = {"by_KE": by_KE, "by_mu": by_mu, "runs": list(cache.values())}
    res["slope_tau_vs_KE"] = {
        mu: power_law_exponent([r["KE"] for r in rows], [r["tau_L"] for r in rows]) for mu, rows in by_KE.items()
    }
    # local slope between the two smallest K_E (the paper: "a bit shallower at small K_E")
    res["slope_tau_vs_KE_small"] = {
        mu: power_law_exponent([r["KE"] for r in rows[:2]], [r["tau_L"] for r in rows[:2]])
        for mu, rows in by_KE.items()
    }
    res["slope_tau_vs_mu_eff"] = {
        KE: power_law_exponent([r["mu_xi_eff"] for r in rows], [r["tau_L"] for r in rows]) for KE, rows in by_mu.items()
    }
    bends = {
        KE: cache[(float(KE), float(preset.snapshot_mu))]["chord_deviation_T"]
        for KE in preset.bend_KE
        if (float(KE), float(preset.snapshot_mu)) in cache
    }
    res["chord_deviation_T"] = bends
    ref = cache.get((float(preset.profile_KE), float(preset.snapshot_mu)))
    if ref is not None:
        res["flow"] = {
            "above": ref["perp_flow_above"],
            "below": ref["perp_flow_below"],
            "t": ref["flow_time"],
            "KE": ref["KE"],
            "mu": ref["mu"],
        }
        res["profile_r2"] = ref["profile_r2"]
    its = [r for r in cache.values()]
    fpi = [r for r in its if r["coupling"] == "fpi"] or its
    res["iterations_mean"] = float(np.mean([r["iterations_mean"] for r in fpi]))  # FPI runs only
    res["iterations_max"] = int(max(r["iterations_max"] for r in fpi))
    res["fpi_diverged"] = [(r["KE"], r["mu"]) for r in its if r["fpi_diverged"]]
    res["wall_s"] = float(sum(r["wall_s"] for r in its))
    return res


def run(preset: str = "coarse", method: str = "fd") -> dict:
    """{"paper": Fig 5 / S3 numbers, "femfib-<method>": {"edge": sweep, "centre": sweep, ...}}."""
    p = PRESETS[preset]
    ours = {pos: sweep(pos, p, method) for pos in p.positions}
    if "edge" in ours and "centre" in ours:
        e = {(r["KE"], r["mu"]): r["tau_L"] for r in ours["edge"]["runs"]}
        c = {(r["KE"], r["mu"]): r["tau_L"] for r in ours["centre"]["runs"]}
        ratios = [c[k] / e[k] for k in e if k in c]
        ours["centre_over_edge_tau"] = {
            "mean": float(np.mean(ratios)),
            "min": float(np.min(ratios)),
            "max": float(np.max(ratios)),
        }
    return {"paper": paper_numbers(__file__), f"femfib-{method}": ours}


# ----------------------------------------------------------------------------- output


def write(results: dict, out):
    for source, ours in results.items():
        if source == "paper":
            continue
        rows, summary = [], []
        for pos in ("edge", "centre"):
            if pos not in ours:
                continue
            res = ours[pos]
            rows += [dict(source=source, **public(r)) for r in res["runs"]]
            for mu, s in res["slope_tau_vs_KE"].items():
                summary.append(dict(source=source, position=pos, measure="slope_tau_vs_KE", at=f"mu={mu:g}", value=s))
                summary.append(
                    dict(
                        source=source,
                        position=pos,
                        measure="slope_tau_vs_KE_smallest_two",
                        at=f"mu={mu:g}",
                        value=res["slope_tau_vs_KE_small"][mu],
                    )
                )
            for KE, s in res["slope_tau_vs_mu_eff"].items():
                summary.append(
                    dict(source=source, position=pos, measure="slope_tau_vs_mu_xi_Fs/v0", at=f"KE={KE:g}", value=s)
                )
            for KE, d in res["chord_deviation_T"].items():
                summary.append(dict(source=source, position=pos, measure="chord_deviation_T", at=f"KE={KE:g}", value=d))
            if "flow" in res:
                f = res["flow"]
                at = f"KE={f['KE']:g},mu={f['mu']:g},t={f['t']:.3g}"
                summary.append(dict(source=source, position=pos, measure="perp_flow_above", at=at, value=f["above"]))
                summary.append(dict(source=source, position=pos, measure="perp_flow_below", at=at, value=f["below"]))
                summary.append(dict(source=source, position=pos, measure="profile_r2", at=at, value=res["profile_r2"]))
            summary.append(
                dict(
                    source=source,
                    position=pos,
                    measure="iterations_mean",
                    at="steps 1..n",
                    value=res["iterations_mean"],
                )
            )
            summary.append(
                dict(
                    source=source, position=pos, measure="iterations_max", at="steps 1..n", value=res["iterations_max"]
                )
            )
            summary.append(dict(source=source, position=pos, measure="wall_s", at="sweep", value=res["wall_s"]))
        if "centre_over_edge_tau" in ours:
            for k, v in ours["centre_over_edge_tau"].items():
                summary.append(
                    dict(source=source, position="both", measure=f"centre_over_edge_tau_{k}", at="all", value=v)
                )
        write_csv(out / "tau_L.csv", rows)
        write_csv(out / "summary.csv", summary)
        lengths = []
        for pos in ("edge", "centre"):
            for r in ours.get(pos, {}).get("runs", []):
                lengths += [
                    {"position": pos, "KE": r["KE"], "mu": r["mu"], "t": float(t), "L": float(L)}
                    for t, L in zip(r["_t"], r["_L"])
                ]
        write_csv(out / "lengths.csv", lengths)


def visualize(results: dict, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    source = next(k for k in results if k != "paper")
    ours = results[source]
    for pos, name, title in (
        ("edge", "fig5a", "Fig 5a (fiber 0.1 from the edge)"),
        ("centre", "figS3a", "Fig S3a (fiber at the centre)"),
    ):
        if pos not in ours:
            continue
        res = ours[pos]
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        for mu, rows in res["by_KE"].items():
            KE = np.array([r["KE"] for r in rows])
            ax[0].loglog(
                KE, [r["tau_L"] for r in rows], "o-", label=f"μ = {mu:g}: slope {res['slope_tau_vs_KE'][mu]:.2f}"
            )
        KE = np.array(sorted({r["KE"] for rows in res["by_KE"].values() for r in rows}))
        ref = max(r["tau_L"] for rows in res["by_KE"].values() for r in rows)
        ax[0].loglog(KE, ref * KE[0] / KE, "k:", label="slope −1")
        ax[0].set(xlabel="K_E", ylabel="τ_L")
        ax[0].legend(fontsize=8)
        for KE_, rows in res["by_mu"].items():
            x = np.array([r["mu_xi_eff"] for r in rows])
            ax[1].loglog(
                x, [r["tau_L"] for r in rows], "s-", label=f"K_E = {KE_:g}: slope {res['slope_tau_vs_mu_eff'][KE_]:.2f}"
            )
        rows = next(iter(res["by_mu"].values()))
        x = np.array([r["mu_xi_eff"] for r in rows])
        ax[1].loglog(x, rows[0]["tau_L"] * x / x[0], "k:", label="slope +1")
        ax[1].set(xlabel="μ + ξ + F_s/v0", ylabel="τ_L")
        ax[1].legend(fontsize=8)
        fig.suptitle(f"{title}, {source}")
        fig.tight_layout()
        fig.savefig(out / f"{name}.png", dpi=120)
        plt.close(fig)

        snaps = [r for r in res["runs"] if "_snapshots" in r]
        if snaps:
            nrow, ncol = len(snaps), len(snaps[0]["_snapshots"])
            fig, axs = plt.subplots(nrow, ncol, figsize=(2.6 * ncol, 2.6 * nrow), squeeze=False)
            for i, r in enumerate(snaps):
                for j, sn in enumerate(r["_snapshots"]):
                    a = axs[i, j]
                    X, Y, U, V = sn["quiver"]
                    # the paper's quiver scale: speed 1 ↦ 0.35 spatial units
                    a.quiver(X, Y, U, V, angles="xy", scale_units="xy", scale=1 / 0.35, width=0.004)
                    a.plot(sn["X"][:, 0], sn["X"][:, 1], "-", color="tab:orange", lw=2)
                    a.set(xlim=(0, 1), ylim=(0, 1), aspect="equal", xticks=[], yticks=[])
                    a.set_title(f"K_E={r['KE']:g}, t={sn['t']:.2f}", fontsize=8)
            fig.suptitle(f"{'Fig 5c–e' if pos == 'edge' else 'Fig S3'}: μ = {snaps[0]['mu']:g}, {source}")
            fig.tight_layout()
            fig.savefig(out / f"{'fig5cde' if pos == 'edge' else 'figS3_config'}.png", dpi=110)
            plt.close(fig)

        prof = next((r for r in res["runs"] if "_profiles" in r), None)
        if prof is not None:
            fig, ax = plt.subplots(figsize=(5.5, 4))
            cmap = plt.get_cmap("viridis")
            P = prof["_profiles"]
            for i, (tt, s, v) in enumerate(P):
                ax.plot(s, v, ".-", color=cmap(i / max(1, len(P) - 1)), label=f"t = {tt:.2f}")
            ax.set(
                xlabel="distance from the midpoint along the fiber",
                ylabel="tangential velocity",
                title=f"{'Fig 5b' if pos == 'edge' else 'S3'}: K_E = {prof['KE']:g}, μ = {prof['mu']:g}; "
                f"R²(t={prof['profile_time']:.2f}) = {prof['profile_r2']:.3f}",
            )
            ax.title.set_fontsize(9)
            ax.legend(fontsize=7)
            fig.tight_layout()
            fig.savefig(out / f"{'fig5b' if pos == 'edge' else 'figS3_profile'}.png", dpi=120)
            plt.close(fig)


def report(results: dict):
    paper = results["paper"]
    for source, ours in results.items():
        if source == "paper":
            continue
        for pos in ("edge", "centre"):
            if pos not in ours:
                continue
            r = ours[pos]
            print(
                f"[{source} {pos}] slope τ vs K_E: "
                + ", ".join(
                    f"μ={m:g}: {s:.3f} (smallest two {r['slope_tau_vs_KE_small'][m]:.3f})"
                    for m, s in r["slope_tau_vs_KE"].items()
                )
                + f"  (paper ≈ {paper['slope_tau_vs_KE']})"
            )
            print(
                f"[{source} {pos}] slope τ vs μ+ξ+Fs/v0: "
                + ", ".join(f"K_E={k:g}: {s:.3f}" for k, s in r["slope_tau_vs_mu_eff"].items())
                + f"  (paper K_E=1: {paper['slope_tau_vs_mu_eff_KE1']}, K_E=6: ≈ {paper['slope_tau_vs_mu_eff_KE6']})"
            )
            print(
                f"[{source} {pos}] chord deviation at T: "
                + ", ".join(f"K_E={k:g}: {d:.4f}" for k, d in r["chord_deviation_T"].items())
            )
            if "flow" in r:
                f = r["flow"]
                print(
                    f"[{source} {pos}] perpendicular flow at t={f['t']:.2f} (K_E={f['KE']:g}, μ={f['mu']:g}): "
                    f"above {f['above']:+.4f}, below {f['below']:+.4f}; tangential profile R² = {r['profile_r2']:.4f}"
                )
            print(f"[{source} {pos}] FPI diverged (rerun implicit) at (K_E, μ): {r['fpi_diverged']}")
            print(
                f"[{source} {pos}] FPI runs, network solves per step (steps ≥ 1): mean {r['iterations_mean']:.3f}, max {r['iterations_max']}; "
                f"wall {r['wall_s']:.0f} s"
            )
        if "centre_over_edge_tau" in ours:
            c = ours["centre_over_edge_tau"]
            print(f"[{source}] τ_centre/τ_edge: mean {c['mean']:.3f} (range {c['min']:.3f}–{c['max']:.3f})")


def main(argv=None):
    ap = cli("Fig 5 / S3: contractile fiber in a passive network (τ_L vs K_E and μ)")
    args = ap.parse_args(argv)
    out = output_dir(__file__, args.out, args.preset if args.method == "fd" else f"{args.preset}-{args.method}")
    results = run(args.preset, args.method)
    write(results, out)
    visualize(results, out)
    report(results)
    print(f"wrote {out}")
    return results


if __name__ == "__main__":
    main()
