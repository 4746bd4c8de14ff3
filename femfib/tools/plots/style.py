"""What every picture shares: matplotlib (lazily, Agg), the fonts, the fiber colours, the colours of
the lines that are not fibers, the colour limits of a field and its colour bar, saving a PNG."""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = [
    "FIBER_COLOURS",
    "LINE_COLOURS",
    "COLOUR_PERCENTILE",
    "COLOUR_MIN_CELLS",
    "FONT",
    "ColourLimits",
    "colour_limits",
    "pooled_limits",
    "fiber_colours",
    "pyplot",
    "save_figure",
    "save_image_figure",
]

# one colour per fiber (the pieces of an ablated fiber keep its colour); none of them is close to
# the magma myosin map or the cyan flow arrows
FIBER_COLOURS = (
    "tab:orange",
    "tab:green",
    "tab:red",
    "tab:purple",
    "tab:pink",
    "tab:olive",
    "tab:brown",
    "tab:blue",
    "gold",
    "lime",
)

#: the lines that are not fibers (speeds, myosin, the outline's measures, velocity components) are
#: black, greys and the flow arrows' cyan: never a fiber's colour
LINE_COLOURS = {
    "max_speed": "k",
    "fiber_speed": "0.55",
    "network_speed": "tab:cyan",
    "max_bound_myosin": "k",
    "max_free_myosin": "0.55",
    "area": "k",
    "perimeter": "0.55",
}

#: fonts a talk's slide shows legibly (a 16:9 overview at 1920 px) and the gallery still holds
FONT = {
    "font.size": 12,
    "axes.titlesize": 12,
    "axes.labelsize": 12,
    "xtick.labelsize": 11,
    "ytick.labelsize": 11,
    "legend.fontsize": 10.5,
    "figure.titlesize": 13,
}
DPI = 144  # a 13.33 × 7.5 in overview is 1920 × 1080 px

#: colour limits: the top of the colour bar is this (area- or volume-weighted) percentile of the field,
#: so that one element's peak does not set the scale and hide the rest, but never below the value
#: COLOUR_MIN_CELLS cells reach, so that a peak resolved by several cells is not cut; the true
#: maximum is on the bar. Measured on the built-in scenes' last frames (max → top): default
#: 1.63 → 1.19, spread-cell (one tetrahedron at 160, the next at 62) 160 → 42, disk-ring 2.71 →
#: 2.02, square-fiber-fd's smooth spot 2.66 → 2.16 (with the 99th percentile alone: 0.77)
COLOUR_PERCENTILE = 99.5
COLOUR_MIN_CELLS = 4
#: a field at most this factor above the range's top is drawn to its maximum, unclipped
CLIP_RATIO = 1.1


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def styled(draw):
    """A picture function drawn with the house fonts (a context: a caller's own figures keep theirs)."""

    @functools.wraps(draw)
    def inner(*args, **kwargs):
        import matplotlib

        with matplotlib.rc_context(FONT):
            return draw(*args, **kwargs)

    return inner


def save_figure(fig, path: Path, dpi: int = DPI) -> Path:
    """The figure as a PNG, written to a temporary name and renamed."""
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    fig.savefig(tmp, dpi=dpi)
    tmp.replace(path)
    return path


def save_image_figure(fig, ax, path: Path, title: str = "", legend: bool = True) -> Path:
    """A picture drawn over an image in scene coordinates (mask and trace previews): equal axes
    labelled x and y, the legend, the title; saved as a PNG at `path` and closed."""
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    if legend:
        ax.legend(loc="upper right")
    ax.set_title(title, fontsize=11)
    fig.tight_layout()
    out = save_figure(fig, path)
    pyplot().close(fig)
    return out


# ----------------------------------------------------------------------------- fibers


def base_name(name) -> str:
    """The scene fiber a piece comes from ('left.0', 'left.1' -> 'left')."""
    head, _, tail = str(name).rpartition(".")
    return head if head and tail.isdigit() else str(name)


def colour_list(names, n: int, order=None) -> list[str]:
    """A colour per fiber, by the place of its scene fiber in `order` (the scene's fibers; default:
    the order of first appearance in `names`): the same fiber has the same colour in every picture."""
    if not names:
        return [FIBER_COLOURS[i % len(FIBER_COLOURS)] for i in range(n)]
    base = [base_name(nm) for nm in names]
    order = list(order) if order else []
    order += [b for b in dict.fromkeys(base) if b not in order]
    return [FIBER_COLOURS[order.index(b) % len(FIBER_COLOURS)] for b in base]


def fiber_colours(run_or_names) -> dict[str, str]:
    """Fiber name → the colour femfib's pictures draw it in, for a run (its scene's fibers and the
    pieces of those cut: ``run.fibers``' names) or a list of names in the scene's order: so that
    one's own plots use the same colours. A cut fiber's pieces have its colour."""
    if hasattr(run_or_names, "scene"):
        order = [f.name for f in run_or_names.scene.fibers]
        names = list(dict.fromkeys([*order, *getattr(run_or_names, "fibers", {})]))
    else:
        names = list(run_or_names)
        order = [n for n in names if base_name(n) == n]
    return dict(zip(names, colour_list(names, len(names), order)))


# ----------------------------------------------------------------------------- colour limits


@dataclass(frozen=True)
class ColourLimits:
    """A field's colour range: lo to hi on the bar, max the field's true maximum (above hi when one
    element's peak was kept off the scale)."""

    lo: float
    hi: float
    max: float

    @property
    def clipped(self) -> bool:
        """True when values above hi exist (the bar is then extended and says the maximum)."""
        return self.max > self.hi * (1 + 1e-6) + 1e-300


def colour_limits(
    values, weights=None, percentile: float = COLOUR_PERCENTILE, min_cells: int = COLOUR_MIN_CELLS
) -> ColourLimits:
    """The colour range of a field (values per cell, with the area or volume each stands for as
    `weights`): from min(0, its minimum) to its weighted `percentile`, or the `min_cells`-th largest
    value if higher, so that a peak in one element does not set the scale (a 0.3 background under a
    one-element 12 stays visible) while a peak several cells resolve keeps its shape; the true
    maximum is kept to be said on the bar. Every picture of a run uses it: overviews,
    ``femfib plot``, movies (over their frames), compare (over both runs)."""
    v = np.asarray(values, float).ravel()
    w = np.ones_like(v) if weights is None else np.broadcast_to(np.asarray(weights, float).ravel(), v.shape)
    ok = np.isfinite(v) & np.isfinite(w) & (w > 0)
    v, w = v[ok], w[ok]
    if not len(v):
        return ColourLimits(0.0, 1.0, 1.0)
    lo, top = min(0.0, float(v.min())), float(v.max())
    order = np.argsort(v)
    cum = np.cumsum(w[order])
    k = int(np.searchsorted(cum, percentile / 100.0 * cum[-1]))
    hi = float(v[order][min(k, len(v) - 1)])
    hi = max(hi, float(v[order][max(len(v) - min_cells, 0)]))  # what min_cells cells reach
    return settled(lo, hi, top)


def settled(lo: float, hi: float, top: float) -> ColourLimits:
    """The range lo–hi of a field whose maximum is `top`: to the maximum when that is at most
    CLIP_RATIO above hi (a peak barely above is not worth a clipped bar), the whole range for a
    flat field."""
    if top <= CLIP_RATIO * hi:
        hi = top
    if not hi > lo:  # a flat field, or one whose mass sits at its minimum: the whole range
        hi = top if top > lo else lo + 1.0
    return ColourLimits(lo, hi, max(top, hi))


def pooled_limits(limits) -> ColourLimits | None:
    """One range for several fields drawn on one scale (a movie's frames, compare's two runs): the
    lowest lo, the highest robust hi, the highest maximum."""
    limits = [x for x in limits if x is not None]
    if not limits:
        return None
    return settled(min(x.lo for x in limits), max(x.hi for x in limits), max(x.max for x in limits))


def colour_bar(fig, mappable, ax, limits: ColourLimits, label: str, **kw):
    """A colour bar for `mappable` just right of the axis `ax`, as tall as its drawn box (an inset
    of it: an equal-aspect map's box is not its layout slot). When the field rises above the range,
    the bar is extended at the top and its top tick says so: "≥ 3.2, max 160" (on two lines)."""
    cax = ax.inset_axes([1.03, 0.0, 0.04, 1.0])
    cb = fig.colorbar(mappable, cax=cax, label=label, extend="max" if limits.clipped else "neither", **kw)
    if limits.clipped:
        span = limits.hi - limits.lo
        ticks = [t for t in cb.get_ticks() if limits.lo - 1e-12 * span <= t <= limits.hi - 0.12 * span]
        cb.set_ticks([*ticks, limits.hi])
        cb.set_ticklabels([f"{t:g}" for t in ticks] + [f"≥ {limits.hi:.3g}\nmax {limits.max:.3g}"])
    return cb


def nice(x: float) -> float:
    """A round number (1, 2 or 5 × 10^k) at most x."""
    if not (x > 0 and np.isfinite(x)):
        return 0.0
    e = 10.0 ** np.floor(np.log10(x))
    return float(max(c for c in (1.0, 2.0, 5.0) if c * e <= x * (1 + 1e-12)) * e)
