"""A spread cell in 3D (issue 12, item 7): the flagship's peripheral fibers and ablation on the
concave-arc cell, as a thin 3D cell against the 2D model.

Geometry. The footprint is the concave-arc cell (meshes/concave-cell.toml: corners 0.05–0.95,
width W = 0.9) under the spread-cell dome (femfib.meshes3d.spread_cell) of height 0.1 W = 0.09,
rim 0.1 of the height. Four basal peripheral fibers follow the four arcs, `offset` inside the
outline, from 0.125 to 0.875 along each side (as in studies/fig7_fig8_peripheral_fibers), at the
small height `z_fiber` above the basal face. A myosin spot (width 0.1) sits at the centre.

Parameters: the flagship's (FIBER, NETWORK, MYOSIN from studies/fig7_fig8_peripheral_fibers;
ends adhered, k_adh = 100); the left fiber is cut at its middle at t_cut. The 2D model's network
is a sheet: its μ, λ, ζ are per unit thickness and its m a force per length. The 3D network has
the 2D values divided by the mean thickness H̄ = volume / footprint area (μ₃ = μ₂/H̄, ζ₃ = ζ₂/H̄,
m₃ = m₂/H̄), and the 2D drag ζ₂ = 1 (the sheet's friction with its surroundings) is split into
friction on the basal face k = (1 − f) ζ₂ (network.basal_friction) and a bulk drag ζ₃ = f ζ₂/H̄
(f = bulk_drag_fraction = 0.1); the substrate is impenetrable (network.basal_contact =
"no-penetration": u_z = 0 on the basal face; with isotropic friction only, the cut fiber ends dive
through the substrate). So that the depth-integrated thin-film limit of the 3D problem is
the 2D one: what
is left is what the third dimension changes (the dome, thin where the fibers are; a line load in
a 3D medium; flow through the thickness).

Measured for 2D (FEM, the same footprint and fibers) and 3D: the cut piece's τ_L and final length
(fit from fit_delay after the cut), the max network speed before the cut, and the 3D cost per
step (wall s and unknowns). 3D fibers use the slip law (motion = "slip", radius a) so that node
mobility does not depend on the mesh (studies/slip_mobility_3d); `--no-slip` runs them as point
loads. Mesh convergence: the 3D run at the preset's fiber mesh sizes.

    OMP_NUM_THREADS=1 python -m studies.spread_cell_3d.spread_cell_3d --preset coarse
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

import femfib
from femfib import load_scene
from femfib.geometry.outline import boundary_fiber
from femfib.tools.analysis import exponential_fit
from studies.common import output_dir, public, write_csv
from studies.fig7_fig8_peripheral_fibers.fig7_fig8_peripheral_fibers import FIBER, MYOSIN, NETWORK

MESHES = Path(__file__).resolve().parents[2] / "meshes"
WIDTH = 0.9
SIDES = {  # counter-clockwise from → to, the nearest outline points
    "bottom": ((0.125, 0.05), (0.875, 0.05)),
    "right": ((0.95, 0.125), (0.95, 0.875)),
    "top": ((0.875, 0.95), (0.125, 0.95)),
    "left": ((0.05, 0.875), (0.05, 0.125)),
}


@dataclass(frozen=True)
class Preset:
    n_points: int = 16
    mesh_size: float = 0.15
    fiber_mesh_sizes: tuple = (0.06,)  # 3D runs, one per size (mesh convergence)
    fem2d_mesh_size: float = 0.06
    fem2d_fiber_mesh_size: float = 0.03
    layers: int | None = 2
    offset: float = 0.05
    z_fiber: float = 0.008
    radius: float = 0.003  # fiber radius a of the 3D slip law
    dt: float = 4e-3
    t_cut: float = 0.5
    end: float = 3.0
    fit_delay: float = 0.3
    adaptive: float | None = 1e-3
    bulk_drag_fraction: float = 0.1  # of the 2D drag ζ₂ = 1: the rest is friction on the basal face


PRESETS = {
    "coarse": Preset(),
    "medium": Preset(
        n_points=24,
        mesh_size=0.12,
        fiber_mesh_sizes=(0.06, 0.045),
        fem2d_mesh_size=0.04,
        fem2d_fiber_mesh_size=0.02,
        layers=3,
        t_cut=1.0,
        end=6.0,
        fit_delay=0.5,
        adaptive=1e-4,
    ),
}


def footprint() -> dict:
    with open(MESHES / "concave-cell.toml", "rb") as fh:
        return tomllib.load(fh)["domain"]


def fiber_points_2d(p: Preset) -> dict[str, list]:
    dom = load_scene({"domain": footprint(), "fiber": [{"points": [[0.5, 0.5], [0.6, 0.5]], "drag": 1.0}]}).domain
    return {name: boundary_fiber(dom, p.offset, a, b)[0].tolist() for name, (a, b) in SIDES.items()}


def fibers(p: Preset, dim: int, slip: bool) -> list[dict]:
    out = []
    for name, pts in fiber_points_2d(p).items():
        pts = [list(q) + [p.z_fiber] for q in pts] if dim == 3 else pts
        f = {"name": name, "points": pts, "n_points": p.n_points, "adhesion": {"k": 100.0, "nodes": "ends"}, **FIBER}
        if dim == 3 and slip:
            f.update(motion="slip", radius=p.radius)
        out.append(f)
    return out


def scene(p: Preset, dim: int, fiber_mesh_size: float, slip: bool = True, thickness: float | None = None) -> dict:
    height = 0.1 * WIDTH
    t = {"dt": p.dt, "end": p.end}  # every accepted step saved: the series counts the steps
    if p.adaptive is not None:
        t["adaptive"] = {"tol": p.adaptive}
    solver = {"method": "fem", "coupling": "implicit", "implicit_solver": "krylov", "stiff_forces": "implicit"}
    if dim == 2:
        return {
            "name": "spread-cell-2d",
            "domain": footprint(),
            "network": dict(NETWORK, zeta=1.0),
            "myosin": {
                **MYOSIN,
                "bound": [{"gaussian": {"center": [0.5, 0.5], "width": 0.1}}],
                "free": [{"gaussian": {"center": [0.5, 0.5], "width": 0.1}}],
            },
            "fiber": fibers(p, 2, False),
            "event": [{"time": p.t_cut, "ablate": {"fiber": "left", "after_node": p.n_points // 2 - 1}}],
            "time": t,
            "solver": {**solver, "mesh_size": p.fem2d_mesh_size, "fiber_mesh_size": p.fem2d_fiber_mesh_size},
        }
    H = thickness
    spot = [{"gaussian": {"center": [0.5, 0.5, 0.5 * height], "width": 0.1, "amplitude": 1.0 / H}}]
    dom = {"shape": "spread-cell", "footprint": footprint(), "height": height}
    if p.layers is not None:
        dom["layers"] = p.layers
    return {
        "name": "spread-cell-3d",
        "domain": dom,
        "network": {
            "mu": NETWORK["mu"] / H,
            "lam": NETWORK["lam"] / H,
            "zeta": p.bulk_drag_fraction / H,
            "basal_friction": 1.0 - p.bulk_drag_fraction,
            "basal_contact": "no-penetration",
        },
        "myosin": {**MYOSIN, "bound": spot, "free": spot},
        "fiber": fibers(p, 3, slip),
        "event": [{"time": p.t_cut, "ablate": {"fiber": "left", "after_node": p.n_points // 2 - 1}}],
        "time": t,
        "solver": {**solver, "mesh_size": p.mesh_size, "fiber_mesh_size": fiber_mesh_size},
    }


def mean_thickness(p: Preset, fiber_mesh_size: float) -> float:
    """Volume / footprint area of the spread-cell mesh the 3D run uses."""
    from femfib.model import mesh_for_scene_3d

    s = load_scene(scene(p, 3, fiber_mesh_size, thickness=1.0))
    m = mesh_for_scene_3d(s)
    return float(m.volume / m.face_area("basal"))


def analyse(run, p: Preset, wall: float) -> dict:
    t = run.series["time"]
    L = run.series["length:left.0"]
    tau, L_inf, _ = exponential_fit(t, L, t_start=p.t_cut + p.fit_delay)
    pre = t < p.t_cut - 1e-9
    net = run.model.network
    return {
        "tau_L": tau,
        "final_length_fit": L_inf,
        "length_at_end": float(L[np.isfinite(L)][-1]),
        "length_at_cut": float(L[np.isfinite(L)][0]),
        "max_speed_pre_cut": float(np.nanmax(run.series["max_speed"][pre])),
        "network_unknowns": int(net.n_dofs),
        "steps": int(len(t) - 1),
        "wall_s": wall,
        "wall_per_step_s": wall / max(1, len(t) - 1),
        "mean_iterations": float(np.nanmean(run.series["iterations"][1:])),
        "_t": t,
        "_L": L,
        "_fit": (tau, L_inf),
    }


def run_one(sc: dict, p: Preset) -> dict:
    t0 = time.perf_counter()
    r = femfib.simulate(sc, progress=False)
    wall = time.perf_counter() - t0
    out = analyse(r, p, wall)
    out["status"] = r.status
    return out


def figure(rows, p: Preset, path: Path):
    """The cut piece's length against time after the cut, 2D and 3D, with the fitted exponentials."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for r in rows:
        t, L = r["_t"], r["_L"]
        ok = np.isfinite(L)
        (line,) = ax.plot(
            t[ok], L[ok], label=f"{r['model']}, fiber mesh {r['fiber_mesh_size']}: τ_L = {r['tau_L']:.3g}"
        )
        tau, L_inf = r["_fit"]
        s = t[ok][t[ok] >= p.t_cut + p.fit_delay]
        if len(s):
            L0 = L[ok][t[ok] >= p.t_cut + p.fit_delay][0]
            ax.plot(s, L_inf + (L0 - L_inf) * np.exp(-(s - s[0]) / tau), "--", color=line.get_color(), lw=0.8)
    ax.set(
        xlabel="t",
        ylabel="length of the cut piece left.0",
        title="spread cell: ablation of the left fiber, 2D against 3D",
    )
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", choices=sorted(PRESETS), default="coarse")
    ap.add_argument("--out", default=None)
    ap.add_argument("--no-slip", action="store_true", help="3D fibers as point loads (no slip law)")
    ap.add_argument("--fiber-mesh-sizes", type=float, nargs="+", help="3D runs at these sizes (default: the preset's)")
    args = ap.parse_args(argv)
    p = PRESETS[args.preset]
    if args.fiber_mesh_sizes:
        p = replace(p, fiber_mesh_sizes=tuple(args.fiber_mesh_sizes))
    out = output_dir(__file__, args.out, args.preset + ("-noslip" if args.no_slip else ""))
    rows = []
    r2 = run_one(scene(p, 2, p.fem2d_fiber_mesh_size), p)
    rows.append({"model": "2D", "fiber_mesh_size": p.fem2d_fiber_mesh_size, "mean_thickness": np.nan, **r2})
    print(json.dumps(public(rows[-1]), default=float), flush=True)
    for hf in p.fiber_mesh_sizes:
        H = mean_thickness(p, hf)
        r3 = run_one(scene(p, 3, hf, slip=not args.no_slip, thickness=H), p)
        rows.append(
            {"model": "3D" + ("" if args.no_slip else " slip"), "fiber_mesh_size": hf, "mean_thickness": H, **r3}
        )
        print(json.dumps(public(rows[-1]), default=float), flush=True)
    write_csv(out / "spread_cell_3d.csv", [public(r) for r in rows])
    write_csv(
        out / "cut_piece_length.csv",
        [
            {"model": r["model"], "fiber_mesh_size": r["fiber_mesh_size"], "time": float(t), "length": float(L)}
            for r in rows
            for t, L in zip(r["_t"], r["_L"])
            if np.isfinite(L)
        ],
    )
    figure(rows, p, out / "spread_cell_3d.png")
    print(
        "| model | fiber mesh | unknowns | steps | s/step | τ_L (cut piece) | final length | L at end | max speed before cut |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['model']} | {r['fiber_mesh_size']} | {r['network_unknowns']} | {r['steps']} | {r['wall_per_step_s']:.3f} "
            f"| {r['tau_L']:.4g} | {r['final_length_fit']:.4g} | {r['length_at_end']:.4g} | {r['max_speed_pre_cut']:.4g} |"
        )
    print(f"wrote {out}")
    return rows


if __name__ == "__main__":
    main(sys.argv[1:])
