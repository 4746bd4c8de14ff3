"""Fig 4: an isolated stress fiber under a linear drag (no network).

Each node k feels a drag ν Δq U_k (ν the drag per unit length, as in the authors' MATLAB drag
model, where the per-node drag is γ·Δq), so femfib solves (ν Δq I + C) U = F_pos and moves the
nodes by forward Euler.

(a) A contractile fiber released at rest length L0 shortens as
        L(t) = L∞ + (L0 − L∞) exp(−t/τ_L),   τ_L = (ξ + F_s/v0)/K_E,   L∞ = L0 (1 − F_s/K_E),
    with a telescopic velocity profile (tangential velocity linear in distance from the midpoint).
    The drag adds about ν L²/π² to the numerator (slowest mode of ν u = ∂_s(K_E ε + η ε_t) with
    free ends); the paper's formula is the ν → 0 limit.
(b) τ_L over sweeps of K_E and ξ: slopes −1 and +1 on log-log axes, on the theory line.
(c,d) A bent, nearly inextensible fiber (K_E = 100) straightens under ν ∂X/∂t = −K_B ∂⁴X/∂q⁴:
    the maximum discrete curvature |C_k| = |X_{k+1} − 2X_k + X_{k−1}|/Δq² decays with
    τ_C ∝ ν L⁴/K_B.

The initial bent shape follows the authors' fiber_IC.m (IC 6): a parabola y = a x (x − c) through
two points a chord c = 0.5 apart, with a chosen so that its arc length is 0.6, taken as the rest
configuration. The time step of (c,d) is the forward-Euler stability limit 2/λ_max(−J/(ν Δq)) of
the initial shape times a safety factor (bending makes it ∝ ν Δq⁴/K_B).

    python -m studies.fig4_isolated_fiber.fig4_isolated_fiber --preset paper
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, curve_fit

import femfib
from femfib import fibers as fib
from femfib.tools.analysis import exponential_fit, power_law_exponent
from studies.common import cli, output_dir, paper_numbers, public, write_csv

# ----------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class Preset:
    # (a, b) contracting fiber
    n_points: int = 60
    dt: float | None = 1e-4  # None: dt = τ_theory / steps_per_tau
    steps_per_tau: int = 150
    end: float | None = 1.0  # None: end = tau_windows × τ_theory
    tau_windows: float = 5.0
    drag_per_length: float = 0.01  # ν of (a, b): small enough for 2 % over the 4b sweep
    drag_scan: tuple = (1.0, 0.1, 0.01)  # effect of ν on τ_L at Fig 4a parameters
    KE_sweep: tuple = (1.0, 2.0, 4.0, 6.0, 8.0, 10.0)
    xi_sweep: tuple = (0.05, 0.1, 0.2, 0.3, 0.5, 1.0)
    xi_fixed: float = 0.3  # ξ of the K_E sweep
    KE_fixed: float = 4.0  # K_E of the ξ sweep
    # (c, d) bending fiber
    bend_points: int = 60
    bend_KB: float = 0.02
    bend_drag: float = 3.0
    KB_sweep: tuple = (0.005, 0.01, 0.02, 0.04, 0.08)
    nu_sweep: tuple = (1.0, 2.0, 3.0, 5.0, 10.0)
    bend_windows: float = 4.0  # T = bend_windows × ν L⁴/(K_B β⁴), β L = 4.730
    dt_safety: float = 0.8


PRESETS = {
    "coarse": Preset(
        n_points=12,
        dt=None,
        end=None,
        steps_per_tau=100,
        tau_windows=6.0,
        drag_scan=(),
        KE_sweep=(1.0, 4.0, 10.0),
        xi_sweep=(0.05, 0.3, 1.0),
        bend_points=12,
        KB_sweep=(0.01, 0.02, 0.04),
        nu_sweep=(1.5, 3.0),
        bend_windows=2.5,
    ),
    "paper": Preset(),
}

L0 = 0.5  # (a, b) initial = rest length
V0 = 15.0
FIG4A = dict(KE=4.0, xi=0.3, Fs=1.0)
FS_4B = 0.5
BEND_LENGTH, BEND_CHORD, BEND_KE = 0.6, 0.5, 100.0
FREE_FREE_BETA_L = 4.730  # first free-free beam mode: cosh βL cos βL = 1


def tau_L_theory(KE, xi, Fs, v0=V0):
    """The paper's eq. (tauL): (ξ + F_s/v0)/K_E."""
    return (xi + Fs / v0) / KE


def tau_L_with_drag(KE, xi, Fs, nu, L=L0, v0=V0):
    """Slowest longitudinal mode with drag ν per length: (ξ + F_s/v0 + ν L²/π²)/K_E."""
    return (xi + Fs / v0 + nu * L**2 / math.pi**2) / KE


def tau_C_estimate(nu, KB, L=BEND_LENGTH):
    """Small-amplitude first symmetric free-free mode: ν L⁴/(K_B (βL)⁴); sets the run length only."""
    return nu * L**4 / (KB * FREE_FREE_BETA_L**4)


# ----------------------------------------------------------------------------- scenes


def contracting_scene(KE, xi, Fs, n_points, drag_per_length, dt, end, save_every=None, v0=V0):
    """A straight fiber of length L0 at rest, centred at (0.5, 0.5), along x."""
    dq = L0 / (n_points - 1)
    return {
        "name": "fig4-contracting",
        "fiber": [
            {
                "name": "fiber",
                "points": [[0.5 - L0 / 2, 0.5], [0.5 + L0 / 2, 0.5]],
                "n_points": n_points,
                "KE": KE,
                "xi": xi,
                "Fs": Fs,
                "v0": v0,
                "drag": drag_per_length * dq,
            }
        ],
        "time": {"dt": dt, "end": end, "save_every": save_every if save_every else dt},
    }


def bent_shape(chord=BEND_CHORD, arc=BEND_LENGTH, start=(0.5 - BEND_CHORD / 2, 0.5), samples=2001):
    """Parabola y = a x (x − chord) (sagging below the chord) of the given arc length."""
    x = np.linspace(0.0, chord, samples)

    def excess(a):
        return np.hypot(np.diff(x), np.diff(a * x * (x - chord))).sum() - arc

    a = brentq(excess, 1e-9, 1e3)
    return np.column_stack([x + start[0], start[1] + a * x * (x - chord)])


def bending_scene(KB, nu, n_points, dt, end, KE=BEND_KE, save_every=None):
    """The bent fiber of Fig 4c: rest configuration = the bent shape (rest_length = its length)."""
    dq = BEND_LENGTH / (n_points - 1)
    return {
        "name": "fig4-bending",
        "fiber": [
            {
                "name": "fiber",
                "points": bent_shape().tolist(),
                "n_points": n_points,
                "KE": KE,
                "KB": KB,
                "drag": nu * dq,
            }
        ],
        "time": {"dt": dt, "end": end, "save_every": save_every if save_every else dt},
    }


# ----------------------------------------------------------------------------- measures


def telescopic_profile(X, U):
    """(s, v): signed distance of each node from the fiber midpoint along the chord, and its
    tangential velocity."""
    X, U = np.asarray(X), np.asarray(U)
    t = X[-1] - X[0]
    t = t / np.linalg.norm(t)
    mid = 0.5 * (X[0] + X[-1])
    return (X - mid) @ t, U @ t


def linear_r2(s, v):
    """R² of the least-squares line v ≈ a s + b."""
    coef = np.polyfit(s, v, 1)
    res = v - np.polyval(coef, s)
    tot = v - v.mean()
    return float(1.0 - (res @ res) / (tot @ tot))


def max_curvature(X, dq):
    """max_k |X_{k+1} − 2X_k + X_{k−1}| / Δq² over interior nodes (the authors' Cmax)."""
    X = np.asarray(X)
    C = (X[2:] - 2 * X[1:-1] + X[:-2]) / dq**2
    return float(np.linalg.norm(C, axis=1).max())


def pure_exponential_fit(t, y):
    """Fit y = b exp(−t/τ) (the authors' fittype 'b*exp(-c*x)'); returns (τ, b)."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    s = np.polyfit(t, np.log(y), 1)  # log-linear start
    popt, _ = curve_fit(lambda t, b, tau: b * np.exp(-t / tau), t, y, p0=(math.exp(s[1]), -1.0 / s[0]), maxfev=20000)
    return float(popt[1]), float(popt[0])


def stable_dt(scene) -> float:
    """Forward-Euler limit 2/λ_max of the linearised isolated-fiber update at t = 0.

    Node velocity U = F(X)/ν_node with F = position forces, so the amplification of a
    perturbation is 1 + dt J/ν_node; J = ∂F/∂X (symmetric) from femfib."""
    s = femfib.load_scene(scene)
    state = fib.initial_state(s.fibers[0])
    J = fib.position_force_jacobian(state).toarray()
    lam = np.linalg.eigvalsh(-J).max() / s.fibers[0].drag
    return 2.0 / lam


# ----------------------------------------------------------------------------- runs


def contract(KE, xi, Fs, preset: Preset, drag_per_length=None, profile_time=None):
    """Run a contracting fiber; fit L(t). Returns a dict of numbers (and the series)."""
    nu = preset.drag_per_length if drag_per_length is None else drag_per_length
    tau_th = tau_L_theory(KE, xi, Fs)
    dt = preset.dt if preset.dt is not None else tau_th / preset.steps_per_tau
    end = preset.end if preset.end is not None else preset.tau_windows * tau_th
    run = femfib.simulate(contracting_scene(KE, xi, Fs, preset.n_points, nu, dt, end), progress=False)
    t, L = run.series["time"], run.series["length:fiber"]
    tau, L_inf, _ = exponential_fit(t, L)
    out = {
        "KE": KE,
        "xi": xi,
        "Fs": Fs,
        "v0": V0,
        "drag_per_length": nu,
        "n_points": preset.n_points,
        "dt": dt,
        "end": end,
        "tau_L": tau,
        "tau_L_theory": tau_th,
        "rel_dev": tau / tau_th - 1.0,
        "tau_L_drag_estimate": tau_L_with_drag(KE, xi, Fs, nu),
        "L_final": float(L[-1]),
        "L_inf_fit": L_inf,
        "L_inf_theory": L0 * (1 - Fs / KE),
    }
    if profile_time is not None:
        k = int(np.argmin(np.abs(t - profile_time)))
        st = run.states[k]
        s, v = telescopic_profile(st.fibers[0].X, st.U[0])
        out.update(profile_time=float(t[k]), profile_r2=linear_r2(s, v))
        out["_run"] = run
    out["_t"], out["_L"] = t, L
    return out


def relax(scene, every: int):
    """Forward-Euler run of an isolated passive fiber (no dashpots): X ← X + dt F(X)/ν_node.

    The same update femfib.simulate makes for this scene (checked in tests), with the constant
    bending matrix built once instead of every step. Returns (times, frames)."""
    s = femfib.load_scene(scene)
    f = s.fibers[0]
    state = fib.initial_state(f)
    if f.xi > 0 or f.Fs > 0:
        raise ValueError("relax() is for passive fibers: no Kelvin–Voigt or myosin forces")
    X, dq = state.X.copy(), state.dq
    K = fib.bending_stiffness(state.n, dq, f.KB)
    step = s.time.dt / f.drag
    times, frames = [0.0], [X.copy()]
    for n in range(1, s.time.n_steps + 1):
        X = X + step * (fib.elastic_force(X, dq, f.KE) - K @ X)
        if n % every == 0 or n == s.time.n_steps:
            times.append(n * s.time.dt)
            frames.append(X.copy())
    return np.array(times), np.array(frames)


def bend(KB, nu, preset: Preset, n_frames=200):
    """Relax the bent fiber; fit max curvature. dt = safety × stability limit."""
    T = preset.bend_windows * tau_C_estimate(nu, KB)
    probe = bending_scene(KB, nu, preset.bend_points, 1.0, T)
    dt_max = stable_dt(probe)
    n_steps = int(math.ceil(T / (preset.dt_safety * dt_max)))
    dt = T / n_steps
    scene = bending_scene(KB, nu, preset.bend_points, dt, T)
    t, frames = relax(scene, every=max(1, n_steps // n_frames))
    dq = BEND_LENGTH / (preset.bend_points - 1)
    C = np.array([max_curvature(X, dq) for X in frames])
    tau, b = pure_exponential_fit(t, C)
    return {
        "KB": KB,
        "drag_per_length": nu,
        "KE": BEND_KE,
        "n_points": preset.bend_points,
        "dt": dt,
        "dt_stable": dt_max,
        "steps": n_steps,
        "end": T,
        "tau_C": tau,
        "C0_fit": b,
        "C_max_0": float(C[0]),
        "C_max_end": float(C[-1]),
        "tau_C_small_amplitude": tau_C_estimate(nu, KB),
        "_t": t,
        "_C": C,
        "_frames": frames,
    }


def fig4a(preset: Preset):
    p = FIG4A
    main = contract(p["KE"], p["xi"], p["Fs"], preset, profile_time=0.01)
    scan = [
        main if nu == preset.drag_per_length else contract(p["KE"], p["xi"], p["Fs"], preset, drag_per_length=nu)
        for nu in preset.drag_scan
    ]
    return {"main": main, "drag_scan": scan}


def fig4b(preset: Preset):
    by_KE = [contract(KE, preset.xi_fixed, FS_4B, preset) for KE in preset.KE_sweep]
    shared = {(r["KE"], r["xi"]): r for r in by_KE}
    by_xi = [
        shared.get((preset.KE_fixed, xi)) or contract(preset.KE_fixed, xi, FS_4B, preset) for xi in preset.xi_sweep
    ]
    rows = by_KE + by_xi
    return {
        "by_KE": by_KE,
        "by_xi": by_xi,
        "slope_tau_vs_KE": power_law_exponent([r["KE"] for r in by_KE], [r["tau_L"] for r in by_KE]),
        "slope_tau_vs_xi_eff": power_law_exponent([r["xi"] + FS_4B / V0 for r in by_xi], [r["tau_L"] for r in by_xi]),
        "max_abs_rel_dev": float(max(abs(r["rel_dev"]) for r in rows)),
        # L(T) still carries exp(−T/τ_L) of the transient where T/τ_L is only 3 (K_E = 1, T = 1)
        "max_final_length_rel_dev": float(max(abs(r["L_final"] / r["L_inf_theory"] - 1) for r in rows)),
        "max_L_inf_fit_rel_dev": float(max(abs(r["L_inf_fit"] / r["L_inf_theory"] - 1) for r in rows)),
    }


def fig4cd(preset: Preset):
    ref = bend(preset.bend_KB, preset.bend_drag, preset)
    by_KB = [ref if KB == preset.bend_KB else bend(KB, preset.bend_drag, preset) for KB in preset.KB_sweep]
    by_nu = [ref if nu == preset.bend_drag else bend(preset.bend_KB, nu, preset) for nu in preset.nu_sweep]
    return {
        "reference": ref,
        "by_KB": by_KB,
        "by_nu": by_nu,
        "slope_tau_vs_KB": power_law_exponent([r["KB"] for r in by_KB], [r["tau_C"] for r in by_KB]),
        "slope_tau_vs_nu": power_law_exponent([r["drag_per_length"] for r in by_nu], [r["tau_C"] for r in by_nu]),
    }


def run(preset: str = "coarse", parts=("a", "b", "cd")) -> dict:
    """Results keyed by source: {"paper": the .paper.toml numbers, "femfib": {"fig4a", "fig4b", "fig4cd"}}."""
    p = PRESETS[preset]
    ours = {}
    if "a" in parts:
        ours["fig4a"] = fig4a(p)
    if "b" in parts:
        ours["fig4b"] = fig4b(p)
    if "cd" in parts:
        ours["fig4cd"] = fig4cd(p)
    return {"paper": paper_numbers(__file__), "femfib": ours}


# ----------------------------------------------------------------------------- output


def visualize(results: dict, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ours = results["femfib"]
    if "fig4a" in ours:
        a = ours["fig4a"]["main"]
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        t, L = a["_t"], a["_L"]
        ax[0].plot(t, L, "r-", label="femfib L(t)")
        Lth = a["L_inf_theory"] + (L0 - a["L_inf_theory"]) * np.exp(-t / a["tau_L_theory"])
        ax[0].plot(t, Lth, "k--", label=f"theory, τ_L = {a['tau_L_theory']:.4f}")
        ax[0].set(xlabel="t", ylabel="length", title=f"Fig 4a: fitted τ_L = {a['tau_L']:.4f}")
        ax[0].legend()
        run_ = a["_run"]
        times = run_.series["time"]
        cmap = plt.get_cmap("viridis")
        for i, tt in enumerate((0.001, 0.01, 0.05, 0.1, 0.2, 0.4)):
            k = int(np.argmin(np.abs(times - tt)))
            st = run_.states[k]
            s, v = telescopic_profile(st.fibers[0].X, st.U[0])
            ax[1].plot(s, v, ".-", color=cmap(i / 5), label=f"t = {times[k]:.3f}")
        ax[1].set(
            xlabel="distance from midpoint",
            ylabel="tangential velocity",
            title=f"telescopic profile (R² = {a['profile_r2']:.6f} at t = {a['profile_time']:.3f})",
        )
        ax[1].legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / "fig4a.png", dpi=120)
        plt.close(fig)
    if "fig4b" in ours:
        b = ours["fig4b"]
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        KE = np.array([r["KE"] for r in b["by_KE"]])
        ax[0].loglog(KE, [r["tau_L"] for r in b["by_KE"]], "o", label="femfib")
        ax[0].loglog(KE, [r["tau_L_theory"] for r in b["by_KE"]], "k:", label="(ξ + F_s/v0)/K_E")
        ax[0].set(xlabel="K_E", ylabel="τ_L", title=f"slope {b['slope_tau_vs_KE']:.4f}")
        ax[0].legend()
        xe = np.array([r["xi"] + FS_4B / V0 for r in b["by_xi"]])
        ax[1].loglog(xe, [r["tau_L"] for r in b["by_xi"]], "o", label="femfib")
        ax[1].loglog(xe, [r["tau_L_theory"] for r in b["by_xi"]], "k:", label="(ξ + F_s/v0)/K_E")
        ax[1].set(xlabel="ξ + F_s/v0", ylabel="τ_L", title=f"slope {b['slope_tau_vs_xi_eff']:.4f}")
        ax[1].legend()
        fig.suptitle(f"Fig 4b: max |τ_L/theory − 1| = {100 * b['max_abs_rel_dev']:.2f} %")
        fig.tight_layout()
        fig.savefig(out / "fig4b.png", dpi=120)
        plt.close(fig)
    if "fig4cd" in ours:
        c = ours["fig4cd"]
        ref = c["reference"]
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        frames, t = ref["_frames"], ref["_t"]
        cmap = plt.get_cmap("Blues_r")
        picks = np.unique(np.linspace(0, len(frames) - 1, 8).astype(int))
        for i, k in enumerate(picks):
            ax[0].plot(
                frames[k][:, 0], frames[k][:, 1], ".-", color=cmap(0.8 * i / len(picks)), label=f"t = {t[k]:.3f}"
            )
        ax[0].set_aspect("equal")
        ax[0].set(xlabel="x", ylabel="y", title=f"Fig 4c: K_B = {ref['KB']}, ν = {ref['drag_per_length']}")
        ax[0].legend(fontsize=7)
        ax[1].semilogy(t, ref["_C"], "r-", label="max |C_k|")
        ax[1].semilogy(t, ref["C0_fit"] * np.exp(-t / ref["tau_C"]), "b--", label=f"fit, τ_C = {ref['tau_C']:.4f}")
        ax[1].set(xlabel="t", ylabel="max curvature")
        ax[1].legend()
        fig.tight_layout()
        fig.savefig(out / "fig4c.png", dpi=120)
        plt.close(fig)
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        for axis, rows, key, slope, lab in (
            (ax[0], c["by_KB"], "KB", c["slope_tau_vs_KB"], "K_B"),
            (ax[1], c["by_nu"], "drag_per_length", c["slope_tau_vs_nu"], "ν"),
        ):
            x = np.array([r[key] for r in rows])
            y = np.array([r["tau_C"] for r in rows])
            axis.loglog(x, y, "o", label="femfib")
            coef = np.polyfit(np.log(x), np.log(y), 1)
            axis.loglog(x, np.exp(np.polyval(coef, np.log(x))), "k:", label=f"fit, slope {slope:.3f}")
            axis.set(xlabel=lab, ylabel="τ_C")
            axis.legend()
        fig.suptitle("Fig 4d: curvature relaxation time")
        fig.tight_layout()
        fig.savefig(out / "fig4d.png", dpi=120)
        plt.close(fig)


def write(results: dict, out):
    ours = results["femfib"]
    if "fig4a" in ours:
        a = ours["fig4a"]
        write_csv(out / "fig4a_length.csv", [{"t": t, "L": L} for t, L in zip(a["main"]["_t"], a["main"]["_L"])])
        write_csv(
            out / "fig4a_summary.csv", [public(a["main"])] + [public(r) for r in a["drag_scan"] if r is not a["main"]]
        )
    if "fig4b" in ours:
        b = ours["fig4b"]
        write_csv(
            out / "fig4b_tau.csv",
            [dict(sweep="KE", **public(r)) for r in b["by_KE"]] + [dict(sweep="xi", **public(r)) for r in b["by_xi"]],
        )
        write_csv(out / "fig4b_summary.csv", [{k: v for k, v in b.items() if not isinstance(v, list)}])
    if "fig4cd" in ours:
        c = ours["fig4cd"]
        ref = c["reference"]
        write_csv(out / "fig4c_curvature.csv", [{"t": t, "C_max": C} for t, C in zip(ref["_t"], ref["_C"])])
        write_csv(
            out / "fig4d_tau.csv",
            [dict(sweep="KB", **public(r)) for r in c["by_KB"]] + [dict(sweep="nu", **public(r)) for r in c["by_nu"]],
        )
        write_csv(out / "fig4d_summary.csv", [{k: v for k, v in c.items() if isinstance(v, float)}])


def main(argv=None):
    ap = cli("Fig 4: isolated stress fiber (contraction time τ_L, curvature relaxation τ_C)")
    ap.add_argument("--parts", default="a,b,cd", help="comma-separated subset of a, b, cd")
    args = ap.parse_args(argv)
    out = output_dir(__file__, args.out, args.preset)
    results = run(args.preset, parts=tuple(args.parts.split(",")))
    write(results, out)
    visualize(results, out)
    ours = results["femfib"]
    if "fig4a" in ours:
        a = ours["fig4a"]
        for r in [a["main"]] + [r for r in a["drag_scan"] if r is not a["main"]]:
            print(
                f"4a ν={r['drag_per_length']:g}: τ_L = {r['tau_L']:.5f} (theory {r['tau_L_theory']:.5f}, "
                f"{100 * r['rel_dev']:+.2f} %; drag estimate {r['tau_L_drag_estimate']:.5f}), "
                f"L_final = {r['L_final']:.5f} (theory {r['L_inf_theory']:.5f})"
                + (f", profile R² = {r['profile_r2']:.8f}" if "profile_r2" in r else "")
            )
    if "fig4b" in ours:
        b = ours["fig4b"]
        for r in b["by_KE"] + b["by_xi"]:
            print(
                f"4b KE={r['KE']:g} ξ={r['xi']:g}: τ_L = {r['tau_L']:.5f} theory {r['tau_L_theory']:.5f} "
                f"({100 * r['rel_dev']:+.3f} %)"
            )
        print(
            f"4b slopes: KE {b['slope_tau_vs_KE']:.4f}, ξ+Fs/v0 {b['slope_tau_vs_xi_eff']:.4f}; "
            f"max dev {100 * b['max_abs_rel_dev']:.3f} %, final length dev {100 * b['max_final_length_rel_dev']:.3f} % "
            f"(fitted L_inf: {100 * b['max_L_inf_fit_rel_dev']:.4f} %)"
        )
    if "fig4cd" in ours:
        c = ours["fig4cd"]
        for r in c["by_KB"] + c["by_nu"]:
            print(
                f"4d KB={r['KB']:g} ν={r['drag_per_length']:g}: τ_C = {r['tau_C']:.5f} "
                f"(small-amplitude {r['tau_C_small_amplitude']:.5f}), dt = {r['dt']:.3g} "
                f"(stable {r['dt_stable']:.3g}), {r['steps']} steps"
            )
        print(f"4d slopes: KB {c['slope_tau_vs_KB']:.4f}, ν {c['slope_tau_vs_nu']:.4f}")
    print(f"wrote {out}")
    return results


if __name__ == "__main__":
    main()
