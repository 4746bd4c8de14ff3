"""A fit's report: fit.toml, its summary text and its figure."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from femfib.io.files import atomic_write
from femfib.tools.fit import FitResult, naive_model

__all__ = ["write_fit"]


# ----------------------------------------------------------------------------- output


def write_fit(result: FitResult, out) -> Path:
    """fit.toml, fit.csv (data, best fit, residuals, naive fit) and fit.png in `out`."""
    import tomli_w

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)

    def clean(v):
        if isinstance(v, dict):
            return {k: clean(w) for k, w in v.items() if w is not None}
        if isinstance(v, (list, tuple)):
            return [clean(w) for w in v]
        if isinstance(v, (np.floating, float)):
            return float(v) if math.isfinite(v) else ("nan" if math.isnan(v) else ("inf" if v > 0 else "-inf"))
        if isinstance(v, (np.integer,)):
            return int(v)
        if isinstance(v, np.bool_):
            return bool(v)
        return v

    atomic_write(out / "fit.toml", tomli_w.dumps(clean(result.as_dict())).encode())
    d = result.data
    cols = ["time"]
    rows = [list(d.time)]
    for c, y in d.columns.items():
        m = result.best[c]
        cols += [c, f"fit:{c}", f"residual:{c}"]
        rows += [list(y), list(m), list(m - y)]
        if c in result.naive and "tau" in result.naive[c]:
            cols.append(f"naive:{c}")
            rows.append(list(naive_model(d.time, result.naive[c])))
    import io

    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(cols)
    for r in zip(*rows):
        w.writerow([repr(float(v)) for v in r])
    atomic_write(out / "fit.csv", buf.getvalue().encode())
    try:
        from femfib.tools.plots import fit_figure

        fit_figure(result, out / "fit.png")
    except Exception as e:  # the numbers are written; a picture must not lose them
        import sys

        print(f"femfib fit: (no fit.png: {e})", file=sys.stderr)
    return out / "fit.toml"


def summary_text(result: FitResult) -> str:
    lines = []
    for i, q in enumerate(result.parameters):
        if result.determined[i]:
            lines.append(
                f"{q.name:>10s} = {result.value[i]:.6g} ± {result.stderr[i]:.3g}  "
                f"95 % [{result.ci95[i, 0]:.6g}, {result.ci95[i, 1]:.6g}]  (start {q.start:g})"
            )
        else:
            lines.append(f"{q.name:>10s} = {result.value[i]:.6g}  (not determined by the data; start {q.start:g})")
        if q.name in result.profile:
            a, b = result.profile[q.name]["ci95"]
            lines.append(f"{'':>10s}   profile-likelihood 95 % [{a:.6g}, {b:.6g}]")
    lines.append("singular values of the scaled Jacobian: " + ", ".join(f"{v:.3g}" for v in result.singular_values))
    for c in result.combinations:
        lines.append(
            f"  {'determined' if c['determined'] else 'NOT determined'}: {c['name']} "
            f"(σ = {c['singular_value']:.3g}, relative stderr {c['relative_stderr']:.2g})"
        )
    for c, nv in result.naive.items():
        if "tau" not in nv:
            lines.append(f"naive fit of {c}: {nv.get('error', 'none')}")
            continue
        if nv.get("problem"):
            lines.append(
                f"naive isolated-fiber fit of {c}: the exponential does not fit ({nv['problem']}); "
                "its τ and L∞, and the F_s and ξ they would imply, say nothing of these data"
            )
            continue
        txt = f"naive isolated-fiber fit of {c}: τ = {nv['tau']:.4g}, L∞ = {nv['L_inf']:.4g}"
        if "Fs_over_KE" in nv:
            txt += f", apparent F_s/K_E = {nv['Fs_over_KE']:.4g}, (ξ + F_s/v0)/K_E = τ"
        if "xi" in nv:
            txt += f"; with K_E = {nv['KE']:.4g}: F_s = {nv['Fs']:.4g}, ξ = {nv['xi']:.4g}"
        lines.append(txt)
    lines.append(
        f"residual norm {result.residual_norm:.4g}; {result.forward_runs} forward runs; "
        f"wall time {result.wall_time:.1f} s"
    )
    return "\n".join(lines)
