"""Draw the sample microscopy mask: a fibroblast-like cell, as a segmentation tool would save it.

    python meshes/sample_cell_mask.py            # write meshes/sample-cell-mask.png (and its copy in
                                                 # femfib/scene/builtin/)
    python meshes/sample_cell_mask.py --check    # verify the committed files match a fresh drawing

The cell is a smooth closed curve r(θ) = R (1 + Σ a_k cos(kθ − φ_k)) around (0.5, 0.5), drawn on a
256 × 256 grid (pixel size 1/256, so the image covers the unit square) with 4 × 4 supersampling
(anti-aliased edge, as a thresholded-and-smoothed segmentation looks), 8-bit grey, foreground
bright. A small speck of debris away from the cell and a hole inside it (a nucleus left
unsegmented) show the tracer's warnings; the cell itself does not touch the border.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
OUT = HERE / "sample-cell-mask.png"
PACKAGE_COPY = HERE.parent / "femfib" / "scene" / "builtin" / "sample-cell-mask.png"
SIZE = 256
SUPERSAMPLE = 4
RADIUS = 0.33
# (k, amplitude, phase): a four-cornered cell with two long protrusions and concave edges between them
HARMONICS = ((2, 0.16, 0.35), (3, 0.05, 1.1), (4, 0.13, 0.2), (5, 0.03, 2.0))


def cell_radius(theta):
    r = np.ones_like(theta)
    for k, a, phi in HARMONICS:
        r = r + a * np.cos(k * theta - phi)
    return RADIUS * r


def draw() -> np.ndarray:
    """The mask as a (SIZE, SIZE) uint8 array; row 0 is the top of the picture (largest y)."""
    n = SIZE * SUPERSAMPLE
    c = (np.arange(n) + 0.5) / n  # sub-pixel centres in [0, 1]
    X, Y = np.meshgrid(c, 1.0 - c)  # row 0 at the top
    dx, dy = X - 0.5, Y - 0.5
    inside = np.hypot(dx, dy) < cell_radius(np.arctan2(dy, dx))
    inside &= np.hypot(X - 0.47, Y - 0.52) > 0.045  # the unsegmented nucleus: a hole
    inside |= np.hypot(X - 0.9, Y - 0.1) < 0.015  # debris
    grey = inside.reshape(SIZE, SUPERSAMPLE, SIZE, SUPERSAMPLE).mean(axis=(1, 3))
    return np.round(255 * grey).astype(np.uint8)


def main(argv=None) -> int:
    import imageio.v3 as iio

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args(argv)
    img = draw()
    if args.check:
        ok = all(p.exists() and np.array_equal(iio.imread(p), img) for p in (OUT, PACKAGE_COPY))
        print("sample mask up to date" if ok else "sample mask differs from a fresh drawing")
        return 0 if ok else 1
    for p in (OUT, PACKAGE_COPY):
        iio.imwrite(p, img)
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
