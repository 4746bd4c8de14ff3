"""Hydrodynamic radius of an immersed point force, FD and FEM, and the 2D slip law.

1. The analytic drag D(a) of a disk (femfib.drag.disk_drag) against a P2 FEM solve of a disk
   hole (u = U on it) in a disk domain of radius 8 ≫ ℓ, its a ≪ ℓ limit and its incompressible
   (Brinkman) limit.
2. The finite-domain correction Δ(x) = 1/D_square(a0) − 1/D(a0) at the centre of the unit square
   (no-stress edges): independent of a0, and *not* small (the free edges roughly double the
   mobility of a point at the centre at μ = 0.6).
3. r_h/h: the point mobility m = e·P A⁻¹ Pᵀ e at random sub-cell positions around the centre (both
   directions), r_h solving 1/D(r_h) = m − Δ; FD grids 32, 64, 128 (h = grid spacing), FEM P2 and P1
   on uniform gmsh meshes of size 1/16, 1/32, 1/64 (h = mean edge length within 2h of the point).
   The raw fit without Δ is written too (r_h_raw), to show how much the domain matters.
4. Slip law: the self-mobility of the nodes of the Fig 5 fiber (60 nodes on y = 0.1, each forced
   alone: the diagonal of M, mean over nodes and both directions) at three sizes, with the plain
   IBM and with U = P u + F/γ (femfib.slip; one fiber radius a for FD and FEM, half the smallest r_h), and the uniform-load line
   mobility of the same fiber with and without slip.

    python -m studies.hydrodynamic_radius.hydrodynamic_radius --preset paper
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from femfib.fibers import drag
from femfib.fibers.slip import RH_RATIO, hydrodynamic_radius, slip_coefficient
from femfib.geometry.mesh import build_mesh
from femfib.network.fd import FDNetwork, StaggeredGrid
from femfib.network.fem import FEMNetwork
from femfib.scene import Domain, Network
from femfib.tools import mobility
from studies.common import cli, output_dir, paper_numbers, write_csv

MU, LAM, ZETA = 0.6, 0.4, 1.0
FIBER = np.column_stack([np.linspace(0.125, 0.875, 60), np.full(60, 0.1)])


@dataclass(frozen=True)
class Preset:
    fd_grids: tuple = (32, 64, 128)
    fem_sizes: tuple = (1 / 16, 1 / 32, 1 / 64)
    fem_orders: tuple = (2, 1)
    n_positions: int = 16
    check_radii: tuple = (0.01, 0.05, 0.2)
    correction_radii: tuple = (0.005, 0.01, 0.02)
    fiber_nodes: tuple = tuple(range(60))


PRESETS = {
    "coarse": Preset(
        fd_grids=(16, 32, 64),
        fem_sizes=(1 / 8, 1 / 16, 1 / 32),
        n_positions=6,
        check_radii=(0.05,),
        correction_radii=(0.01,),
        fiber_nodes=tuple(range(20, 40, 4)),
    ),
    "paper": Preset(),
}


def fd_network(n):
    return FDNetwork(StaggeredGrid((0.0, 0.0), (1.0, 1.0), n), Network(MU, LAM, ZETA))


def fem_network(h, order):
    return FEMNetwork(build_mesh(Domain(), h).to_skfem(), Network(MU, LAM, ZETA), order=order)


def drag_checks(preset):
    rows = []
    for a in preset.check_radii:
        t = time.perf_counter()
        Df = mobility.disk_drag_fem((0.0, 0.0), a, MU, LAM, ZETA, outer=("disk", 0.0, 0.0, 8.0), h_far=0.5)
        D = drag.disk_drag(a, MU, LAM, ZETA)
        rows.append(
            dict(
                a=a,
                D_analytic=D,
                D_fem=Df,
                rel_diff=Df / D - 1,
                D_small_a=drag.disk_drag_small(a, MU, LAM, ZETA),
                D_brinkman_lam1e8=drag.disk_drag(a, MU, 1e8, ZETA),
                seconds=time.perf_counter() - t,
            )
        )
    return rows


def corrections(preset):
    rows = []
    for a0 in preset.correction_radii:
        rows.append(dict(a0=a0, delta=mobility.domain_correction((0.5, 0.5), MU, LAM, ZETA, a0=a0)))
    return rows


def radius_rows(net, label, h_nominal, delta, n, rng):
    X = 0.5 + h_nominal * (rng.random((n, 2)) - 0.5)
    rows = []
    for d in ((1.0, 0.0), (0.0, 1.0)):
        m = mobility.point_mobility(net, X, d)
        for x, mi in zip(X, m):
            h = mobility.local_spacing(net, x)
            r = drag.radius_from_mobility(mi - delta, MU, LAM, ZETA)
            r_raw = drag.radius_from_mobility(mi, MU, LAM, ZETA)
            rows.append(
                dict(
                    method=label,
                    h_nominal=h_nominal,
                    h_local=h,
                    x=x[0],
                    y=x[1],
                    direction=int(d[1]),
                    mobility=mi,
                    r_h=r,
                    ratio=r / h,
                    ratio_raw=r_raw / h,
                )
            )
    return rows


def summarize(rows):
    out = []
    keys = sorted({(r["method"], r["h_nominal"]) for r in rows}, key=lambda k: (k[0], -k[1]))
    for k in keys:
        sel = np.array([r["ratio"] for r in rows if (r["method"], r["h_nominal"]) == k])
        raw = np.array([r["ratio_raw"] for r in rows if (r["method"], r["h_nominal"]) == k])
        out.append(
            dict(
                method=k[0],
                h=k[1],
                ratio_mean=sel.mean(),
                ratio_std=sel.std(),
                ratio_min=sel.min(),
                ratio_max=sel.max(),
                ratio_raw_mean=raw.mean(),
                n=len(sel),
            )
        )
    return out


def node_mobilities(net, nodes):
    """Mean over the given fiber nodes and both directions of the diagonal of M (each node forced alone)."""
    X = FIBER[list(nodes)]
    m = np.concatenate([mobility.point_mobility(net, X, d) for d in ((1.0, 0.0), (0.0, 1.0))])
    return float(m.mean()), float(m.min()), float(m.max())


def slip_rows(preset, nets, a):
    """nets: list of (label, size, network); a: the fiber's physical radius (below every r_h)."""
    rows = []
    for label, size, net in nets:
        r_h = hydrodynamic_radius(net, FIBER)
        inv_gamma = 1.0 / slip_coefficient(a, r_h, MU, LAM, ZETA)
        m, mn, mx = node_mobilities(net, preset.fiber_nodes)
        line = mobility.line_mobility(net, FIBER)
        line_s = mobility.line_mobility(net, FIBER, slip=inv_gamma)
        rows.append(
            dict(
                method=label,
                h=size,
                a=a,
                r_h=r_h,
                inv_gamma=inv_gamma,
                node_mobility_ibm=m,
                node_mobility_slip=m + inv_gamma,
                node_min_ibm=mn,
                node_max_ibm=mx,
                target_1_over_D_a=1 / drag.disk_drag(a, MU, LAM, ZETA),
                line_tangential_ibm=line["tangential"],
                line_tangential_slip=line_s["tangential"],
                line_normal_ibm=line["normal"],
                line_normal_slip=line_s["normal"],
            )
        )
    for label in {r["method"] for r in rows}:
        sel = [r for r in rows if r["method"] == label]
        for key in ("node_mobility_ibm", "node_mobility_slip", "line_tangential_ibm", "line_tangential_slip"):
            v = np.array([r[key] for r in sel])
            for r in sel:
                r[key + "_spread"] = float((v.max() - v.min()) / v.mean())
    return rows


def run(preset: str = "coarse") -> dict:
    p = PRESETS[preset]
    rng = np.random.default_rng(20240611)
    res = {"drag": drag_checks(p), "correction": corrections(p)}
    delta = res["correction"][len(res["correction"]) // 2]["delta"]
    rows = []
    fd_nets = []
    for n in p.fd_grids:
        net = fd_network(n)
        rows += radius_rows(net, "fd", 1.0 / n, delta, p.n_positions, rng)
        fd_nets.append(("fd", 1.0 / n, net))
    fem_nets = []
    for order in p.fem_orders:
        for h in p.fem_sizes:
            net = fem_network(h, order)
            rows += radius_rows(net, f"fem{order}", h, delta, p.n_positions, rng)
            if order == 2:
                fem_nets.append(("fem2", h, net))
    res["positions"] = rows
    res["ratios"] = summarize(rows)
    # one fiber radius for both methods: half the smallest hydrodynamic radius (FEM P2, finest mesh),
    # so that FD and FEM with slip should give the same node mobility 1/D(a) + Δ(x)
    a = 0.5 * min(hydrodynamic_radius(net, FIBER) for _, _, net in fd_nets + fem_nets)
    res["slip"] = slip_rows(p, fd_nets, a) + slip_rows(p, fem_nets, a)
    res["paper"] = paper_numbers(__file__)
    return res


def plot(res, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    for method, mk in (("fd", "o"), ("fem2", "s"), ("fem1", "^")):
        sel = [r for r in res["ratios"] if r["method"] == method]
        if sel:
            ax[0].errorbar(
                [r["h"] for r in sel],
                [r["ratio_mean"] for r in sel],
                yerr=[r["ratio_std"] for r in sel],
                fmt=mk + "-",
                capsize=3,
                label=f"{method} (RH_RATIO {RH_RATIO[method]})",
            )
    ax[0].set_xscale("log")
    ax[0].set_xlabel("h")
    ax[0].set_ylabel("r_h / h")
    ax[0].set_title("hydrodynamic radius of a point force (mean ± std over positions)")
    ax[0].legend(fontsize=8)
    for method, c in (("fd", "C0"), ("fem2", "C1")):
        sel = [r for r in res["slip"] if r["method"] == method]
        if not sel:
            continue
        h = [r["h"] for r in sel]
        ax[1].plot(h, [r["node_mobility_ibm"] for r in sel], c + "o--", label=f"{method} plain IBM")
        ax[1].plot(h, [r["node_mobility_slip"] for r in sel], c + "s-", label=f"{method} slip, a = {sel[0]['a']:.3g}")
    ax[1].set_xscale("log")
    ax[1].set_xlabel("h")
    ax[1].set_ylabel("node self-mobility (velocity / point force)")
    ax[1].set_title("Fig 5 fiber nodes, y = 0.1")
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    path = out / "hydrodynamic_radius.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def main(argv=None):
    args = cli(__doc__.splitlines()[0]).parse_args(argv)
    out = output_dir(__file__, args.out, args.preset)
    res = run(args.preset)
    write_csv(out / "drag_check.csv", res["drag"])
    write_csv(out / "domain_correction.csv", res["correction"])
    write_csv(out / "positions.csv", res["positions"])
    write_csv(out / "ratios.csv", res["ratios"])
    write_csv(out / "slip_mobility.csv", res["slip"])
    plot(res, out)
    for key in ("drag", "correction", "ratios", "slip"):
        print(f"-- {key}")
        for r in res[key]:
            print({k: (round(v, 5) if isinstance(v, float) else v) for k, v in r.items()})
    return res


if __name__ == "__main__":
    main()
