"""Speed against accuracy of the network solve: FD staggered grid vs FEM P1/P2 (centred spot).

Scene: unit square, bound myosin m = exp(−|x − (0.5, 0.5)|²/0.1²), λ = 2μ/3, ζ = 1, μ = 0.06 and
0.6, no fibers. FD: m at the cell centres (as ``FDMyosin.initial``). FEM: m is the L2 projection
``FEMMyosin.project_bound`` onto the bound-myosin space of the transport that runs with it:
P0 ("DG-P0", the default transport) or P1-DG ("DG-P1").

Error (against the reference, on a common 50 × 50 lattice x_i = 0.01 + 0.98 i/49 inside the square,
sampled with each solver's own ``sample``):

    L2 error   = ‖u_h − u_ref‖ / ‖u_ref‖ over the lattice (root mean square ratio),
    max error  = |max_speed(u_h) − max|u_ref|| / max|u_ref|, max_speed at the solver's own unknowns
                 (FD: velocity faces, FEM: Lagrange nodes), the reference's at its P2 nodes.

Reference: FEM P2 with P1-DG myosin on a gmsh mesh of size 1/128 (≈ 150k unknowns). Why: it
converges at third order in the velocity (the largest cases here are ~10⁻⁵ off it) while FD
converges at second order. Check (``--check-reference``, slow): FD 512² (525k unknowns) is
3.0e-5 (μ = 0.06) and 2.1e-5 (μ = 0.6) off the reference in L2 and < 1e-5 in max speed, consistent
with FD's own second-order error (8.6e-5 at 256²), so the reference is good to ~1e-5.

Timings (time.perf_counter, median of ``--repeats``):
    setup   assemble + factor + one solve (FDNetwork/FEMNetwork construction, myosin_load, solve);
            meshing (gmsh) and building the myosin transport (its matrices and the initial m) are
            reported separately (mesh_ms, transport_ms) and excluded;
    step    one time step of the loop: myosin step (FD: CTU + Crank–Nicolson; FEM: DG upwind
            (P0 forward Euler or P1-DG SSP-RK2) + Crank–Nicolson), myosin_load, one solve;
            dt = 1e-3, α = β = 1, d0 = 0.001, first call (factoring the CN matrix) excluded.

    OMP_NUM_THREADS=1 python -m studies.bench_speed_accuracy [--repeats 11] [--quick] [--check-reference]

writes studies/bench_speed_accuracy/output/speed_accuracy.{csv,png} and prints a markdown table.

Result (2 shared cores; step timings carry ±2–5× noise from other load, the setup ones less):
at 1% both FD 32² (setup ~30 ms, step 0.6–1.2 ms) and FEM P2/DG-P1 h = 1/16 (~100 ms, 1.2–6 ms)
qualify; FD is cheapest to set up, per step they are comparable. FEM with the default P0
bound myosin is first order (P2/DG-P0 needs h = 1/32, ~7.5 ms per step, and never beats FD).
Below 1% FEM P2/DG-P1 wins: 0.1% at h = 1/32 (step ~10 ms) vs FD 128² (24–41 ms); 1e-4 at
h = 1/64 (~50 ms, setup ~2.2 s) vs FD 256² (~120 ms, setup 3.3–4 s).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")

OUT = Path(__file__).resolve().parent / "bench_speed_accuracy" / "output"
CENTER, WIDTH = (0.5, 0.5), 0.1
DT = 1e-3
FD_GRIDS = (32, 64, 128, 256)
FEM_SIZES = (1 / 8, 1 / 16, 1 / 32, 1 / 64)
MUS = (0.06, 0.6)
REF_SIZE = 1 / 128


def lattice(n: int = 50, margin: float = 0.01) -> np.ndarray:
    """n × n points inside the unit square (the common sample points)."""
    s = np.linspace(margin, 1.0 - margin, n)
    X, Y = np.meshgrid(s, s, indexing="ij")
    return np.column_stack([X.ravel(), Y.ravel()])


def network(mu: float):
    from femfib.scene import Network

    return Network(mu=mu, lam=2.0 * mu / 3.0, zeta=1.0)


def myosin():
    from femfib.scene import Myosin, Spot

    spot = Spot(center=CENTER, width=WIDTH)
    return Myosin(alpha=1.0, beta=1.0, d0=0.001, bound=(spot,), free=(spot,))


_MESHES: dict[float, object] = {}


def square_mesh(h: float):
    """skfem mesh of the unit square (gmsh, size h), cached per process; (mesh, meshing seconds)."""
    from femfib.geometry.mesh import build_mesh
    from femfib.scene import Domain

    if h not in _MESHES:
        t = time.perf_counter()
        m = build_mesh(Domain(shape="rectangle", origin=(0.0, 0.0), size=(1.0, 1.0)), h).to_skfem()
        _MESHES[h] = (m, time.perf_counter() - t)
    return _MESHES[h]


class FDCase:
    label = "FD"

    def __init__(self, N: int, mu: float):
        from femfib.network.fd import FDNetwork, StaggeredGrid
        from femfib.network.fd_myosin import FDMyosin

        self.N, self.mu = N, mu
        t = time.perf_counter()
        self.grid = StaggeredGrid((0.0, 0.0), (1.0, 1.0), N)
        self.net = FDNetwork(self.grid, network(mu))
        t_net = time.perf_counter() - t
        t = time.perf_counter()
        self.transport = FDMyosin(self.grid, myosin())
        self.m, self.b = self.transport.initial()
        self.transport_s = time.perf_counter() - t
        t = time.perf_counter()
        self.u = self.net.solve(self.net.myosin_load(self.m))
        self.setup_s = t_net + time.perf_counter() - t
        self.mesh_s = 0.0
        self.n_dofs = self.net.n_dofs
        self.name = "FD"
        self.resolution = f"{N}²"

    def step(self):
        m, b = self.transport.step(self.m, self.b, self.u, DT)
        return self.net.solve(self.net.myosin_load(m))


class FEMCase:
    def __init__(self, h: float, mu: float, order: int = 2, dg_order: int = 0):
        from femfib.network.fem import FEMNetwork
        from femfib.network.fem_myosin import FEMMyosin

        self.h, self.mu, self.order, self.dg_order = h, mu, order, dg_order
        mesh, self.mesh_s = square_mesh(h)
        t = time.perf_counter()
        self.net = FEMNetwork(mesh, network(mu), order=order)
        t_net = time.perf_counter() - t
        t = time.perf_counter()
        self.transport = FEMMyosin(mesh, myosin(), self.net, dg_order=dg_order)
        self.m, self.b = self.transport.initial()
        self.transport_s = time.perf_counter() - t
        t = time.perf_counter()
        self.u = self.net.solve(self.net.myosin_load(self.m))
        self.setup_s = t_net + time.perf_counter() - t
        self.n_dofs = self.net.n_dofs
        self.name = f"FEM P{order}/DG-P{dg_order}"
        self.resolution = f"h = 1/{round(1 / h)}"

    def step(self):
        m, b = self.transport.step(self.m, self.b, self.u, DT)
        return self.net.solve(self.net.myosin_load(m))


def fd_flow(N: int, mu: float):
    """(FDNetwork, u) for the centred spot on the unit square at N²."""
    c = FDCase(N, mu)
    return c.net, c.u


def fem_flow(h: float, mu: float, order: int = 2, dg_order: int = 0):
    """(FEMNetwork, u) for the centred spot on the unit square at mesh size h."""
    c = FEMCase(h, mu, order, dg_order)
    return c.net, c.u


def rel_l2(a: np.ndarray, b: np.ndarray) -> float:
    """‖a − b‖ / ‖b‖ over sample points (arrays (n, 2))."""
    return float(np.sqrt(((a - b) ** 2).sum() / (b**2).sum()))


def median_time(fn, repeats: int) -> float:
    fn()  # warm-up: factors the Crank–Nicolson matrix, touches caches
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts))


def reference(mu: float, h: float = REF_SIZE):
    """(velocity on the lattice, max speed at its P2 nodes (spacing h/2), (net, u)) of FEM P2 / DG-P1 at h."""
    net, u = fem_flow(h, mu, order=2, dg_order=1)
    return net.sample(u, lattice()), net.max_speed(u), (net, u)


def measure(case, ref_samples, ref_max, repeats: int) -> dict:
    X = lattice()
    s = case.net.sample(case.u, X)
    # setup time: rebuild (median over repeats, mesh excluded)
    cls = type(case)
    args = (case.N, case.mu) if isinstance(case, FDCase) else (case.h, case.mu, case.order, case.dg_order)
    setup = [case.setup_s] + [cls(*args).setup_s for _ in range(max(0, min(repeats, 3) - 1))]
    return dict(
        method=case.name,
        resolution=case.resolution,
        mu=case.mu,
        n_dofs=case.n_dofs,
        l2_error=rel_l2(s, ref_samples),
        max_speed_error=abs(case.net.max_speed(case.u) - ref_max) / ref_max,
        setup_ms=1e3 * float(np.median(setup)),
        step_ms=1e3 * median_time(case.step, repeats),
        mesh_ms=1e3 * case.mesh_s,
        transport_ms=1e3 * case.transport_s,
    )


def run(repeats: int = 5, quick: bool = False, check_reference: bool = False):
    rows = []
    refs = {}
    for mu in MUS:
        t = time.perf_counter()
        ref_s, ref_max, (rnet, ru) = reference(mu, 1 / 64 if quick else REF_SIZE)
        refs[mu] = (ref_s, ref_max)
        print(
            f"# reference μ = {mu}: FEM P2/DG-P1 h = 1/{round(1 / (1 / 64 if quick else REF_SIZE))}, "
            f"{rnet.n_dofs} unknowns, max speed {ref_max:.6g} ({time.perf_counter() - t:.1f} s)",
            flush=True,
        )
        if check_reference:
            fnet, fu = fd_flow(512, mu)
            print(
                f"#   FD 512² vs reference: L2 {rel_l2(fnet.sample(fu, lattice()), ref_s):.2e}, "
                f"max speed {abs(fnet.max_speed(fu) - ref_max) / ref_max:.2e}",
                flush=True,
            )
            del fnet, fu
        del rnet, ru
        grids = FD_GRIDS[:3] if quick else FD_GRIDS
        sizes = FEM_SIZES[:3] if quick else FEM_SIZES
        cases = [lambda N=N: FDCase(N, mu) for N in grids]
        for order, dg in ((1, 0), (2, 0), (2, 1)):
            cases += [lambda h=h, o=order, d=dg: FEMCase(h, mu, o, d) for h in sizes]
        for make in cases:
            c = make()
            r = measure(c, ref_s, ref_max, repeats)
            rows.append(r)
            print(
                f"  {r['method']:16s} {r['resolution']:9s} μ={mu}: L2 {r['l2_error']:.2e} "
                f"max {r['max_speed_error']:.2e} setup {r['setup_ms']:.1f} ms step {r['step_ms']:.2f} ms",
                flush=True,
            )
            del c
    return rows


def markdown(rows) -> str:
    head = (
        "| μ | method | resolution | unknowns | L2 error | max-speed error | setup (ms) | step (ms) |\n"
        "|---|---|---|---:|---:|---:|---:|---:|"
    )
    lines = [head]
    for r in rows:
        lines.append(
            f"| {r['mu']} | {r['method']} | {r['resolution']} | {r['n_dofs']} | {r['l2_error']:.2e} | "
            f"{r['max_speed_error']:.2e} | {r['setup_ms']:.1f} | {r['step_ms']:.2f} |"
        )
    return "\n".join(lines)


def cheapest_below(rows, tol=0.01):
    """Per (μ, method): the cheapest case with L2 error and max-speed error both below tol."""
    out = {}
    for r in rows:
        if r["l2_error"] < tol and r["max_speed_error"] < tol:
            k = (r["mu"], r["method"])
            if k not in out or r["step_ms"] < out[k]["step_ms"]:
                out[k] = r
    return out


def plot(rows, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(10, 8), sharey="row")
    methods = sorted({r["method"] for r in rows}, key=lambda s: (not s.startswith("FD"), s))
    styles = dict(zip(methods, ["ks-", "bo-", "r^-", "gv-", "m*-"]))
    for j, mu in enumerate(MUS):
        for i, (key, lab) in enumerate(
            (("setup_ms", "assemble + factor + one solve (ms)"), ("step_ms", "one step: myosin + solve (ms)"))
        ):
            ax = axes[i, j]
            for meth in methods:
                rr = [r for r in rows if r["method"] == meth and r["mu"] == mu]
                if rr:
                    ax.loglog([r[key] for r in rr], [r["l2_error"] for r in rr], styles[meth], label=meth)
            ax.axhline(0.01, color="0.6", ls="--", lw=0.8)
            ax.set_xlabel(lab)
            ax.set_title(f"μ = {mu}, λ = 2μ/3")
            if j == 0:
                ax.set_ylabel("relative L2 error of u (lattice)")
            ax.grid(True, which="both", alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    tmp.replace(path)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=11)
    ap.add_argument("--quick", action="store_true", help="coarser reference and no finest level (smoke run)")
    ap.add_argument("--check-reference", action="store_true", help="also solve FD 512² and compare")
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    rows = run(a.repeats, a.quick, a.check_reference)
    out = Path(a.out) if a.out else OUT
    out.mkdir(parents=True, exist_ok=True)
    from studies.common import write_csv

    write_csv(out / "speed_accuracy.csv", rows)
    plot(rows, out / "speed_accuracy.png")
    print()
    print(markdown(rows))
    for tol in (1e-2, 1e-3, 1e-4):
        print(f"\ncheapest case per method with L2 and max-speed errors both below {tol:g}:")
        best = cheapest_below(rows, tol)
        for mu in MUS:
            for (m_, meth), r in sorted(best.items()):
                if m_ == mu:
                    print(
                        f"- μ = {mu}: {meth} at {r['resolution']}: L2 {r['l2_error']:.1e}, "
                        f"setup {r['setup_ms']:.1f} ms, step {r['step_ms']:.2f} ms"
                    )
    print(f"\nwrote {out / 'speed_accuracy.csv'} and {out / 'speed_accuracy.png'}")
    return rows


if __name__ == "__main__":
    main()
