"""Benchmark: P0 against limited P1-DG bound myosin on FEM — accuracy per second.

Three measurements (each wall time beside the other order's, measured in the same run):

``fig2``   the Fig 2 spot's flow (centred spot of width 0.1, λ = 2μ/3, μ = 0.06 and 0.6): max |u|
           against the P2 flow of the exact spot on a mesh of 0.0071 (its load integrated from the
           exact field), per mesh size and order, with the wall time of build + projection + solve.
``fig3b``  the Fig 3b (top) spot before its collapse: max m at t = 1 against wall time to t = 1,
           from the refinement runs of studies/fig3b_steady_myosin/collapse.py (its
           output/collapse/refinement.json), against the 1D radial model's converged peak there is
           no 2D reference: the error is taken against the finest P1-DG run.
``chart``  the work–precision chart: the fig2 and fig3b errors against wall time, and the adaptive
           flagship's τ_L and final length (bench_flagship rows fem-uniform / fem-uniform-p1 at the
           r_h of FD 256², studies/bench_myosin_order/output/flagship_p1.json) against FD 256².

    OMP_NUM_THREADS=1 python -m studies.bench_myosin_order [fig2] [chart]
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parent / "bench_myosin_order" / "output"
COLLAPSE = Path(__file__).resolve().parent / "fig3b_steady_myosin" / "output" / "collapse" / "refinement.json"
FD256 = {"tau_L": 3.164, "final_length": 0.30750}  # README: the adaptive FD 256² flagship


def spot_scene(mu: float, h: float, order: int) -> dict:
    spot = [{"gaussian": {"center": [0.5, 0.5], "width": 0.1}}]
    return {
        "name": "fig2-spot",
        "network": {"mu": mu, "lam": 2 * mu / 3},
        "myosin": {"alpha": 0.0, "beta": 0.0, "d0": 0.0, "bound": spot},
        "time": {"dt": 1e-3, "end": 1e-3},
        "solver": {"method": "fem", "mesh_size": h, "order": 2, "myosin_order": order},
    }


def spot_flow_max_speed(mu: float, h: float, order: int) -> tuple[float, float]:
    """(max |u| of the spot's flow, wall time of build + initial myosin + solve)."""
    import femfib
    from femfib.model import build_model

    t = time.perf_counter()
    model = build_model(femfib.load_scene(spot_scene(mu, h, order)))
    m, _ = model.transport.initial()
    u = model.network.solve(model.network.myosin_load(m))
    return model.network.max_speed(u), time.perf_counter() - t


def exact_spot_max_speed(mu: float, h: float = 0.0071) -> float:
    """max |u| of the P2 flow of the exact spot on a fine mesh (load from the exact field)."""
    import skfem
    from skfem import LinearForm, asm
    from skfem.helpers import div

    import femfib
    from femfib.model import build_model

    net = build_model(femfib.load_scene(spot_scene(mu, h, 0))).network

    @LinearForm
    def load(v, w):
        return -np.exp(-((w.x[0] - 0.5) ** 2 + (w.x[1] - 0.5) ** 2) / 0.1**2) * div(v)

    return net.max_speed(net.solve(asm(load, skfem.Basis(net.mesh, net.basis.elem, intorder=8))))


def fig2(meshes=(0.08, 0.05, 0.035, 0.025)) -> list[dict]:
    rows = []
    for mu in (0.06, 0.6):
        ref = exact_spot_max_speed(mu)
        for h in meshes:
            for order in (0, 1):
                speed, wall = spot_flow_max_speed(mu, h, order)
                rows.append(dict(mu=mu, mesh=h, order=order, max_speed=speed, error=abs(speed / ref - 1), wall=wall))
                print(json.dumps(rows[-1]), flush=True)
    return rows


def fig3b_rows() -> list[dict]:
    if not COLLAPSE.exists():
        return []
    runs = [r for r in json.loads(COLLAPSE.read_text()) if r["method"] == "fem" and "1.0" in r["at"]]
    ref = min((r for r in runs if r["order"] == 1), key=lambda r: r["resolution"])
    peak_ref = ref["at"]["1.0"][0]
    return [
        dict(
            order=r["order"],
            mesh=r["resolution"],
            peak=r["at"]["1.0"][0],
            error=abs(r["at"]["1.0"][0] / peak_ref - 1),
            wall=r["at"]["1.0"][2],
            reference=r is ref,
        )
        for r in runs
    ]


def chart(fig2_rows, fig3b, flagship):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    style = {0: ("tab:blue", "o", "P0"), 1: ("tab:red", "s", "limited P1-DG")}
    ax = axes[0]
    for mu in sorted({r["mu"] for r in fig2_rows}):
        for order, (c, mk, name) in style.items():
            rr = sorted((r for r in fig2_rows if r["mu"] == mu and r["order"] == order), key=lambda r: r["wall"])
            ax.loglog(
                [r["wall"] for r in rr],
                [r["error"] for r in rr],
                marker=mk,
                color=c,
                ls="-" if mu == 0.06 else "--",
                label=f"{name}, μ = {mu}",
            )
    ax.set(
        xlabel="wall time (s): build + projection + solve", ylabel="relative error of max |u|", title="Fig 2 spot: flow"
    )
    ax.legend(fontsize=8)
    ax = axes[1]
    for order, (c, mk, name) in style.items():
        rr = sorted((r for r in fig3b if r["order"] == order and not r["reference"]), key=lambda r: r["wall"])
        ax.loglog([r["wall"] for r in rr], [r["error"] for r in rr], marker=mk, color=c, label=name)
        for r in rr:
            ax.annotate(f"{r['mesh']:g}", (r["wall"], r["error"]), fontsize=7)
    ax.set(
        xlabel="wall time to t = 1 (s)",
        ylabel="relative error of max m at t = 1 (vs finest P1-DG)",
        title="Fig 3b spot before its collapse",
    )
    ax.legend(fontsize=8)
    ax = axes[2]
    for r in flagship:
        order = r.get("myosin_order", 0)
        c, mk, name = style[order]
        for key, mark in (("tau_L", mk), ("final_length", "x")):
            err = abs(r[key] / FD256[key] - 1)
            ax.loglog(
                [r["total_wall"]],
                [max(err, 1e-5)],
                marker=mark,
                color=c,
                ls="",
                label=f"{name}: {'τ_L' if key == 'tau_L' else 'final length'}",
            )
    ax.set(
        xlabel="wall time of the whole flagship (s)",
        ylabel="relative difference to FD 256²",
        title="adaptive flagship, FEM at the r_h of 256²",
    )
    handles, labels = ax.get_legend_handles_labels()
    uniq = dict(zip(labels, handles))
    ax.legend(uniq.values(), uniq.keys(), fontsize=8)
    fig.tight_layout()
    OUT.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT / "work_precision.png", dpi=130)
    print(f"wrote {OUT / 'work_precision.png'}")


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    OUT.mkdir(parents=True, exist_ok=True)
    if "fig2" in argv:
        (OUT / "fig2.json").write_text(json.dumps(fig2(), indent=1))
    if "chart" in argv:
        fig2_rows = json.loads((OUT / "fig2.json").read_text()) if (OUT / "fig2.json").exists() else []
        fl = OUT / "flagship_p1.json"
        flagship = json.loads(fl.read_text()) if fl.exists() else []
        rows = fig3b_rows()
        (OUT / "fig3b.json").write_text(json.dumps(rows, indent=1))
        chart(fig2_rows, rows, flagship)


if __name__ == "__main__":
    main()
