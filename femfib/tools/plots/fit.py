"""A fit's figure (fit.png): each data column with the network-corrected fit and, for lengths, the
naive isolated-fiber fit (labelled as not fitting where it does not); residuals below; the fitted
values (± stderr) in the title."""

from __future__ import annotations

from pathlib import Path

from femfib.tools.plots.style import pyplot, save_figure, styled

__all__ = ["fit_figure"]


@styled
def fit_figure(result, path, title: str | None = None, truth: dict | None = None) -> Path:
    """A fit (femfib.fit.FitResult): each data column with the network fit and, for lengths, the naive
    isolated-fiber fit; residuals below; the fitted values (± stderr) and the naive ones in the title."""
    from femfib.tools.fit import naive_model

    plt = pyplot()
    cols = list(result.data.columns)
    fig, axes = plt.subplots(
        2, len(cols), figsize=(7.5 * len(cols), 7.0), squeeze=False, gridspec_kw={"height_ratios": [3, 1]}
    )
    t = result.data.time
    for j, c in enumerate(cols):
        ax, axr = axes[0, j], axes[1, j]
        y, m = result.data.columns[c], result.best[c]
        ax.plot(t, y, "o", ms=3, color="0.35", label="data")
        ax.plot(t, m, "-", color="C0", lw=2, label="femfib fit (with the network)")
        axr.plot(t, m - y, "o", ms=2.5, color="C0", label="femfib fit")
        nv = result.naive.get(c, {})
        if "tau" in nv:
            yn = naive_model(t, nv)
            label = (
                "naive isolated fit: does not fit (" + nv["problem"].split(" (")[0].split(";")[0] + ")"
                if nv.get("problem")
                else f"naive isolated fit: τ = {nv['tau']:.3g}"
                + (f", apparent F_s/K_E = {nv['Fs_over_KE']:.3g}" if "Fs_over_KE" in nv else "")
            )
            ax.plot(t, yn, ":" if nv.get("problem") else "--", color="C3", lw=1.5, label=label)
            axr.plot(t, yn - y, "x", ms=3, color="C3", label="naive fit")
        ax.set_ylabel(c)
        ax.legend(fontsize=9)
        ax.grid(alpha=0.3)
        axr.axhline(0, color="k", lw=0.5)
        axr.set_xlabel("time since the cut" if result.t_offset else "time")
        axr.set_ylabel("residual")
        axr.grid(alpha=0.3)
    parts = []
    for i, q in enumerate(result.parameters):
        s = f"{q.name} = {result.value[i]:.4g}"
        s += f" ± {result.stderr[i]:.2g}" if result.determined[i] else " (not determined)"
        if truth and q.name in truth:
            s += f" (true {truth[q.name]:.4g})"
        parts.append(s)
    head = title + "\n" if title else ""
    fig.suptitle(head + "; ".join(parts), fontsize=11)
    fig.tight_layout()
    out = save_figure(fig, Path(path))
    plt.close(fig)
    return out
