"""Where each coupling fails: stability maps over (ξ/μ, dt) and (K_B, dt), and the myosin CFL limit.

Map A — the Fig 5 fiber (from (0.125, 0.1) to (0.875, 0.1), K_E = 2, F_s = 0.5, v0 = 15, passive
network μ = 0.6, λ = 0.4) for ξ/μ and dt on a grid, with each coupling:
    explicit   fiber velocity lagged one step, one solve per step
    fpi        the paper's fixed-point iteration (its tol = 1e-5 on the change of Xⁿ⁺¹)
    implicit   femfib's Newton iteration with a stored mobility (coupling = "implicit")
and, for the stiff forces, explicit (the paper's) or femfib's linearised backward Euler.
Map B — the bent, nearly inextensible fiber of Fig 6 (K_E = 100, length 0.6) for K_B and dt.

Each cell is classified as
    fpi-diverged   the fixed-point iteration did not converge (CouplingError)
    unstable       the run blew up (non-finite values, a node left the domain, the CFL check of
                   the myosin transport, or lengths off by more than 50 %)
    ran            finished, but L(T) (map A) or the fiber's sag (map B) is more than 1 % off a
                   reference with the smallest dt and implicit coupling
    accurate       finished and within 1 % of that reference.
The paper's operating points (ξ = 0.018 and 0.035 at dt = 1e-3; Fig 6 at dt = 5e-5) are marked.

Map C — the CFL limit of the bound-myosin transport, measured against the predicted
``stable_dt`` (FD CTU: dt · max over cells of max(x-outflow/hx, y-outflow/hy) ≤ 1, the paper's
max(|u|, |v|) dt/h ≤ 1 for a uniform or rotating flow; FEM DG-P0: dt ≤ |K| / Σ outflow; P1-DG: 0.3×
that), by two criteria (column ``criterion``):
    bounded    a smooth bump under a solid-body rotation stays bounded by its initial maximum
               and ≥ 0 over 400 steps (P1-DG, which has no limiter: its L2 norm does not grow);
    positive   one step maps every m ≥ 0 to m ≥ 0 (the image of every cell's indicator ≥ 0),
               for the rotation, a contracting flow (the network's response to a myosin spot)
               and the reverse, diverging flow.
``stable_dt`` is the positivity bound: the transports subcycle a longer step with it.

    python -m studies.stability_maps.stability_maps --preset paper [--maps C]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import femfib
from femfib.stepping.stepper import SimulationError
from studies.common import cli, output_dir, write_csv


@dataclass(frozen=True)
class Preset:
    grid: int = 64
    n_points: int = 40
    end_A: float = 0.3
    xi_over_mu: tuple = (0.0, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0)
    dts_A: tuple = (1e-4, 3e-4, 1e-3, 3e-3, 1e-2)
    end_B: float = 0.2
    KBs: tuple = (0.005, 0.02, 0.08)
    dts_B: tuple = (2e-5, 5e-5, 2e-4, 1e-3, 4e-3)
    mu_B: float = 0.19


PRESETS = {
    "coarse": Preset(
        grid=24,
        n_points=16,
        end_A=0.05,
        xi_over_mu=(0.0, 1.0),
        dts_A=(1e-3, 1e-2),
        end_B=0.02,
        KBs=(0.02,),
        dts_B=(1e-4, 2e-3),
    ),
    "paper": Preset(),
}
MU, LAM = 0.6, 0.4
SCHEMES = (("explicit", "explicit"), ("fpi", "explicit"), ("implicit", "explicit"), ("implicit", "implicit"))


def _fig5_scene(p: Preset, xi: float, dt: float, coupling: str, stiff: str, end: float) -> dict:
    return {
        "name": "map-A",
        "network": {"mu": MU, "lam": LAM},
        "fiber": [
            {
                "name": "f",
                "points": [[0.125, 0.1], [0.875, 0.1]],
                "n_points": p.n_points,
                "KE": 2.0,
                "xi": xi,
                "Fs": 0.5,
                "v0": 15.0,
            }
        ],
        "time": {"dt": dt, "end": end, "save_every": end},
        "solver": {"method": "fd", "grid": p.grid, "coupling": coupling, "stiff_forces": stiff},
    }


def bent_points():
    """The Fig 4c/6 initial shape (authors' fiber_IC.m case 6), from the Fig 4 study."""
    from studies.fig4_isolated_fiber.fig4_isolated_fiber import bent_shape

    return np.asarray(bent_shape(), dtype=float)


def _fig6_scene(p: Preset, KB: float, dt: float, coupling: str, stiff: str, end: float) -> dict:
    pts = bent_points()
    return {
        "name": "map-B",
        "network": {"mu": p.mu_B, "lam": 2 * p.mu_B / 3},
        "fiber": [
            {"name": "b", "points": [list(map(float, q)) for q in pts], "n_points": p.n_points, "KE": 100.0, "KB": KB}
        ],
        "time": {"dt": dt, "end": end, "save_every": end},
        "solver": {"method": "fd", "grid": p.grid, "coupling": coupling, "stiff_forces": stiff},
    }


def _outcome(scene: dict, measure):
    try:
        run = femfib.simulate(scene, progress=False)
    except SimulationError as e:
        return ("fpi-diverged" if "fixed-point" in str(e) else "unstable"), np.nan, float(np.nan)
    value = measure(run)
    return "ran", value, float(run.series["iterations"][1:].mean()) if len(run.series["iterations"]) > 1 else 0.0


def _classify(rows, ref_value, key):
    for r in rows:
        if r["outcome"] == "ran":
            err = abs(r[key] - ref_value) / abs(ref_value)
            r["relative_error"] = err
            r["outcome"] = "accurate" if err < 0.01 else ("unstable" if err > 0.5 else "ran")
        else:
            r["relative_error"] = np.nan
    return rows


def map_A(p: Preset):
    length = lambda run: float(run.series["length:f"][-1])
    rows = []
    for ratio in p.xi_over_mu:
        xi = ratio * MU
        ref = _outcome(_fig5_scene(p, xi, min(p.dts_A), "implicit", "implicit", p.end_A), length)[1]
        cells = []
        for dt in p.dts_A:
            for coupling, stiff in SCHEMES:
                out, L, it = _outcome(_fig5_scene(p, xi, dt, coupling, stiff, p.end_A), length)
                cells.append(
                    {
                        "map": "A",
                        "xi_over_mu": ratio,
                        "xi": xi,
                        "dt": dt,
                        "coupling": coupling,
                        "stiff_forces": stiff,
                        "outcome": out,
                        "length": L,
                        "solves_per_step": it,
                    }
                )
        rows += _classify(cells, ref, "length")
    return rows


def _sag(run):
    X = run.fibers["b"][-1]
    return float(X[:, 1].max() - X[:, 1].min())


def map_B(p: Preset):
    rows = []
    for KB in p.KBs:
        ref = _outcome(_fig6_scene(p, KB, min(p.dts_B), "implicit", "implicit", p.end_B), _sag)[1]
        cells = []
        for dt in p.dts_B:
            for coupling, stiff in (("explicit", "explicit"), ("implicit", "implicit")):
                out, sag, it = _outcome(_fig6_scene(p, KB, dt, coupling, stiff, p.end_B), _sag)
                cells.append(
                    {
                        "map": "B",
                        "KB": KB,
                        "dt": dt,
                        "coupling": coupling,
                        "stiff_forces": stiff,
                        "outcome": out,
                        "sag": sag,
                        "solves_per_step": it,
                    }
                )
        rows += _classify(cells, ref, "sag")
    return rows


def map_C(p: Preset):
    """Measured vs predicted CFL limit of the explicit bound-myosin step, FD CTU and FEM DG-P0."""
    from femfib.network.fd import StaggeredGrid
    from femfib.network.fd_myosin import FDMyosin
    from femfib.scene import Myosin, Network, Spot

    rows = []
    # a solid-body rotation about the centre keeps the bump inside, so growth is seen, not advected out
    g = StaggeredGrid((0, 0), (1, 1), p.grid)
    tr = FDMyosin(g, Myosin(alpha=0, beta=0, d0=0))
    xc, yc = np.meshgrid(*g.cell_centres(), indexing="ij")
    bump = Spot(center=(0.5, 0.3), width=0.08)
    m0 = bump(xc, yc)
    xu, yu = np.meshgrid(*g.u_faces(), indexing="ij")
    xv, yv = np.meshgrid(*g.v_faces(), indexing="ij")
    for omega in (1.0, 3.0):
        w = g.join(-omega * (yu - 0.5), omega * (xv - 0.5))
        predicted = tr.stable_dt(w)
        measured = _largest_stable(lambda dt: _bounded(lambda m, dt: tr.advect(m, w, dt), m0, dt), predicted)
        rows.append(
            {
                "map": "C",
                "method": "fd-ctu",
                "rotation_rate": omega,
                "predicted_dt": predicted,
                "measured_dt": measured,
                "measured_over_predicted": measured / predicted,
            }
        )
    try:
        from femfib.geometry.mesh import build_mesh
        from femfib.network.fem import FEMNetwork
        from femfib.network.fem_myosin import FEMMyosin
        from femfib.scene import Domain

        mesh = build_mesh(Domain(), 2.0 / p.grid).to_skfem()
        net = FEMNetwork(mesh, Network(MU, LAM, 1.0), order=2)
        fm = FEMMyosin(mesh, Myosin(alpha=0, beta=0, d0=0), net, dg_order=0)
        m0f = fm.project_bound(lambda x, y: bump(x, y))
        nodes = net.nodes
        for omega in (1.0, 3.0):
            u = np.zeros(net.n_dofs)
            u[net.component_dofs[:, 0]] = -omega * (nodes[:, 1] - 0.5)
            u[net.component_dofs[:, 1]] = omega * (nodes[:, 0] - 0.5)
            predicted = fm.stable_dt(u)
            measured = _largest_stable(lambda dt: _bounded(lambda m, dt: fm.advect(m, u, dt), m0f, dt), predicted)
            rows.append(
                {
                    "map": "C",
                    "method": "fem-dg-p0",
                    "rotation_rate": omega,
                    "predicted_dt": predicted,
                    "measured_dt": measured,
                    "measured_over_predicted": measured / predicted,
                }
            )
            # P1-DG: no limiter, so the criterion is that its L2 norm does not grow
            f1 = FEMMyosin(mesh, Myosin(alpha=0, beta=0, d0=0), net, dg_order=1)
            m1 = f1.project_bound(lambda x, y: bump(x, y))
            predicted = f1.stable_dt(u)
            l2 = lambda m: float(np.sqrt(m @ (f1.Mm @ m)))
            measured = _largest_stable(lambda dt: _l2_bounded(lambda m, dt: f1.advect(m, u, dt), m1, dt, l2), predicted)
            rows.append(
                {
                    "map": "C",
                    "method": "fem-dg-p1",
                    "criterion": "bounded",
                    "rotation_rate": omega,
                    "predicted_dt": predicted,
                    "measured_dt": measured,
                    "measured_over_predicted": measured / predicted,
                }
            )
    except Exception as e:  # the FEM part needs gmsh; report rather than lose map C
        rows.append({"map": "C", "method": "fem-dg-p0", "error": repr(e)})
    for r in rows:
        r.setdefault("criterion", "bounded")
    return rows + map_C_positivity(p)


def map_C_positivity(p: Preset):
    """The largest dt for which one explicit step keeps every m ≥ 0 non-negative, measured by
    probing, against stable_dt: FD CTU (and the paper's max(|u|, |v|) dt/h bound) and FEM DG-P0."""
    from femfib.network.fd import FDNetwork, StaggeredGrid
    from femfib.network.fd_myosin import FDMyosin
    from femfib.scene import Myosin, Network, Spot

    rows = []
    g = StaggeredGrid((0, 0), (1, 1), p.grid)
    tr = FDMyosin(g, Myosin(alpha=0, beta=0, d0=0))
    xc, yc = np.meshgrid(*g.cell_centres(), indexing="ij")
    xu, yu = np.meshgrid(*g.u_faces(), indexing="ij")
    xv, yv = np.meshgrid(*g.v_faces(), indexing="ij")
    net = FDNetwork(g, Network(MU, LAM, 1.0))
    contraction = net.solve(net.myosin_load(Spot(center=(0.45, 0.55), width=0.15)(xc, yc)))
    flows = {"rotation": g.join(-(yu - 0.5), xv - 0.5), "contraction": contraction, "divergence": -contraction}
    # the CTU update of a cell reads only its 3×3 neighbourhood: indicators of every third cell in
    # each direction have disjoint images, so 9 probes give every entry of the update matrix
    probes = [
        ((np.arange(g.Nx)[:, None] % 3 == a) & (np.arange(g.Ny)[None, :] % 3 == c)).astype(float)
        for a in range(3)
        for c in range(3)
    ]
    fd_positive = lambda w, dt: min(tr.advect(e, w, dt).min() for e in probes) >= -1e-13
    for name, w in flows.items():
        u, v = g.split(w)
        paper = 1.0 / max(np.abs(u).max() / g.hx, np.abs(v).max() / g.hy)
        predicted = tr.stable_dt(w)
        measured = _largest_stable(lambda dt: fd_positive(w, dt), predicted)
        rows.append(
            {
                "map": "C",
                "method": "fd-ctu",
                "criterion": "positive",
                "flow": name,
                "predicted_dt": predicted,
                "measured_dt": measured,
                "measured_over_predicted": measured / predicted,
                "paper_bound_dt": paper,
                "paper_bound_positive": bool(fd_positive(w, paper)),
            }
        )
    try:
        from femfib.geometry.mesh import build_mesh
        from femfib.network.fem import FEMNetwork
        from femfib.network.fem_myosin import FEMMyosin
        from femfib.scene import Domain

        mesh = build_mesh(Domain(), 2.0 / p.grid).to_skfem()
        fnet = FEMNetwork(mesh, Network(MU, LAM, 1.0), order=2)
        fm = FEMMyosin(mesh, Myosin(alpha=0, beta=0, d0=0), fnet, dg_order=0)
        cen = mesh.p[:, mesh.t].mean(axis=1)
        contraction = fnet.solve(fnet.myosin_load(Spot(center=(0.45, 0.55), width=0.15)(cen[0], cen[1])))
        nodes = fnet.nodes
        rot = np.zeros(fnet.n_dofs)
        rot[fnet.component_dofs[:, 0]] = -(nodes[:, 1] - 0.5)
        rot[fnet.component_dofs[:, 1]] = nodes[:, 0] - 0.5
        eye = np.eye(fm.n_m)
        for name, u in {"rotation": rot, "contraction": contraction, "divergence": -contraction}.items():
            positive = lambda dt: min(fm.advect(eye[k], u, dt).min() for k in range(fm.n_m)) >= -1e-13
            predicted = fm.stable_dt(u)
            measured = _largest_stable(positive, predicted)
            rows.append(
                {
                    "map": "C",
                    "method": "fem-dg-p0",
                    "criterion": "positive",
                    "flow": name,
                    "predicted_dt": predicted,
                    "measured_dt": measured,
                    "measured_over_predicted": measured / predicted,
                }
            )
    except Exception as e:
        rows.append({"map": "C", "method": "fem-dg-p0", "criterion": "positive", "error": repr(e)})
    return rows


def _l2_bounded(step, m0, dt, norm, steps=400):
    """True if `steps` explicit steps keep norm(m) ≤ norm(m0) (+ 1e-9)."""
    m = m0.copy()
    top = norm(m0)
    for _ in range(steps):
        m = step(m, dt)
        if not np.isfinite(m).all() or norm(m) > 2 * top:
            return False
    return bool(norm(m) <= top * (1 + 1e-9))


def _bounded(step, m0, dt, steps=400):
    """True if `steps` explicit steps keep the bump bounded by its initial maximum (+ 1e-9)."""
    m = m0.copy()
    top = np.abs(m0).max()
    for _ in range(steps):
        m = step(m, dt)
        if not np.isfinite(m).all() or np.abs(m).max() > 2 * top:
            return False
    return bool(np.abs(m).max() <= top * (1 + 1e-9) and m.min() >= -1e-9 * top)


def _largest_stable(stable, guess, lo_factor=0.25, hi_factor=4.0, iters=14):
    lo, hi = guess * lo_factor, guess * hi_factor
    if not stable(lo):
        return np.nan
    if stable(hi):
        return np.inf
    for _ in range(iters):
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


COLORS = {"accurate": "tab:green", "ran": "gold", "fpi-diverged": "tab:purple", "unstable": "tab:red"}


def _plot(outdir, rows_A, rows_B, p: Preset):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(SCHEMES) + 2, figsize=(4.2 * (len(SCHEMES) + 2), 4))
    for ax, (coupling, stiff) in zip(axes, SCHEMES):
        for r in rows_A:
            if r["coupling"] == coupling and r["stiff_forces"] == stiff:
                x = max(r["xi_over_mu"], 0.003)
                ax.scatter(x, r["dt"], c=COLORS[r["outcome"]], s=120, marker="s")
        for xi in (0.018, 0.035):
            ax.scatter(xi / MU, 1e-3, marker="*", c="k", s=120, zorder=5)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("ξ/μ (0 drawn at 0.003)")
        ax.set_ylabel("dt")
        ax.set_title(f"Fig 5 fiber: {coupling} coupling,\n{stiff} stiff forces", fontsize=9)
    for ax, (coupling, stiff) in zip(axes[len(SCHEMES) :], (("explicit", "explicit"), ("implicit", "implicit"))):
        for r in rows_B:
            if r["coupling"] == coupling and r["stiff_forces"] == stiff:
                ax.scatter(r["KB"], r["dt"], c=COLORS[r["outcome"]], s=120, marker="s")
        ax.scatter(0.02, 5e-5, marker="*", c="k", s=120, zorder=5)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("K_B")
        ax.set_ylabel("dt")
        ax.set_title(f"Fig 6 bent fiber: {coupling} coupling,\n{stiff} stiff forces", fontsize=9)
    handles = [plt.Line2D([], [], marker="s", ls="", color=c, label=k) for k, c in COLORS.items()]
    handles.append(plt.Line2D([], [], marker="*", ls="", color="k", label="paper's operating point"))
    fig.legend(handles=handles, loc="lower center", ncol=5)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(outdir / "stability_maps.png", dpi=100)
    plt.close(fig)


def run(preset: str = "coarse", method: str = "fd", out=None, maps: str = "ABC") -> dict:
    """Run the maps named in ``maps`` (a map left out keeps its CSV; the figure needs A and B)."""
    p = PRESETS[preset]
    outdir = output_dir(__file__, out, preset)
    rows_A = map_A(p) if "A" in maps else []
    rows_B = map_B(p) if "B" in maps else []
    rows_C = map_C(p) if "C" in maps else []
    for name, rows in (("map_A_fig5.csv", rows_A), ("map_B_fig6.csv", rows_B), ("map_C_cfl.csv", rows_C)):
        write_csv(outdir / name, rows)
    if rows_A and rows_B:
        try:
            _plot(outdir, rows_A, rows_B, p)
        except Exception as e:
            print(f"(plot failed: {e})")
    return {"paper": {"fpi_xi_max": 0.018, "fig6_dt": 5e-5}, "femfib-fd": {"A": rows_A, "B": rows_B, "C": rows_C}}


def main(argv=None):
    ap = cli(__doc__.splitlines()[0])
    ap.add_argument("--maps", default="ABC", help="which maps to run, e.g. C (default ABC)")
    args = ap.parse_args(argv)
    res = run(args.preset, args.method, args.out, args.maps)["femfib-fd"]
    for key in args.maps:
        for r in res[key]:
            print({k: (f"{v:.3g}" if isinstance(v, float) else v) for k, v in r.items()})


if __name__ == "__main__":
    main()
