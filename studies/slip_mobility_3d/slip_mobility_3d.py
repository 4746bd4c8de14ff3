"""3D slip law: node mobility with U = P u + F/γ is independent of the mesh (issue 12, item 5).

A point force at points near the centre of a ball (free boundary, the model's network with drag
ζ), P2 on tetrahedra graded to h_near around the points. For each mesh the self-mobility of a
node is M = e·P A⁻¹ Pᵀ e (the IBM part, ∝ 1/r_h: it grows as the mesh is refined) and, with the
slip law, M + 1/γ, 1/γ = 1/D(a) − 1/D(r_h), D = sphere_drag_3d, r_h = rh_ratio_3d × h_near
(femfib.slip). Printed: a table by mesh size, mean ± std over points and directions, and the
relative spread of the slipped mobility against that of the unslipped one.

    OMP_NUM_THREADS=1 python -m studies.slip_mobility_3d.slip_mobility_3d --sizes 0.12 0.08 0.06 --points 4
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

import numpy as np

from femfib.fibers.slip import hydrodynamic_radius, slip_coefficient_3d
from femfib.geometry import mesh3d as meshes3d
from femfib.network.fem3d import FEMNetwork3D
from femfib.scene import Network

HERE = Path(__file__).parent
PRESETS = {"coarse": dict(sizes=(0.16, 0.1), points=3), "paper": dict(sizes=(0.12, 0.08, 0.06, 0.045), points=6)}


def mobilities(h_near: float, points: int, a: float, network: Network, R: float = 0.5, seed: int = 0):
    """(rows, h_mean): per point and direction the mobility without and with slip."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(-0.03, 0.03, size=(points, 3))
    mesh = meshes3d.ball(
        (0, 0, 0),
        R,
        max(0.2, 2 * h_near),
        refine_near=[X[[k, k]] for k in range(points)],
        refine_size=h_near,
        refine_distance=0.15,
    )
    net = FEMNetwork3D(mesh, network, order=2, solver="direct")
    rows = []
    for k in range(points):
        P = net.interpolation(X[k : k + 1])
        r_h = hydrodynamic_radius(net, X[k : k + 1])
        inv_gamma = 1.0 / slip_coefficient_3d(a, r_h, network.mu, network.lam)
        for c in range(3):
            u = net.solve(P[c].toarray().ravel())
            m = float((P[c] @ u)[0])
            rows.append(
                dict(
                    h=h_near,
                    h_near=net.spacing_near(X[k : k + 1]),
                    r_h=r_h,
                    point=k,
                    direction=c,
                    mobility=m,
                    slip=inv_gamma,
                    mobility_slip=m + inv_gamma,
                    n_dofs=net.n_dofs,
                )
            )
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", choices=sorted(PRESETS), default="coarse")
    ap.add_argument("--sizes", type=float, nargs="*")
    ap.add_argument("--points", type=int)
    ap.add_argument("--radius", type=float, default=0.005, help="fiber radius a")
    ap.add_argument("--lam", type=float, default=0.4)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    pre = PRESETS[args.preset]
    sizes = args.sizes or pre["sizes"]
    points = args.points or pre["points"]
    net = Network(mu=0.6, lam=args.lam, zeta=1.0)
    out = args.out or HERE / "output" / args.preset
    out.mkdir(parents=True, exist_ok=True)
    all_rows, table = [], []
    for h in sizes:
        t0 = time.perf_counter()
        rows = mobilities(h, points, args.radius, net)
        all_rows += rows
        m = np.array([r["mobility"] for r in rows])
        ms = np.array([r["mobility_slip"] for r in rows])
        table.append(
            dict(
                h=h,
                h_near=np.mean([r["h_near"] for r in rows]),
                n_dofs=rows[0]["n_dofs"],
                mobility=m.mean(),
                mobility_std=m.std(),
                mobility_slip=ms.mean(),
                mobility_slip_std=ms.std(),
                seconds=time.perf_counter() - t0,
            )
        )
    with open(out / "mobility.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(all_rows[0]))
        w.writeheader()
        w.writerows(all_rows)
    print(f"a = {args.radius}, mu = {net.mu}, lam = {net.lam}, zeta = {net.zeta}; ball R = 0.5")
    print("| h | h_near | unknowns | mobility (no slip) | mobility with slip | s |")
    print("|---|---|---|---|---|---|")
    for r in table:
        print(
            f"| {r['h']:.3g} | {r['h_near']:.3g} | {r['n_dofs']} | {r['mobility']:.4g} ± {r['mobility_std']:.2g} "
            f"| {r['mobility_slip']:.4g} ± {r['mobility_slip_std']:.2g} | {r['seconds']:.1f} |"
        )
    m = np.array([r["mobility"] for r in table])
    ms = np.array([r["mobility_slip"] for r in table])
    spread = dict(
        no_slip=float(np.ptp(m) / m.mean()),
        slip=float(np.ptp(ms) / ms.mean()),
        target=1.0 / __import__("femfib").slip.sphere_drag_3d(net.mu, net.lam, args.radius),
    )
    print(
        f"relative spread over meshes: no slip {spread['no_slip']:.3f}, with slip {spread['slip']:.3f}; "
        f"1/D(a) = {spread['target']:.4g}"
    )
    return table, spread


if __name__ == "__main__":
    main(sys.argv[1:])
