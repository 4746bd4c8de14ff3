"""``femfib mask``'s preview: a microscopy mask with its traced outline and the smoothed one the mesh
goes through."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from femfib.tools.plots.style import pyplot, save_image_figure, styled

__all__ = ["mask_preview"]


@styled
def mask_preview(image, traced, outline, path, extent, title="") -> Path:
    """The mask image with its traced outline (raw, sub-pixel) and the smoothed, resampled one the
    mesh goes through, in scene coordinates; PNG at `path`. extent: (x_min, x_max, y_min, y_max)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.imshow(image, cmap="gray", extent=extent, origin="upper", interpolation="nearest", vmin=0, vmax=1)
    T = np.vstack([traced, traced[:1]])
    O = np.vstack([outline, outline[:1]])
    ax.plot(T[:, 0], T[:, 1], "-", color="tab:cyan", lw=1.0, label="traced (sub-pixel)")
    ax.plot(O[:, 0], O[:, 1], "-", color="tab:orange", lw=1.5, label=f"meshed outline ({len(outline)} points)")
    ax.plot(O[:, 0], O[:, 1], ".", color="tab:orange", ms=3)
    return save_image_figure(fig, ax, path, title)
