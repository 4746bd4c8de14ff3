"""A free disk contracting around a centred myosin spot: the FEM free outline (ALE, femfib) against
the 1D radial reference (femfib.reference.free_disk) under mesh refinement.

The case is the reference's ``contracting_spot_case``: μ = 0.6, λ = 0.4, ζ = 1, α = β = 0.5623,
d0 = 0.01, m0 = b0 = 0.5 exp(−r²/0.1²) + 0.02 on a disk of radius R0 = 0.5, no fibers, to t_end = 1.
Both sides use the same free-myosin condition on the moving outline, zero flux relative to it
(−d0 ∂b/∂n = b V_n; the reference's default ``free_wall = "no-flux"``), and no bound myosin crosses it.

FEM side: ``domain.boundary = "free"`` on a gmsh disk at mesh sizes h (P2 velocity, P0 bound myosin by
conservative ALE upwinding, P1 free myosin), fixed steps dt. Measured per run: R(t) = √(area/π) of the
outline polygon, and R_v(t) the mean distance of the outline's vertices from its centroid (the vertices
start on the circle: no polygon bias), max m (the P0 cell maximum, as the reference's largest cell mean),
the drift of ∫(m + b), the remeshes and the wall time. Reference: n_cells = 800, dt = 0.0025 (its own
errors, radial_reference.txt: below 1e-10 in R, 1e-4 in max m). Orders are least-squares slopes of
log |error at t_end| against log h.

Measured (paper preset, dt = 0.005; output/paper/contracting_disk.txt): R(t) within 5.4e-4, 1.4e-4,
3.4e-5 (relative, over the whole run) at h = 0.04, 0.02, 0.01 — order 1.99 at t_end, far inside the
issue's 0.5 % —; R_v within 7e-6 everywhere; max m off by 0.049, 0.022, 0.0043 (order 1.75; most of it
the P0 cell mean of the peak, already 0.51 against 0.52 at t = 0); in dt (successive differences at
h = 0.02) R at order 2.29 (the outline moves by Adams–Bashforth), max m at 0.98 (the myosin is first
order); ∫(m + b) drifts by 5e-15 at most; no remesh needed (the disk shrinks by 3 %). Adaptive steps
(tol 1e-3, h = 0.02): R0 − R (the polygon's own R(0) − R(t)) within 0.003 % of the reference's and max m
within 4.4 % (the same mesh at dt = 1e-3: 0.003 %, 3.5 %), in 22 steps and 0.026 of the wall time of the
1000 steps at dt = 1e-3 (3.9 s against 152 s). Preset paper-p1dg (limited P1-DG bound myosin,
output/paper-p1dg): R the same to 1e-7; max m off by 0.030, 0.014, 0.0022 (order 1.89), at 2.5× the
wall time of P0 (its moved transport is rebuilt by scikit-fem, P0's in closed form).

    OMP_NUM_THREADS=1 python -m studies.free_boundary.contracting_disk --preset paper   # or coarse

Results (``contracting_disk.csv``, ``contracting_disk.png``) go to studies/free_boundary/output/<preset>.
"""

from __future__ import annotations

import time

import numpy as np

import femfib
from femfib.reference.free_disk import contracting_spot_case, free_disk
from studies.common import preset_study_main, write_csv

PRESETS = {
    "coarse": dict(
        mesh_sizes=(0.1, 0.05), dt=0.02, t_end=0.2, save_every=0.1, time_h=0.1, time_dts=(), adaptive=(0.1, 1e-3, 0.01)
    ),
    "paper": dict(
        mesh_sizes=(0.04, 0.02, 0.01),
        dt=0.005,
        t_end=1.0,
        save_every=0.05,
        time_h=0.02,
        time_dts=(0.02, 0.01),
        adaptive=(0.02, 1e-3, 1e-3),
    ),
    # the same with the limited P1-DG bound myosin (solver.myosin_order = 1)
    "paper-p1dg": dict(
        mesh_sizes=(0.04, 0.02, 0.01), dt=0.005, t_end=1.0, save_every=0.05, time_h=0.02, time_dts=(), myosin_order=1
    ),
}
#: adaptive = (h, time.adaptive.tol, the fixed dt it is timed against): the same disk with adaptive steps
REFERENCE = dict(n_cells=800, dt=0.0025)


def scene(
    h: float, dt: float, t_end: float, save_every: float, myosin_order: int = 0, tol: float | None = None
) -> dict:
    """The contracting disk as a femfib scene (a free outline); `tol`: adaptive steps to this tolerance."""
    case = contracting_spot_case()
    spots = [{"gaussian": {"center": [0.0, 0.0], "width": 0.1, "amplitude": 0.5}}, {"uniform": {"amplitude": 0.02}}]
    return {
        "name": f"contracting-disk-h{h:g}",
        "domain": {"shape": "disk", "center": [0.0, 0.0], "radius": case["R0"], "boundary": "free"},
        "network": {"mu": case["mu"], "lam": case["lam"], "zeta": case["zeta"]},
        "myosin": {"alpha": case["alpha"], "beta": case["beta"], "d0": case["d0"], "bound": spots, "free": spots},
        "time": {"dt": dt, "end": t_end, "save_every": save_every, **({"adaptive": {"tol": tol}} if tol else {})},
        "solver": {"method": "fem", "mesh_size": h, "myosin_order": myosin_order},
    }


def fem_run(h: float, dt: float, t_end: float, save_every: float, myosin_order: int = 0, tol=None) -> dict:
    """One FEM free-disk run: R(t), R_v(t), max m(t), the drift of ∫(m + b), remeshes and wall time."""
    t0 = time.perf_counter()
    sc = femfib.load_scene(scene(h, dt, t_end, save_every, myosin_order, tol))
    model = femfib.model.build_model(sc)
    run = femfib.simulate(sc, model=model, progress=False)
    wall = time.perf_counter() - t0
    s = run.series
    Rv = []
    for k in range(len(run.times)):
        xy = run.outline(k)
        c = np.array([s["centroid_x"][k], s["centroid_y"][k]])
        Rv.append(float(np.linalg.norm(xy - c, axis=1).mean()))
    total = s["total_myosin"]
    return {
        "h": h,
        "dt": dt,
        "tol": tol or 0.0,
        "steps": int(run.final.step),
        "myosin_order": myosin_order,
        "triangles": int(model.grid.t.shape[1]),
        "remeshes": int(model.motion.remeshes),
        "drift": float(np.abs(total - total[0]).max() / total[0]),
        "wall": wall,
        "_t": run.times,
        "_R": np.sqrt(s["area"] / np.pi),
        "_Rv": np.array(Rv),
        "_m_peak": s["max_bound_myosin"],
    }


def reference(t_end: float, save_every: float) -> dict:
    sol = free_disk(
        **{**contracting_spot_case(), "t_end": t_end},
        **REFERENCE,
        save_times=np.round(np.arange(0.0, t_end + 1e-12, save_every), 12),
    )
    return {"_t": sol.t, "_R": sol.R, "_m_peak": sol.m_peak, "drift": float(np.abs(sol.total - sol.total[0]).max())}


def run(preset: str = "coarse") -> dict:
    """{"reference": the 1D run, "femfib-fem": one row per mesh size, with its errors at t_end and orders}."""
    p = PRESETS[preset]
    ref = reference(p["t_end"], p["save_every"])
    order = p.get("myosin_order", 0)
    rows = [fem_run(h, p["dt"], p["t_end"], p["save_every"], order) for h in p["mesh_sizes"]]
    # the time step's share: the same mesh at longer steps (the scheme is first order in dt)
    in_time = [fem_run(p["time_h"], dt, p["t_end"], p["save_every"], order) for dt in p["time_dts"]]
    in_time += [r for r in rows if r["h"] == p["time_h"]]
    for r in rows + in_time:
        for key in ("R", "Rv", "m_peak"):
            ref_key = "_R" if key == "Rv" else f"_{key}"
            ref_at = np.interp(r["_t"], ref["_t"], ref[ref_key])
            err = np.abs(r[f"_{key}"] - ref_at)
            r[f"{key}_end"] = float(r[f"_{key}"][-1])
            r[f"error_{key}_end"] = float(err[-1])
            r[f"max_rel_error_{key}"] = float((err / ref_at).max())
    orders = {}
    if len(rows) > 1:
        hs = np.log([r["h"] for r in rows])
        for key in ("R", "Rv", "m_peak"):
            e = np.array([r[f"error_{key}_end"] for r in rows])
            orders[key] = float(np.polyfit(hs, np.log(np.maximum(e, 1e-300)), 1)[0])
    if len(in_time) > 2:  # the time step's order from successive differences (the mesh's error cancels)
        for key in ("R", "m_peak"):
            q = [r[f"{key}_end"] for r in in_time]
            orders[f"{key}_dt"] = float(np.log2(abs(q[0] - q[1]) / abs(q[1] - q[2])))
    ref["R_end"], ref["m_peak_end"] = float(ref["_R"][-1]), float(ref["_m_peak"][-1])
    adaptive = []
    if "adaptive" in p:  # adaptive steps against the reference, and timed against a short fixed step
        h, tol, dt_fixed = p["adaptive"]
        for dt, tl in ((p["dt"], tol), (dt_fixed, None)):
            r = fem_run(h, dt, p["t_end"], p["save_every"], order, tol=tl)
            R0 = contracting_spot_case()["R0"]
            ref_R = np.interp(r["_t"], ref["_t"], ref["_R"])
            ref_m = np.interp(r["_t"], ref["_t"], ref["_m_peak"])
            late = r["_t"] >= 0.5 * p["t_end"] - 1e-9  # R0 − R is small early: its relative error there says little
            rel_R = ((r["_R"][0] - r["_R"]) - (R0 - ref_R))[late] / (R0 - ref_R)[late]
            rel_m = (r["_m_peak"] - ref_m) / ref_m
            r.update(
                rel_error_contraction_end=float(rel_R[-1]),
                max_rel_error_contraction=float(np.abs(rel_R).max()),
                rel_error_m_end=float(rel_m[-1]),
                max_rel_error_m=float(np.abs(rel_m).max()),
            )
            adaptive.append(r)
    return {
        "reference": ref,
        "femfib-fem": rows,
        "in_time": in_time,
        "orders": orders,
        "preset": preset,
        "adaptive": adaptive,
    }


def summary(results: dict) -> str:
    ref = results["reference"]
    lines = [
        f"contracting disk ({results['preset']}; bound myosin P{results['femfib-fem'][0]['myosin_order']}"
        f"{'-DG limited' if results['femfib-fem'][0]['myosin_order'] else ''}): reference R(t_end) = {ref['R_end']:.6f}, "
        f"max m(t_end) = {ref['m_peak_end']:.5f}",
        f"{'h':>6} {'dt':>6} {'tri':>6} {'R(t_end)':>10} {'err R':>9} {'max rel':>9} {'err R_v':>9} {'max m':>8} "
        f"{'err m':>9} {'drift':>9} {'remesh':>6} {'wall s':>7}",
    ]
    for r in results["femfib-fem"] + [r for r in results["in_time"] if r not in results["femfib-fem"]]:
        lines.append(
            f"{r['h']:>6g} {r['dt']:>6g} {r['triangles']:>6d} {r['R_end']:>10.6f} {r['error_R_end']:>9.2e} "
            f"{r['max_rel_error_R']:>9.2e} {r['error_Rv_end']:>9.2e} {r['m_peak_end']:>8.5f} "
            f"{r['error_m_peak_end']:>9.2e} {r['drift']:>9.1e} {r['remeshes']:>6d} {r['wall']:>7.1f}"
        )
    if results["orders"]:
        o = results["orders"]
        lines.append(f"orders in h at t_end: R {o['R']:.2f}, R_v {o['Rv']:.2f}, max m {o['m_peak']:.2f}")
        if "R_dt" in o:
            lines.append(
                f"orders in dt at t_end (h = {results['in_time'][0]['h']:g}, successive differences): "
                f"R {o['R_dt']:.2f}, max m {o['m_peak_dt']:.2f}"
            )
    if results.get("adaptive"):
        lines.append(
            "adaptive steps (time.adaptive.tol) against a fixed short step, the same mesh; errors against the reference "
            "(R0 − R: the outline's own R(0) − R(t), relative, max over the second half; max m relative, max over the run):"
        )
        lines.append(
            f"{'h':>6} {'tol':>7} {'dt':>7} {'steps':>6} {'err R0-R':>9} {'max':>9} {'err m':>9} {'max':>9} {'wall s':>7}"
        )
        for r in results["adaptive"]:
            lines.append(
                f"{r['h']:>6g} {r['tol'] or '-':>7} {('-' if r['tol'] else format(r['dt'], 'g')):>7} {r['steps']:>6d} "
                f"{r['rel_error_contraction_end']:>9.2e} {r['max_rel_error_contraction']:>9.2e} "
                f"{r['rel_error_m_end']:>9.2e} {r['max_rel_error_m']:>9.2e} {r['wall']:>7.1f}"
            )
        a, f = results["adaptive"]
        lines.append(f"adaptive over fixed dt = {f['dt']:g}: {a['wall'] / f['wall']:.3f} of its wall time")
    return "\n".join(lines)


def write(results: dict, out) -> None:
    runs = results["femfib-fem"] + [r for r in results["in_time"] if r not in results["femfib-fem"]]
    runs += results.get("adaptive", [])
    rows = [{k: v for k, v in r.items() if not k.startswith("_")} for r in runs]
    write_csv(out / "contracting_disk.csv", rows)
    (out / "contracting_disk.txt").write_text(summary(results) + "\n")
    from femfib.tools.plots import pyplot

    plt = pyplot()
    fig, ax = plt.subplots(1, 3, figsize=(13, 4), layout="constrained")
    ref = results["reference"]
    ax[0].plot(ref["_t"], ref["_R"], "k-", lw=2, label="1D reference")
    ax[1].plot(ref["_t"], ref["_m_peak"], "k-", lw=2, label="1D reference")
    for r in results["femfib-fem"]:
        ax[0].plot(r["_t"], r["_R"], "--", label=f"FEM h = {r['h']:g}")
        ax[1].plot(r["_t"], r["_m_peak"], "--", label=f"FEM h = {r['h']:g}")
    hs = [r["h"] for r in results["femfib-fem"]]
    for key, mark in (("R", "o"), ("Rv", "s"), ("m_peak", "^")):
        ax[2].loglog(hs, [r[f"error_{key}_end"] for r in results["femfib-fem"]], mark + "-", label=key)
    ax[0].set(xlabel="t", ylabel="R(t)", title="outline radius √(area/π)")
    ax[1].set(xlabel="t", ylabel="max m", title="peak bound myosin")
    ax[2].set(xlabel="h", ylabel="|error| at t_end", title="against the reference")
    for a in ax:
        a.legend(fontsize=8)
    fig.savefig(out / "contracting_disk.png", dpi=120)
    plt.close(fig)


def main(argv=None) -> dict:
    return preset_study_main(__file__, __doc__, PRESETS, run, write, summary, argv)


if __name__ == "__main__":
    main()
