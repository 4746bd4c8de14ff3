"""The flagship's cell with a free outline pinned at its four adhesion corners, under a line tension:
the edges between the pins as circular arcs, their radii R against the peripheral fibers' tension T
and the outline's tension γ (the settled Laplace law R = (T + γ)/σ), and the ablation of one fiber.

The cell is the default scene's (femfib/scene/builtin/default.toml: inward arcs of sagitta 0.08
between the corners (0.05, 0.05), (0.95, 0.05), (0.95, 0.95), (0.05, 0.95), initial arc radius 1.31)
with ``domain.boundary = "free"``, ``domain.pins`` at those four corners and ``domain.tension = γ``. A
peripheral fiber runs along each edge ``offset`` inside the outline, from 0.06 past one corner to
0.06 before the next (its ends adhered, k = 100, rest length = initial length; K_E = 2, ξ = 0.018,
v0 = 15, F_s as given). The network (μ = 0.6, λ = 0.4, ζ = 1) carries a uniform myosin m0 = 0.3 (bound
and free alike) whose isotropic stress pulls every edge inward, with faster exchange than the paper's
(α = β = 1, d0 = 0.01): at the paper's α = β = 0.5623 and a spot, the bound myosin collapses (DESIGN.md;
the peak's compression −div u outruns α), and a collapsing spot is not a settled state to measure.
Each run reports the largest m and the compression −div u at the m peak (after the first saved frame:
the fibers' first pull is a transient), to show it stays out of that regime.

Measured per saved frame and edge (between two consecutive pins, counter-clockwise: bottom, right,
top, left): a least-squares circle (algebraic fit refined by Gauss–Newton on the geometric
distances) through the outline's vertices whose projection on the pins' chord lies in its central
80 % (the last 10 % at either pin, where the outline bends toward the pin, left out): its radius R,
the sagitta s (the largest distance of those vertices from the chord, > 0 inward), the fit's rms; the
fiber's tension, segment-averaged, from its length L in the series,

    T = K_E (L/L0 − 1) + F_s (1 + L̇/(v0 L0)) + ξ L̇/L0,

(L0 the rest length = the length at t = 0, L̇ by centred differences of the saved lengths), and the
network's pull σ, the mean bound myosin m (its isotropic stress) on the mesh vertices within 0.08 of
the edge's central outline vertices. An edge carrying the outline's tension γ and the fiber's T in a
band pulled in by σ settles where R = (T + γ)/σ (Laplace's law for the band); after the fiber is cut,
its edge carries γ alone: R = γ/σ.

Runs: (i) the main run (γ, F_s) = (0.1, 0.5), the left fiber cut at t_cut in its middle (``ablate``,
the cut segment and ``remove`` nodes beyond it taken out), to t_end; (ii) sweeps over γ (F_s = 0.5)
and over F_s (γ = 0.1) without a cut, to t_cut; (iii) the main point at half the mesh size and step,
to t_cut (the refinement table).

Measured (paper preset: mesh 0.06/0.03, dt 0.01, the tension implicit; output/paper/pinned_cell.txt):
the edges straighten from R = 1.31 and settle by t ≈ 3 as arcs (fit rms 5e-4); at γ = 0.1, F_s = 0.5,
t = 3.75: R = 1.795 against (T + γ)/σ = 1.676 (R/Laplace 1.07, R falling 1.5 % a time unit); over the
five completed runs (γ 0.05–0.2, F_s 0.25–1) R = 0.96 (T + γ)/σ on average, within 30 % edge by edge
(R/Laplace 1.24 at F_s = 0.25, 0.89 at F_s = 1, still relaxing at dR/dt = −0.14). Halving the mesh and
the step: R 0.6 %, T 0.04 %, σ 0.4 %, the sagitta 0.09 % (the run's largest m, a transient near the
fibers' adhered ends, 0.67 against 0.43: not converged, and not σ's). The compression at the m peak
stays below α (0.59 < 1). At γ = 0 the myosin collapses at a pin (m 1.65, −div u 2.6 > α) and the
outline pinches into a spike at t = 1.66. The cut (t = 4) edge bows in from R = 1.79 (sagitta 0.078)
to 0.82 (0.15) by t = 6, toward γ/σ = 0.23; the other three straighten a little (to 1.88–1.91).
∫(m + b) drifts by 8e-15 at most.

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
from femfib.stepping.stepper import SimulationError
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
MAIN = dict(gamma=0.1, Fs=0.5)

PRESETS = {
    "coarse": dict(
        mesh_size=0.1,
        fiber_mesh_size=0.05,
        n_points=20,
        dt=0.01,
        t_cut=0.4,
        t_end=0.6,
        save_every=0.1,
        offset=0.03,
        gammas=(0.2,),
        forces=(),
        refine=False,
        remove=1,
    ),
    "paper": dict(
        mesh_size=0.06,
        fiber_mesh_size=0.03,
        n_points=32,
        dt=0.01,
        t_cut=4.0,
        t_end=6.0,
        save_every=0.25,
        offset=0.03,
        gammas=(0.0, 0.05, 0.2),
        forces=(0.25, 1.0),
        refine=True,
        remove=1,
    ),
}


def scene(p: dict, gamma: float, Fs: float, cut: bool, refine: int = 1) -> dict:
    """The pinned cell as a femfib scene: the built-in ``pinned-cell`` (whose myosin, network, fibers and
    pins are this study's) at line tension γ and stall force F_s; `refine`: the mesh sizes and the step
    divided by it."""
    sc = tomllib.loads(femfib.builtin_scenes()["pinned-cell"].read_text())
    sc["name"] = f"pinned-cell-g{gamma:g}-Fs{Fs:g}" + ("-cut" if cut else "")
    sc["domain"]["tension"] = gamma
    n = (p["n_points"] - 1) * refine + 1
    for f in sc["fiber"]:
        a, b = FIBER_ENDS[f["name"]]
        f.update(FIBER, Fs=Fs, n_points=n, boundary={"from": a, "to": b, "offset": p["offset"]})
    sc["event"] = []
    if cut:
        sc["event"] = [
            {"time": p["t_cut"], "ablate": {"fiber": "left", "after_node": n // 2 - 1, "remove": p["remove"]}}
        ]
    sc["time"] = {"dt": p["dt"] / refine, "end": p["t_end"] if cut else p["t_cut"], "save_every": p["save_every"]}
    sc["solver"].update(mesh_size=p["mesh_size"] / refine, fiber_mesh_size=p["fiber_mesh_size"] / refine)
    return sc


def myosin() -> dict:
    """The built-in scene's myosin: α, β, d0 and the uniform m0."""
    m = tomllib.loads(femfib.builtin_scenes()["pinned-cell"].read_text())["myosin"]
    return dict(alpha=m["alpha"], beta=m["beta"], d0=m["d0"], m0=m["bound"][0]["uniform"]["amplitude"])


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


def compression(model, state) -> float:
    """The compression −div u (the mean over its quadrature points) in the cell with the most bound
    myosin: the Riccati law's rate there, Dm/Dt = m(−div u − α) + βb, which a collapse drives past α."""
    at = model.at(state.mesh)
    g = at.network.basis.interpolate(state.u).grad
    return float(-(g[0, 0] + g[1, 1]).mean(axis=1)[int(np.argmax(at.transport.cell_values(state.m)))])


def measure(run, gamma: float, Fs: float, t_cut: float | None) -> list[dict]:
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
        squeeze = compression(run.model, st)
        for i, (e, exy) in enumerate(zip(EDGES, outline_edges(xy))):
            a, b = PINS[i], PINS[(i + 1) % 4]
            arc = edge_arc(exy, a, b, centroid)
            mid = _central(exy, np.asarray(a, float), np.asarray(b, float))
            near = np.min(np.linalg.norm(pv[:, None, :] - mid[None, :, :], axis=2), axis=1) < SIGMA_BAND
            sigma = float(mv[near].mean())
            Te = float(T[e][k]) if e in fib else 0.0  # a cut fiber carries no tension across its edge
            R_fiber = edge_arc(fib[e], a, b, centroid)["R"] if e in fib else np.nan
            rows.append(
                {
                    "gamma": gamma,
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
                    "laplace_R": (Te + gamma) / sigma,
                    "area": float(s["area"][k]),
                    "total_myosin": float(s["total_myosin"][k]),
                    "max_m": float(s["max_bound_myosin"][k]),
                    "max_compression": squeeze,
                }
            )
    return rows


def one(p: dict, gamma: float, Fs: float, cut: bool, refine: int = 1) -> dict:
    t0 = time.perf_counter()
    sc = femfib.load_scene(scene(p, gamma, Fs, cut, refine))
    model = femfib.build_model(sc)
    try:
        run = femfib.simulate(sc, model=model, progress=False)
    except SimulationError as e:  # measured up to where it stopped: its status and error say why
        run = e.run
    total = run.series["total_myosin"]
    rows = measure(run, gamma, Fs, p["t_cut"] if cut else None)
    return {
        "gamma": gamma,
        "Fs": Fs,
        "refine": refine,
        "rows": rows,
        "run": run,
        "remeshes": int(model.motion.remeshes),
        "drift": float(np.abs(total - total[0]).max() / total[0]),
        "wall": time.perf_counter() - t0,
        "status": run.status,
        "error": run.error,
        "max_m": float(max(r["max_m"] for r in rows)),
        # after the first saved frame (the fibers' first pull is a transient of the whole cell)
        "max_compression": float(max(r["max_compression"] for r in rows if r["t"] > 0)),
    }


def settled(r: dict, t_at: float) -> dict:
    """The four edges' means at the frame nearest t_at (before any cut), and R's rate of change there."""
    times = sorted({w["t"] for w in r["rows"]})
    t1 = max(t for t in times if t <= t_at + 1e-9)
    t0 = max(t for t in times if t < t1 - 1e-9)
    at = [w for w in r["rows"] if w["t"] == t1]
    before = [w for w in r["rows"] if w["t"] == t0]
    mean = lambda rows, k: float(np.mean([w[k] for w in rows]))
    return {
        "gamma": r["gamma"],
        "Fs": r["Fs"],
        "refine": r["refine"],
        "t": t1,
        "T": mean(at, "T"),
        "sigma": mean(at, "sigma"),
        "R": mean(at, "R"),
        "R_spread": float(np.std([w["R"] for w in at])),
        "R_rate": (mean(at, "R") - mean(before, "R")) / (t1 - t0),
        "laplace_R": mean(at, "laplace_R"),
        "sagitta": mean(at, "sagitta"),
        "fit_rms": mean(at, "fit_rms"),
        "max_m": r["max_m"],
        "max_compression": r["max_compression"],
        "status": r["status"],
    }


def run(preset: str = "coarse") -> dict:
    """{"main": the run with the cut, "sweep": the runs without one, "refined": the main point at half
    the mesh size and step (paper), "points": each run's settled state before t_cut}."""
    p = PRESETS[preset]
    main = one(p, MAIN["gamma"], MAIN["Fs"], cut=True)
    sweep = [one(p, g, MAIN["Fs"], cut=False) for g in p["gammas"]]
    sweep += [one(p, MAIN["gamma"], Fs, cut=False) for Fs in p["forces"]]
    refined = [one(p, MAIN["gamma"], MAIN["Fs"], cut=False, refine=2)] if p["refine"] else []
    t_pre = p["t_cut"] - 0.5 * p["save_every"]  # the last frame before the cut, in every run
    points = [settled(r, t_pre) for r in [main] + sweep]
    resolution = [settled(r, t_pre) for r in [main] + refined]
    return {
        "preset": preset,
        "p": p,
        "main": main,
        "sweep": sweep,
        "refined": refined,
        "points": points,
        "resolution": resolution,
    }


def summary(res: dict) -> str:
    p, main = res["p"], res["main"]
    myo = myosin()
    rows = main["rows"]
    lines = [
        f"pinned cell ({res['preset']}): mesh {p['mesh_size']:g}/{p['fiber_mesh_size']:g}, dt {p['dt']:g}, uniform m0 "
        f"{myo['m0']:g}, α = β = {myo['alpha']:g}, d0 {myo['d0']:g}, fibers {p['offset']:g} inside; main run "
        f"γ = {MAIN['gamma']:g}, F_s = {MAIN['Fs']:g}, left fiber cut at t = {p['t_cut']:g}",
        f"main run: {main['status']}, {main['remeshes']} remeshes, ∫(m + b) drift {main['drift']:.1e}, wall {main['wall']:.1f} s; "
        f"largest m {main['max_m']:.3f}, largest −div u at the m peak {main['max_compression']:.3f} (below α = {myo['alpha']:g}: "
        f"{'yes' if main['max_compression'] < myo['alpha'] else 'NO'})",
        "",
        "per edge over time (R: circle through the outline between the pins, central 80 %; s: sagitta, > 0 inward; rms: the",
        "fit's rms distance; R_f: circle through the fiber; T: fiber tension; σ: mean m near the edge; Laplace: (T + γ)/σ)",
        f"{'t':>5} {'edge':>6} {'R':>7} {'rms':>7} {'s':>7} {'R_f':>7} {'T':>7} {'σ':>6} {'(T+γ)/σ':>8} {'R/Lapl.':>8}",
    ]
    times = sorted({w["t"] for w in rows})
    pick = times[:: max(1, len(times) // 8)]
    pick += [t for t in (max(t for t in times if t < p["t_cut"] - 1e-9), times[-1]) if t not in pick]
    for w in rows:
        if w["t"] in pick:
            lines.append(
                f"{w['t']:>5.2f} {w['edge']:>6} {w['R']:>7.3f} {w['fit_rms']:>7.1e} {w['sagitta']:>7.4f} {w['R_fiber']:>7.3f} "
                f"{w['T']:>7.4f} {w['sigma']:>6.3f} {w['laplace_R']:>8.3f} {w['R'] / w['laplace_R']:>8.3f}"
            )
    head = f"{'γ':>5} {'F_s':>5} {'T':>7} {'σ':>6} {'R':>7} {'±':>6} {'dR/dt':>7} {'(T+γ)/σ':>8} {'R/Lapl.':>8} {'s':>7} {'max m':>6} {'−div u':>7}"

    def point_line(q):
        return (
            f"{q['gamma']:>5g} {q['Fs']:>5g} {q['T']:>7.4f} {q['sigma']:>6.3f} {q['R']:>7.3f} {q['R_spread']:>6.3f} "
            f"{q['R_rate']:>7.3f} {q['laplace_R']:>8.3f} {q['R'] / q['laplace_R']:>8.3f} {q['sagitta']:>7.4f} "
            f"{q['max_m']:>6.3f} {q['max_compression']:>7.3f}"
            + ("" if q["status"] == "completed" else f"  ({q['status']} at t = {q['t']:g})")
        )

    lines += [
        "",
        f"settled at t = {res['points'][0]['t']:g} (no cut; the four edges' mean and spread; dR/dt: R's rate then):",
        head,
    ]
    lines += [point_line(q) for q in res["points"]]
    q = [w for w in res["points"] if w["status"] == "completed"]
    x = np.array([w["laplace_R"] for w in q])
    y = np.array([w["R"] for w in q])
    slope = float((x @ y) / (x @ x))
    lines.append(
        f"R against (T + γ)/σ over the {len(q)} completed runs: R = {slope:.3f} (T + γ)/σ (least squares through the "
        f"origin), largest deviation {np.abs(y / (slope * x) - 1).max():.1%}"
    )
    if len(res["resolution"]) > 1:
        a, b = res["resolution"]
        lines += ["", "refinement (the main point, mesh and dt halved):", head]
        lines += [point_line(w) + f"   (refine {w['refine']})" for w in res["resolution"]]
        lines.append(
            "relative change: "
            + ", ".join(
                f"{k} {abs(b[k] - a[k]) / abs(b[k]):.1e}" for k in ("R", "T", "sigma", "laplace_R", "sagitta", "max_m")
            )
        )
    cut = [w for w in rows if w["cut"]]
    if cut:
        pre = max(w["t"] for w in rows if not w["cut"])
        end = max(w["t"] for w in rows)
        lines += [
            "",
            f"ablation of the left fiber at t = {p['t_cut']:g} (each edge before and at the end; after the cut the",
            "left edge carries γ alone, Laplace's R = γ/σ):",
        ]
        lines.append(f"{'edge':>6} {'R before':>9} {'s':>7} {'R end':>8} {'s':>7} {'rms':>7} {'(T+γ)/σ end':>12}")
        for e in EDGES:
            a = next(w for w in rows if w["t"] == pre and w["edge"] == e)
            b = next(w for w in rows if w["t"] == end and w["edge"] == e)
            lines.append(
                f"{e:>6} {a['R']:>9.3f} {a['sagitta']:>7.4f} {b['R']:>8.3f} {b['sagitta']:>7.4f} {b['fit_rms']:>7.1e} {b['laplace_R']:>12.3f}"
            )
    for r in res["sweep"] + res["refined"]:
        lines.append(
            f"(γ {r['gamma']:g}, F_s {r['Fs']:g}, refine {r['refine']}: {r['status']}"
            f"{' — ' + r['error'] if r['error'] else ''}, {r['remeshes']} remeshes, drift "
            f"{r['drift']:.1e}, wall {r['wall']:.1f} s)"
        )
    return "\n".join(lines)


def write(res: dict, out) -> None:
    rows = [{"run": "main", **w} for w in res["main"]["rows"]]
    for r in res["sweep"]:
        rows += [{"run": "sweep", **w} for w in r["rows"]]
    for r in res["refined"]:
        rows += [{"run": "refined", **w} for w in r["rows"]]
    write_csv(out / "pinned_cell.csv", rows)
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
    ax[0].set(
        aspect="equal", xlabel="x", ylabel="y", title="outlines; fibers before the cut (dotted), at the end (red)"
    )
    rows = res["main"]["rows"]
    for e in EDGES:
        w = [r for r in rows if r["edge"] == e]
        (line,) = ax[1].plot([r["t"] for r in w], [r["R"] for r in w], "-o", ms=3, label=f"{e}")
        ax[1].plot([r["t"] for r in w], [r["laplace_R"] for r in w], ":", color=line.get_color())
    ax[1].axvline(p["t_cut"], color="k", lw=0.8, ls="--")
    ax[1].set(xlabel="t", ylabel="arc radius R", title="R per edge (dotted: (T + γ)/σ); the cut dashed")
    ax[1].legend(fontsize=8)
    q = [w for w in res["points"] if w["status"] == "completed"]
    x = np.array([w["laplace_R"] for w in q])
    ax[2].plot(x, [w["R"] for w in q], "o", label="the runs' edges, settled")
    for w in q:
        ax[2].annotate(f"γ {w['gamma']:g}, F_s {w['Fs']:g}", (w["laplace_R"], w["R"]), fontsize=7, color="0.4")
    xx = np.linspace(0, x.max() * 1.1, 20)
    ax[2].plot(xx, xx, "k--", label="Laplace: R = (T + γ)/σ")
    ax[2].set(xlabel="(T + γ)/σ", ylabel="R", title="the settled Laplace law")
    ax[2].legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> dict:
    return preset_study_main(__file__, __doc__, PRESETS, run, write, summary, argv)


if __name__ == "__main__":
    main()
