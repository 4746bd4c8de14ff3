"""Fibers traced from actin images (femfib.geometry.trace, `femfib trace`), on synthetic images drawn here.

An image is made as a microscope makes one: thin curves (the fibers' axes) blurred by a Gaussian
point-spread function of the fibers' width, on a background, with Gaussian noise. A fiber is traced
well when every traced point lies within 2 pixels of its axis and its axis within 2 pixels of the
traced line, its length within 5 %, and no other fiber is traced.
"""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from femfib.geometry.mask import pixel_centres
from femfib.geometry.trace import smooth_polyline, trace_fibers

TOL_PX, TOL_LENGTH = 2.0, 0.05


def draw(shape, fibers, width=3.0, background=0.1, noise=0.0, seed=0):
    """An image of `fibers` ([(axis points (n, 2) in (row, col) pixels, peak brightness)]): each
    axis splatted every 0.05 pixel, blurred by a Gaussian of FWHM `width`, scaled so a straight
    fiber peaks at its brightness; plus `background` and Gaussian noise of std `noise`, clipped to [0, 1]."""
    H, W = shape
    sigma = width / 2.355
    img = np.full((H, W), float(background))
    for axis, peak in fibers:
        A = np.asarray(axis, float)
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(A, axis=0), axis=1))])
        t = np.arange(0.0, s[-1], 0.05)
        P = np.column_stack([np.interp(t, s, A[:, 0]), np.interp(t, s, A[:, 1])])
        layer = np.zeros((H, W))
        r0, c0 = np.floor(P[:, 0]).astype(int), np.floor(P[:, 1]).astype(int)
        fr, fc = P[:, 0] - r0, P[:, 1] - c0
        for dr, dc, w in ((0, 0, (1 - fr) * (1 - fc)), (1, 0, fr * (1 - fc)), (0, 1, (1 - fr) * fc), (1, 1, fr * fc)):
            r, c = r0 + dr, c0 + dc
            ok = (r >= 0) & (r < H) & (c >= 0) & (c < W)
            np.add.at(layer, (r[ok], c[ok]), 0.05 * w[ok])
        img += peak * np.sqrt(2 * np.pi) * sigma * gaussian_filter(layer, sigma, mode="constant")
    if noise:
        img += np.random.default_rng(seed).normal(0.0, noise, img.shape)
    return np.clip(img, 0.0, 1.0)


def arc(centre, radius, a0, a1):
    t = np.linspace(a0, a1, 400)
    return np.column_stack([centre[0] + radius * np.sin(t), centre[1] + radius * np.cos(t)])


def distance_to(P, A):
    """Distance of each point of P to the polyline A."""
    d = np.full(len(P), np.inf)
    for a, b in zip(A[:-1], A[1:]):
        ab = b - a
        t = np.clip(((P - a) @ ab) / (ab @ ab), 0.0, 1.0)
        d = np.minimum(d, np.linalg.norm(P - (a + t[:, None] * ab), axis=1))
    return d


def length(A):
    return float(np.sum(np.linalg.norm(np.diff(np.asarray(A, float), axis=0), axis=1)))


def dense(A):
    A = np.asarray(A, float)
    return np.vstack([np.linspace(a, b, 50) for a, b in zip(A[:-1], A[1:])])


def match(traced, truths):
    """For each true axis: (distance, relative length error) of the traced fiber closest to it; and
    the traced fibers matched to none."""
    out, used = [], set()
    for A in truths:
        A = np.asarray(A, float)
        best = None
        for k, f in enumerate(traced):
            d = max(distance_to(f.points, A).max(), distance_to(dense(A), f.points).max())
            if best is None or d < best[0]:
                best = (d, f.length / length(A) - 1.0, k)
        out.append(best[:2])
        used.add(best[2])
    return out, [f for k, f in enumerate(traced) if k not in used]


# name: (image shape, [(axis, brightness)], noise, width)
CASES = {
    "straight": ((128, 128), [([[20, 15], [100, 110]], 1.0)], 0.0, 3.0),
    "curved": ((128, 128), [(arc((64, 64), 45, -1.2, 1.5), 1.0)], 0.0, 3.0),
    "crossing": ((128, 128), [([[10, 20], [118, 108]], 1.0), ([[15, 110], [110, 12]], 1.0)], 0.0, 3.0),
    "crossing at 54°": ((128, 128), [([[30, 5], [90, 123]], 1.0), ([[90, 5], [30, 123]], 1.0)], 0.0, 3.0),
    "T junction": ((128, 128), [([[20, 64], [64, 64]], 1.0), ([[64, 10], [64, 118]], 1.0)], 0.03, 3.0),
    "near the edge": ((128, 128), [([[2, 10], [2, 118]], 1.0), ([[40, 125.5], [120, 125.5]], 1.0)], 0.0, 3.0),
    "low contrast": ((128, 128), [([[20, 20], [110, 100]], 0.1)], 0.03, 3.0),
    "noise": ((128, 128), [([[20, 20], [110, 100]], 0.5), (arc((64, 64), 40, 0.3, 2.5), 0.5)], 0.1, 3.0),
    "three in parallel": (
        (128, 128),
        [([[10, 20], [120, 30]], 1.0), ([[10, 60], [120, 60]], 1.0), ([[10, 100], [120, 90]], 1.0)],
        0.05,
        3.0,
    ),
    "wide": ((160, 160), [([[20, 20], [140, 130]], 1.0), (arc((100, 40), 45, 0.3, 2.2), 1.0)], 0.05, 6.0),
}


@pytest.mark.parametrize("name", list(CASES))
def test_synthetic_fibers_are_traced_within_2_pixels_and_5_percent(name):
    shape, fibers, noise, width = CASES[name]
    img = draw(shape, fibers, width=width, noise=noise, seed=1)
    traced = trace_fibers(img, width=width).fibers
    found, spurious = match(traced, [a for a, _ in fibers])
    for k, (d, dl) in enumerate(found):
        assert d <= TOL_PX, f"{name}: fiber {k} traced {d:.2f} px from its axis"
        assert abs(dl) <= TOL_LENGTH, f"{name}: fiber {k} length off by {100 * dl:+.1f} %"
    assert not spurious, f"{name}: spurious fibers of lengths {[round(f.length, 1) for f in spurious]} px"


def test_noise_alone_traces_no_fiber():
    img = np.clip(0.1 + np.random.default_rng(2).normal(0.0, 0.1, (128, 128)), 0.0, 1.0)
    assert trace_fibers(img).fibers == ()


def test_a_fiber_outside_the_mask_is_not_traced():
    img = draw((96, 96), [([[20, 10], [20, 85]], 1.0), ([[70, 10], [70, 85]], 1.0)])
    mask = np.zeros(img.shape, bool)
    mask[45:, :] = True
    traced = trace_fibers(img, mask=mask).fibers
    assert len(traced) == 1
    assert np.all(np.abs(traced[0].points[:, 0] - 70) < TOL_PX)


def test_smoothing_keeps_a_straight_line_straight_and_in_place():
    P = np.column_stack([np.arange(0, 40.0), 0.5 * np.arange(0, 40.0)])
    S = smooth_polyline(P, 2.0)
    assert np.allclose(S[[0, -1]], P[[0, -1]], atol=1e-9)
    assert np.allclose(S[:, 1], 0.5 * S[:, 0], atol=1e-9)


def _png(path, img):
    import imageio.v3 as iio

    iio.imwrite(path, (np.clip(img, 0, 1) * 255).round().astype(np.uint8))


def test_trace_command_writes_fibers_in_scene_coordinates_as_a_mask_maps_pixels(tmp_path):
    from femfib.cli import main

    H, W, s, x0, y0 = 80, 120, 0.05, 1.0, 2.0
    img = draw((H, W), [([[30, 10], [30, 110]], 1.0)])
    _png(tmp_path / "actin.png", img)
    out = tmp_path / "fibers.toml"
    argv = ["trace", str(tmp_path / "actin.png"), "--pixel-size", str(s), "--origin", str(x0), str(y0)]
    assert main([*argv, "--out", str(out)]) == 0
    data = tomllib.loads(out.read_text())
    (fiber,) = data["fiber"]
    P = np.asarray(fiber["points"])
    # the axis: row 30, columns 10..110, through the mask domain's pixel mapping
    axis = pixel_centres([[30, 10], [30, 110]], H, s, (x0, y0))
    assert np.allclose(P[:, 1], axis[0, 1], atol=TOL_PX * s)
    assert abs(length(P) / length(axis) - 1) < TOL_LENGTH
    assert (tmp_path / "fibers.png").stat().st_size > 0


def test_trace_command_with_a_mask_writes_a_scene_that_loads(tmp_path, capsys):
    from femfib.cli import main
    from femfib.geometry.curves import inside_polygon
    from femfib.geometry.outline import boundary_curve
    from femfib.model import load_scene

    H, W = 100, 140
    img = draw((H, W), [([[50, 5], [50, 135]], 1.0), ([[10, 30], [90, 110]], 1.0)])
    rr, cc = np.mgrid[0:H, 0:W]
    mask = ((rr - 50) / 42.0) ** 2 + ((cc - 70) / 60.0) ** 2 < 1
    _png(tmp_path / "actin.png", img)
    _png(tmp_path / "cell.png", mask.astype(float))
    (tmp_path / "scenes").mkdir()
    out = tmp_path / "scenes" / "cell.toml"
    argv = ["trace", str(tmp_path / "actin.png"), "--pixel-size", "0.01", "--mask", str(tmp_path / "cell.png")]
    assert main([*argv, "--out", str(out)]) == 0
    scene = load_scene(out)
    assert scene.domain.shape == "mask" and scene.domain.file == str((tmp_path / "cell.png").resolve())
    assert tomllib.loads(out.read_text())["domain"]["file"] == "../cell.png"  # relative to the scene file
    assert len(scene.fibers) == 2  # both cut at the outline (the horizontal one leaves the cell)
    outline = boundary_curve(scene.domain, 0.04)
    n = len(outline)
    edges = np.column_stack([np.arange(n), (np.arange(n) + 1) % n])
    for f in scene.fibers:
        assert inside_polygon(np.asarray(f.points), outline, edges).all()
    # the horizontal fiber spans the cell: its ends within a few pixels of the outline
    horizontal = max(scene.fibers, key=lambda f: np.ptp(np.asarray(f.points)[:, 0]))
    assert np.ptp(np.asarray(horizontal.points)[:, 0]) > 0.01 * (2 * 60 - 8)


def test_trace_command_refuses_a_missing_image_in_one_line(tmp_path, capsys):
    from femfib.cli import main

    code = main(["trace", str(tmp_path / "none.png"), "--pixel-size", "1", "--out", str(tmp_path / "f.toml")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "none.png" in err[0] and "does not exist" in err[0]
    assert not (tmp_path / "f.toml").exists()
