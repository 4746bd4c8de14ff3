"""The same scene on finite elements and on finite differences, side by side: `femfib compare`.

Both runs go to their own folder (``OUT/fem``, ``OUT/fd``); :func:`differences` is a table of what
they disagree on (the time series at the saved times, the final velocity on a lattice, the final
myosin peaks, the final fiber positions), written as ``OUT/differences.csv``. Every relative
difference is |FEM − FD| over the FD value's largest magnitude (over the saved times for a series,
over the domain for a field, the FD fiber's length for positions); the ``relative_to`` column says
which. Series that describe the solver rather than the solution (iterations, dt, myosin substeps)
are left out.
"""

from __future__ import annotations

import csv
import dataclasses
import io
from pathlib import Path

import numpy as np

from femfib.io.files import atomic_write
from femfib.model import load_scene
from femfib.scene.checks import SceneError

__all__ = ["compare", "differences", "method_variants"]


#: the note a comparison logs when the scene's FPI is replaced on the FEM side
FPI_ON_FEM = (
    'compare: the FEM run takes coupling = "auto" for the scene\'s "fpi" (FPI diverges on P2 point '
    "loads wherever ρ(M C) ≥ 1; auto keeps FPI where it converges and solves implicitly elsewhere)"
)


def method_variants(scene, log=None) -> dict:
    """{"fem": scene, "fd": scene}: the scene with each method (named <name>-fem, <name>-fd), for a
    rectangle with a network; a scene asking for FPI gets coupling = "auto" on the FEM side (logged)."""
    if not scene.domain.is_rectangle:
        raise SceneError(
            f"scene key 'domain.shape': compare needs a rectangle (the finite-difference solver's "
            f"domain), not a {scene.domain.shape}"
        )
    if scene.network is None:
        raise SceneError("scene key 'network': an isolated-fiber scene has no network to discretise two ways")
    out = {
        m: dataclasses.replace(scene, name=f"{scene.name}-{m}", solver=dataclasses.replace(scene.solver, method=m))
        for m in ("fem", "fd")
    }
    if scene.solver.coupling == "fpi":
        fem = out["fem"]
        out["fem"] = dataclasses.replace(fem, solver=dataclasses.replace(fem.solver, coupling="auto"))
        if log is not None:
            log(f"femfib: {FPI_ON_FEM}")
    return out


#: series of the solver's own working, not of the solution: no FEM-vs-FD difference to speak of
SOLVER_COLUMNS = ("time", "iterations", "dt", "myosin_substeps")
#: myosin_outflow below this fraction of the total myosin in both runs is left out of the table
OUTFLOW_NEGLIGIBLE = 1e-9


def differences(fem, fd) -> list[dict]:
    """Rows (quantity, fem, fd, abs_diff, rel_diff, relative_to): each series' worst difference over
    the common saved times, the final velocity on a 21 × 21 lattice, peaks, fiber positions; rel_diff
    is abs_diff over the FD value's largest magnitude (named in relative_to)."""
    rows = []
    sf, sd = fem.series, fd.series
    n = min(len(sf["time"]), len(sd["time"]))
    for k in sd:
        if k in SOLVER_COLUMNS or k not in sf:
            continue
        a, b = sf[k][:n], sd[k][:n]
        ok = np.isfinite(a) & np.isfinite(b)
        if not ok.any():
            continue
        if (
            k == "myosin_outflow"
            and max(np.abs(a[ok]).max(), np.abs(b[ok]).max())
            <= OUTFLOW_NEGLIGIBLE * np.abs(sd.get("total_myosin", np.ones(1))).max()
        ):
            continue  # nothing left the domain in either run: round-off, not a difference to report
        diff = np.abs(a[ok] - b[ok])
        i = int(np.argmax(diff))
        rows.append(
            {
                "quantity": f"{k} (worst saved time, t = {sd['time'][:n][ok][i]:g})",
                "fem": a[ok][i],
                "fd": b[ok][i],
                "abs_diff": diff[i],
                "rel_diff": diff[i] / max(np.abs(b[ok]).max(), 1e-300),
                "relative_to": f"max |FD {k}| over the saved times",
            }
        )
    d = fd.scene.domain
    (x0, y0), (w, h) = d.origin, d.size
    g = np.linspace(0.02, 0.98, 21)
    P = np.array([[x0 + w * x, y0 + h * y] for x in g for y in g])
    uf, ud = fem.velocity(P), fd.velocity(P)
    err = np.linalg.norm(uf - ud, axis=1)
    fd_max = float(np.linalg.norm(ud, axis=1).max())
    rows.append(
        {
            "quantity": "final velocity on a 21x21 lattice (max |u_fem - u_fd| over the lattice)",
            "fem": float(np.linalg.norm(uf, axis=1).max()),
            "fd": fd_max,
            "abs_diff": float(err.max()),
            "rel_diff": float(err.max() / max(fd_max, 1e-300)),
            "relative_to": "max |u_fd| over the lattice",
        }
    )
    from femfib.tools.sweep import headline

    hf, hd = headline(fem), headline(fd)
    for k in hd:
        if k in hf and k not in ("t_final",) and np.isfinite(hd[k]) and np.isfinite(hf[k]):
            rows.append(
                {
                    "quantity": k if k.startswith("final") else f"final {k}",
                    "fem": hf[k],
                    "fd": hd[k],
                    "abs_diff": abs(hf[k] - hd[k]),
                    "rel_diff": abs(hf[k] - hd[k]) / max(abs(hd[k]), 1e-300),
                    "relative_to": f"|FD {k}|",
                }
            )
    for name, X in fd.fibers.items():
        if name in fem.fibers and fem.fibers[name].shape[1:] == X.shape[1:]:
            dist = np.linalg.norm(fem.fibers[name][-1] - X[-1], axis=1)
            length = float(np.linalg.norm(np.diff(X[-1], axis=0), axis=1).sum())
            rows.append(
                {
                    "quantity": f"final position of fiber '{name}' (max node distance)",
                    "fem": np.nan,
                    "fd": np.nan,
                    "abs_diff": float(dist.max()),
                    "rel_diff": float(dist.max() / max(length, 1e-300)),
                    "relative_to": f"the FD fiber '{name}''s length",
                }
            )
    return rows


def table_text(rows: list[dict]) -> str:
    """The table as text; the relative column is |fem − fd| over the FD value's largest magnitude. A
    row without FEM and FD values of its own (a fiber's position: only its distance) leaves them blank."""
    w = max(len(r["quantity"]) for r in rows)
    lines = [f"{'quantity':{w}s}  {'fem':>11s}  {'fd':>11s}  {'|fem - fd|':>11s}  {'relative*':>9s}"]
    num = lambda v, spec: format(v, spec) if np.isfinite(v) else " " * int(spec.split(".")[0])  # no value: blank
    for r in rows:
        lines.append(
            f"{r['quantity']:{w}s}  {num(r['fem'], '11.5g')}  {num(r['fd'], '11.5g')}  "
            f"{num(r['abs_diff'], '11.3g')}  {num(r['rel_diff'], '9.2e')}".rstrip()
        )
    lines.append(
        "* |fem - fd| / max |fd|: over the saved times for a series, over the domain for a field, the FD "
        "fiber's length for positions (differences.csv: relative_to)"
    )
    return "\n".join(lines)


def compare(scene, out, progress: bool | None = False, log=None, overwrite: bool = False, verbose: bool = False):
    """Run `scene` with method = "fem" and "fd" into OUT/fem and OUT/fd; write OUT/differences.csv and
    OUT/compare.png; returns (rows, png path). `log` and `verbose` as :func:`femfib.simulate`'s."""
    from femfib.io.run import simulate

    scene = load_scene(scene)
    out = Path(out)
    runs = {
        m: simulate(
            s, out=out / m, progress=progress, log=log, overwrite=overwrite, keep_checkpoint=False, verbose=verbose
        )
        for m, s in method_variants(scene, log).items()
    }
    rows = differences(runs["fem"], runs["fd"])
    buf = io.StringIO()
    wr = csv.DictWriter(buf, fieldnames=["quantity", "fem", "fd", "abs_diff", "rel_diff", "relative_to"])
    wr.writeheader()
    wr.writerows(rows)
    atomic_write(out / "differences.csv", buf.getvalue().encode())
    from femfib.tools.plots import compare_figure

    png = compare_figure(out / "fem", out / "fd", out / "compare.png")
    return rows, png
