"""Hydrodynamic radius of a P2 point load on tetrahedra (3D counterpart of studies/hydrodynamic_radius).

A unit point force e_c at X, spread and interpolated by the P2 basis (FEMNetwork3D.interpolation),
in the ball |x| < R = 1 with u = 0 on its sphere and ζ = 0 (the drag problem of the 3D slip law),
moves at m = e_c·P A⁻¹ Pᵀ e_c. A rigid sphere of radius r at the centre of that ball has mobility
1/D(r, R) = c0/r + c1/R + O(r²/R³) (studies/sphere_drag_3d: c0 = 1/sphere_drag_3d(μ, λ, 1), c1 from
its wall fit), so the point load's hydrodynamic radius is r_h = c0/(m − c1/R). Points: random
positions within 0.05 of the centre, all three directions; mesh: size h within 0.25 of the
centre (femfib.meshes3d.ball, refine_near the centre), graded to 0.3 outside.

    OMP_NUM_THREADS=1 python -m studies.hydrodynamic_radius_3d [--sizes 0.1 0.07 0.05] [--points 8]
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import scipy.sparse.linalg as spla

from femfib.fibers.slip import sphere_drag_3d
from femfib.geometry.mesh3d import ball
from femfib.network.fem3d import FEMNetwork3D

MU = 1.0
LAMBDAS = {"lam=2mu/3": 2.0 / 3.0, "lam=10mu": 10.0}
DRAG_CSV = Path(__file__).resolve().parent / "sphere_drag_3d" / "output" / "paper" / "drag_by_radius.csv"


def wall_offset(lam: float) -> float:
    """c1/R (R = 1): the finite-ball part of a centred sphere's mobility, from the drag study's
    paper preset (a/D fitted linearly in β = a/R over its radii)."""
    rows = [r for r in csv.DictReader(open(DRAG_CSV)) if abs(float(r["lam_over_mu"]) - lam / MU) < 1e-9]
    a = np.array([float(r["a"]) for r in rows])
    d = np.array([float(r["drag_over_pi_mu_a"]) for r in rows]) * math.pi * MU  # D/a
    c = np.polyfit(a, 1.0 / d, 2)  # a/D = c0 + c1 β + c2 β²
    return float(c[1])


def point_mobilities(h: float, lam: float, n_points: int, seed: int = 0) -> tuple[np.ndarray, float]:
    mesh = ball((0, 0, 0), 1.0, 0.3, refine_near=[np.zeros((1, 3))], refine_size=h, refine_distance=0.25)
    net = FEMNetwork3D(mesh, SimpleNamespace(mu=MU, lam=lam, zeta=0.0), solver="none")  # ζ = 0: singular without the BC
    sd = np.unique(net.scalar_basis.get_dofs("boundary").flatten())
    D = net.component_dofs[sd].ravel()
    free = np.setdiff1d(np.arange(net.n_dofs), D)
    lu = spla.splu(net.operator[free][:, free].tocsc(), permc_spec="MMD_AT_PLUS_A", options=dict(SymmetricMode=True))
    rng = np.random.default_rng(seed)
    X = rng.uniform(-0.05, 0.05, (n_points, 3))
    P = net.interpolation(X).tocsc()[:, free]
    mob = []
    for k in range(3 * n_points):
        u = lu.solve(P[k].toarray().ravel())
        mob.append(float((P[k] @ u)[0]))
    return np.array(mob), net.spacing_near(X)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=float, nargs="+", default=[0.1, 0.07, 0.05])
    ap.add_argument("--points", type=int, default=8)
    args = ap.parse_args(argv)
    print(f"{'case':>10s} {'h':>6s} {'h_near':>7s} {'mobility':>10s} {'r_h':>8s} {'r_h/h_near':>10s} {'± std':>7s}")
    for name, lam in LAMBDAS.items():
        c0 = 1.0 / sphere_drag_3d(MU, lam, 1.0)
        c1 = wall_offset(lam)
        for h in args.sizes:
            m, hn = point_mobilities(h, lam, args.points)
            rh = c0 / (m - c1)
            print(
                f"{name:>10s} {h:6.3f} {hn:7.4f} {m.mean():10.4f} {rh.mean():8.4f} {rh.mean() / hn:10.3f} "
                f"{rh.std() / hn:7.3f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
