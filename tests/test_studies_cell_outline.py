"""The cell-outline fiber study (studies/cell_outline_fibers): its coarse preset runs every cell,
the ablated pieces retract as the flagship's do, and the table, checks and figures are written.

The coarse preset's τ_L fits span less than one τ_L and its meshes are coarse: the assertions are on
what holds there (retraction, an apparent F_s/K_E below the true 0.2 as in the paper's S4, the
square's myosin shifting away from the cut fiber), not on its numbers.
"""

import csv

import numpy as np
import pytest

from studies.cell_outline_fibers import cell_outline_fibers as study

# the sample mask's debris and nucleus are drawn on purpose (tests/test_mask.py checks the warnings)
pytestmark = pytest.mark.filterwarnings("ignore:mask 'sample-cell-mask.png'")


@pytest.fixture(scope="module")
def coarse(tmp_path_factory):
    out = tmp_path_factory.mktemp("cell_outline_fibers")
    return study.run("coarse", out=out)["femfib-fem"], out


def test_every_cell_runs_and_its_cut_piece_retracts(coarse):
    res, _ = coarse
    p = study.PRESETS["coarse"]
    assert [r["cell"] for r in res["cells"]] == list(study.CELLS)
    for r in res["cells"] + [res["convergence"]["fine"], res["fem_vs_fd"]["fd"]]:
        run = r["_run"]
        assert run.status == "completed", r["cell"]
        piece = next(k for k in run.series if k.startswith("length:") and k.endswith(".0"))
        L, t = run.series[piece], run.series["time"]
        first = int(np.argmax(np.isfinite(L)))  # the piece exists from the cut on
        assert t[first] == pytest.approx(p.t_cut, abs=p.save_every)
        fit_start = int(np.argmax(t >= p.t_cut + p.fit_delay))
        assert L[fit_start] < L[first], r["cell"]  # it retracts after the cut
        assert r["tau_L"] > 0 if r["fit_monotone"] else np.isnan(r["tau_L"]), r["cell"]
    square, fd = res["cells"][0], res["fem_vs_fd"]["fd"]
    for r in (square, fd):  # the flagship's geometry: a clean retraction to below the rest length
        assert r["fit_monotone"] and r["final_length"] < r["piece_rest_length"]
        assert 0.05 < r["apparent_Fs_over_KE"] < 0.2  # below the true F_s/K_E, as in Fig S4
    assert square["tau_L_vs_square"] == 1.0
    assert square["myosin_shift_x"] > 0  # myosin shifts away from the cut (left) fiber


def test_tables_and_figures_are_written(coarse):
    res, out = coarse
    rows = list(csv.DictReader(open(out / "cells.csv")))
    assert [r["cell"] for r in rows] == list(study.CELLS)
    checks = list(csv.DictReader(open(out / "checks.csv")))
    assert len(checks) == 3 and checks[1]["check"].startswith("FEM vs FD")
    assert float(checks[1]["relative"]) == pytest.approx(res["fem_vs_fd"]["tau_L_relative_difference"])
    for f in ("cells_snapshots.png", "cells_series.png"):
        assert (out / f).stat().st_size > 10_000
    assert "mesh convergence" in study.summary({"femfib-fem": res})


def test_rows_on_disk_rebuild_the_tables(coarse):
    """Every finished run leaves its row (row_<key>.json): the tables are rebuilt from the folder alone
    (a long preset run in parallel pieces, or stopped early), and a check whose runs are missing is
    left out rather than faked."""
    res, out = coarse
    p = study.PRESETS["coarse"]
    rows = study._rows_from(out, {})
    assert sorted(rows) == sorted(study.run_key(*r) for r in study.runs_of(p))
    again = study._results(p, rows)["femfib-fem"]
    assert again["fem_vs_fd"]["tau_L_relative_difference"] == pytest.approx(
        res["fem_vs_fd"]["tau_L_relative_difference"]
    )
    assert again["convergence"]["tau_L_relative_change"] == pytest.approx(res["convergence"]["tau_L_relative_change"])
    partial = study._results(p, {k: v for k, v in rows.items() if k != study.run_key("square", "fd")})["femfib-fem"]
    assert "fem_vs_fd" not in partial and "convergence" in partial
    assert "FEM vs FD" not in study.summary({"femfib-fem": partial})
    with pytest.raises(SystemExit, match="unknown run"):
        study.run("coarse", out=out, only=["square_fem_2"])


def test_adaptive_preset_scene():
    """The adaptive preset: the paper's times, time.adaptive with its tolerance, L-stable stiff forces."""
    import femfib

    p = study.PRESETS["adaptive"]
    assert (p.t_cut, p.end, p.myosin_prerun) == (30.0, 50.0, 30.0)
    sc = femfib.load_scene(study.scene("square", p))
    assert sc.time.adaptive is not None and sc.time.adaptive.tol == p.adaptive == 1e-4
    assert sc.solver.stiff_forces == "implicit" and sc.solver.coupling == "implicit"
    assert femfib.load_scene(study.scene("square", study.PRESETS["coarse"])).time.adaptive is None
