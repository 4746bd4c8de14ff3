"""The cut-resolution study at its coarse preset: a cut whose gap (one segment, Δq = 0.05 here) is
narrower than the discretisation's kernel leaves the two pieces' opposite pulls on the same grid
faces, and the pieces hardly retract; resolve the gap and they do. FEM P2 with the hydrodynamic
radius of the resolving grid has an element 2.3 gaps wide, and retracts between the two."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from studies.cut_resolution import cut_resolution as study  # noqa: E402


def test_an_unresolved_cut_barely_retracts_and_a_resolved_one_does(tmp_path):
    res = study.run("coarse")
    assert all(r["status"] == "completed" for r in res["rows"])
    rows = {r["run"]: r for r in res["rows"] if r["remove"] == 0}
    end = f"retraction_t{res['preset'].end:g}"
    coarse, fine, fem = rows["FD 16²"], rows["FD 48²"], rows["FEM P2, r_h of 48²"]
    assert coarse["kernel_over_gap"] > 4 and fine["kernel_over_gap"] < 2
    assert 0 < coarse[end] < 0.25 * fine[end]  # measured 0.00085 against 0.00742
    assert coarse[end] < fem[end] < fine[end]  # measured 0.00323
    assert abs(fem["r_h"] - fine["r_h"]) < 1e-12  # the same self-mobility: the difference is the kernel's width
    # a wider cut (2 more nodes: gap 0.15) is resolved by both: FEM and FD at the same r_h agree
    wide = {r["run"]: r for r in res["rows"] if r["remove"] == 2}
    assert wide["FD 48²"]["kernel_over_gap"] < 1 and wide["FEM P2, r_h of 48²"]["kernel_over_gap"] < 1
    assert abs(fem[end] / fine[end] - 1) > 0.5  # the one-segment cut: measured −56 %
    assert abs(wide["FEM P2, r_h of 48²"][end] / wide["FD 48²"][end] - 1) < 0.1  # measured −7 %
    assert wide["FD 16²"][end] > 5 * coarse[end]  # FD 16² now retracts (measured 8.4×)
    study.write(res, tmp_path)
    assert (tmp_path / "retraction.csv").exists() and (tmp_path / "retraction.png").exists()


def test_a_cut_narrower_than_the_kernel_is_flagged():
    import dataclasses
    import warnings

    import pytest

    from femfib.stepping.stepper import UnresolvedCutWarning

    p = dataclasses.replace(study.PRESETS["coarse"], end=0.25)
    with pytest.warns(UnresolvedCutWarning, match=r"gap of 0\.0499.*5\.0 gaps"):
        study.femfib.simulate(study.scene(p, {"method": "fd", "grid": 16}), progress=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UnresolvedCutWarning)
        study.femfib.simulate(study.scene(p, {"method": "fd", "grid": 48}), progress=False)  # 1.7 gaps: resolved
