"""Fig 6: a bent, nearly inextensible fiber relaxing in a passive bulk network.

The fiber of Fig 4c (the authors' fiber_IC.m, IC 6: the parabola y = a x (x − 0.5) of arc
length 0.6 hanging below the chord from (0.25, 0.5) to (0.75, 0.5), taken as the rest
configuration; ``studies.fig4_isolated_fiber.bent_shape``) with K_E = 100, bending modulus K_B,
no myosin and no internal viscosity, sits in the network

    μ Δu + (λ + μ/3) ∇(div u) = u + f,   σ·n = 0 on ∂[0, 1]²,   λ = 2μ/3.

The maximum discrete curvature max_k |X_{k+1} − 2X_k + X_{k−1}|/Δq² is fitted over [0, T] to
b exp(−t/τ_C) (the authors' fittype 'b*exp(-c*x)'). An isolated fiber under drag ν gives
τ_C ∝ ν L⁴/K_B; the paper finds τ_C ∝ μ/K_B in the network.

Time stepping. The paper steps the elastic and bending forces explicitly with dt = 5e-5 (and
omits pairs that need less). femfib runs the sweep with coupling = "implicit" and
stiff_forces = "implicit" (linearised backward Euler of the elastic and bending forces, solved
together with the network) at dt = 1e-3. To show that this is the same solution, one (K_B, μ)
pair is also run at a coarse grid with the paper's explicit forces at dt = 5e-5, and with
explicit forces at dt = 1e-3, which is unstable.

The flow at an early time is read off below the fiber: the vorticity ω = ∂v/∂x − ∂u/∂y left
and right of the fiber's middle (the paper: vortices below the fiber as its centre rises and
its ends spread).

    python -m studies.fig6_bending_in_network.fig6_bending_in_network --preset paper
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from femfib.tools.analysis import exponential_fit, power_law_exponent
from studies.common import cli, output_dir, paper_numbers, public, write_csv
from studies.fig4_isolated_fiber.fig4_isolated_fiber import BEND_KE, BEND_LENGTH, bent_shape, max_curvature
from studies.fig5_fiber_in_network.fig5_fiber_in_network import quiver_field, simulate_counting


@dataclass(frozen=True)
class Preset:
    grid: int = 100
    n_points: int = 60
    dt: float = 1e-3
    end: float = 2.0  # the paper's T = 5 cut to 2 for wall time (τ_C ≤ 0.5 here; C(2) is ≲ 1e-2 C(0))
    save_every: float = 0.01
    KB_sweep: tuple = (0.005, 0.01, 0.02, 0.04)
    mu_of_KB_sweep: tuple = (0.1897,)  # one τ_C(K_B) curve per μ (0.6 cut for wall time)
    mu_sweep: tuple = (0.06, 0.1897, 0.6)  # log-spaced (μ = 0.6/√10 is the paper's Fig 6b value)
    KB_of_mu_sweep: tuple = (0.02,)
    snapshot: tuple = (0.02, 0.1897)  # Fig 6b: K_B = 0.02, μ = 0.1897
    snapshot_times: tuple = (0.0, 0.02, 0.1, 0.3, 1.0, 2.0)
    vortex_time: float = 0.02
    quiver_n: int = 17
    # the time-stepping comparison, at a coarse grid
    compare: dict = field(
        default_factory=lambda: dict(
            grid=32, n_points=60, KB=0.02, mu=0.1897, end=2.0, dt_explicit=5e-5, dt=1e-3, blowup_end=1.0
        )
    )
    mesh_size: float = 0.05  # method = "fem"
    fiber_mesh_size: float = 0.01


PRESETS = {
    "coarse": Preset(
        grid=32,
        n_points=24,
        end=0.5,
        KB_sweep=(0.01, 0.04),
        mu_of_KB_sweep=(0.1897,),
        mu_sweep=(0.1897, 0.6),
        snapshot_times=(0.0, 0.02, 0.1, 0.5),
        quiver_n=9,
        compare=dict(grid=16, n_points=24, KB=0.02, mu=0.1897, end=0.3, dt_explicit=2e-4, dt=1e-3, blowup_end=0.3),
    ),
    "paper": Preset(),
}


def scene(KB, mu, grid, n_points, dt, end, save_every, stiff="implicit", method="fd", preset: Preset | None = None):
    coupling = "implicit" if stiff == "implicit" else "explicit"  # no dashpot: explicit = one solve per step
    if method == "fd":
        solver = {"method": "fd", "grid": grid, "coupling": coupling, "stiff_forces": stiff}
    else:
        solver = {
            "method": "fem",
            "mesh_size": preset.mesh_size,
            "fiber_mesh_size": preset.fiber_mesh_size,
            "coupling": coupling,
            "stiff_forces": stiff,
        }
    return {
        "name": f"fig6-KB{KB:g}-mu{mu:g}",
        "network": {"mu": mu, "lam": 2.0 * mu / 3.0},
        "fiber": [{"name": "fiber", "points": bent_shape().tolist(), "n_points": n_points, "KE": BEND_KE, "KB": KB}],
        "time": {"dt": dt, "end": end, "save_every": max(save_every, dt)},
        "solver": solver,
    }


# ----------------------------------------------------------------------------- measures


def vorticity(run, frame, points, e=0.01):
    """ω = ∂v/∂x − ∂u/∂y at the points, by central differences of the sampled velocity."""
    P = np.atleast_2d(points)
    ex, ey = np.array([e, 0.0]), np.array([0.0, e])
    vx = (run.velocity(P + ex, frame)[:, 1] - run.velocity(P - ex, frame)[:, 1]) / (2 * e)
    uy = (run.velocity(P + ey, frame)[:, 0] - run.velocity(P - ey, frame)[:, 0]) / (2 * e)
    return vx - uy


def vortices_below(run, frame):
    """Mean vorticity in boxes below the fiber, left and right of its middle node, and the
    motion of the fiber at that frame (middle rises, ends spread)."""
    st = run.states[frame]
    X, U = st.fibers[0].X, st.U[0]
    mid = X[len(X) // 2]
    ys = np.linspace(mid[1] - 0.2, mid[1] - 0.04, 5)
    out = {}
    for side, xs in (("left", np.linspace(0.32, 0.46, 5)), ("right", np.linspace(0.54, 0.68, 5))):
        P = np.array([(x, y) for x in xs for y in ys])
        out[f"vorticity_{side}"] = float(vorticity(run, frame, P).mean())
    out["mid_vy"] = float(U[len(X) // 2, 1])
    out["ends_spread_rate"] = float(U[-1, 0] - U[0, 0])
    return out


def relax(KB, mu, preset: Preset, method="fd", keep=False) -> dict:
    t0 = time.perf_counter()
    run, its, status, message = simulate_counting(
        scene(
            KB, mu, preset.grid, preset.n_points, preset.dt, preset.end, preset.save_every, "implicit", method, preset
        )
    )
    wall = time.perf_counter() - t0
    out = measure(run, preset.n_points)
    kv = int(np.argmin(np.abs(out["_t"] - preset.vortex_time)))
    out.update(
        KB=KB,
        mu=mu,
        lam=2 * mu / 3,
        method=method,
        grid=preset.grid,
        dt=preset.dt,
        stiff_forces="implicit",
        status=status,
        message=message[:200],
        wall_s=wall,
        vortex_time=float(out["_t"][kv]),
        iterations_step0=int(its[0]),
        iterations_mean=float(its[1:].mean()) if len(its) > 1 else np.nan,
        iterations_max=int(its[1:].max()) if len(its) > 1 else 0,
        **vortices_below(run, kv),
    )
    if keep:
        snaps = []
        for ts in preset.snapshot_times:
            k = int(np.argmin(np.abs(out["_t"] - ts)))
            snaps.append(
                {"t": float(out["_t"][k]), "X": run.fibers["fiber"][k], "quiver": quiver_field(run, k, preset.quiver_n)}
            )
        out["_snapshots"] = snaps
    print(
        f"  KB={KB:g} mu={mu:g}: tau_C={out['tau_C']:.4f} C0={out['C_max_0']:.3f} C(T)={out['C_max_end']:.3g} "
        f"solves/step {out['iterations_mean']:.2f} (max {out['iterations_max']}) [{wall:.1f} s] {status}",
        flush=True,
    )
    return out


def measure(run, n_points) -> dict:
    t = run.series["time"]
    dq = BEND_LENGTH / (n_points - 1)
    C = np.array([max_curvature(X, dq) for X in run.fibers["fiber"]])
    finite = np.isfinite(C)
    # C(t) = C∞ + (C0 − C∞) e^{−t/τ_C}: the max discrete curvature does not decay to zero in the
    # network — a node-scale zig-zag (fiber spacing Δq ≈ h) that the 4-point interpolation barely
    # sees keeps a floor C∞ — so a pure exponential would fit the floor, not the relaxation.
    tau, C_inf, b = (
        exponential_fit(t[finite], C[finite])
        if finite.sum() > 5 and np.all(C[finite] > 0)
        else (np.nan, np.nan, np.nan)
    )
    L = run.series["length:fiber"]
    return {
        "tau_C": tau,
        "C0_fit": b,
        "C_floor_fit": C_inf,
        "C_max_0": float(C[0]),
        "C_max_end": float(C[-1]),
        "t_end": float(t[-1]),
        "length_change": float(np.nanmax(np.abs(L - L[0]))),
        "_t": t,
        "_C": C,
    }


def time_stepping(preset: Preset) -> dict:
    """One (K_B, μ) pair at a coarse grid: implicit forces at dt vs the paper's explicit forces
    at dt_explicit, and explicit forces at dt (expected to blow up)."""
    c = preset.compare
    rows = {}
    for label, stiff, dt, end in (
        ("implicit", "implicit", c["dt"], c["end"]),
        ("explicit_small_dt", "explicit", c["dt_explicit"], c["end"]),
        ("explicit_large_dt", "explicit", c["dt"], c["blowup_end"]),
    ):
        t0 = time.perf_counter()
        run, its, status, message = simulate_counting(
            scene(c["KB"], c["mu"], c["grid"], c["n_points"], dt, end, 0.01, stiff)
        )
        r = measure(run, c["n_points"])
        C = r["_C"]
        blown = np.flatnonzero(~np.isfinite(C) | (C > 10 * C[0]))
        r.update(
            label=label,
            stiff_forces=stiff,
            dt=dt,
            end=end,
            KB=c["KB"],
            mu=c["mu"],
            grid=c["grid"],
            n_points=c["n_points"],
            status=status,
            message=message[:200],
            wall_s=time.perf_counter() - t0,
            steps=len(its) - 1,
            finite=bool(status == "completed" and np.all(np.isfinite(C))),
            C_max_peak=float(np.nanmax(C)),
            t_C_exceeds_10x=float(r["_t"][blown[0]]) if len(blown) else np.nan,
        )
        if not (np.isfinite(r["tau_C"]) and r["finite"] and r["C_max_end"] < r["C_max_0"]):
            r["tau_C"] = np.nan  # an unstable run has no relaxation time
        print(
            f"  compare {label}: dt={dt:g} status={status} tau_C={r['tau_C']:.4f} peak C={r['C_max_peak']:.3g} "
            f"[{r['wall_s']:.1f} s]",
            flush=True,
        )
        rows[label] = r
    a, b = rows["implicit"]["tau_C"], rows["explicit_small_dt"]["tau_C"]
    return {"runs": rows, "tau_C_rel_diff": float(abs(a - b) / b) if np.isfinite(a) and np.isfinite(b) else np.nan}


def run(preset: str = "coarse", method: str = "fd", compare: bool = True) -> dict:
    """{"paper": Fig 6 numbers, "femfib-<method>": {"by_KB", "by_mu", slopes, "time_stepping"}}."""
    p = PRESETS[preset]
    cache: dict = {}

    def get(KB, mu):
        key = (float(KB), float(mu))
        if key not in cache:
            cache[key] = relax(KB, mu, p, method, keep=np.allclose(key, p.snapshot))
        return cache[key]

    by_KB = {mu: [get(KB, mu) for KB in p.KB_sweep] for mu in p.mu_of_KB_sweep}
    by_mu = {KB: [get(KB, mu) for mu in p.mu_sweep] for KB in p.KB_of_mu_sweep}
    ours = {
        "by_KB": by_KB,
        "by_mu": by_mu,
        "runs": list(cache.values()),
        "slope_tau_vs_KB": {
            mu: power_law_exponent([r["KB"] for r in rows], [r["tau_C"] for r in rows]) for mu, rows in by_KB.items()
        },
        "slope_tau_vs_mu": {
            KB: power_law_exponent([r["mu"] for r in rows], [r["tau_C"] for r in rows]) for KB, rows in by_mu.items()
        },
        "all_finite": bool(all(r["status"] == "completed" and np.isfinite(r["tau_C"]) for r in cache.values())),
        "wall_s": float(sum(r["wall_s"] for r in cache.values())),
    }
    ref = next((r for r in cache.values() if "_snapshots" in r), None)
    if ref is not None:
        ours["vortices"] = {
            k: ref[k]
            for k in ("KB", "mu", "vortex_time", "vorticity_left", "vorticity_right", "mid_vy", "ends_spread_rate")
        }
    if compare and method == "fd":
        ours["time_stepping"] = time_stepping(p)
    return {"paper": paper_numbers(__file__), f"femfib-{method}": ours}


# ----------------------------------------------------------------------------- output


def write(results: dict, out):
    for source, ours in results.items():
        if source == "paper":
            continue
        write_csv(out / "tau_C.csv", [dict(source=source, **public(r)) for r in ours["runs"]])
        summary = [
            dict(source=source, measure="slope_tau_vs_KB", at=f"mu={m:g}", value=s)
            for m, s in ours["slope_tau_vs_KB"].items()
        ]
        summary += [
            dict(source=source, measure="slope_tau_vs_mu", at=f"KB={k:g}", value=s)
            for k, s in ours["slope_tau_vs_mu"].items()
        ]
        for k, v in ours.get("vortices", {}).items():
            summary.append(dict(source=source, measure=f"vortex_{k}", at="Fig 6b pair", value=v))
        if "time_stepping" in ours:
            ts = ours["time_stepping"]
            write_csv(out / "time_stepping.csv", [dict(source=source, **public(r)) for r in ts["runs"].values()])
            summary.append(
                dict(
                    source=source,
                    measure="tau_C_implicit_vs_explicit_rel_diff",
                    at="coarse grid",
                    value=ts["tau_C_rel_diff"],
                )
            )
        write_csv(out / "summary.csv", summary)
        write_csv(
            out / "curvature.csv",
            [
                {"KB": r["KB"], "mu": r["mu"], "t": float(t), "C_max": float(C)}
                for r in ours["runs"]
                for t, C in zip(r["_t"], r["_C"])
            ],
        )


def visualize(results: dict, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    source = next(k for k in results if k != "paper")
    ours = results[source]
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for mu, rows in ours["by_KB"].items():
        ax[0].loglog(
            [r["KB"] for r in rows],
            [r["tau_C"] for r in rows],
            "o-",
            label=f"μ = {mu:g}: slope {ours['slope_tau_vs_KB'][mu]:.2f}",
        )
    for KB, rows in ours["by_mu"].items():
        ax[1].loglog(
            [r["mu"] for r in rows],
            [r["tau_C"] for r in rows],
            "s-",
            label=f"K_B = {KB:g}: slope {ours['slope_tau_vs_mu'][KB]:.2f}",
        )
    ax[0].set(xlabel="K_B", ylabel="τ_C")
    ax[1].set(xlabel="μ (λ = 2μ/3)", ylabel="τ_C")
    for a in ax:
        a.legend(fontsize=8)
    fig.suptitle(f"Fig 6a: curvature relaxation in the network, {source} (implicit forces, dt = {dt_label(ours)})")
    fig.tight_layout()
    fig.savefig(out / "fig6a.png", dpi=120)
    plt.close(fig)

    ref = next((r for r in ours["runs"] if "_snapshots" in r), None)
    if ref is not None:
        sn = ref["_snapshots"]
        fig, axs = plt.subplots(1, len(sn) + 1, figsize=(2.8 * (len(sn) + 1), 3))
        for a, s in zip(axs, sn):
            X, Y, U, V = s["quiver"]
            a.quiver(X, Y, U, V, angles="xy", scale_units="xy", scale=1 / 0.2, width=0.004)  # speed 1 ↦ 0.2
            a.plot(s["X"][:, 0], s["X"][:, 1], "-", color="tab:orange", lw=2)
            a.set(xlim=(0, 1), ylim=(0, 1), aspect="equal", xticks=[], yticks=[])
            a.set_title(f"t = {s['t']:.2f}", fontsize=9)
        axs[-1].semilogy(ref["_t"], ref["_C"], "r-", label="max |C_k|")
        axs[-1].semilogy(
            ref["_t"], ref["C0_fit"] * np.exp(-ref["_t"] / ref["tau_C"]), "b--", label=f"τ_C = {ref['tau_C']:.3f}"
        )
        axs[-1].set(xlabel="t", ylim=(max(1e-3, np.nanmin(ref["_C"])), 2 * ref["C_max_0"]))
        axs[-1].legend(fontsize=7)
        fig.suptitle(
            f"Fig 6b: K_B = {ref['KB']:g}, μ = {ref['mu']:g}; vorticity below the fiber at "
            f"t = {ref['vortex_time']:.2f}: left {ref['vorticity_left']:+.3f}, right {ref['vorticity_right']:+.3f}"
        )
        fig.tight_layout()
        fig.savefig(out / "fig6b.png", dpi=110)
        plt.close(fig)

    if "time_stepping" in ours:
        ts = ours["time_stepping"]["runs"]
        fig, ax = plt.subplots(figsize=(5.5, 4))
        for label, r in ts.items():
            ax.semilogy(
                r["_t"],
                r["_C"],
                "-" if label != "explicit_small_dt" else "--",
                label=f"{r['stiff_forces']} forces, dt = {r['dt']:g} ({r['status']}); τ_C = {r['tau_C']:.4f}",
            )
        ax.set(
            xlabel="t",
            ylabel="max curvature",
            title=f"grid {next(iter(ts.values()))['grid']}, K_B = {next(iter(ts.values()))['KB']:g}, "
            f"μ = {next(iter(ts.values()))['mu']:g}",
        )
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / "fig6_time_stepping.png", dpi=120)
        plt.close(fig)


def dt_label(ours) -> str:
    return ", ".join(sorted({f"{r['dt']:g}" for r in ours["runs"]}))


def report(results: dict):
    paper = results["paper"]
    for source, ours in results.items():
        if source == "paper":
            continue
        print(
            f"[{source}] slope τ_C vs K_B: "
            + ", ".join(f"μ={m:g}: {s:.3f}" for m, s in ours["slope_tau_vs_KB"].items())
            + f" (paper ≈ {paper['slope_tau_vs_KB']})"
        )
        print(
            f"[{source}] slope τ_C vs μ: "
            + ", ".join(f"K_B={k:g}: {s:.3f}" for k, s in ours["slope_tau_vs_mu"].items())
            + f" (paper ≈ {paper['slope_tau_vs_mu']})"
        )
        print(f"[{source}] all implicit runs finite: {ours['all_finite']}; wall {ours['wall_s']:.0f} s")
        if "vortices" in ours:
            v = ours["vortices"]
            print(
                f"[{source}] t={v['vortex_time']:.2f}: vorticity below-left {v['vorticity_left']:+.4f}, below-right "
                f"{v['vorticity_right']:+.4f}; middle node v_y {v['mid_vy']:+.4f}, ends spread at {v['ends_spread_rate']:+.4f}"
            )
        if "time_stepping" in ours:
            ts = ours["time_stepping"]
            for r in ts["runs"].values():
                print(
                    f"[{source}] {r['label']}: dt={r['dt']:g}, {r['status']}, τ_C={r['tau_C']:.5f}, peak C {r['C_max_peak']:.3g}, "
                    f"C>10·C0 at t={r['t_C_exceeds_10x']:.3g} [{r['wall_s']:.0f} s]"
                )
            print(f"[{source}] |τ_C implicit − explicit| / explicit = {ts['tau_C_rel_diff']:.2e}")


def main(argv=None):
    ap = cli("Fig 6: bent fiber relaxing in a passive network (τ_C vs K_B and μ)")
    ap.add_argument("--no-compare", action="store_true", help="skip the explicit-vs-implicit time-step comparison")
    args = ap.parse_args(argv)
    out = output_dir(__file__, args.out, args.preset if args.method == "fd" else f"{args.preset}-{args.method}")
    results = run(args.preset, args.method, compare=not args.no_compare)
    write(results, out)
    visualize(results, out)
    report(results)
    print(f"wrote {out}")
    return results


if __name__ == "__main__":
    main()
