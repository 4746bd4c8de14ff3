"""``femfib trace``'s picture: the actin image with the traced fibers (and a mask's outline) over it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from femfib.tools.plots.style import fiber_colours, pyplot, save_image_figure, styled

__all__ = ["trace_preview"]


@styled
def trace_preview(image, fibers: dict, path, extent, outline=None, title="") -> Path:
    """The image (grey) with each traced fiber (name → (n, 2) scene points) in its colour and named
    at its start, and the meshed outline of a mask, in scene coordinates; PNG at `path`.
    extent: (x_min, x_max, y_min, y_max)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 7))
    lo, hi = np.percentile(image, [0.5, 99.5])
    hi = max(hi, lo + 1e-12)
    ax.imshow(image, cmap="gray", extent=extent, origin="upper", interpolation="nearest", vmin=lo, vmax=hi)
    if outline is not None:
        O = np.vstack([outline, outline[:1]])
        ax.plot(O[:, 0], O[:, 1], "-", color="tab:cyan", lw=1.2, label="mask outline")
    colours = fiber_colours(list(fibers))
    for name, P in fibers.items():
        ax.plot(P[:, 0], P[:, 1], "-", color=colours[name], lw=1.6)
        ax.text(P[0, 0], P[0, 1], name, color=colours[name], fontsize=8, ha="right", va="bottom")
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    return save_image_figure(fig, ax, path, title, legend=outline is not None)
