"""Cell outlines from microscopy masks: a ``domain = { shape = "mask", file, pixel_size, origin,
threshold, invert }`` traced into the closed curve an outline domain is meshed through.

Reading: PNG or TIFF (anything imageio reads), 8 or 16 bit integers scaled by their largest value
to [0, 1] (floats taken as they are, booleans as 0/1); colour is converted to luminance
(0.2125 R + 0.7154 G + 0.0721 B, scikit-image's weights), an alpha channel dropped.

Geometry: pixel (row r, column c) of an H-row image covers x ∈ x0 + s·[c, c + 1],
y ∈ y0 + s·[H − 1 − r, H − r] (the top row has the largest y), so its centre is
(x0 + s(c + ½), y0 + s(H − r − ½)).

Tracing: foreground is value > threshold (``invert``: value < threshold); of its 4-connected regions
the largest is kept and its holes filled; its outer boundary is the iso-line value = threshold of
the grey image (scikit-image's marching squares, sub-pixel: the grey levels of the boundary pixels
place the line between pixel centres), with every other region held below the threshold so the
line goes round this one only. The traced polygon is smoothed along its length (Gaussian, σ = 1
pixel: it removes the marching-squares staircase and shrinks a curve of radius R pixels by only
about 1/(2R) pixel) and resampled at the mesh size; the mesh is the smooth closed spline through
those points, as for ``shape = "outline"``.

Errors (:class:`femfib.scene.SceneError`, key ``domain.file``): a missing or unreadable file, no
foreground. Warnings: several regions (the largest is used; the count is named), holes in it
(ignored: the cell is the region with its holes filled), a region touching the image border (the
outline there is the image edge, not the cell's).
"""

from __future__ import annotations

import functools
import math
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from femfib.scene.checks import SceneError
from femfib.scene.data import Domain

__all__ = ["MaskTrace", "read_mask_image", "trace_mask", "outline_points", "pixel_centres", "LUMINANCE"]

LUMINANCE = (0.2125, 0.7154, 0.0721)
SMOOTHING_PIXELS = 1.0  # σ of the Gaussian smoothing along the traced outline, in pixels


def _fail(reason: str, key: str | None = "domain.file"):
    raise SceneError(f"scene key '{key}': {reason}" if key else reason)


def pixel_centres(rc, image_height: int, pixel_size: float, origin=(0.0, 0.0)) -> np.ndarray:
    """Scene (x, y) of fractional pixel positions (row r, column c) of an image `image_height` rows
    high: (x0 + s(c + ½), y0 + s(H − r − ½)), the centre of pixel (r, c) for whole r and c."""
    rc = np.asarray(rc, float).reshape(-1, 2)
    s, H = float(pixel_size), int(image_height)
    return np.column_stack([origin[0] + s * (rc[:, 1] + 0.5), origin[1] + s * (H - rc[:, 0] - 0.5)])


def read_mask_image(path, key: str | None = "domain.file", what: str = "mask file") -> np.ndarray:
    """The image at `path` as a 2-D float array with values in [0, 1] (luminance for colour).
    A bad file is a SceneError naming `key` (None: a plain line, for an image a command reads)."""
    import imageio.v3 as iio

    _fail_here = functools.partial(_fail, key=key)
    p = Path(path)
    if not p.exists():
        _fail_here(f"{what} '{p}' does not exist")
    try:
        with warnings.catch_warnings():  # imageio tries its legacy plugins on a file it cannot place
            warnings.simplefilter("ignore", DeprecationWarning)
            # from the bytes: a file imageio cannot place is then never left open behind it
            img = np.asarray(iio.imread(p.read_bytes(), extension=p.suffix or None))
    except Exception as e:  # noqa: BLE001 - any read failure is the same user error
        _fail_here(f"{what} '{p}' cannot be read as an image (PNG or TIFF): {e}")
    if img.dtype == bool:
        img = img.astype(float)
    elif np.issubdtype(img.dtype, np.integer):
        img = img.astype(float) / float(np.iinfo(img.dtype).max)
    elif np.issubdtype(img.dtype, np.floating):
        img = img.astype(float)
    else:
        _fail_here(f"{what} '{p}' has pixels of type {img.dtype}; expected grey or colour intensities")
    if img.ndim == 3 and img.shape[-1] in (3, 4):
        img = img[..., :3] @ np.asarray(LUMINANCE)
    elif img.ndim == 3 and img.shape[-1] == 2:  # grey + alpha
        img = img[..., 0]
    if img.ndim != 2:
        _fail_here(f"{what} '{p}' is not a single 2-D image (shape {img.shape}); save one plane as PNG or TIFF")
    if min(img.shape) < 2 or not np.all(np.isfinite(img)):
        _fail_here(f"{what} '{p}' is empty or holds non-finite values")
    return img


@dataclass(frozen=True, eq=False)
class MaskTrace:
    """A traced mask: the raw sub-pixel outline of its largest region, in scene coordinates.

    outline: (n, 2) closed counter-clockwise polygon (no repeated end point); n_regions: foreground
    regions found; n_holes: holes in the largest (filled); touches_border: the largest reaches the
    image border; region_pixels: its pixel count (holes filled); image_shape: (H, W).
    """

    outline: np.ndarray
    n_regions: int
    n_holes: int
    touches_border: bool
    region_pixels: int
    image_shape: tuple[int, int]


def _signed_area(P) -> float:
    x, y = P[:, 0], P[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


@functools.lru_cache(maxsize=16)
def _trace(
    file: str, stamp, pixel_size: float, origin: tuple[float, float], threshold: float, invert: bool
) -> MaskTrace:
    from scipy import ndimage
    from skimage import measure

    img = read_mask_image(file)
    f, level = (1.0 - img, 1.0 - threshold) if invert else (img, threshold)
    fg = f > level
    labels, n_regions = ndimage.label(fg)  # 4-connected, as marching squares joins bright pixels
    if n_regions == 0:
        _fail(
            f"mask file '{file}' has no foreground: no pixel is {'below' if invert else 'above'} the "
            f"threshold {threshold:g} (values span {img.min():.3g}..{img.max():.3g}; "
            f"set domain.threshold{'' if invert else ' or domain.invert = true'})"
        )
    sizes = np.bincount(labels.ravel())[1:]
    region = labels == (1 + int(np.argmax(sizes)))
    filled = ndimage.binary_fill_holes(region)
    _, n_holes = ndimage.label(filled & ~region)
    H, W = img.shape
    touches = bool(filled[0].any() or filled[-1].any() or filled[:, 0].any() or filled[:, -1].any())

    # the grey image around this region only: holes lifted above the level, other regions (and
    # anything beyond the region's 1-pixel ring) pushed below it
    ring = ndimage.binary_dilation(filled, structure=np.ones((3, 3), bool)) & ~filled
    g = np.full((H + 2, W + 2), level - 1.0)
    inner = g[1:-1, 1:-1]
    inner[filled] = np.maximum(f[filled], level + 1e-9)
    inner[filled & ~region] = level + 1.0
    inner[ring] = np.minimum(f[ring], level - 1e-9)
    contours = measure.find_contours(g, level, fully_connected="low")
    closed = [c for c in contours if len(c) >= 4 and np.allclose(c[0], c[-1])]
    if not closed:  # pragma: no cover - a padded image always gives closed contours
        _fail(f"mask file '{file}': the outline of the foreground could not be traced")
    rc = max(closed, key=lambda c: abs(_signed_area(c)))[:-1] - 1.0  # back to unpadded (row, col)
    xy = pixel_centres(rc, H, pixel_size, origin)
    if _signed_area(xy) < 0:
        xy = xy[::-1].copy()
    xy.setflags(write=False)
    return MaskTrace(
        outline=xy,
        n_regions=int(n_regions),
        n_holes=int(n_holes),
        touches_border=touches,
        region_pixels=int(filled.sum()),
        image_shape=(H, W),
    )


def _stamp(file: str):
    try:
        st = os.stat(file)
        return (st.st_mtime_ns, st.st_size)
    except OSError:
        return None


def trace_mask(domain: Domain, warn: bool = True) -> MaskTrace:
    """Trace the mask of a ``shape = "mask"`` domain (cached on the file's path, time and size)."""
    if domain.shape != "mask" or not domain.file:
        raise ValueError('trace_mask needs a domain with shape = "mask" and a file')
    t = _trace(
        str(domain.file),
        _stamp(str(domain.file)),
        float(domain.pixel_size),
        tuple(map(float, domain.origin)),
        float(domain.threshold),
        bool(domain.invert),
    )
    if warn:
        name = Path(domain.file).name
        if t.n_regions > 1:
            warnings.warn(
                f"mask '{name}': {t.n_regions} separate foreground regions; the largest "
                f"({t.region_pixels} pixels) is the cell, the other {t.n_regions - 1} are ignored",
                stacklevel=3,
            )
        if t.n_holes:
            warnings.warn(
                f"mask '{name}': the cell region has {t.n_holes} hole(s); they are ignored "
                f"(the domain is the region with its holes filled)",
                stacklevel=3,
            )
        if t.touches_border:
            warnings.warn(
                f"mask '{name}': the cell region touches the image border; the outline there follows the image edge",
                stacklevel=3,
            )
    return t


def _resample_closed(P: np.ndarray, n: int) -> np.ndarray:
    Q = np.vstack([P, P[:1]])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(Q, axis=0), axis=1))])
    t = np.linspace(0.0, s[-1], n, endpoint=False)
    return np.column_stack([np.interp(t, s, Q[:, 0]), np.interp(t, s, Q[:, 1])])


def outline_points(domain: Domain, spacing: float | None = None, warn: bool = True) -> np.ndarray:
    """The traced outline, smoothed (σ = 1 pixel along it) and resampled every `spacing` (default:
    4 pixels): the points the mesh's closed spline goes through. Counter-clockwise, (n, 2)."""
    from scipy.ndimage import gaussian_filter1d

    t = trace_mask(domain, warn=warn)
    s = float(domain.pixel_size)
    P = t.outline
    perimeter = float(np.sum(np.linalg.norm(np.roll(P, -1, axis=0) - P, axis=1)))
    fine = _resample_closed(P, max(16, int(math.ceil(perimeter / (0.5 * s)))))  # every half pixel
    sigma = SMOOTHING_PIXELS / 0.5
    fine = np.column_stack(
        [gaussian_filter1d(fine[:, 0], sigma, mode="wrap"), gaussian_filter1d(fine[:, 1], sigma, mode="wrap")]
    )
    h = 4.0 * s if spacing is None else float(spacing)
    return _resample_closed(fine, max(12, int(round(perimeter / h))))
