"""The flagship's cell with a free outline, pinned at its four adhesion corners: how the edges curve
inward between the pins, their arcs' radii against the peripheral fibers' tension (the
tension–elasticity picture, R ≈ T/σ), and what the ablation of one fiber does to its edge.

The cell is the default scene's (femfib/scene/builtin/default.toml: inward arcs of sagitta 0.08
between the corners (0.05, 0.05), (0.95, 0.05), (0.95, 0.95), (0.05, 0.95), initial arc radius
1.31) with ``domain.boundary = "free"`` and ``domain.pins`` at those four corners. A peripheral fiber
runs along each edge, ``offset`` inside the outline, from 0.06 past one corner to 0.06 before the
next (its ends adhered, k = 100, rest length = initial length; K_E = 2, ξ = 0.018, v0 = 15, F_s
as given). The network (μ = 0.6, λ = 0.4, ζ = 1, α = β = 0.5623, d0 = 0.00178) contracts around
the default myosin spot (Gaussian, width 0.1, amplitude 1, at the centre) on a uniform background
m0 (bound and free alike): the background's isotropic stress m0 is what pulls every edge inward
(a spot alone pulls the edges too little: the fibers then straighten them).

Measured per saved frame and edge (between two consecutive pins, counter-clockwise: bottom, right,
top, left): a least-squares circle (algebraic fit refined by Gauss–Newton on the geometric
distances) through the outline's vertices whose projection on the pins' chord lies in its central
80 % (the last 10 % at either pin, where the outline pinches toward the pin, left out): its radius R
and the sagitta s (the largest distance of those vertices from the chord, positive toward the cell's
centroid: inward); the same circle through the fiber's nodes (R_fiber); the fiber's tension,
segment-averaged, from its length L in the series:

    T = K_E (L/L0 − 1) + F_s (1 + L̇/(v0 L0)) + ξ L̇/L0

(L0 the rest length = the length at t = 0; L̇ by centred differences of the saved lengths; the
mean over the segments of the per-segment Kelvin–Voigt + myosin tension, exact for a uniform rest
spacing), and the network's pull σ, the mean bound myosin m (its isotropic stress) on the mesh
vertices within 0.08 of the edge's central outline vertices. The Laplace law predicts R = T/σ.

Runs: (i) the main run, the left fiber cut at t_cut in its middle (``ablate``, the cut segment
and ``remove`` nodes beyond taken out); (ii) a sweep over F_s without a cut, R at t_cut against T.

Measured (paper preset: mesh 0.05, fibers' 0.025, dt 0.005; output/paper/pinned_cell.txt): there is
no static balance — a viscous network on a drag keeps flowing — but the edges settle. At F_s = 0.5
the four edges curve inward together (sagitta 0.080 → 0.089, R 1.305 → 1.252 by t = 0.8, then
1.252 at t = 0.9) while T/σ falls 1.65 → 1.39 (T ≈ 0.478, σ rising 0.30 → 0.34 as the contraction
gathers myosin): R σ/T = 0.90 at t = 0.9, an effective pull σ_eff = T/R = 0.38, 12 % above the
local m. Against the tension (F_s 0.25, 0.5, 0.75, 1: T 0.265, 0.478, 0.702, 0.933): R at t = 0.9
is 0.911, 1.252, 1.704, 2.274, growing with T about linearly (R = 2.04 T + 0.32; log–log slope
0.72), not R ∝ T with the local σ (R σ/T 1.27, 0.90, 0.79, 0.76). Those radii are a transient's:
except at F_s = 0.5 they still move away from the common start 1.31 (F_s = 1: 2.21, 2.31, 2.39 at
t = 0.8, 0.9, 1.0), which biases the slope below 1. Cut (left fiber, t = 1): its edge bows in
further (sagitta 0.0889 → 0.0937 at t = 1.4) and stops being an arc (fit rms 3.7e-4 → 6.2e-3, the
fitted R 1.25 → 1.58 is no longer meaningful): the pieces retract toward their adhered ends and the
middle, with no tension, moves in; the two neighbouring edges straighten a little (sagitta
0.0890 → 0.0875, 0.0885 → 0.0867), the opposite one curves in (0.0888 → 0.0922). ∫(m + b) drifts
by 2e-15 through 5 remeshes. A longer run (t ≈ 1.5 at this mesh) stops where the outline pinches
into a spike at a pin.

    OMP_NUM_THREADS=1 python -m studies.free_boundary.pinned_cell --preset paper   # or coarse

Results (``pinned_cell.txt``, ``pinned_cell.csv``, ``pinned_cell.png``) go to
studies/free_boundary/output/<preset>.
"""

from __future__ import annotations

import time
import tomllib

import numpy as np

import femfib
from femfib.io.fields import frame_fields
from studies.common import preset_study_main, write_csv

PINS = [[0.05, 0.05], [0.95, 0.05], [0.95, 0.95], [0.05, 0.95]]
EDGES = ("bottom", "right", "top", "left")  # edge i runs from pin i to pin i + 1 (counter-clockwise)
# the fibers' ends: 0.06 from the corners along the edges (a fiber follows the outline from the
# boundary point nearest `from` to the one nearest `to`, counter-clockwise)
FIBER_ENDS = {
    "bottom": ([0.11, 0.07], [0.89, 0.07]),
    "right": ([0.93, 0.11], [0.93, 0.89]),
    "top": ([0.89, 0.93], [0.11, 0.93]),
    "left": ([0.07, 0.89], [0.07, 0.11]),
}
FIBER = dict(KE=2.0, KB=0.0, xi=0.018, v0=15.0)
TRIM = 0.1  # the share of the chord left out at either pin
SIGMA_BAND = 0.08  # σ: the mean m within this distance of the edge's central outline vertices

PRESETS = {
    "coarse": dict(
        mesh_size=0.08,
        fiber_mesh_size=0.04,
        n_points=24,
        dt=0.01,
        t_cut=0.8,
        t_end=1.4,
        save_every=0.1,
        offset=0.03,
        m0=0.3,
        Fs=0.5,
        sweep=(0.25, 1.0),
        remove=1,
    ),
    "paper": dict(
        mesh_size=0.05,
        fiber_mesh_size=0.025,
        n_points=40,
        dt=0.005,
        t_cut=1.0,
        t_end=1.4,
        save_every=0.1,
        offset=0.03,
        m0=0.3,
        Fs=0.5,
        sweep=(0.25, 0.75, 1.0),
        remove=1,
    ),
}


def scene(p: dict, Fs: float, cut: bool) -> dict:
    """The pinned cell as a femfib scene."""
    sc = tomllib.loads(femfib.builtin_scenes()["default"].read_text())
    sc["name"] = f"pinned-cell-Fs{Fs:g}" + ("-cut" if cut else "")
    sc["domain"].update(boundary="free", pins=PINS)
    spots = [
        {"gaussian": {"center": [0.5, 0.5], "width": 0.1, "amplitude": 1.0}},
        {"uniform": {"amplitude": p["m0"]}},
    ]
    sc["myosin"].update(bound=spots, free=spots)
    for f in sc["fiber"]:
        a, b = FIBER_ENDS[f["name"]]
        f.update(FIBER, Fs=Fs, n_points=p["n_points"], boundary={"from": a, "to": b, "offset": p["offset"]})
    sc["event"] = []
    if cut:
        sc["event"] = [
            {
                "time": p["t_cut"],
                "ablate": {"fiber": "left", "after_node": p["n_points"] // 2 - 1, "remove": p["remove"]},
            }
        ]
    sc["time"] = {"dt": p["dt"], "end": p["t_end"] if cut else p["t_cut"], "save_every": p["save_every"]}
    sc["solver"].update(mesh_size=p["mesh_size"], fiber_mesh_size=p["fiber_mesh_size"])
    return sc


# -- geometry -------------------------------------------------------------------------------------


def fit_circle(xy: np.ndarray) -> tuple[np.ndarray, float]:
    """(centre, radius) of the least-squares circle through the points: the algebraic (Kåsa) fit,
    refined by Gauss–Newton on the geometric distances. A straight row of points: radius inf."""
    x, y = xy[:, 0], xy[:, 1]
    A = np.column_stack([x, y, np.ones_like(x)])
    D, E, F = np.linalg.lstsq(A, -(x**2 + y**2), rcond=None)[0]
    c = np.array([-D / 2, -E / 2])
    r2 = c @ c - F
    if not np.isfinite(r2) or r2 <= 0 or np.sqrt(r2) > 1e4 * np.ptp(xy, axis=0).max():
        return np.array([np.nan, np.nan]), np.inf
    R = np.sqrt(r2)
    for _ in range(20):
        d = xy - c
        rho = np.linalg.norm(d, axis=1)
        J = np.column_stack([-d / rho[:, None], -np.ones_like(rho)])  # ∂(ρ − R)/∂(c, R)
        step = np.linalg.lstsq(J, -(rho - R), rcond=None)[0]
        c, R = c + step[:2], R + step[2]
        if np.abs(step).max() < 1e-13:
            break
    if not np.isfinite(R) or abs(R) > 1e4 * np.ptp(xy, axis=0).max():
        return np.array([np.nan, np.nan]), np.inf
    return c, float(abs(R))


def _central(xy: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The points whose projection on the chord a → b lies in its central (1 − 2 TRIM)."""
    e = b - a
    s = (xy - a) @ e / (e @ e)
    return xy[(s > TRIM) & (s < 1 - TRIM)]


def edge_arc(xy: np.ndarray, a, b, inside) -> dict:
    """Radius, signed curvature (> 0 inward) and sagitta (> 0 inward) of the points between pins a
    and b, `inside` a point of the cell (its centroid)."""
    a, b, inside = (np.asarray(v, dtype=float) for v in (a, b, inside))
    pts = _central(xy, a, b)
    e = (b - a) / np.linalg.norm(b - a)
    nrm = np.array([-e[1], e[0]])
    side = np.sign((inside - a) @ nrm)  # the chord's normal pointing into the cell: side · nrm
    h = ((pts - a) @ nrm) * side
    c, R = fit_circle(pts)
    inward = 1.0 if not np.isfinite(R) else (1.0 if ((c - a) @ nrm) * side < 0 else -1.0)
    sag = h[np.argmax(np.abs(h))] if len(h) else np.nan
    res = float(np.sqrt(np.mean((np.linalg.norm(pts - c, axis=1) - R) ** 2))) if np.isfinite(R) else np.nan
    return {"R": R, "kappa": inward / R, "sagitta": float(sag), "fit_rms": res, "n": len(pts), "_centre": c}


def outline_edges(xy: np.ndarray) -> list[np.ndarray]:
    """The outline's vertices from each pin to the next (counter-clockwise), pins included."""
    k = [int(np.argmin(np.linalg.norm(xy - p, axis=1))) for p in PINS]
    out = []
    for i in range(4):
        i0, i1 = k[i], k[(i + 1) % 4]
        idx = np.arange(i0, i1 + 1) if i1 >= i0 else np.r_[np.arange(i0, len(xy)), np.arange(0, i1 + 1)]
        out.append(xy[idx])
    return out


# -- one run --------------------------------------------------------------------------------------


def tension(L: np.ndarray, t: np.ndarray, Fs: float) -> np.ndarray:
    """T = K_E (L/L0 − 1) + F_s (1 + L̇/(v0 L0)) + ξ L̇/L0 from the saved lengths (L0 = L[0])."""
    L0 = L[0]
    ok = np.isfinite(L)  # a cut fiber's length is NaN after the cut: the rate from the frames before
    Ld = np.full_like(L, np.nan)
    Ld[ok] = np.gradient(L[ok], t[ok]) if ok.sum() > 1 else 0.0
    return FIBER["KE"] * (L / L0 - 1) + Fs * (1 + Ld / (FIBER["v0"] * L0)) + FIBER["xi"] * Ld / L0


def measure(run, Fs: float, t_cut: float | None) -> list[dict]:
    """One row per saved frame and edge."""
    s, t = run.series, run.times
    T = {e: tension(s[f"length:{e}"], s["time"], Fs) for e in EDGES}
    rows = []
    for k, st in enumerate(run.states):
        xy = run.outline(k)
        centroid = np.array([s["centroid_x"][k], s["centroid_y"][k]])
        pts, _, pdata, _ = frame_fields(run.model, st)
        pv, mv = pts[:, :2], pdata["bound_myosin"]
        fib = {f.name: f.X for f in st.fibers}
        for i, (e, exy) in enumerate(zip(EDGES, outline_edges(xy))):
            a, b = PINS[i], PINS[(i + 1) % 4]
            arc = edge_arc(exy, a, b, centroid)
            mid = _central(exy, np.asarray(a, float), np.asarray(b, float))
            near = np.min(np.linalg.norm(pv[:, None, :] - mid[None, :, :], axis=2), axis=1) < SIGMA_BAND
            sigma = float(mv[near].mean())
            Te = float(T[e][k]) if e in fib else np.nan  # a cut fiber carries no tension across its edge
            R_fiber = edge_arc(fib[e], a, b, centroid)["R"] if e in fib else np.nan
            rows.append(
                {
                    "Fs": Fs,
                    "t": float(t[k]),
                    "edge": e,
                    "cut": bool(t_cut is not None and t[k] >= t_cut - 1e-9),
                    "R": arc["R"],
                    "kappa": arc["kappa"],
                    "sagitta": arc["sagitta"],
                    "fit_rms": arc["fit_rms"],
                    "R_fiber": R_fiber,
                    "L": float(s[f"length:{e}"][k]) if e in fib else np.nan,
                    "T": Te,
                    "sigma": sigma,
                    "T_over_sigma": Te / sigma,
                    "area": float(s["area"][k]),
                    "total_myosin": float(s["total_myosin"][k]),
                }
            )
    return rows


def one(p: dict, Fs: float, cut: bool) -> dict:
    t0 = time.perf_counter()
    sc = femfib.load_scene(scene(p, Fs, cut))
    model = femfib.build_model(sc)
    run = femfib.simulate(sc, model=model, progress=False)
    total = run.series["total_myosin"]
    return {
        "Fs": Fs,
        "rows": measure(run, Fs, p["t_cut"] if cut else None),
        "run": run,
        "remeshes": int(model.motion.remeshes),
        "drift": float(np.abs(total - total[0]).max() / total[0]),
        "wall": time.perf_counter() - t0,
        "status": run.status,
    }


def run(preset: str = "coarse", sweep: bool = True) -> dict:
    """{"main": the run with the cut, "sweep": one run per F_s to t_cut (the main run's F_s included)}."""
    p = PRESETS[preset]
    main = one(p, p["Fs"], cut=True)
    runs = [one(p, Fs, cut=False) for Fs in (p["sweep"] if sweep else ())]
    # each run's last frame before t_cut (the main run's before its cut)
    points = []
    for r in runs + [main]:
        t_pre = max(w["t"] for w in r["rows"] if w["t"] < p["t_cut"] - 1e-9)
        points += [w for w in r["rows"] if w["t"] == t_pre]
    return {"preset": preset, "p": p, "main": main, "sweep": runs, "points": points}


def _fit_through_origin(x, y) -> float:
    x, y = np.asarray(x), np.asarray(y)
    return float((x @ y) / (x @ x))


def summary(res: dict) -> str:
    p, main = res["p"], res["main"]
    rows = main["rows"]
    lines = [
        f"pinned cell ({res['preset']}): mesh {p['mesh_size']:g}/{p['fiber_mesh_size']:g}, dt {p['dt']:g}, "
        f"m0 {p['m0']:g}, fibers {p['offset']:g} inside, F_s {p['Fs']:g}, left fiber cut at t = {p['t_cut']:g}",
        f"main run: {main['status']}, {main['remeshes']} remeshes, ∫(m + b) drift {main['drift']:.1e}, "
        f"wall {main['wall']:.1f} s",
        "",
        "per edge over time (R: circle through the outline between the pins, central 80 %; s: sagitta, > 0 inward;",
        "rms: the fit's rms distance; R_f: circle through the fiber; T: fiber tension; σ: mean m near the edge; Laplace: R = T/σ)",
        f"{'t':>5} {'edge':>6} {'R':>7} {'rms':>7} {'s':>7} {'R_f':>7} {'T':>7} {'σ':>6} {'T/σ':>7} {'R/(T/σ)':>8}",
    ]
    times = sorted({w["t"] for w in rows})
    pick = times[:: max(1, len(times) // 7)] + (
        [times[-1]] if times[-1] not in times[:: max(1, len(times) // 7)] else []
    )
    for w in rows:
        if w["t"] in pick:
            lines.append(
                f"{w['t']:>5.2f} {w['edge']:>6} {w['R']:>7.3f} {w['fit_rms']:>7.1e} {w['sagitta']:>7.4f} {w['R_fiber']:>7.3f} "
                f"{w['T']:>7.4f} {w['sigma']:>6.3f} {w['T_over_sigma']:>7.3f} {w['R'] / w['T_over_sigma']:>8.3f}"
            )
    lines += ["", "R before t_cut against the tension (no cut; the four edges' mean and spread):"]
    lines.append(f"{'F_s':>5} {'T':>7} {'σ':>6} {'R':>7} {'±':>6} {'R_f':>7} {'T/σ':>7} {'R σ/T':>7} {'s':>7}")
    by_fs = {}
    for w in res["points"]:
        by_fs.setdefault(w["Fs"], []).append(w)
    table = []
    for Fs in sorted(by_fs):
        ws = by_fs[Fs]
        T = np.mean([w["T"] for w in ws])
        sig = np.mean([w["sigma"] for w in ws])
        R = np.array([w["R"] for w in ws])
        Rf = np.mean([w["R_fiber"] for w in ws])
        sag = np.mean([w["sagitta"] for w in ws])
        table.append((Fs, T, sig, R.mean()))
        lines.append(
            f"{Fs:>5g} {T:>7.4f} {sig:>6.3f} {R.mean():>7.3f} {R.std():>6.3f} {Rf:>7.3f} {T / sig:>7.3f} "
            f"{R.mean() * sig / T:>7.3f} {sag:>7.4f}"
        )
    if len(table) > 1:
        T = np.array([r[1] for r in table])
        R = np.array([r[3] for r in table])
        slope, icpt = np.polyfit(T, R, 1)
        expo = np.polyfit(np.log(T), np.log(R), 1)[0]
        lines.append(
            f"R against T: R = {slope:.3f} T + {icpt:.3f} (least squares); log–log slope {expo:.3f} (R ∝ T: 1); "
            f"through the origin R = {_fit_through_origin(T, R):.3f} T"
        )
    # the ablation
    cut_t = min(w["t"] for w in rows if w["cut"]) if any(w["cut"] for w in rows) else None
    if cut_t is not None:
        pre = max(w["t"] for w in rows if not w["cut"])
        end = max(w["t"] for w in rows)
        lines += ["", f"ablation of the left fiber at t = {p['t_cut']:g} (R, s of each edge before and after):"]
        lines.append(
            f"{'edge':>6} {'R t=' + format(pre, '.2f'):>10} {'s':>7} {'R t=' + format(end, '.2f'):>10} {'s':>7}"
        )
        for e in EDGES:
            a = next(w for w in rows if w["t"] == pre and w["edge"] == e)
            b = next(w for w in rows if w["t"] == end and w["edge"] == e)
            lines.append(f"{e:>6} {a['R']:>10.3f} {a['sagitta']:>7.4f} {b['R']:>10.3f} {b['sagitta']:>7.4f}")
    for r in res["sweep"]:
        lines.append(
            f"(sweep F_s {r['Fs']:g}: {r['status']}, {r['remeshes']} remeshes, drift {r['drift']:.1e}, wall {r['wall']:.1f} s)"
        )
    return "\n".join(lines)


def write(res: dict, out) -> None:
    rows = [{k: v for k, v in w.items() if not k.startswith("_")} for w in res["main"]["rows"]]
    for r in res["sweep"]:
        rows += [{**w, "run": "sweep"} for w in r["rows"]]
    write_csv(out / "pinned_cell.csv", [{"run": w.get("run", "main"), **w} for w in rows])
    (out / "pinned_cell.txt").write_text(summary(res) + "\n")
    figure(res, out / "pinned_cell.png")


def figure(res: dict, path) -> None:
    from femfib.tools.plots import pyplot

    plt = pyplot()
    p, run_ = res["p"], res["main"]["run"]
    fig, ax = plt.subplots(1, 3, figsize=(16, 5), layout="constrained")
    n = len(run_.times)
    cmap = plt.get_cmap("viridis")
    for k in range(n):
        xy = run_.outline(k)
        ax[0].plot(*np.vstack([xy, xy[:1]]).T, "-", color=cmap(k / max(n - 1, 1)), lw=0.8)
    ts = run_.fiber_times
    for name, X in run_.fibers.items():
        ax[0].plot(X[-1, :, 0], X[-1, :, 1], "-", color="tab:red", lw=1.5)
        if name in EDGES:
            k = int(np.searchsorted(ts[name], p["t_cut"] - 1e-9)) - 1
            ax[0].plot(X[max(k, 0), :, 0], X[max(k, 0), :, 1], ":", color="tab:red", lw=1)
    ax[0].plot(*np.array(PINS).T, "ks", ms=5)
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(0, run_.times[-1]))
    fig.colorbar(sm, ax=ax[0], label="t (outline)")
    ax[0].set(aspect="equal", title="outlines; fibers before the cut (dotted) and at the end (red)")
    rows = res["main"]["rows"]
    for e in EDGES:
        w = [r for r in rows if r["edge"] == e]
        (line,) = ax[1].plot([r["t"] for r in w], [r["R"] for r in w], "-o", ms=3, label=f"{e} (outline)")
        ax[1].plot([r["t"] for r in w], [r["T_over_sigma"] for r in w], ":", color=line.get_color())
    for r in res["sweep"]:  # the F_s sweep: the bottom edge (no cut)
        w = [q for q in r["rows"] if q["edge"] == "bottom"]
        ax[1].plot([q["t"] for q in w], [q["R"] for q in w], "-", color="0.6", lw=0.8)
        ax[1].annotate(f"F_s {r['Fs']:g}", (w[-1]["t"], w[-1]["R"]), fontsize=7, color="0.4")
    ax[1].axvline(p["t_cut"], color="k", lw=0.8, ls="--")
    ax[1].set(
        xlabel="t",
        ylabel="arc radius R",
        title="R(t) per edge (dotted: T/σ; grey: the F_s sweep's bottom edge); cut: dashed",
    )
    ax[1].legend(fontsize=8)
    pts = res["points"]
    T = np.array([w["T"] for w in pts])
    R = np.array([w["R"] for w in pts])
    sig = np.array([w["sigma"] for w in pts])
    ax[2].plot(T, R, "o", label="R (outline), each edge, before t_cut")
    ax[2].plot(T, [w["R_fiber"] for w in pts], "x", label="R (fiber)")
    tt = np.linspace(0, T.max() * 1.1, 20)
    ax[2].plot(tt, tt / sig.mean(), "k--", label=f"Laplace R = T/σ (σ = {sig.mean():.3f})")
    ax[2].set(xlabel="fiber tension T", ylabel="R", title="R against T (F_s sweep, the frame before t_cut)")
    ax[2].legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> dict:
    return preset_study_main(__file__, __doc__, PRESETS, run, write, summary, argv)


if __name__ == "__main__":
    main()
