"""Axes in a scene's physical units: a run whose scene has ``[units]`` is drawn in the model's values
(what series.csv and the frames hold) and its axes labelled and ticked in the user's units (µm, s,
µm/s): the ticks are placed at round values in those units and read value × factor."""

from __future__ import annotations

from femfib.tools.plots.view import RunView

__all__ = ["in_units", "label_axes", "time_text"]

#: what each kind of axis measures: (length, time, force) exponents
LENGTH, TIME, VELOCITY = (1, 0, 0), (0, 1, 0), (1, -1, 0)


def in_units(axis, factor: float, unit: str, label: str) -> None:
    """Ticks of a linear matplotlib `axis` (ax.xaxis, ax.yaxis) at round values of value × factor,
    labelled so; the axis label ``label (unit)``."""
    from matplotlib.ticker import FuncFormatter, Locator, MaxNLocator

    class Scaled(Locator):
        def __init__(self):
            self.inner = MaxNLocator(nbins="auto", steps=[1, 2, 2.5, 5, 10])

        def set_axis(self, a):
            super().set_axis(a)
            self.inner.set_axis(a)

        def __call__(self):
            lo, hi = self.axis.get_view_interval()
            return self.tick_values(lo, hi)

        def tick_values(self, vmin, vmax):
            return self.inner.tick_values(vmin * factor, vmax * factor) / factor

    axis.set_major_locator(Scaled())
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v * factor:.6g}"))
    axis.set_label_text(f"{label} ({unit})")


def label_axes(ax, view: RunView, x: tuple | None = None, y: tuple | None = None) -> None:
    """`ax`'s x and y axes in the run's units where its scene gave them (else as they are):
    x, y = (dimension exponents, the axis's label)."""
    if view.units is None:
        return
    for axis, what in ((ax.xaxis, x), (ax.yaxis, y)):
        if what is None or axis.get_scale() != "linear":
            continue
        factor, unit = view.units.factor(what[0])
        in_units(axis, factor, unit, what[1])


def time_text(view: RunView, t: float, fmt: str = "g") -> str:
    """``t = 0.04``, or in the run's time unit where its scene gave units: ``t = 0.4 s``."""
    if view.units is None:
        return f"t = {t:{fmt}}"
    factor, unit = view.units.factor(TIME)
    return f"t = {t * factor:{fmt}} {unit}"
