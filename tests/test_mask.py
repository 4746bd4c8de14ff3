"""Mask domains: `domain = { shape = "mask", file, pixel_size, origin, threshold, invert }`.

The traced outline is checked against a shape known analytically (a disk rasterised at 100 × 100
pixels, radius 40 pixels, no anti-aliasing): area and centred-spot max flow speed (FEM) within
0.5 % of the disk's own; the pixel geometry convention on a block of pixels; image formats; and
every error and warning.
"""

import dataclasses
import math
import re
import subprocess
import sys
import warnings
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

import femfib
from femfib import load_scene
from femfib.geometry.mask import read_mask_image, trace_mask
from femfib.scene import Domain
from femfib.scene.checks import SceneError
from femfib.scene.toml import scene_to_dict

REPO = Path(__file__).resolve().parents[1]
N, R_PX = 100, 40  # the rasterised disk: 100 × 100 pixels of size 1/100, radius 40 pixels (0.4)


def disk_image(n=N, r_px=R_PX, supersample=1, dtype=np.uint8):
    c = (np.arange(n * supersample) + 0.5) / supersample
    X, Y = np.meshgrid(c, c)
    inside = (np.hypot(X - n / 2, Y - n / 2) < r_px).reshape(n, supersample, n, supersample).mean(axis=(1, 3))
    return np.round(np.iinfo(dtype).max * inside).astype(dtype)


def spot_scene(domain, h=0.03):
    return {
        "name": "spot",
        "domain": domain,
        "network": {"mu": 0.6, "lam": 0.4},
        "myosin": {"bound": [{"gaussian": {"center": [0.5, 0.5], "width": 0.1}}]},
        "time": {"dt": 1e-3, "end": 0.0},
        "solver": {"method": "fem", "mesh_size": h},
    }


def mask(path, **kw):
    return {"shape": "mask", "file": str(path), "pixel_size": 1.0 / N, **kw}


def test_rasterised_disk_gives_the_disk_area_and_spot_flow(tmp_path):
    iio.imwrite(tmp_path / "disk.png", disk_image())
    disk = femfib.simulate(spot_scene({"shape": "disk", "center": [0.5, 0.5], "radius": 0.4}))
    traced = femfib.simulate(spot_scene(mask(tmp_path / "disk.png")))
    a_disk, a_mask = disk.model.mesh.area, traced.model.mesh.area
    assert abs(a_mask / (math.pi * 0.4**2) - 1) < 5e-3
    assert abs(a_mask / a_disk - 1) < 5e-3
    v_disk, v_mask = disk.series["max_speed"][0], traced.series["max_speed"][0]
    assert abs(v_mask / v_disk - 1) < 5e-3
    # and the traced outline is round: every point at radius 0.4 to a fraction of a pixel
    P = trace_mask(
        Domain(**{k: tuple(v) if isinstance(v, list) else v for k, v in mask(tmp_path / "disk.png").items()})
    )
    r = np.hypot(*(P.outline - 0.5).T)
    assert np.all(np.abs(r - 0.4) < 0.5 / N)


def test_pixel_geometry_convention(tmp_path):
    # a block of rows 10..29, columns 50..89 of a 60 × 120 image; origin (2, -1), pixel size 0.5
    img = np.zeros((60, 120), np.uint8)
    img[10:30, 50:90] = 255
    iio.imwrite(tmp_path / "block.png", img)
    dom = Domain(shape="mask", file=str(tmp_path / "block.png"), pixel_size=0.5, origin=(2.0, -1.0))
    P = trace_mask(dom).outline
    H, s, (x0, y0) = 60, 0.5, (2.0, -1.0)
    # x ∈ x0 + s·[c, c + 1], y ∈ y0 + s·[H − 1 − r, H − r]: the block's edges are pixel edges
    assert P[:, 0].min() == pytest.approx(x0 + s * 50) and P[:, 0].max() == pytest.approx(x0 + s * 90)
    assert P[:, 1].min() == pytest.approx(y0 + s * (H - 30)) and P[:, 1].max() == pytest.approx(y0 + s * (H - 10))
    area = 0.5 * np.sum(P[:, 0] * np.roll(P[:, 1], -1) - np.roll(P[:, 0], -1) * P[:, 1])
    assert area > 0  # counter-clockwise
    assert area == pytest.approx(20 * 40 * s * s, rel=2e-3)  # marching squares cuts the 4 corners (½ px² each)


def test_formats_colour_16_bit_tiff_and_invert(tmp_path):
    grey = disk_image(supersample=4)
    iio.imwrite(tmp_path / "grey.png", grey)
    rgb = np.stack([grey, grey, grey], axis=-1)
    iio.imwrite(tmp_path / "rgb.png", rgb)
    iio.imwrite(tmp_path / "deep.tif", disk_image(supersample=4, dtype=np.uint16))
    iio.imwrite(tmp_path / "dark.png", 255 - grey)
    assert read_mask_image(tmp_path / "rgb.png") == pytest.approx(read_mask_image(tmp_path / "grey.png"), abs=1e-3)
    assert read_mask_image(tmp_path / "deep.tif").max() == 1.0
    ref = trace_mask(Domain(shape="mask", file=str(tmp_path / "grey.png"), pixel_size=0.01)).outline
    for name, kw in (("rgb.png", {}), ("deep.tif", {}), ("dark.png", {"invert": True})):
        P = trace_mask(Domain(shape="mask", file=str(tmp_path / name), pixel_size=0.01, **kw)).outline
        assert len(P) == len(ref) and np.abs(P - ref).max() < 0.01 * 0.01, name
    # anti-aliased edge: the grey levels place the outline to a small fraction of a pixel
    r = np.hypot(*(ref - 0.5).T)
    assert np.abs(r - 0.4).max() < 0.2 * 0.01  # measured 0.12 pixel (4 × 4 supersampled edge: 17 grey levels)
    # colour → luminance: pure green counts 0.7154, pure blue 0.0721
    col = np.zeros((20, 20, 3), np.uint8)
    col[5:15, 5:15, 1] = 255
    col[0:3, 0:3, 2] = 255
    iio.imwrite(tmp_path / "green.png", col)
    assert read_mask_image(tmp_path / "green.png")[10, 10] == pytest.approx(0.7154, abs=1e-3)
    assert read_mask_image(tmp_path / "green.png")[1, 1] == pytest.approx(0.0721, abs=1e-3)


def test_mask_scene_round_trips_and_refers_to_its_file_relative_to_the_scene(tmp_path):
    from femfib.scene.toml import to_toml

    iio.imwrite(tmp_path / "cell.png", disk_image())
    (tmp_path / "s.toml").write_text(
        '[domain]\nshape = "mask"\nfile = "cell.png"\npixel_size = 0.01\n'
        '[network]\nmu = 0.6\n[[fiber]]\nname = "ring"\nboundary = { offset = 0.05 }\n'
        '[solver]\nmethod = "fem"\nmesh_size = 0.05\n'
    )
    s = load_scene(tmp_path / "s.toml")
    assert s.domain.file == str((tmp_path / "cell.png").resolve())
    assert s.domain.threshold == 0.5 and s.domain.invert is False and s.domain.origin == (0.0, 0.0)
    assert np.allclose(np.hypot(*(np.asarray(s.fibers[0].points) - 0.5).T), 0.35, atol=0.5 / N)
    d = scene_to_dict(s)
    assert d["domain"] == {
        "shape": "mask",
        "file": s.domain.file,
        "pixel_size": 0.01,
        "origin": [0.0, 0.0],
        "threshold": 0.5,
        "invert": False,
    }
    (tmp_path / "again.toml").write_text(to_toml(d))
    assert dataclasses.replace(load_scene(tmp_path / "again.toml"), source=None) == dataclasses.replace(s, source=None)


@pytest.mark.parametrize(
    "domain, key, reason",
    [
        ({"shape": "mask"}, "domain.file", "needs the image file"),
        ({"shape": "mask", "file": "nope.png"}, "domain.file", "does not exist"),
        ({"shape": "mask", "file": "text.png"}, "domain.file", "cannot be read as an image"),
        ({"shape": "mask", "file": "black.png"}, "domain.file", "no foreground"),
        ({"shape": "mask", "file": "white.png", "invert": True}, "domain.file", "no foreground"),
        ({"shape": "mask", "file": "disk.png", "pixel_size": 0.0}, "domain.pixel_size", "must be > 0"),
        ({"shape": "mask", "file": "disk.png", "threshold": 1.0}, "domain.threshold", r"\[0, 1\)"),
        ({"shape": "mask", "file": "disk.png", "threshold": "half"}, "domain.threshold", "must be a number"),
        ({"shape": "mask", "file": "disk.png", "invert": 1}, "domain.invert", "true or false"),
        ({"shape": "mask", "file": "disk.png", "radius": 0.4}, "domain.radius", "unknown key"),
        ({"shape": "mask", "file": "disk.png", "origin": [0.0]}, "domain.origin", "pair"),
    ],
)
def test_errors_name_the_key(tmp_path, domain, key, reason):
    iio.imwrite(tmp_path / "disk.png", disk_image())
    iio.imwrite(tmp_path / "black.png", np.zeros((20, 20), np.uint8))
    iio.imwrite(tmp_path / "white.png", np.full((20, 20), 255, np.uint8))
    (tmp_path / "text.png").write_text("not an image")
    d = dict(domain)
    if "file" in d:
        d["file"] = str(tmp_path / d["file"])
    with pytest.raises(SceneError, match=rf"'{re.escape(key)}'.*{reason}"):
        load_scene(spot_scene(d))


def _warnings_of(path, **kw):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        load_scene(spot_scene({"shape": "mask", "file": str(path), "pixel_size": 0.01, **kw}, h=0.05))
    return [str(w.message) for w in caught if issubclass(w.category, UserWarning)]  # not a ResourceWarning of GC


def test_warnings_several_regions_holes_and_border(tmp_path):
    img = disk_image()
    iio.imwrite(tmp_path / "clean.png", img)
    assert _warnings_of(tmp_path / "clean.png") == []
    specks = img.copy()
    specks[2:5, 2:5] = 255
    specks[95:98, 2:5] = 255
    iio.imwrite(tmp_path / "specks.png", specks)
    (w,) = _warnings_of(tmp_path / "specks.png")
    assert "3 separate foreground regions" in w and "largest" in w
    holed = img.copy()
    holed[45:55, 45:55] = 0
    holed[30:33, 60:63] = 0
    iio.imwrite(tmp_path / "holed.png", holed)
    (w,) = _warnings_of(tmp_path / "holed.png")
    assert "2 hole(s)" in w and "ignored" in w
    # holes are filled: the domain's area is the disk's
    with pytest.warns(UserWarning, match="hole"):
        s = load_scene(spot_scene({"shape": "mask", "file": str(tmp_path / "holed.png"), "pixel_size": 0.01}))
    assert trace_mask(s.domain, warn=False).region_pixels == int((img > 127).sum())
    edge = np.zeros((100, 100), np.uint8)
    edge[:, :40] = 255  # a cell cut by the left border of the image
    iio.imwrite(tmp_path / "edge.png", edge)
    (w,) = _warnings_of(tmp_path / "edge.png")
    assert "touches the image border" in w


def test_sample_mask_is_the_committed_drawing_and_traces(tmp_path):
    r = subprocess.run(
        [sys.executable, str(REPO / "meshes" / "sample_cell_mask.py"), "--check"], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stdout + r.stderr
    dom = Domain(shape="mask", file=str(REPO / "meshes" / "sample-cell-mask.png"), pixel_size=1 / 256)
    t = trace_mask(dom, warn=False)
    assert (t.n_regions, t.n_holes, t.touches_border) == (2, 1, False)  # debris and nucleus, as drawn


def test_cli_mask_preview(tmp_path):
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "femfib.cli",
            "mask",
            str(REPO / "meshes" / "sample-cell-mask.png"),
            "--pixel-size",
            "0.00390625",
            "--mesh-size",
            "0.03",
            "--out",
            str(tmp_path / "p.png"),
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "p.png").stat().st_size > 10_000
    assert "2 region(s), 1 hole(s)" in r.stdout and 'shape = "mask"' in r.stdout
    assert "separate foreground regions" in r.stderr
    bad = subprocess.run(
        [sys.executable, "-m", "femfib.cli", "mask", str(tmp_path / "nope.png")],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert bad.returncode == 2 and "domain.file" in bad.stderr
