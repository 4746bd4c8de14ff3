"""Ablation of a stress fiber adhered along its length: the recoil's profile along the fiber against
the cut's position and the adhesion's strength.

A contractile fiber (K_E = 1, F_s = 0.2, ξ = 0.035, v0 = 15; tension F_s at rest length) lies
straight across a passive network (FD, unit square, μ = 0.6, λ = 0.4) at y = 0.5, from x = 0.1 to
0.9. It is adhered at every node (``adhesion.nodes = "all"``: a node's bond pulls with
k (X − Z)/Δq) or, for comparison, only at its ends (k = 100, the paper's focal adhesions). It
settles, and at t_cut is cut (the segment after a node, with ``remove`` more nodes so that the gap
is resolved), in the middle or a quarter of the way along. The recoil is each node's displacement
along the fiber since the cut, against its distance from the cut.

What theory says (femfib.reference.remodelling.free_end_bond_force): once the network has come to
rest, a piece adhered along its length is displaced by u_j = u_0 rʲ at the j-th node from the cut,
r = 1 + a/2 − √(a + a²/4), a = k/K_E, the new end by u_0 = F_s Δq/(k + K_E (1 − r)); the decay
length along the fiber is ℓ = Δq/ln(1/r) (≈ Δq √(K_E/k) for k ≪ K_E). The recoil decays with
distance from the cut, exponentially, and does not depend on where the cut is while the pieces are
longer than ℓ. Adhered at its ends only, a piece retracts uniformly (the isolated fiber's
telescopic profile): the recoil falls linearly from the cut to the piece's adhered end. And with a
rupture force below the free end's load F_0 (``adhesion.rupture_force``) the front peels the piece.

Notes. (1) The paper's law divides the bond by Δq, so a given k holds a node more firmly on a finer
fiber: at fixed k the decay length ℓ is a fixed number of nodes, i.e. ∝ Δq. A study that refines
the fiber must scale k with Δq² to keep ℓ in length. (2) The recoil profile is a node-scale
pattern: the network must resolve the node spacing (grid spacing h < Δq). On a grid coarser than
the nodes (h = 0.05 against Δq = 0.04 tried here) the spread forces of neighbouring nodes cancel
and the pieces come to rest at another shape (the end's recoil 0.0045 instead of 0.0049 at
k = K_E, alternating signs far from the cut); from h = 0.031 on the resting chain's is reached.

Measured (``output/<preset>/``): ``profiles.csv`` (the recoil of every node at profile_times after
the cut, with the resting recoil at the last), ``summary.csv`` and ``summary.md`` (per case the
end's recoil and the fitted decay length at the end of the run against theory, the bonds left),
``profiles.png``.

    OMP_NUM_THREADS=1 .venv/bin/python -m studies.adhered_ablation.adhered_ablation --preset paper
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np

import femfib
from femfib.reference.remodelling import (
    along_length_springs,
    chain_equilibrium,
    free_end_bond_force,
    quasi_static_peel,
)
from studies.common import cli, draw_figures, output_dir, paper_numbers, pyplot, write_csv

FIBER = dict(KE=1.0, Fs=0.2, xi=0.035, v0=15.0)
NETWORK = dict(mu=0.6, lam=0.4)
START, END, Y = 0.1, 0.9, 0.5


@dataclass(frozen=True)
class Preset:
    grid: int = 64  # h = 0.0156 < Δq = 0.02: finer than the node spacing (module docstring)
    n_points: int = 41
    strengths: tuple = (0.1, 0.3, 1.0, 3.0)  # adhesion k along the length (K_E = 1)
    cuts: tuple = (0.5, 0.25)  # where the cut falls, as a fraction of the fiber
    remove: int = 1  # nodes taken out with the cut: a gap of remove + 1 segments
    peel_k: float = 1.0  # the rupture case: this k, rupture force 0.9 × the free end's load F_0
    passive_ends: int = 8  # the rupture case: segments without myosin at either end
    t_cut: float = 10.0  # the fiber's ends settle first (their bonds bear its tension too)
    after: float = 15.0  # run time after the cut: the pieces come to rest through the network
    dt: float = 1e-3  # the first step; the steps are error-controlled (time.adaptive)
    tol: float = 1e-5
    save_every: float = 0.25
    profile_times: tuple = (0.25, 1.0, 3.0, 15.0)  # after the cut


PRESETS = {
    "paper": Preset(),
    "coarse": Preset(
        grid=32,
        n_points=21,
        strengths=(0.1, 1.0),
        cuts=(0.5,),
        t_cut=3.0,
        after=8.0,
        passive_ends=4,
        tol=1e-4,
        save_every=1.0,
        profile_times=(1.0, 8.0),
    ),
}


def cut_node(p: Preset, where: float) -> int:
    """The node the cut falls after."""
    return int(round(where * (p.n_points - 1))) - 1 - p.remove // 2


def stall_forces(p: Preset, passive_ends: int = 0) -> list[float]:
    """F_s of each segment: the fiber's, but 0 on `passive_ends` segments at either end."""
    m = p.n_points - 1
    return [0.0 if (s < passive_ends or s >= m - passive_ends) else FIBER["Fs"] for s in range(m)]


def scene(p: Preset, where: float, adhesion: dict, passive_ends: int = 0, name: str = "adhered-ablation") -> dict:
    """The fiber across the passive network, cut at `where` (a fraction of its length) at t_cut;
    `passive_ends` segments at either end without myosin (F_s = 0)."""
    return {
        "name": name,
        "network": NETWORK,
        "fiber": [
            {
                "name": "f",
                "points": [[START, Y], [END, Y]],
                "n_points": p.n_points,
                "adhesion": adhesion,
                **FIBER,
                "Fs": stall_forces(p, passive_ends) if passive_ends else FIBER["Fs"],
            }
        ],
        "event": [{"time": p.t_cut, "ablate": {"fiber": "f", "after_node": cut_node(p, where), "remove": p.remove}}],
        "time": {"dt": p.dt, "end": p.t_cut + p.after, "save_every": p.save_every, "adaptive": {"tol": p.tol}},
        "solver": {"method": "fd", "grid": p.grid, "coupling": "implicit", "stiff_forces": "implicit"},
    }


def theory(p: Preset, k: float) -> dict:
    """The closed form of the resting recoil of a semi-infinite piece adhered along its length
    (module docstring): the end's recoil u_0, the decay length ℓ, the free end's load F_0, r."""
    dq = (END - START) / (p.n_points - 1)
    F0, r = free_end_bond_force(FIBER["Fs"], FIBER["KE"], k)
    return {"end_recoil": F0 * dq / k, "decay_length": dq / np.log(1.0 / r), "free_end_load": F0, "ratio": r}


def resting_recoil(p: Preset, where: float, adhesion: dict, passive_ends: int = 0) -> dict:
    """The recoil at rest of this very fiber (its finite pieces, the nodes the cut removes), from the
    straight chain's equilibria before and after the cut (femfib.reference.remodelling), node by
    node and positive away from the cut; for breaking bonds, after the quasi-static peeling. Returns
    {node: recoil} and the bonds left (None for bonds that do not break)."""
    n = p.n_points
    m = n - 1
    dq = np.full(m, (END - START) / m)
    KE, Fs = np.full(m, FIBER["KE"]), np.array(stall_forces(p, passive_ends))
    a = cut_node(p, where)
    b = a + 1 + p.remove
    if adhesion["nodes"] == "ends":
        kappa = np.zeros(n)
        kappa[[0, -1]] = adhesion["k"]
    else:
        kappa = along_length_springs(dq, adhesion["k"])
    bonds_left = None
    before_bonds = after_bonds = np.ones(n, dtype=bool)
    if adhesion.get("rupture_force") is not None:
        before_bonds, after_bonds, _, _ = quasi_static_peel(
            KE, Fs, dq, adhesion["k"], adhesion["rupture_force"], a, p.remove
        )
        bonds_left = int(after_bonds[: a + 1].sum() + after_bonds[b:].sum())
    joined = np.ones(m, dtype=bool)
    u_before = chain_equilibrium(KE, Fs, dq, kappa * before_bonds, joined)
    joined[a:b] = False
    kept = np.ones(n, dtype=bool)
    kept[a + 1 : b] = False
    u_after = chain_equilibrium(KE, Fs, dq, kappa * after_bonds * kept, joined)
    recoil = {j: float(u_after[j] - u_before[j]) * (1.0 if j >= b else -1.0) for j in np.flatnonzero(kept)}
    for piece in (np.arange(a + 1), np.arange(b, n)):  # a piece whose bonds all broke floats: no resting place
        if not (kappa * after_bonds)[piece].any():
            recoil.update({int(j): float("nan") for j in piece})
    return {"recoil": recoil, "bonds_left": bonds_left}


def recoil(run, p: Preset, where: float) -> list[dict]:
    """Each node's displacement along the fiber since the cut (towards its own piece's interior),
    against its distance from the cut, at the saved frames after the cut."""
    a = cut_node(p, where)
    b = a + 1 + p.remove
    frames, times = run.fibers, run.fiber_times
    before = frames["f"][-1]  # the last frame before the cut
    rows = []
    for piece, nodes, sign in (("f.0", np.arange(a + 1), -1.0), ("f.1", np.arange(b, p.n_points), 1.0)):
        if piece not in frames:
            continue
        X0 = before[nodes]
        cut_x = before[a, 0] if piece == "f.0" else before[b, 0]
        for t, X in zip(times[piece], frames[piece]):
            du = sign * (X[:, 0] - X0[:, 0])  # along the fiber, positive away from the cut
            for j, (x0, u) in enumerate(zip(X0[:, 0], du)):
                rows.append(
                    {
                        "piece": piece,
                        "node": int(nodes[j]),
                        "time_after_cut": float(t - p.t_cut),
                        "distance": float(abs(x0 - cut_x)),
                        "recoil": float(u),
                    }
                )
    return rows


def fitted_decay_length(
    rows: list[dict], t_after: float, piece: str = "f.1", key: str = "recoil", floor: float = 1e-2
) -> float:
    """ℓ from a log-linear fit of the recoil against distance at the last frame, over the nodes from
    the cut up to the first whose recoil falls below `floor` × the end's (the piece's far end, whose
    own bonds relax after the cut, stays out); NaN with fewer than three such nodes."""
    last = max(r["time_after_cut"] for r in rows if r["piece"] == piece and r["time_after_cut"] <= t_after + 1e-9)
    pts = sorted((r["distance"], r[key]) for r in rows if r["piece"] == piece and r["time_after_cut"] == last)
    d, u = np.array(pts).T
    below = np.flatnonzero(u <= floor * u[0])
    stop = below[0] if len(below) else len(u)
    if stop < 3:
        return float("nan")
    slope = np.polyfit(d[:stop], np.log(u[:stop]), 1)[0]
    return float(-1.0 / slope)


def cases(p: Preset):
    """(label, k, cut position, adhesion table, passive end segments) of every run. The rupture
    case's fiber has no myosin on its last p.passive_ends segments at either end, so that its own
    ends load their bonds less than a cut does (0.72 F_0 for a step in F_s deep inside an adhered
    chain at k = K_E; the free end's F_0): its bonds hold until the cut, and peel from it."""
    out = [(f"along, k = {k:g}, cut at {w:g}", k, w, {"k": k, "nodes": "all"}, 0) for k in p.strengths for w in p.cuts]
    out.append((f"ends only, cut at {p.cuts[0]:g}", 0.0, p.cuts[0], {"k": 100.0, "nodes": "ends"}, 0))
    F0 = theory(p, p.peel_k)["free_end_load"]
    peel = {"k": p.peel_k, "nodes": "all", "rupture_force": 0.9 * F0}
    label = f"along, k = {p.peel_k:g}, rupture at 0.9 F_0, cut at {p.cuts[0]:g}"
    out.append((label, p.peel_k, p.cuts[0], peel, p.passive_ends))
    return out


def run(preset: str = "coarse", out=None) -> dict:
    p = PRESETS[preset]
    summary_rows, profiles = [], []
    for label, k, where, adhesion, passive in cases(p):
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", femfib.UnresolvedCutWarning)
            r = femfib.simulate(scene(p, where, adhesion, passive), progress=False)
        rows = recoil(r, p, where)
        for row in rows:
            row["case"] = label
        profiles += rows
        rest = resting_recoil(p, where, adhesion, passive)
        final = [x for x in rows if abs(x["time_after_cut"] - p.after) < 1e-9]
        for x in final:
            x["recoil_at_rest"] = rest["recoil"][x["node"]]
        end = min((x for x in final if x["piece"] == "f.1"), key=lambda x: x["distance"])
        worst = max((abs(x["recoil"] - x["recoil_at_rest"]) for x in final), default=float("nan"))
        s = {
            "case": label,
            "k": k,
            "cut_at": where,
            "status": r.status,
            "end_recoil": end["recoil"],
            "end_recoil_at_rest": end["recoil_at_rest"],
            "profile_max_error_over_end_recoil": worst / abs(end["recoil_at_rest"]),
            "decay_length": fitted_decay_length(rows, p.after),
            "decay_length_at_rest": fitted_decay_length(final, p.after, key="recoil_at_rest"),
            "seconds": time.perf_counter() - t0,
        }
        if k > 0 and "rupture_force" not in adhesion:
            th = theory(p, k)
            s.update(end_recoil_semi_infinite=th["end_recoil"], decay_length_semi_infinite=th["decay_length"])
        if "bonds:f.1" in r.series:
            s["bonds_left"] = float(r.series["bonds:f.0"][-1] + r.series["bonds:f.1"][-1])
            s["bonds_left_quasi_static"] = rest["bonds_left"]
            s["bonds_before_cut"] = float(r.series["bonds:f"][np.isfinite(r.series["bonds:f"])][-1])
        summary_rows.append(s)
    res = {"paper": paper_numbers(__file__), "femfib-fd": {"preset": p, "summary": summary_rows, "profiles": profiles}}
    outdir = output_dir(__file__, out, preset)
    write(res, outdir)
    return res


def summary(res) -> str:
    rows = res["femfib-fd"]["summary"]
    nan = float("nan")
    lines = [
        "| case | end recoil | at rest | semi-infinite | profile error / end | decay length | at rest | "
        "semi-infinite | bonds left | quasi-static |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in rows:
        lines.append(
            f"| {s['case']} | {s['end_recoil']:.5f} | {s['end_recoil_at_rest']:.5f} | "
            f"{s.get('end_recoil_semi_infinite', nan):.5f} | {s['profile_max_error_over_end_recoil']:.2e} | "
            f"{s['decay_length']:.4f} | {s['decay_length_at_rest']:.4f} | {s.get('decay_length_semi_infinite', nan):.4f} | "
            f"{s.get('bonds_left', '')} | {s.get('bonds_left_quasi_static', '')} |"
        )
    return "\n".join(lines)


def write(res, outdir):
    r = res["femfib-fd"]
    p = r["preset"]
    write_csv(outdir / "summary.csv", r["summary"])
    (outdir / "summary.md").write_text(summary(res) + "\n")
    at = [x for x in r["profiles"] if any(abs(x["time_after_cut"] - t) < 1e-9 for t in p.profile_times)]
    write_csv(outdir / "profiles.csv", at)  # the profiles at profile_times (every frame is in the results)
    draw_figures(_figure, outdir, r, p)


def _figure(outdir, r, p: Preset):
    plt = pyplot()

    cases_ = [s["case"] for s in r["summary"]]
    fig, axes = plt.subplots(1, 3, figsize=(17, 4.6))
    last = p.after
    for i, case in enumerate(cases_):
        rows = [x for x in r["profiles"] if x["case"] == case and x["piece"] == "f.1"]
        at = [x for x in rows if abs(x["time_after_cut"] - last) < 1e-9]
        d = np.array([x["distance"] for x in at])
        u = np.array([x["recoil"] for x in at])
        style = "--" if "ends" in case else (":" if "rupture" in case else "-")
        axes[0].plot(d, u, style, color=f"C{i}", marker=".", label=case)
        pos = u > 0
        axes[1].semilogy(d[pos], u[pos], style, color=f"C{i}", marker=".", label=case)
    for s in r["summary"]:
        if "decay_length_theory" in s:
            th = theory(p, s["k"])
            d = np.linspace(0, 0.4, 50)
            axes[1].semilogy(d, th["end_recoil"] * np.exp(-d / th["decay_length"]), "k-", lw=0.5)
    axes[0].set_title(f"recoil {last:g} after the cut (the piece on the right)")
    axes[1].set_title("the same, log scale; thin lines: the closed form u₀ e^(−d/ℓ)")
    for ax in axes[:2]:
        ax.set_xlabel("distance from the cut")
        ax.set_ylabel("recoil (displacement since the cut)")
    axes[1].set_ylim(1e-6, None)
    axes[0].legend(fontsize=7)
    case = cases_[0]
    rows = [x for x in r["profiles"] if x["case"] == case and x["piece"] == "f.1"]
    for t in p.profile_times:
        at = [x for x in rows if abs(x["time_after_cut"] - t) < 0.5 * p.save_every]
        if at:
            axes[2].plot([x["distance"] for x in at], [x["recoil"] for x in at], marker=".", label=f"t − t_cut = {t:g}")
    axes[2].set_title(f"{case}: the recoil spreading in time")
    axes[2].set_xlabel("distance from the cut")
    axes[2].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(outdir / "profiles.png", dpi=100)
    plt.close(fig)


def main(argv=None):
    args = cli(__doc__.splitlines()[0], presets=tuple(PRESETS)).parse_args(argv)
    if args.method != "fd":
        raise SystemExit("this study runs on the finite-difference network (--method fd)")
    res = run(args.preset, args.out)
    print(summary(res))


if __name__ == "__main__":
    main()
