"""A contracting Kelvin–Voigt ring: femfib's FEM (and FD) against the 1D reference femfib.reference.ring.

The scene is bench_coupling's ``ring_scene()``: a closed ring of N = 188 nodes, K_E = 1, ξ = 0.5, no
myosin, rest length 2π·0.2, starting as a circle of radius 0.3 centred at (0.5, 0.5) in a free disk of
radius 0.5 (μ = 0.6, λ = 0.4, ζ = 1), implicit coupling (tol 1e-9), dt = 1e-3 to t = 0.1. Measured per
run: the mean node radius R(t) about the centre (as bench_coupling.part6), and its initial value, which
is 0.29999383, not 0.3 (the nodes are resampled along the chords of a 400-gon); the reference starts from
the run's own R(0), so ΔR = R(0) − R(t_end) on both sides.

Two references per run (femfib.reference.ring, eq. (3), with the run's N in the chord factor):
``exact`` integrates the ring ODE (solve_ivp, rtol 1e-12); ``euler`` steps the same ODE by forward
Euler at the run's dt. femfib moves the nodes with the velocity solved at the step's start, which for a
circular ring *is* forward Euler on R (checked: halving dt at h = 0.04 leaves the error against
``euler`` unchanged to 1e-6), so the error against ``euler`` is the spatial error alone and the orders in
h are taken from it; the error against ``exact`` is what a run at dt = 1e-3 delivers (Euler's own error
at dt = 1e-3 is +5.7e-4 of ΔR).

Groups of FEM runs (P2, uniform mesh size h): ``benchmark`` (N = 188 at every h), ``line-resolved``
(N ∝ 1/h, node spacing a = 2π·0.3/N = h/4: the ring is a line load for the mesh), ``nodes`` (N = 94,
376 at h = 0.02, 0.01), ``time step`` (h = 0.04 at dt = 5e-4). FD runs on the unit square, not a disk,
so the disk reference does not apply; instead a variational bracket: the network's solution minimises
½a(v, v) − ℓ(v) with a pointwise non-negative integrand (λ + μ/3 ≥ 0), so a smaller domain has a
larger mobility ℓ(u)/|f|² for the same load. The unit square lies between the disks of radius 0.5 and
√2/2 about its centre, so for a circular ring under uniform tension the square's mean inward speed lies
between the two disks', and (eq. (3) is monotone in g) so does ΔR. This holds to first order in the
ring's non-circularity (the square's cos 4θ mode: max − min radius 4e-4 at t = 0.1, 4 % of ΔR) and
brackets the continuum answer, not a discrete one: it is checked on the FD values' extrapolation.

Measured (paper preset; output/ring.md; ΔR reference 0.01081010 for N = 188):
- benchmark (N = 188): ΔR −0.391 %, −0.165 %, +0.055 % off the exact reference at h = 0.04, 0.02, 0.01
  (spatial error −0.449 %, −0.223 %, −0.003 %): within the issue's 0.5 % at the benchmark's h = 0.02
  (and at 0.04). Order 1.01 from 0.04 to 0.02; from 0.02 to 0.01 the error nearly vanishes ("order"
  6.4), by cancellation, not convergence (next two items).
- line-resolved (a = h/4): spatial error −0.449 %, −0.232 %, −0.118 %, orders 0.95 and 0.97: the
  immersed boundary smears the line over about a cell and the ring contracts too little, first order.
- nodes: the spatial error at h = 0.01 is +0.680 %, −0.003 %, −0.113 %, −0.118 % for N = 94, 188, 376,
  752 (a/h = 2, 1, 0.5, 0.25), at h = 0.02 −0.016 %, −0.223 %, −0.232 % for N = 94, 188, 376: once the
  mesh resolves the node spacing (a ≳ h), the point loads' own log-singular 2D flows add to the line's
  and the ring contracts more. N = 188 at h = 0.01 lands on the reference because +0.115 % of this
  cancels the −0.118 % of smearing; at the benchmark's h = 0.02 (a = h/2) the nodes add only +0.009 %.
- time step: h = 0.04 at dt = 5e-4 is −0.449 % off its Euler reference, as at dt = 1e-3 (and −0.420 %
  off the exact one: Euler's own +5.7e-4 at dt = 1e-3 had offset part of the mesh's error).
- the whole curve: the relative error of ΔR(t) varies by at most 0.025 % over t ∈ (0, 0.1] for N ≥ 188
  (0.07 % for N = 94 at h = 0.01); max |R − R_ref| 4.2e-5, 1.8e-5, 5.9e-6 at h = 0.04, 0.02, 0.01.
- FD 64², 128², 256²: ΔR 0.010515, 0.010589, 0.010626, first order (successive differences 7.4e-5,
  3.7e-5, order 0.99), extrapolated 0.010664, inside the bracket [0.010130, 0.010816] (disks √2/2 and
  0.5, Euler at dt = 1e-3); the bracket is 6.5 % wide, so this is a weak check.
- wall time: 1.6, 4.5, 24 s (FEM h = 0.04, 0.02, 0.01), 1.2, 4.4, 25 s (FD 64², 128², 256²), one core.

    OMP_NUM_THREADS=1 python -m studies.ring_contraction.study --preset paper   # or coarse

Results (``ring.md``, ``ring.csv``, ``ring_curves.csv``) go to studies/ring_contraction/output (the
paper preset) or output/<preset>.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import femfib
from femfib.reference.ring import ring_contraction, ring_contraction_euler
from studies.common import RING, RING_CENTER, RING_RADIUS, ring_fiber, write_csv

HERE = Path(__file__).resolve().parent
CENTER, R_START = RING_CENTER, RING_RADIUS
DISK_RADIUS = 0.5
#: the ring and network of bench_coupling.ring_scene (the reference's parameters)
PHYSICS = dict(**RING, mu=0.6, lam=0.4, zeta=1.0)
SQUARE_DISKS = (0.5, float(np.sqrt(0.5)))  # inscribed and circumscribed disks of the unit square

PRESETS = {
    # a smoke run (seconds): two meshes, two grids, a short time
    "coarse": dict(
        t_end=0.03,
        dt=1e-3,
        tol=1e-7,
        save_every=0.01,
        runs=[
            ("benchmark", "fem", 0.08, 188, 1e-3),
            ("benchmark", "fem", 0.04, 188, 1e-3),
            ("fd", "fd", 32, 188, 1e-3),
            ("fd", "fd", 64, 188, 1e-3),
        ],
    ),
    "paper": dict(
        t_end=0.1,
        dt=1e-3,
        tol=1e-9,
        save_every=0.005,
        runs=[
            ("benchmark", "fem", 0.04, 188, 1e-3),
            ("benchmark", "fem", 0.02, 188, 1e-3),
            ("benchmark", "fem", 0.01, 188, 1e-3),
            ("line-resolved", "fem", 0.04, 188, 1e-3),
            ("line-resolved", "fem", 0.02, 376, 1e-3),
            ("line-resolved", "fem", 0.01, 752, 1e-3),
            ("nodes", "fem", 0.02, 94, 1e-3),
            ("nodes", "fem", 0.02, 376, 1e-3),
            ("nodes", "fem", 0.01, 94, 1e-3),
            ("nodes", "fem", 0.01, 376, 1e-3),
            ("time step", "fem", 0.04, 188, 5e-4),
            ("fd", "fd", 64, 188, 1e-3),
            ("fd", "fd", 128, 188, 1e-3),
            ("fd", "fd", 256, 188, 1e-3),
        ],
    ),
}


def scene(
    method="fem", resolution=0.02, n=188, dt=1e-3, t_end=0.1, tol=1e-9, save_every=None, implicit_solver="krylov"
):
    """The ring scene: FEM on the disk (``resolution`` = mesh size) or FD on the unit square
    (``resolution`` = cells along a side). FEM at (0.02, 188, 1e-3, 0.1, 1e-9) is bench_coupling's
    ``ring_scene()`` (save_every aside)."""
    d = {
        "name": "ring",
        "domain": {"shape": "disk", "center": list(CENTER), "radius": DISK_RADIUS},
        "network": {"mu": PHYSICS["mu"], "lam": PHYSICS["lam"]},
        "fiber": [ring_fiber(n)],
        "time": {"dt": dt, "end": t_end, "save_every": save_every},
        "solver": {
            "method": "fem",
            "mesh_size": resolution,
            "coupling": "implicit",
            "tol": tol,
            "implicit_solver": implicit_solver,
        },
    }
    if method == "fd":
        d["domain"] = {"shape": "rectangle", "origin": [0.0, 0.0], "size": [1.0, 1.0]}
        d["solver"] = {"method": "fd", "grid": int(resolution), "coupling": "implicit", "tol": tol}
    return d


def mean_radius(X):
    """Mean node distance from the centre, per frame (X: frames × nodes × 2)."""
    return np.linalg.norm(np.asarray(X) - np.asarray(CENTER), axis=-1).mean(axis=-1)


def femfib_run(method, resolution, n, dt, t_end, tol, save_every) -> dict:
    t0 = time.perf_counter()
    sc = femfib.load_scene(scene(method, resolution, n, dt, t_end, tol, save_every))
    run = femfib.simulate(sc, progress=False)
    wall = time.perf_counter() - t0
    X = run.fibers["ring"]
    r = np.linalg.norm(X - np.asarray(CENTER), axis=-1)
    return {"_t": np.asarray(run.times), "_R": r.mean(axis=1), "noncircular": float(np.ptp(r[-1])), "wall_s": wall}


def references(R_initial, n, dt, t, t_end, disk_radius=DISK_RADIUS):
    """(exact R(t), forward-Euler R(t)) of the ring ODE from R_initial at the frame times t."""
    exact = ring_contraction(R_initial, t_end, **PHYSICS, disk_radius=disk_radius, n_nodes=n)
    steps = int(round(t_end / dt))
    euler = ring_contraction_euler(R_initial, dt, steps, **PHYSICS, disk_radius=disk_radius, n_nodes=n)
    return exact(t), np.interp(t, dt * np.arange(steps + 1), euler)


def compare(r: dict, n: int, dt: float, t_end: float) -> dict:
    """Errors of one run against its references (the disk's; FD: the square's bracket)."""
    t, R = r["_t"], r["_R"]
    R_initial = float(R[0])
    dR = R_initial - R
    out = {"R_initial": R_initial, "R_end": float(R[-1]), "dR": float(dR[-1])}
    if r["method"] == "fem":
        exact, euler = references(R_initial, n, dt, t, t_end)
        dR_exact, dR_euler = R_initial - exact, R_initial - euler
        out.update(
            dR_ref=float(dR_exact[-1]),
            err=float(dR[-1] / dR_exact[-1] - 1),
            err_space=float(dR[-1] / dR_euler[-1] - 1),
            curve_max_abs=float(np.abs(R - exact).max()),  # the whole curve against the exact reference
            curve_err_space_spread=float(np.ptp(dR[1:] / dR_euler[1:] - 1)),  # how the ΔR(t) error varies in t
        )
        r["_R_ref"] = exact
    else:
        inner = R_initial - references(R_initial, n, dt, t, t_end, SQUARE_DISKS[0])[1]
        outer = R_initial - references(R_initial, n, dt, t, t_end, SQUARE_DISKS[1])[1]
        out.update(dR_bracket_low=float(outer[-1]), dR_bracket_high=float(inner[-1]))
    return out


def _order(e1, e2, h1, h2):
    if e1 * e2 <= 0:
        return float("nan")  # a sign change: no order
    return float(np.log(abs(e1) / abs(e2)) / np.log(h1 / h2))


def run(preset: str = "coarse") -> dict:
    """{"femfib-fem": rows, "femfib-fd": rows, "orders": {...}, "fd_extrapolated": ..., "preset"}."""
    p = PRESETS[preset]
    cache, rows = {}, []
    for group, method, res, n, dt in p["runs"]:
        key = (method, res, n, dt)
        if key not in cache:
            r = femfib_run(method, res, n, dt, p["t_end"], p["tol"], p["save_every"])
            r["method"] = method
            r.update(compare(r, n, dt, p["t_end"]))
            cache[key] = r
        rows.append({"group": group, "method": method, "resolution": res, "N": n, "dt": dt, **cache[key]})
    fem = [r for r in rows if r["method"] == "fem"]
    fd = [r for r in rows if r["method"] == "fd"]
    orders = {}
    for group in ("benchmark", "line-resolved"):
        g = [r for r in fem if r["group"] == group]
        orders[group] = [
            _order(a["err_space"], b["err_space"], a["resolution"], b["resolution"]) for a, b in zip(g, g[1:])
        ]
    extrapolated = None
    if len(fd) >= 3:
        d1, d2 = fd[-2]["dR"] - fd[-3]["dR"], fd[-1]["dR"] - fd[-2]["dR"]
        orders["fd"] = float(np.log2(d1 / d2)) if d1 * d2 > 0 else float("nan")
        extrapolated = fd[-1]["dR"] + d2 / (2 ** orders["fd"] - 1) if d1 * d2 > 0 else None
    return {
        "femfib-fem": fem,
        "femfib-fd": fd,
        "orders": orders,
        "fd_extrapolated": extrapolated,
        "preset": preset,
        "t_end": p["t_end"],
    }


def _fmt_orders(o):
    return ", ".join("—" if np.isnan(x) else f"{x:.2f}" for x in o) or "—"


def markdown(results: dict) -> str:
    t_end = results["t_end"]
    L = [
        f"# Contracting Kelvin–Voigt ring: femfib against the 1D reference (preset {results['preset']}, t = {t_end:g})",
        "",
        "ΔR = R(0) − R(t_end) of the mean node radius (R(0) = the run's own, 0.29999383 for the 400-gon start). "
        "`err`: against the exact ring ODE; `err_space`: against the same ODE by forward Euler at the run's dt "
        "(femfib's time stepping for a circular ring), i.e. the spatial error alone. "
        "`curve |R − R_ref|`: max over the saved times; `spread in t`: max − min over t of the ΔR(t) error "
        "against Euler. a = 2π·0.3/N is the node spacing.",
        "",
        "## FEM (P2) on the disk",
        "",
        "| group | h | N | a/h | dt | ΔR femfib | ΔR reference | err | err_space | curve abs(R − R_ref) "
        "| spread in t | wall s |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results["femfib-fem"]:
        a = 2 * np.pi * R_START / r["N"]
        L.append(
            f"| {r['group']} | {r['resolution']:g} | {r['N']} | {a / r['resolution']:.2f} | {r['dt']:g} "
            f"| {r['dR']:.8f} | {r['dR_ref']:.8f} | {100 * r['err']:+.3f} % | {100 * r['err_space']:+.3f} % "
            f"| {r['curve_max_abs']:.2e} | {100 * r['curve_err_space_spread']:.3f} % | {r['wall_s']:.1f} |"
        )
    o = results["orders"]
    got = [f"{g} {_fmt_orders(o[g])}" for g in ("benchmark", "line-resolved") if o.get(g)]
    if got:
        L += ["", f"Observed orders of err_space between successive h: {'; '.join(got)} (— : the error changes sign)."]
    if results["femfib-fd"]:
        L += [
            "",
            "## FD on the unit square (no disk reference: variational bracket between the disks of radius √2/2 "
            "and 0.5, Euler at the run's dt)",
            "",
            "| grid | N | ΔR femfib | bracket low (disk √2/2) | bracket high (disk 0.5) | inside | max − min radius | wall s |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for r in results["femfib-fd"]:
            inside = r["dR_bracket_low"] <= r["dR"] <= r["dR_bracket_high"]
            L.append(
                f"| {r['resolution']}² | {r['N']} | {r['dR']:.8f} | {r['dR_bracket_low']:.8f} "
                f"| {r['dR_bracket_high']:.8f} | {'yes' if inside else 'no'} | {r['noncircular']:.2e} "
                f"| {r['wall_s']:.1f} |"
            )
        if results["fd_extrapolated"] is not None:
            e, last = results["fd_extrapolated"], results["femfib-fd"][-1]
            inside = last["dR_bracket_low"] <= e <= last["dR_bracket_high"]
            L += [
                "",
                f"FD order from successive differences {o['fd']:.2f}; extrapolated ΔR {e:.8f}, "
                f"{'inside' if inside else 'outside'} the bracket.",
            ]
    return "\n".join(L) + "\n"


def write(results: dict, out: Path) -> None:
    runs = results["femfib-fem"] + results["femfib-fd"]
    write_csv(out / "ring.csv", [{k: v for k, v in r.items() if not k.startswith("_")} for r in runs])
    seen, curves = set(), {"time": runs[0]["_t"]}
    for r in runs:
        name = f"{r['method']}_{r['resolution']:g}_N{r['N']}_dt{r['dt']:g}"
        if name in seen or len(r["_t"]) != len(curves["time"]):
            continue
        seen.add(name)
        curves[f"R:{name}"] = r["_R"]
        if "_R_ref" in r:
            curves[f"R_ref:{name}"] = r["_R_ref"]
    n = len(curves["time"])
    write_csv(out / "ring_curves.csv", [{k: float(v[i]) for k, v in curves.items()} for i in range(n)])
    (out / "ring.md").write_text(markdown(results))


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", choices=tuple(PRESETS), default="coarse")
    ap.add_argument("--out", default=None, help="output folder (default: output/ for paper, output/<preset> else)")
    args = ap.parse_args(argv)
    results = run(args.preset)
    out = Path(args.out) if args.out else HERE / "output" / ("" if args.preset == "paper" else args.preset)
    out.mkdir(parents=True, exist_ok=True)
    write(results, out)
    print(markdown(results))
    print(f"wrote {out}")
    return results


if __name__ == "__main__":
    main()
