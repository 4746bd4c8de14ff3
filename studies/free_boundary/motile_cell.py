"""A motile cell under a line tension: a free disk that protrudes at its front while its outline's
tension and the contractile network pull its rear in. Does a steady moving shape appear (speed, shape,
myosin band), and how does it compare with the keratocyte picture (a steadily moving, crescent-like
cell, wider than long, with myosin in a band at the rear)?

The cell is a disk of radius 0.3 about the origin with ``domain.boundary = "free"``, a line tension
``domain.tension = γ`` and a protrusion at its front, ``domain.protrusion = { speed = v_p, center =
[10, 0], width = w }``: an outward normal speed v_p exp(−s²/w²) in the arc length s from the outline's
point nearest (10, 0), which is its front along x however far it has moved. The network is the paper's
(μ = 0.6, λ = 0.4, ζ = 1) with a uniform myosin m0 = 0.1 (bound and free) and faster exchange than the
paper's (α = β = 3, d0 = 0.01): at the paper's α = β = 0.5623 a rear spot collapses (DESIGN.md), and
with m0 = 0.3 or α = 1 the myosin gathered at the rear does too (the rear's compression −div u passes
α); no fibers, no pins.

Measured per saved frame: the area; the centroid (series) and its speed (centred differences); the
front (the outline's largest x) and the rear (where the outline crosses y = y_centroid behind the
centroid) and their speeds; the bound-myosin centroid relative to the cell's centroid (x: along the
motion; < 0: behind); the cell's length (extent in x) and width (extent in y); the solidity (area /
area of the convex hull: 1 for a convex cell, < 1 for a crescent) and the rear indentation (the rear
point's x minus the outline's smallest x: > 0 when the rear is concave); the largest m and the
compression −div u in the cell that holds it; ∫(m + b) and the remeshes.

Runs: the main run (γ = 0.08) to t_end, the same at half the mesh size and step (the refinement table),
and a sweep over γ.

Measured (paper preset: mesh 0.05, dt 0.01, to t = 8; output/paper/motile_cell.txt): from t = 5.3 on
the cell moves steadily, at 0.130 ± 0.0003 (a protrusion of 0.2), its area 0.301 growing by 0.9 % a time
unit, width/length 1.04, solidity 0.997 (a slightly indented rear), the bound myosin's centroid 0.22
behind the cell's, in a thin layer along the rear edge; halving the mesh and the step: speed 0.131,
area 0.305, width/length 1.04. Not converged: the rear layer's peak, max m 2.95 then 6.38, where the
compression (3.4, then 6.3) passes α = 3 and grows with the resolution. γ = 0: the cell grows without
bound (area ×3.9 by t = 8, width/length 0.56); γ = 0.05: it grows too (area ×1.9); γ = 0.1: it shrinks
(−2 % of its area a time unit). Reproduced of the keratocyte picture: a steadily moving cell with its
myosin at the rear; not: the crescent (2–3 times wider than long), lateral wings, a myosin band of
finite width. ∫(m + b) drifts by 6e-15 at most.

    OMP_NUM_THREADS=1 python -m studies.free_boundary.motile_cell --preset paper   # or coarse

Results (``motile_cell.txt``, ``motile_cell.csv``, ``motile_cell.png``) go to
studies/free_boundary/output/<preset>.
"""

from __future__ import annotations

import time

import numpy as np

import femfib
from femfib.stepping.stepper import SimulationError
from studies.common import preset_study_main, write_csv

MYOSIN = dict(alpha=3.0, beta=3.0, d0=0.01, m0=0.1)
MAIN_GAMMA = 0.08
PRESETS = {
    "coarse": dict(mesh_size=0.06, dt=0.01, t_end=1.0, save_every=0.25, speed=0.2, width=0.5, gammas=(), refine=False),
    "paper": dict(
        mesh_size=0.05, dt=0.01, t_end=8.0, save_every=0.25, speed=0.2, width=0.5, gammas=(0.0, 0.05, 0.1), refine=True
    ),
}


def scene(p: dict, gamma: float = MAIN_GAMMA, refine: int = 1) -> dict:
    """The motile cell as a femfib scene; `refine`: the mesh size and the step divided by it."""
    uniform = [{"uniform": {"amplitude": MYOSIN["m0"]}}]
    return {
        "name": f"motile-disk-g{gamma:g}",
        "domain": {
            "shape": "disk",
            "center": [0.0, 0.0],
            "radius": 0.3,
            "boundary": "free",
            "tension": gamma,
            "protrusion": {"speed": p["speed"], "center": [10.0, 0.0], "width": p["width"]},
        },
        "network": {"mu": 0.6, "lam": 0.4, "zeta": 1.0},
        "myosin": {
            "alpha": MYOSIN["alpha"],
            "beta": MYOSIN["beta"],
            "d0": MYOSIN["d0"],
            "bound": uniform,
            "free": uniform,
        },
        "time": {"dt": p["dt"] / refine, "end": p["t_end"], "save_every": p["save_every"]},
        "solver": {"method": "fem", "mesh_size": p["mesh_size"] / refine},
    }


def _rear(xy: np.ndarray, c: np.ndarray) -> float:
    """x where the outline crosses y = c_y behind the centroid (the smallest such crossing's largest x)."""
    a, b = xy, np.roll(xy, -1, axis=0)
    ya, yb = a[:, 1] - c[1], b[:, 1] - c[1]
    cross = (ya * yb <= 0) & (ya != yb)
    s = ya[cross] / (ya[cross] - yb[cross])
    x = a[cross, 0] + s * (b[cross, 0] - a[cross, 0])
    x = x[x < c[0]]
    return float(x.max()) if len(x) else np.nan


def _hull_area(xy: np.ndarray) -> float:
    from scipy.spatial import ConvexHull

    return float(ConvexHull(xy).volume)


def _compression_at_peak(model, state, cell_m) -> float:
    """−div u (the mean over its quadrature points) in the cell with the most bound myosin."""
    g = model.network.basis.interpolate(state.u).grad
    return float(-(g[0, 0] + g[1, 1]).mean(axis=1)[int(np.argmax(cell_m))])


def measure(run) -> list[dict]:
    s, t = run.series, run.times
    rows = []
    for k, st in enumerate(run.states):
        xy = run.outline(k)
        c = np.array([s["centroid_x"][k], s["centroid_y"][k]])
        model = run.model.at(st.mesh)
        tr, mesh = model.transport, model.grid
        mc = tr.cell_values(st.m)
        cc = mesh.p[:, mesh.t].mean(axis=1)  # the cells' centroids (2, n)
        w = mc * tr.areas
        myo = (cc * w).sum(axis=1) / w.sum()
        rear = _rear(xy, c)
        rows.append(
            {
                "t": float(t[k]),
                "area": float(s["area"][k]),
                "centroid_x": float(c[0]),
                "centroid_y": float(c[1]),
                "front_x": float(xy[:, 0].max()),
                "rear_x": rear,
                "myosin_dx": float(myo[0] - c[0]),
                "myosin_dy": float(myo[1] - c[1]),
                "length": float(np.ptp(xy[:, 0])),
                "width": float(np.ptp(xy[:, 1])),
                "solidity": float(s["area"][k] / _hull_area(xy)),
                "rear_indentation": float(rear - xy[:, 0].min()),
                "max_m": float(s["max_bound_myosin"][k]),
                "compression": _compression_at_peak(model, st, mc),
                "total_myosin": float(s["total_myosin"][k]),
            }
        )
    tt = np.array([r["t"] for r in rows])
    for key, name in (("centroid_x", "speed"), ("front_x", "front_speed"), ("rear_x", "rear_speed")):
        v = np.gradient([r[key] for r in rows], tt)
        for r, x in zip(rows, v):
            r[name] = float(x)
    return rows


def one(p: dict, gamma: float, refine: int = 1) -> dict:
    """One run (to t_end, or to where it stopped: its status and error say so), measured."""
    t0 = time.perf_counter()
    sc = femfib.load_scene(scene(p, gamma, refine))
    model = femfib.build_model(sc)
    try:
        r = femfib.simulate(sc, model=model, progress=False)
    except SimulationError as e:
        r = e.run
    rows = measure(r)
    total = np.array([w["total_myosin"] for w in rows])
    return {
        "gamma": gamma,
        "refine": refine,
        "rows": rows,
        "run": r,
        "status": r.status,
        "error": r.error,
        "remeshes": int(model.motion.remeshes),
        "drift": float(np.abs(total - total[0]).max() / total[0]),
        "wall": time.perf_counter() - t0,
    }


def late(res: dict, start: float) -> dict:
    """Means (and spreads) from t = start on of one run: speed, area and its rate, shape, myosin."""
    rows = [w for w in res["rows"] if w["t"] >= start - 1e-9]
    if len(rows) < 2:
        return {}
    t = np.array([w["t"] for w in rows])
    get = lambda k: np.array([w[k] for w in rows])
    area = get("area")
    return {
        "gamma": res["gamma"],
        "refine": res["refine"],
        "from": float(t[0]),
        "to": float(t[-1]),
        "speed": float(get("speed").mean()),
        "speed_spread": float(get("speed").std()),
        "area": float(area[-1]),
        "area_rate": float(np.polyfit(t, area, 1)[0]),
        "width_over_length": float((get("width") / get("length")).mean()),
        "solidity": float(get("solidity").mean()),
        "indentation": float(get("rear_indentation").mean()),
        "myosin_dx": float(get("myosin_dx").mean()),
        "max_m": float(get("max_m").max()),
        "compression": float(get("compression").max()),
    }


def run(preset: str = "coarse") -> dict:
    p = PRESETS[preset]
    main = one(p, MAIN_GAMMA)
    refined = [one(p, MAIN_GAMMA, refine=2)] if p["refine"] else []
    sweep = [one(p, g) for g in p["gammas"]]
    start = 2.0 * p["t_end"] / 3.0
    return {
        "preset": preset,
        "p": p,
        "main": main,
        "refined": refined,
        "sweep": sweep,
        "late": [late(r, start) for r in [main] + refined + sweep],
        "start": start,
    }


def summary(res: dict) -> str:
    p, main = res["p"], res["main"]
    rows = main["rows"]
    lines = [
        f"motile cell ({res['preset']}): disk R = 0.3, mesh {p['mesh_size']:g}, dt {p['dt']:g}, protrusion {p['speed']:g} "
        f"(width {p['width']:g}) at the front, uniform m0 {MYOSIN['m0']:g}, α = β = {MYOSIN['alpha']:g}, "
        f"d0 {MYOSIN['d0']:g}; main γ = {MAIN_GAMMA:g}",
        f"main: {main['status']}{' (' + main['error'] + ')' if main['error'] else ''}, {main['remeshes']} remeshes, "
        f"∫(m + b) drift {main['drift']:.1e}, wall {main['wall']:.1f} s",
        "",
        "(x: along the motion; speeds by centred differences; m_dx: the bound-myosin centroid minus the cell's;",
        " solidity: area / convex hull; indent: rear point minus the outline's smallest x, > 0: concave rear;",
        " −div u: the compression in the cell with the most myosin, which a collapse drives past α)",
        f"{'t':>5} {'area':>6} {'c_x':>7} {'speed':>6} {'front v':>7} {'rear v':>7} {'m_dx':>7} {'length':>6} "
        f"{'width':>6} {'w/l':>5} {'solid':>6} {'indent':>7} {'max m':>6} {'−div u':>7}",
    ]
    step = max(1, round(0.5 / (rows[1]["t"] - rows[0]["t"]))) if len(rows) > 1 else 1
    for r in rows[::step] + ([rows[-1]] if (len(rows) - 1) % step else []):
        lines.append(
            f"{r['t']:>5.2f} {r['area']:>6.4f} {r['centroid_x']:>7.4f} {r['speed']:>6.3f} {r['front_speed']:>7.3f} "
            f"{r['rear_speed']:>7.3f} {r['myosin_dx']:>7.4f} {r['length']:>6.3f} {r['width']:>6.3f} "
            f"{r['width'] / r['length']:>5.2f} {r['solidity']:>6.4f} {r['rear_indentation']:>7.4f} {r['max_m']:>6.3f} "
            f"{r['compression']:>7.3f}"
        )
    lines += [
        "",
        f"from t = {res['start']:.3g} on (means; speed ± its spread; the area's rate by a line fit; max m and −div u: largest):",
        f"{'γ':>5} {'refine':>6} {'speed':>7} {'±':>6} {'area':>7} {'d area/dt':>9} {'w/l':>5} {'solid':>6} "
        f"{'indent':>7} {'m_dx':>7} {'max m':>6} {'−div u':>7}",
    ]
    for q in res["late"]:
        if q:
            lines.append(
                f"{q['gamma']:>5g} {q['refine']:>6d} {q['speed']:>7.4f} {q['speed_spread']:>6.4f} {q['area']:>7.4f} "
                f"{q['area_rate']:>9.2e} {q['width_over_length']:>5.2f} {q['solidity']:>6.4f} {q['indentation']:>7.4f} "
                f"{q['myosin_dx']:>7.4f} {q['max_m']:>6.3f} {q['compression']:>7.3f}"
            )
    for r in res["refined"] + res["sweep"]:
        lines.append(
            f"(γ {r['gamma']:g}, refine {r['refine']}: {r['status']}{' — ' + r['error'] if r['error'] else ''}, "
            f"{r['remeshes']} remeshes, drift {r['drift']:.1e}, wall {r['wall']:.1f} s)"
        )
    return "\n".join(lines)


def write(res: dict, out) -> None:
    rows = [
        {"gamma": r["gamma"], "refine": r["refine"], **w}
        for r in [res["main"]] + res["refined"] + res["sweep"]
        for w in r["rows"]
    ]
    write_csv(out / "motile_cell.csv", rows)
    (out / "motile_cell.txt").write_text(summary(res) + "\n")
    figure(res, out / "motile_cell.png")


def figure(res: dict, path) -> None:
    from femfib.io.fields import frame_fields
    from femfib.tools.plots import draw_frame, pyplot

    plt = pyplot()
    run_, rows = res["main"]["run"], res["main"]["rows"]
    fig, ax = plt.subplots(1, 4, figsize=(21, 4.8), layout="constrained")
    n = len(run_.times)
    cmap = plt.get_cmap("viridis")
    for k in range(0, n, max(1, n // 10)):
        xy = run_.outline(k)
        ax[0].plot(*np.vstack([xy, xy[:1]]).T, "-", color=cmap(k / max(n - 1, 1)), lw=1)
        r = rows[k]
        ax[0].plot(r["centroid_x"], r["centroid_y"], "k+", ms=6)
        ax[0].plot(r["centroid_x"] + r["myosin_dx"], r["centroid_y"] + r["myosin_dy"], "o", color="tab:red", ms=3)
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(0, run_.times[-1]))
    fig.colorbar(sm, ax=ax[0], label="t")
    ax[0].set(aspect="equal", title="outlines; + cell centroid, • myosin centroid")
    st = run_.final
    pts, cells, pdata, cdata = frame_fields(run_.model, st)
    draw_frame(ax[1], pts, cells, pdata, cdata, title=f"bound myosin and flow at t = {st.t:.2f}")
    ax[1].set_aspect("equal")
    t = [r["t"] for r in rows]
    ax[2].plot(t, [r["speed"] for r in rows], "-", label="centroid speed")
    ax[2].plot(t, [r["front_speed"] for r in rows], "--", label="front speed")
    ax[2].plot(t, [r["rear_speed"] for r in rows], ":", label="rear speed")
    ax[2].plot(t, [r["myosin_dx"] for r in rows], "-", color="tab:red", label="myosin x − cell x")
    ax[2].plot(t, [r["rear_indentation"] for r in rows], "-", color="tab:purple", label="rear indentation")
    ax[2].axhline(0, color="k", lw=0.5)
    ax[2].set(xlabel="t", title="speeds and the myosin's position")
    ax[2].legend(fontsize=8)
    for r, style in zip(
        [res["main"]] + res["refined"] + res["sweep"], ["-", "--", ":", "-.", (0, (1, 3)), (0, (5, 2))]
    ):
        label = f"γ {r['gamma']:g}" + (", refined" if r["refine"] > 1 else "")
        tt = [w["t"] for w in r["rows"]]
        (line,) = ax[3].plot(tt, [w["area"] for w in r["rows"]], linestyle=style, label=f"area, {label}")
        ax[3].plot(
            tt, [0.1 * w["width"] / w["length"] for w in r["rows"]], linestyle=style, color=line.get_color(), lw=0.8
        )
    ax[3].set(xlabel="t", title="area (thick) and width/length ÷ 10 (thin)")
    ax[3].legend(fontsize=7)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> dict:
    return preset_study_main(__file__, __doc__, PRESETS, run, write, summary, argv)


if __name__ == "__main__":
    main()
