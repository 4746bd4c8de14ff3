"""Cell shapes: the Fig 2 spot flow and the Fig 3b myosin relaxation on non-rectangular cells (FEM).

The paper computes both on the unit square only. Here the same two experiments run with method
"fem" on the committed cell outlines (``meshes/*.toml``: square, disk, ellipse, concave-cell,
motile-cell), each with the unit spot m = exp(−|x − c|²/0.1²) at the shape's centroid c (area
centroid of the committed 1/32 mesh), with the square's finite-difference (FD) value beside it.

Part 1, Fig 2 (instantaneous flow, ``time.end = 0``): div σ = u, σ·n = 0, λ = 2μ/3, μ ∈ {0.006,
0.06, 0.6}. Max speed, max |∇u| (Frobenius, max over the mesh) and, along the line from the spot
to its nearest boundary point, the max |u| on the near side over the max |u| on the far side (the
paper's Fig S1 edge effect: the thin strip between spot and boundary flows faster). A second spot
sits in the motile cell's front (its broad lamellipodium-like arc, 0.12 below the leading edge).
Bound myosin is P1-DG here (``solver.myosin_order = 1``): with P0 the FEM flow is only first-order.
The square's FD reference is the paper's staggered grid at 128².

Part 2, Fig 3b (α = β = 0.5623, μ = 0.6, λ = 0.4, d0 ∈ {0.00178, 0.00562}, m = b = the centred
spot, dt = 1e-3, steady when the relative L∞ change of m over 0.2 is below 1e-4, capped in time):
the bound-myosin peak over time, its final value and whether it reached steady state. Bound
myosin is P0 here (upwind DG0, monotone: P1-DG has no limiter and can undershoot over long runs).
The square's FD reference is run here at 64² with the same cap (studies/fig3b_steady_myosin uses
cap 30 at 128², which does not match).

Presets: ``coarse`` (mesh 1/12, square + motile-cell, μ = 0.06, Fig 3b to t = 0.1; for the test)
and ``paper`` (mesh 1/32, five shapes, three μ, a 1/64 re-run of every flow at μ = 0.06, Fig 3b to
t = 15).

    OMP_NUM_THREADS=1 python -m studies.cell_shapes.cell_shapes --preset paper
"""

from __future__ import annotations

import sys
import time as _time
import tomllib
from pathlib import Path

import numpy as np

import femfib
from femfib.geometry.mesh import read_mesh
from femfib.io.checkpoint import load_data, save_data
from femfib.io.fields import frame_fields
from femfib.stepping.stepper import SimulationError
from femfib.tools.analysis import power_law_exponent
from studies.common import cli, output_dir, paper_numbers, write_csv

MESHES = Path(__file__).resolve().parents[2] / "meshes"
ALL_SHAPES = ("square", "disk", "ellipse", "concave-cell", "motile-cell")
FRONT_SPOT = ("motile-cell", (0.50, 0.66))  # in the fan's leading arc, 0.12 below its edge (y ≈ 0.78)
D0S = (0.00178, 0.00562)
ALPHA = BETA = 0.5623

PRESETS = {
    "coarse": dict(
        shapes=("square", "motile-cell"),
        mus=(0.06,),
        h=1 / 12,
        h_fine=None,
        fd_grid=128,
        cap=0.1,
        fd3b_grid=32,
        save_every=0.01,
    ),
    "paper": dict(
        shapes=ALL_SHAPES,
        mus=(0.006, 0.06, 0.6),
        h=1 / 32,
        h_fine=1 / 64,
        fd_grid=128,
        cap=15.0,
        fd3b_grid=64,
        save_every=0.05,
    ),
}
FRAME_MU = 0.06  # the flow drawn in the figure


# ----------------------------------------------------------------------------- shapes


def domain(shape: str) -> dict:
    """The scene's [domain] table of a committed shape."""
    with open(MESHES / f"{shape}.toml", "rb") as fh:
        return tomllib.load(fh)["domain"]


def centroid(shape: str) -> tuple[float, float]:
    """Area centroid of the committed 1/32 mesh (the same for every preset and mesh size)."""
    m = read_mesh(MESHES / f"{shape}.msh")
    a = m.signed_areas()
    c = (m.points[m.triangles].mean(axis=1) * a[:, None]).sum(axis=0) / a.sum()
    return (round(float(c[0]), 4), round(float(c[1]), 4))


def spots(shapes) -> list[tuple[str, str, tuple[float, float]]]:
    """(shape, spot label, centre): every shape's centroid, plus the motile cell's front spot."""
    out = [(s, "centroid", centroid(s)) for s in shapes]
    if FRONT_SPOT[0] in shapes:
        out.append((FRONT_SPOT[0], "front", FRONT_SPOT[1]))
    return out


def spot(center) -> list[dict]:
    return [{"gaussian": {"center": [float(center[0]), float(center[1])], "width": 0.1, "amplitude": 1.0}}]


def scene(
    shape: str,
    center,
    mu: float,
    lam: float,
    method: str = "fem",
    h: float = 1 / 32,
    grid: int = 128,
    myosin_order: int = 1,
    d0: float = D0S[0],
    free: bool = False,
    end: float = 0.0,
    steady_tol: float | None = None,
    save_every: float | None = None,
) -> dict:
    dom = {"shape": "rectangle", "origin": [0.0, 0.0], "size": [1.0, 1.0]} if method == "fd" else domain(shape)
    time = {"dt": 1e-3, "end": end}
    if steady_tol is not None:
        time["steady_tol"] = steady_tol
    if save_every is not None:
        time["save_every"] = save_every
    return dict(
        name=f"cell-shapes-{shape}-{method}",
        domain=dom,
        network=dict(mu=mu, lam=lam, zeta=1.0),
        myosin=dict(alpha=ALPHA, beta=BETA, d0=d0, bound=spot(center), free=spot(center) if free else []),
        time=time,
        solver=dict(method=method, mesh_size=h, grid=grid, myosin_order=myosin_order),
    )


def boundary_segments(model) -> np.ndarray:
    """(e, 2, 2) boundary edges of the run's domain (the outline to draw)."""
    if model.kind == "fd":
        return np.array([[[0, 0], [1, 0]], [[1, 0], [1, 1]], [[1, 1], [0, 1]], [[0, 1], [0, 0]]], float)
    e = model.mesh.topological_boundary()
    return model.mesh.points[e]


# ----------------------------------------------------------------------------- part 1: flow


def _inside(model, pts: np.ndarray) -> np.ndarray:
    if model.kind == "fd":
        return np.all((pts >= 0.0) & (pts <= 1.0), axis=1)
    return model.mesh.contains(pts)


def near_far(model, u, center) -> dict:
    """Max |u| along the ray from the spot to its nearest boundary point vs the opposite ray."""
    c = np.asarray(center, float)
    seg = boundary_segments(model)
    # nearest boundary point: project the centre onto every boundary edge
    a, b = seg[:, 0], seg[:, 1]
    ab = b - a
    s = np.clip(np.einsum("ij,ij->i", c - a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
    q = a + s[:, None] * ab
    k = int(np.argmin(np.linalg.norm(q - c, axis=1)))
    d = float(np.linalg.norm(q[k] - c))
    e = (q[k] - c) / d
    r = np.linspace(0.01, 1.5, 300)
    out = {"near_distance": d, "near_direction": (float(e[0]), float(e[1]))}
    for side, sign in (("near", 1.0), ("far", -1.0)):
        pts = c + sign * r[:, None] * e
        ok = _inside(model, pts)
        ok &= np.cumsum(~ok) == 0  # stop at the first exit
        pts = pts[ok][:-1] if ok.sum() > 2 else pts[ok]  # keep off the boundary itself
        out[f"{side}_speed"] = float(np.linalg.norm(model.network.sample(u, pts), axis=1).max())
    out["near_far_ratio"] = out["near_speed"] / out["far_speed"]
    return out


def flow_case(
    shape: str, label: str, center, mu: float, method: str, h: float, grid: int, keep_frame: bool = False
) -> dict:
    wall = _time.perf_counter()
    run = femfib.simulate(scene(shape, center, mu, 2.0 * mu / 3.0, method=method, h=h, grid=grid), progress=False)
    model, u = run.model, run.final.u
    net = model.network
    probes = np.array([[center[0] - 0.15, center[1]], [center[0] + 0.15, center[1]]])
    ux = net.sample(u, probes)[:, 0]
    res = dict(
        shape=shape if method == "fem" else "square",
        spot=label,
        x0=float(center[0]),
        y0=float(center[1]),
        method=method,
        resolution=(f"h=1/{round(1 / h)}" if method == "fem" else f"{grid}²"),
        mu=mu,
        lam=2.0 * mu / 3.0,
        max_speed=net.max_speed(u),
        max_gradient=net.gradient_max(u),
        u_left=float(ux[0]),
        u_right=float(ux[1]),
        centripetal=bool(ux[0] > 0.0 and ux[1] < 0.0),
        finite=bool(np.all(np.isfinite(np.asarray(u)))),
    )
    res.update(near_far(model, u, center))
    res["n_dofs"] = int(np.asarray(u).size)
    res["wall_time"] = _time.perf_counter() - wall
    if keep_frame:
        res["frame"] = frame(run.model, run.final)
    return res


def frame(model, state) -> dict:
    pts, cells, pdata, cdata = frame_fields(model, state)
    if model.kind == "fem" and state.m is not None and model.transport.dg_order == 0:
        # P0: draw the cell values themselves (vertex averages would lower the peak)
        pdata = {k: v for k, v in pdata.items() if k == "velocity"}
        cdata = {"bound_myosin": [np.asarray(model.transport.cell_values(state.m))]}
    return dict(points=pts, cells=cells, point_data=pdata, cell_data=cdata, outline=boundary_segments(model))


def part_flow(p: dict) -> tuple[list, list]:
    fem, fd = [], []
    for shape, label, c in spots(p["shapes"]):
        for mu in p["mus"]:
            fem.append(flow_case(shape, label, c, mu, "fem", p["h"], 64, keep_frame=np.isclose(mu, FRAME_MU)))
            print(
                f"  flow {shape}/{label} μ = {mu:g}: max speed {fem[-1]['max_speed']:.5g}", file=sys.stderr, flush=True
            )
        if p["h_fine"] is not None:
            fem.append(flow_case(shape, label, c, FRAME_MU, "fem", p["h_fine"], 64))
    if "square" in p["shapes"]:
        for mu in p["mus"]:
            fd.append(
                flow_case(
                    "square",
                    "centroid",
                    centroid("square"),
                    mu,
                    "fd",
                    1.0,
                    p["fd_grid"],
                    keep_frame=np.isclose(mu, FRAME_MU),
                )
            )
    return fem, fd


# ----------------------------------------------------------------------------- part 2: Fig 3b


def myosin_case(shape: str, center, d0: float, method: str, p: dict) -> dict:
    sc = scene(
        shape,
        center,
        0.6,
        0.4,
        method=method,
        h=p["h"],
        grid=p["fd3b_grid"],
        myosin_order=0,
        d0=d0,
        free=True,
        end=p["cap"],
        steady_tol=1e-4,
        save_every=p["save_every"],
    )
    wall = _time.perf_counter()
    message = ""
    try:
        run = femfib.simulate(sc, progress=False)
        status = "steady" if run.status == "steady" else "cap"
    except SimulationError as e:
        run, status, message = e.run, "failed", str(e)
    s = run.series
    out = dict(
        shape=shape if method == "fem" else "square",
        method=method,
        resolution=(f"h=1/{round(1 / p['h'])}" if method == "fem" else f"{p['fd3b_grid']}²"),
        d0=d0,
        cap=p["cap"],
        status=status,
        t_final=float(s["time"][-1]),
        bound_amplitude=float(s["max_bound_myosin"][-1]),
        max_bound_ever=float(np.max(s["max_bound_myosin"])),
        free_amplitude=float(s["max_free_myosin"][-1]),
        max_speed_final=float(s["max_speed"][-1]),
        total_myosin_change=float(s["total_myosin"][-1] / s["total_myosin"][0] - 1.0),
        wall_time=_time.perf_counter() - wall,
        message=message,
        series={k: s[k] for k in ("time", "max_bound_myosin", "max_free_myosin", "max_speed")},
    )
    out["frame"] = frame(run.model, run.final)
    print(
        f"  fig3b {out['shape']} ({method}) d0 = {d0:g}: {status} at t = {out['t_final']:.4g}, "
        f"peak {out['bound_amplitude']:.4g} [{out['wall_time']:.0f} s]",
        file=sys.stderr,
        flush=True,
    )
    return out


def part_myosin(p: dict) -> tuple[list, list]:
    fem = [myosin_case(s, centroid(s), d0, "fem", p) for s in p["shapes"] for d0 in D0S]
    fd = [myosin_case("square", centroid("square"), d0, "fd", p) for d0 in D0S] if "square" in p["shapes"] else []
    return fem, fd


def run(preset: str = "coarse") -> dict:
    p = PRESETS[preset]
    flow_fem, flow_fd = part_flow(p)
    my_fem, my_fd = part_myosin(p)
    return {
        "paper": paper_numbers(__file__),
        "preset": preset,
        "femfib-fem": {"flow": flow_fem, "myosin": my_fem},
        "femfib-fd (square)": {"flow": flow_fd, "myosin": my_fd},
    }


# ----------------------------------------------------------------------------- tables


def _flows(results):
    return results["femfib-fem"]["flow"] + results["femfib-fd (square)"]["flow"]


def _h(results) -> str:
    return f"h=1/{round(1 / PRESETS[results['preset']]['h'])}"


def flow_table(results) -> list[dict]:
    """One row per shape/spot (and the FD square): max speed per μ, its slope, |∇u|, edge ratio, 1/64."""
    mus = PRESETS[results["preset"]]["mus"]
    main = [r for r in _flows(results) if r["resolution"] in (_h(results), f"{PRESETS[results['preset']]['fd_grid']}²")]
    keys = list(dict.fromkeys((r["shape"], r["spot"], r["method"]) for r in main))
    sq = {r["mu"]: r["max_speed"] for r in main if r["shape"] == "square" and r["method"] == "fem"}
    rows = []
    for shape, label, method in keys:
        rs = {r["mu"]: r for r in main if (r["shape"], r["spot"], r["method"]) == (shape, label, method)}
        first = next(iter(rs.values()))
        row = {
            "shape": shape + (" (FD)" if method == "fd" else ""),
            "spot": f"{label} ({first['x0']:.3g}, {first['y0']:.3g})",
            "res": first["resolution"],
        }
        for mu in mus:
            row[f"speed μ={mu:g}"] = rs[mu]["max_speed"]
        if len(mus) > 1:
            row["slope"] = power_law_exponent(np.array(mus), np.array([rs[mu]["max_speed"] for mu in mus]))
        mid = rs[FRAME_MU]
        row[f"|∇u| μ={FRAME_MU:g}"] = mid["max_gradient"]
        row["/square"] = mid["max_speed"] / sq[FRAME_MU] if sq else np.nan
        row["near/far"] = mid["near_far_ratio"]
        row["d_edge"] = mid["near_distance"]
        fine = [
            r
            for r in _flows(results)
            if (r["shape"], r["spot"], r["method"]) == (shape, label, method)
            and r["resolution"] not in (first["resolution"],)
            and r["method"] == "fem"
        ]
        if fine:
            row[f"speed {fine[0]['resolution']}"] = fine[0]["max_speed"]
            row["Δ"] = fine[0]["max_speed"] / mid["max_speed"] - 1.0
        rows.append(row)
    return rows


def myosin_table(results) -> list[dict]:
    cases = results["femfib-fem"]["myosin"] + results["femfib-fd (square)"]["myosin"]
    keys = list(dict.fromkeys((c["shape"], c["method"]) for c in cases))
    rows = []
    for shape, method in keys:
        cs = {c["d0"]: c for c in cases if (c["shape"], c["method"]) == (shape, method)}
        row = {"shape": shape + (" (FD)" if method == "fd" else ""), "res": next(iter(cs.values()))["resolution"]}
        for d0 in D0S:
            c = cs[d0]
            row[f"peak d0={d0:g}"] = c["bound_amplitude"]
            row[f"max ever d0={d0:g}"] = c["max_bound_ever"]
            row[f"status d0={d0:g}"] = f"{c['status']} t={c['t_final']:.3g}"
        rows.append(row)
    return rows


def markdown(rows: list[dict]) -> str:
    cols = list(rows[0])
    for r in rows[1:]:
        cols += [c for c in r if c not in cols]

    def fmt(v):
        if isinstance(v, float):
            return "" if np.isnan(v) else f"{v:.4g}"
        return str(v)

    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(fmt(r.get(c, "")) for c in cols) + " |" for r in rows]
    return "\n".join(lines)


def _fmt_delta(rows):
    for r in rows:
        if "Δ" in r:
            r["Δ"] = f"{r['Δ']:+.2%}"
    return rows


# ----------------------------------------------------------------------------- output


def _draw(ax, fr: dict, title: str, quiver_scale=None):
    from femfib.tools.plots import draw_frame

    draw_frame(ax, fr["points"], fr["cells"], fr["point_data"], fr["cell_data"], quiver_scale=quiver_scale)
    ax.set_title(title, fontsize=8)
    for a, b in fr["outline"]:
        ax.plot([a[0], b[0]], [a[1], b[1]], "-", color="tab:blue", lw=1.2)
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(-0.02, 1.02)


def write(results: dict, out: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    skip = ("frame", "series", "near_direction")
    write_csv(out / "flow.csv", [{k: v for k, v in r.items() if k not in skip} for r in _flows(results)])
    cases = results["femfib-fem"]["myosin"] + results["femfib-fd (square)"]["myosin"]
    write_csv(out / "myosin.csv", [{k: v for k, v in c.items() if k not in skip} for c in cases])
    write_csv(
        out / "myosin_series.csv",
        [
            dict(shape=c["shape"], method=c["method"], d0=c["d0"], **{k: float(v[i]) for k, v in c["series"].items()})
            for c in cases
            for i in range(len(c["series"]["time"]))
        ],
    )
    write_csv(out / "flow_table.csv", _fmt_delta(flow_table(results)))
    write_csv(out / "myosin_table.csv", myosin_table(results))

    # figure 1: the flows at μ = FRAME_MU, shapes side by side
    fr = [r for r in _flows(results) if "frame" in r]
    fig, axs = plt.subplots(1, len(fr), figsize=(4.2 * len(fr), 4.2), squeeze=False)
    for ax, r in zip(axs[0], fr):
        _draw(
            ax,
            r["frame"],
            f"{r['shape']} ({r['method']}, {r['resolution']}), {r['spot']}\n"
            f"μ = {r['mu']:g}: max |u| {r['max_speed']:.3g}, near/far {r['near_far_ratio']:.2f}",
            quiver_scale=r["max_speed"] / 0.07,
        )  # each panel's fastest arrow: 7% of its width
        ax.plot([r["x0"]], [r["y0"]], "+", color="w", ms=8)
    fig.suptitle(
        "Fig 2 on cell shapes: bound-myosin spot (P1-DG) and instantaneous flow (arrows scaled per panel to its max speed)"
    )
    fig.tight_layout()
    fig.savefig(out / "cell_shapes_flow.png", dpi=100)
    plt.close(fig)

    # figure 2: final bound myosin (rows: d0) and peak time series
    ncol = max(len([c for c in cases if c["d0"] == d0]) for d0 in D0S)
    fig = plt.figure(figsize=(4.4 * ncol, 4.0 * (len(D0S) + 1)))
    gs = fig.add_gridspec(len(D0S) + 1, ncol)
    for i, d0 in enumerate(D0S):
        for j, c in enumerate([c for c in cases if c["d0"] == d0]):
            _draw(
                fig.add_subplot(gs[i, j]),
                c["frame"],
                f"{c['shape']} ({c['method']}, {c['resolution']}), d0 = {d0:g}\n"
                f"t = {c['t_final']:.3g} ({c['status']}): peak m {c['bound_amplitude']:.3g}",
            )
    ax = fig.add_subplot(gs[-1, : max(1, ncol - 1)])
    colors = {s: f"C{i}" for i, s in enumerate(ALL_SHAPES)}
    for c in cases:
        fd = c["method"] == "fd"
        ax.semilogy(
            c["series"]["time"],
            c["series"]["max_bound_myosin"],
            ls="-" if c["d0"] == D0S[0] else "--",
            color="k" if fd else colors[c["shape"]],
            lw=2.0 if fd else 1.2,
            label=f"{c['shape']} {c['method']} {c['resolution']}, d0={c['d0']:g}",
        )
    ax.axhline(0.6, color="k", lw=0.8, ls=":", label="paper square, d0=0.00178: ≈ 0.6")
    ax.set_xlabel("t")
    ax.set_title("peak bound myosin")
    ax.legend(fontsize=7, ncol=3, loc="best")
    fig.suptitle("Fig 3b on cell shapes: bound myosin (P0) and flow at the end of the run")
    fig.tight_layout()
    fig.savefig(out / "cell_shapes_myosin.png", dpi=90)
    plt.close(fig)


def summary(results: dict) -> str:
    return (
        "Fig 2 on shapes (max speed; slope over μ; |∇u|; speed / square's; near/far = max |u| toward the nearest "
        "edge over away from it; d_edge; mesh check):\n"
        + markdown(_fmt_delta(flow_table(results)))
        + "\n\nFig 3b on shapes (bound-myosin peak at the end, max over the run, status):\n"
        + markdown(myosin_table(results))
    )


def main(argv=None):
    ap = cli(__doc__.splitlines()[0], presets=tuple(PRESETS))
    ap.add_argument("--redraw", action="store_true", help="redraw tables and figures from output/<preset>/results.npz")
    args = ap.parse_args(argv)
    out = output_dir(__file__, args.out, args.preset)
    cache = out / "results.npz"  # data only (femfib.io.checkpoint): --redraw runs no code from the file
    if args.redraw:
        results = load_data(cache)
    else:
        results = run(args.preset)
        save_data(cache, results)
    write(results, out)
    print(summary(results))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
