"""The time series of a run on separate labelled axes (fiber lengths; speeds; myosin; a free outline's
area and perimeter), the events marked, and each fiber's length and largest curvature.

Lines a reader could not tell apart are not drawn over each other: series equal to within
SAME_LINE of their axis's range (four fibers of a symmetric cell, the largest network speed where
it is a fiber node's) are drawn as one line of interleaved dashes, one dash in each one's colour,
labelled "a = b" (or "a ≈ b"). Fibers keep their colours; the other lines are black, grey and
the flow's cyan. Where the run saved few rows, the rows are marked, so that a straight segment
between two of them is not read as the motion (a transient faster than the saving is not resolved)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from femfib.tools.plots.style import LINE_COLOURS, base_name, colour_list, pyplot, save_figure, styled
from femfib.tools.plots.units import LENGTH, TIME, VELOCITY, label_axes
from femfib.tools.plots.view import RunView

__all__ = ["panel_kinds", "draw_lines", "series_panels", "lengths_and_curvature", "curvature", "SAME_LINE"]

#: two series closer than this fraction of their axis's range at every saved time are one line
SAME_LINE = 3e-3
#: with at most this many saved rows, each is marked
FEW_ROWS = 30
DASH = 7.0  # points: one colour's dash in an interleaved line


def panel_kinds(series: dict) -> list[str]:
    kinds = []
    if any(k.startswith("length:") and np.isfinite(v).any() for k, v in series.items()):
        kinds.append("lengths")
    kinds.append("speeds")
    if "max_bound_myosin" in series:
        kinds.append("myosin")
    if "area" in series and len(series["area"]):
        kinds.append("outline")
    return kinds


def _groups(curves, span: float) -> list[list[int]]:
    """Curves that are one line to the eye: within SAME_LINE × span of each member of a group at
    every row where both are finite (and there is such a row: a fiber up to its cut and the others)."""
    groups: list[list[int]] = []
    ys = [np.asarray(c["y"], float) for c in curves]

    def same(i, j):
        both = np.isfinite(ys[i]) & np.isfinite(ys[j])
        return bool(both.any()) and float(np.max(np.abs(ys[i][both] - ys[j][both]))) <= SAME_LINE * span

    for i in range(len(curves)):
        for g in groups:
            if ys[i].shape == ys[g[0]].shape and all(same(i, j) for j in g):
                g.append(i)
                break
        else:
            groups.append([i])
    return groups


def _equal(a, b) -> bool:
    """Equal to round-off where both have values."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    both = np.isfinite(a) & np.isfinite(b)
    return bool(np.allclose(a[both], b[both], rtol=1e-9, atol=0))


def draw_lines(ax, t, curves, markers: bool | None = None, lw: float = 1.8, legend: bool = True) -> None:
    """Curves (dicts: label, y, colour, style "-" or "--") on `ax`, with a legend; those one line
    to the eye (SAME_LINE) as interleaved dashes, one in each colour, labelled "a = b" (≈ where
    they differ by more than round-off), their legend entry a dash of each colour; each row marked
    when there are few (FEW_ROWS) and `markers` is not False."""
    from matplotlib.legend_handler import HandlerTuple

    t = np.asarray(t, float)
    if not curves or not len(t):
        return
    ys = np.concatenate([np.asarray(c["y"], float) for c in curves])
    ys = ys[np.isfinite(ys)]
    span = float(np.ptp(ys)) if len(ys) else 0.0
    span = span if span > 0 else max(float(np.abs(ys).max()) if len(ys) else 1.0, 1e-300)
    marks = len(t) <= FEW_ROWS if markers is None else markers
    handles, labels = [], []
    groups = _groups(curves, span)
    ys = [np.asarray(c["y"], float) for c in curves]

    def touch(a, b):  # two lines that coincide somewhere (a stretch the eye cannot split)
        both = np.isfinite(ys[a]) & np.isfinite(ys[b])
        return bool(np.any(np.abs(ys[a][both] - ys[b][both]) <= SAME_LINE * span))

    for n, g in enumerate(groups):
        k = len(g)
        # a line drawn before others it meets is wider, so that where they coincide each stays visible
        later = sum(touch(g[0], h[0]) for h in groups[n + 1 :])
        w = lw + 0.8 * min(later, 3)
        if k == 1:
            c = curves[g[0]]
            handles += ax.plot(t, c["y"], c.get("style", "-"), color=c["colour"], lw=w)
            labels.append(c["label"])
        else:
            ref = np.asarray(curves[g[0]]["y"], float)
            same = all(_equal(curves[i]["y"], ref) for i in g)
            # the first one solid underneath (it shows where another has no value: a fiber after its
            # cut), the others' dashes over it, one slot each
            ax.plot(t, curves[g[0]]["y"], "-", color=curves[g[0]]["colour"], lw=w)
            for j, i in enumerate(g[1:], start=1):
                ax.plot(
                    t, curves[i]["y"], color=curves[i]["colour"], lw=w, linestyle=(j * DASH, (DASH, (k - 1) * DASH))
                )
            handles.append(tuple(ax.plot([], [], color=curves[i]["colour"], lw=w)[0] for i in g))
            labels.append((" = " if same else " ≈ ").join(curves[i]["label"] for i in g))
        if marks:
            c = curves[g[0]]
            ax.plot(t, c["y"], ".", color=c["colour"] if k == 1 else "0.3", ms=5)
    if legend:
        ax.legend(handles, labels, handler_map={tuple: HandlerTuple(ndivide=None, pad=0)}, loc="best")


def piece_style(name: str) -> str:
    """A cut fiber's second piece ('left.1') dashed, everything else solid."""
    return "--" if name.endswith(".1") and name != base_name(name) else "-"


def series_panels(axes, view: RunView, t_now: float | None = None) -> None:
    """Time series on separate labelled axes: fiber lengths; speeds; myosin; outline (those that apply)."""
    s = view.series
    t = s.get("time", np.array([]))
    panels = dict(zip(panel_kinds(s), axes))
    if "lengths" in panels:
        ax = panels["lengths"]
        cols = [k for k in s if k.startswith("length:") and np.isfinite(s[k]).any()]  # pieces that exist
        names = [k.split(":", 1)[1] for k in cols]
        colours = colour_list(names, len(names), view.order)
        draw_lines(
            ax,
            t,
            [
                {
                    "label": nm,
                    "y": s[k],
                    "colour": c,
                    "style": "--" if nm != base_name(nm) and nm.endswith(".1") else "-",
                }
                for k, nm, c in zip(cols, names, colours)
            ],
        )
        ax.set_ylabel("fiber length L")
    if "speeds" in panels:
        ax = panels["speeds"]
        curves = [
            {"label": lab, "y": s[k], "colour": LINE_COLOURS[k]}
            for k, lab in (
                ("max_speed", "max |u| (network)" if view.network else "max node speed"),
                ("fiber_speed", "fiber speed"),
                ("network_speed", "network speed away from fibers"),
            )
            if k in s
        ]
        draw_lines(ax, t, curves)
        ax.set_ylabel("speed")
        sp = np.asarray(s.get("max_speed", []), float)
        sp = sp[np.isfinite(sp) & (sp > 0)]
        if len(sp) and sp.max() > 100 * sp.min():  # decades apart (a flow that dies out): a log axis
            ax.set_yscale("log")
    if "myosin" in panels:
        ax = panels["myosin"]
        curves = [{"label": "max m (bound)", "y": s["max_bound_myosin"], "colour": LINE_COLOURS["max_bound_myosin"]}]
        if "max_free_myosin" in s:
            curves.append(
                {"label": "max b (free)", "y": s["max_free_myosin"], "colour": LINE_COLOURS["max_free_myosin"]}
            )
        draw_lines(ax, t, curves)
        ax.set_ylabel("myosin")
    if "outline" in panels:  # a free outline: its area and perimeter against their initial values
        ax = panels["outline"]
        curves = []
        for k, lab in (("area", "area"), ("perimeter", "perimeter")):
            v = np.asarray(s[k], float)
            curves.append({"label": f"{lab} / its t = 0 value", "y": v / v[0], "colour": LINE_COLOURS[k]})
        draw_lines(ax, t, curves)
        ax.set_ylabel("outline")
    for ax in axes:
        mark_events(ax, view, t, label=ax is axes[0])
        if t_now is not None:
            ax.axvline(t_now, color="0.5", lw=0.6)
        ax.grid(alpha=0.3)
    if axes:
        axes[-1].set_xlabel("time t")
    for kind, ax in panels.items():  # a scene with [units]: its axes in the user's units
        y = {"lengths": (LENGTH, "fiber length L"), "speeds": (VELOCITY, "speed")}.get(kind)
        label_axes(ax, view, x=(TIME, "time t") if ax is axes[-1] else None, y=y)
        if ax is not axes[-1]:
            label_axes(ax, view, x=(TIME, ""))
            ax.xaxis.set_label_text("")
    if view.failed and len(t):
        axes[-1].annotate(
            view.status_word,
            (t[-1], 0.05),
            xycoords=("data", "axes fraction"),
            color="tab:red",
            fontsize=9,
            ha="right",
        )


def mark_events(ax, view: RunView, t, label: bool = True, titled: bool = False) -> None:
    """The scene's events as dotted red lines, named on the first axis: above it, or inside at its
    foot when the axis has a title of its own (`titled`)."""
    for te, lab in view.events:
        if len(t) and te <= t[-1] + 1e-12:
            ax.axvline(te, color="tab:red", lw=0.8, ls=":")
            if label:
                y, dy, va = (0.0, 3, "bottom") if titled else (1.0, 1, "bottom")
                ax.annotate(
                    lab,
                    (te, y),
                    xycoords=("data", "axes fraction"),
                    xytext=(3, dy),
                    textcoords="offset points",
                    fontsize=9,
                    color="tab:red",
                    va=va,
                )


def curvature(X: np.ndarray) -> np.ndarray:
    """Discrete curvature at the interior nodes of a polyline: turning angle over the mean adjacent length."""
    d = np.diff(X, axis=0)
    ang = np.arctan2(d[:, 1], d[:, 0])
    turn = np.angle(np.exp(1j * np.diff(ang)))
    ell = np.linalg.norm(d, axis=1)
    return turn / (0.5 * (ell[:-1] + ell[1:]))


def curvature_3d(X: np.ndarray) -> np.ndarray:
    """Discrete curvature of a polyline in space: the turning angle between adjacent segments over
    the mean adjacent length (for planar polylines, |curvature(X)|)."""
    d = np.diff(X, axis=0)
    ell = np.linalg.norm(d, axis=1)
    u = d / np.maximum(ell[:, None], 1e-300)
    cos = np.clip(np.einsum("ij,ij->i", u[:-1], u[1:]), -1.0, 1.0)
    return np.arccos(cos) / (0.5 * (ell[:-1] + ell[1:]))


@styled
def lengths_and_curvature(folder: Path, path: Path | None = None) -> Path:
    """Each fiber's length L(t) (series.csv) and its largest |curvature| over time (fibers.npz)."""
    folder = Path(folder)
    view = RunView.of_folder(folder)
    s = view.series
    names = [k.split(":", 1)[1] for k in s if k.startswith("length:") and np.isfinite(s[k]).any()]
    if not names:
        raise ValueError("the run has no fibers: no lengths or curvatures to draw")
    plt = pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(13.33, 5.0), layout="constrained")
    colours = colour_list(names, len(names), view.order)
    style = lambda n: "--" if n.endswith(".1") and n != base_name(n) else "-"
    draw_lines(
        a,
        s["time"],
        [{"label": n, "y": s[f"length:{n}"], "colour": c, "style": style(n)} for n, c in zip(names, colours)],
    )
    a.set_xlabel("time t")
    a.set_ylabel("length L")
    a.set_title("fiber length")
    curves, times = [], None
    if (folder / "fibers.npz").exists():
        with np.load(folder / "fibers.npz", allow_pickle=False) as z:
            for n, c in zip(names, colours):
                if n in z and f"{n}:time" in z:
                    X, tt = z[n], z[f"{n}:time"]
                    closed = view.closed([n])[0]
                    kappa = [
                        (np.abs(curvature(x)) if x.shape[1] == 2 else curvature_3d(x)).max() if len(x) > 2 else np.nan
                        for x in ((np.vstack([x[-1:], x, x[:1]]) if closed else x) for x in X)
                    ]
                    # on the series' times (NaN where the fiber does not exist), so that the pieces share one axis
                    y = np.full(len(s["time"]), np.nan)
                    idx = np.searchsorted(s["time"], tt)
                    ok = (idx < len(y)) & (np.abs(s["time"][np.clip(idx, 0, len(y) - 1)] - tt) < 1e-9)
                    y[idx[ok]] = np.asarray(kappa)[ok]
                    curves.append({"label": n, "y": y, "colour": c, "style": piece_style(n)})
                    times = s["time"]
    if curves:
        draw_lines(b, times, curves)
    b.set_xlabel("time t")
    b.set_ylabel("max |κ| (1 / length)")
    b.set_title("largest curvature")
    label_axes(a, view, x=(TIME, "time t"), y=(LENGTH, "length L"))
    label_axes(b, view, x=(TIME, "time t"), y=((-1, 0, 0), "max |κ|"))
    for ax in (a, b):
        mark_events(ax, view, s["time"], label=ax is a, titled=True)
        ax.grid(alpha=0.3)
    fig.suptitle(
        view.name + ("" if not view.failed else f": {view.status_line()}"), color="tab:red" if view.failed else "k"
    )
    out = save_figure(fig, Path(path) if path else folder / "plot_lengths.png")
    plt.close(fig)
    return out
