"""studies/spread_cell_3d, coarse preset: the 2D and 3D spread cells run through the cut, the cut
piece of the left fiber retracts in both, and the table is written."""

import csv

import numpy as np

from studies.spread_cell_3d import spread_cell_3d as study


def test_coarse_preset(tmp_path):
    rows = study.main(["--preset", "coarse", "--out", str(tmp_path)])
    assert [r["model"] for r in rows] == ["2D", "3D slip"]
    for r in rows:
        assert r["status"] == "completed"
        assert r["length_at_end"] < r["length_at_cut"]  # the cut piece retracts
        assert 0 < r["tau_L"] < 20 and np.isfinite(r["final_length_fit"])
        assert r["steps"] > 10 and r["network_unknowns"] > 1000
    assert rows[1]["network_unknowns"] > rows[0]["network_unknowns"]
    assert 0.02 < rows[1]["mean_thickness"] < 0.09  # under the dome of height 0.09
    written = list(csv.DictReader(open(tmp_path / "spread_cell_3d.csv")))
    assert len(written) == 2 and float(written[1]["tau_L"]) > 0
    assert (tmp_path / "spread_cell_3d.png").stat().st_size > 0
    lengths = list(csv.DictReader(open(tmp_path / "cut_piece_length.csv")))
    assert {r["model"] for r in lengths} == {"2D", "3D slip"}
