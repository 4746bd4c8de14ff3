"""Does the cut resolve? The early retraction of a cut piece against the grid and the mesh.

The flagship's left fiber (Figs 7/8: 64 nodes from (0.1, 0.125) to (0.1, 0.875), ends adhered,
K_E = 0.25, ξ = 0.035, F_s = 0.05) alone in a passive network, cut after node 31 at t = 0.5
(implicit coupling and forces, adaptive step). A cut removes one segment, so the two new free ends
start Δq = 0.75/63 = 0.0119 apart and pull in opposite directions. Their point forces reach the
network through the discretisation's kernel (the 4-point delta, 4 h wide on FD) or element (P2 on
FEM); where that is wider than the gap the two pulls overlap and largely cancel, and the pieces
hardly move until the gap has opened to about the kernel's width. The retraction just after a cut
is therefore a resolution question, separate from the hydrodynamic radius r_h (the self-mobility of
one node, which the FEM runs match to a grid's: mesh size 1.05 h_FD / 0.19).

Printed and written (output/<preset>/retraction.csv, retraction.png): the retraction
L(t_cut) − L(t) at three times after the cut for FD grids and FEM meshes (P2 with r_h of a grid,
uniform; and graded to a fine size near the fiber), with the kernel width over the gap — for the
paper's one-segment cut and for a wider one (``ablate.remove``: nodes taken out with the cut),
whose gap the coarser discretisations resolve too.

    OMP_NUM_THREADS=1 .venv/bin/python -m studies.cut_resolution.cut_resolution --preset paper
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np

import femfib
from femfib.fibers.slip import RH_RATIO
from studies.common import cli, output_dir, write_csv

FIBER = dict(KE=0.25, KB=0.001, xi=0.035, Fs=0.05, v0=15.0)
NETWORK = dict(mu=0.6, lam=0.4)
LENGTH = 0.75


@dataclass(frozen=True)
class Preset:
    n_points: int = 64
    t_cut: float = 0.5
    end: float = 3.0
    fd_grids: tuple = (64, 128, 192, 256)
    fem_rh_of_grids: tuple = (128, 256)  # FEM P2, uniform mesh with the r_h of these FD grids
    fem_graded: tuple = ((0.043, 0.0102),)  # FEM P2 (mesh_size, fiber_mesh_size)
    removes: tuple = (0, 3)  # nodes taken out with the cut: 0 the paper's cut, 3 a gap of 4 segments
    tol: float = 5e-5

    @property
    def gap(self) -> float:
        """The paper's cut: one segment."""
        return LENGTH / (self.n_points - 1)

    def times(self):
        return tuple(self.t_cut + f * (self.end - self.t_cut) for f in (0.2, 0.6, 1.0))


PRESETS = {
    "paper": Preset(),
    # 16 nodes (gap 0.05): grid 16 (kernel 5 gaps wide) against grid 48 (1.7 gaps) and FEM at its r_h
    "coarse": Preset(
        n_points=16, t_cut=0.2, end=1.2, fd_grids=(16, 48), fem_rh_of_grids=(48,), fem_graded=(), removes=(0, 2)
    ),
}


def scene(p: Preset, solver: dict, remove: int = 0) -> dict:
    a, b, e = 0.125, 0.875, 0.1
    fiber = {
        "name": "left",
        "points": [[e, a], [e, b]],
        "n_points": p.n_points,
        "adhesion": {"k": 100.0, "nodes": "ends"},
        **FIBER,
    }
    return {
        "name": "cut-resolution",
        "network": NETWORK,
        "fiber": [fiber],
        "event": [{"time": p.t_cut, "ablate": {"fiber": "left", "after_node": p.n_points // 2 - 1, "remove": remove}}],
        "time": {"dt": 1e-3, "end": p.end, "save_every": 0.05, "adaptive": {"tol": p.tol}},
        "solver": {**solver, "coupling": "implicit", "stiff_forces": "implicit"},
    }


def configurations(p: Preset, graded: bool = True) -> list[tuple[str, dict, float, float]]:
    """(label, solver, r_h, kernel width) of every run (``graded``: with the FEM meshes graded to a
    fine size near the fiber); the kernel width is 4 h on FD, the mesh size near the fiber on FEM."""
    out = [(f"FD {g}²", {"method": "fd", "grid": g}, RH_RATIO["fd"] / g, 4.0 / g) for g in p.fd_grids]
    for g in p.fem_rh_of_grids:
        h = RH_RATIO["fd"] / g / RH_RATIO["fem2"]
        out.append((f"FEM P2, r_h of {g}²", {"method": "fem", "mesh_size": h}, RH_RATIO["fem2"] * h, h))
    for h, hf in p.fem_graded if graded else ():
        out.append(
            (
                f"FEM P2, {hf:g} near the fiber",
                {"method": "fem", "mesh_size": h, "fiber_mesh_size": hf},
                RH_RATIO["fem2"] * hf,
                hf,
            )
        )
    return out


def run(preset: str = "coarse") -> dict:
    p = PRESETS[preset]
    rows, curves = [], {}
    # the graded meshes (already thinner than the one-segment gap) only for the paper's cut
    for remove, (label, solver, r_h, width) in ((k, c) for k in p.removes for c in configurations(p, graded=k == 0)):
        gap = (remove + 1) * p.gap
        t0 = time.perf_counter()
        with warnings.catch_warnings():  # the unresolved cuts are the point here
            warnings.simplefilter("ignore", femfib.UnresolvedCutWarning)
            r = femfib.simulate(scene(p, solver, remove), progress=False)
        wall = time.perf_counter() - t0
        t = np.asarray(r.series["time"], float)
        L = np.asarray(r.series["length:left.0"], float)
        ok = np.isfinite(L)
        L0 = float(L[ok][0])
        row = {
            "run": label,
            "remove": remove,
            "gap": gap,
            "status": r.status,
            "r_h": r_h,
            "kernel_width": width,
            "kernel_over_gap": width / gap,
            "length_at_cut": L0,
            "seconds": wall,
        }
        for x in p.times():
            row[f"retraction_t{x:g}"] = L0 - float(np.interp(x, t[ok], L[ok]))
        rows.append(row)
        curves[(remove, label)] = (t[ok], L[ok])
    return {"preset": p, "rows": rows, "curves": curves}


def summary(res) -> str:
    p = res["preset"]
    times = p.times()
    lines = [
        f"one segment Δq = {p.gap:.4f}",
        "| run | nodes removed | gap | r_h | kernel / gap | "
        + " | ".join(f"retraction at t = {x:g}" for x in times)
        + " |",
        "|---|---|---|---|---|" + "---|" * len(times),
    ]
    for r in res["rows"]:
        lines.append(
            f"| {r['run']} | {r['remove']} | {r['gap']:.4f} | {r['r_h']:.4f} | {r['kernel_over_gap']:.2f} | "
            + " | ".join(f"{r[f'retraction_t{x:g}']:.5f}" for x in times)
            + " |"
        )
    return "\n".join(lines)


def write(res, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    write_csv(out / "retraction.csv", res["rows"])
    p = res["preset"]
    fig, axes = plt.subplots(1, len(p.removes), figsize=(6.5 * len(p.removes), 4), squeeze=False)
    for ax, remove in zip(axes[0], p.removes):
        for i, ((_, label), (t, L)) in enumerate(kv for kv in res["curves"].items() if kv[0][0] == remove):
            ax.plot(t, L, "--" if label.startswith("FEM") else "-", color=f"C{i}", label=label)
        ax.set_xlabel("t")
        ax.set_ylabel("cut piece's length")
        ax.set_title(f"cut at t = {p.t_cut:g}, {remove} node(s) removed: gap {(remove + 1) * p.gap:.4f}", fontsize=9)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "retraction.png", dpi=110)
    plt.close(fig)


def main(argv=None):
    args = cli(__doc__.splitlines()[0], presets=tuple(PRESETS)).parse_args(argv)
    res = run(args.preset)
    out = output_dir(__file__, args.out, args.preset)
    write(res, out)
    print(summary(res))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
