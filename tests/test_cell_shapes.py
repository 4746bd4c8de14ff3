"""The cell_shapes study (Fig 2 and Fig 3b on non-rectangular cells, FEM): its coarse preset runs,
every shape's flow is finite and centripetal, and the square's FEM flow matches the FD reference."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # `studies` is a top-level package beside `femfib`, not installed
    sys.path.insert(0, str(ROOT))

from studies.cell_shapes import cell_shapes  # noqa: E402


@pytest.fixture(scope="module")
def coarse():
    return cell_shapes.run("coarse")


def test_every_shape_flows_toward_its_spot(coarse):
    flows = coarse["femfib-fem"]["flow"]
    shapes = {r["shape"] for r in flows}
    assert shapes == set(cell_shapes.PRESETS["coarse"]["shapes"])
    for r in flows:
        assert r["finite"] and np.isfinite(r["max_speed"]) and r["max_speed"] > 0.0, r["shape"]
        # 0.15 left of the spot the network moves right (+x), 0.15 right of it moves left
        assert r["u_left"] > 0.0 and r["u_right"] < 0.0, (r["shape"], r["spot"], r["u_left"], r["u_right"])


def test_square_fem_max_speed_within_2_percent_of_fd(coarse):
    fem = [r for r in coarse["femfib-fem"]["flow"] if r["shape"] == "square"]
    fd = coarse["femfib-fd (square)"]["flow"]
    assert fem and fd
    for a, b in zip(fem, fd):
        assert a["mu"] == b["mu"]
        assert abs(a["max_speed"] / b["max_speed"] - 1.0) < 0.02  # measured 0.3% at h = 1/12 vs 128²


def test_front_spot_edge_effect_and_fig3b_runs(coarse):
    front = [r for r in coarse["femfib-fem"]["flow"] if r["spot"] == "front"]
    assert front and all(r["near_far_ratio"] > 1.0 for r in front)  # faster between spot and near edge
    for c in coarse["femfib-fem"]["myosin"] + coarse["femfib-fd (square)"]["myosin"]:
        assert c["status"] in ("cap", "steady") and np.isfinite(c["bound_amplitude"]) and c["bound_amplitude"] > 0.0


def test_tables_and_figures_written(coarse, tmp_path):
    cell_shapes.write(coarse, tmp_path)
    for name in (
        "flow.csv",
        "myosin.csv",
        "myosin_series.csv",
        "flow_table.csv",
        "myosin_table.csv",
        "cell_shapes_flow.png",
        "cell_shapes_myosin.png",
    ):
        assert (tmp_path / name).stat().st_size > 0
    assert "| square (FD) |" in cell_shapes.summary(coarse)


def test_results_are_kept_as_data_and_redraw_from_it(coarse, tmp_path):
    """--redraw reads results.npz (data: nothing in it runs code) back to the same tables."""
    from femfib.io.checkpoint import load_data, save_data

    save_data(tmp_path / "results.npz", coarse)
    back = load_data(tmp_path / "results.npz")
    assert cell_shapes.summary(back) == cell_shapes.summary(coarse)
    frames = [r["frame"] for r in back["femfib-fem"]["flow"] if "frame" in r]
    originals = [r["frame"] for r in coarse["femfib-fem"]["flow"] if "frame" in r]
    assert frames and all(np.array_equal(a["points"], b["points"]) for a, b in zip(frames, originals))
