"""The implicit coupling and the linearised implicit fiber forces: where FPI fails, and the order."""

import numpy as np
import pytest

import femfib
from studies.implicit_coupling import implicit_coupling as study


@pytest.fixture(scope="module")
def coarse():
    return study.run("coarse", out=None)["femfib"]


def test_fpi_limit_is_where_the_spectral_radius_says(coarse):
    check = coarse["fpi_check_fd"]
    assert check["runs_below"] and not check["runs_above"]


def test_implicit_runs_ten_times_above_the_fpi_limit(coarse):
    r = coarse["implicit_at_10x"]
    assert r["ran"] and r["L_end"] < 0.75


def test_implicit_equals_fpi_where_both_converge(coarse):
    assert coarse["implicit_vs_fpi"]["max_relative_difference_L"] < 1e-6


def _bent_isolated(dt, end=0.02):
    s = np.linspace(-0.3, 0.3, 41)
    pts = [[0.5 + x, 0.5 - 0.05 * np.cos(np.pi * x / 0.6)] for x in s]
    d = {
        "fiber": [{"name": "b", "points": pts, "n_points": 24, "KE": 100.0, "KB": 0.02, "drag": 0.05}],
        "time": {"dt": dt, "end": end, "save_every": end},
        "solver": {"coupling": "implicit", "stiff_forces": "implicit"},
    }
    return femfib.simulate(d).fibers["b"][-1]


def test_linearised_backward_euler_is_first_order_and_stable_beyond_the_explicit_limit():
    ref = _bent_isolated(2.5e-5)
    dts = np.array([4e-4, 2e-4, 1e-4])
    errs = np.array([np.abs(_bent_isolated(dt) - ref).max() for dt in dts])
    order = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert 0.85 < order < 1.3, (order, errs)
    # the explicit step at the coarsest dt is unstable for this fiber
    s = np.linspace(-0.3, 0.3, 41)
    d = {
        "fiber": [
            {
                "name": "b",
                "points": [[0.5 + x, 0.5 - 0.05 * np.cos(np.pi * x / 0.6)] for x in s],
                "n_points": 24,
                "KE": 100.0,
                "KB": 0.02,
                "drag": 0.05,
            }
        ],
        "time": {"dt": 4e-4, "end": 0.02},
        "solver": {"coupling": "explicit", "stiff_forces": "explicit"},
    }
    try:
        X = femfib.simulate(d).fibers["b"][-1]
        assert not np.all(np.abs(X) < 10)  # blew up without non-finite values
    except femfib.SimulationError:
        pass
    # stiff_forces = "auto" (the default) sees dt λ_max(M K) past the explicit limit: implicit, stable
    d["solver"].pop("stiff_forces")
    run = femfib.simulate(d)
    assert run.status == "completed" and np.all(np.abs(run.fibers["b"][-1]) < 1)
    assert any("stiff_forces = auto chose implicit" in c for c in run.choices), run.choices


def test_linearised_trapezoidal_rule_is_second_order():
    def final(dt):
        s = np.linspace(-0.3, 0.3, 41)
        pts = [[0.5 + x, 0.5 - 0.05 * np.cos(np.pi * x / 0.6)] for x in s]
        d = {
            "fiber": [{"name": "b", "points": pts, "n_points": 24, "KE": 100.0, "KB": 0.02, "drag": 0.05}],
            "time": {"dt": dt, "end": 0.02, "save_every": 0.02},
            "solver": {"coupling": "implicit", "stiff_forces": "trapezoidal"},
        }
        return femfib.simulate(d).fibers["b"][-1]

    ref = final(2.5e-5)
    dts = np.array([1e-3, 5e-4, 2.5e-4])
    errs = np.array([np.abs(final(dt) - ref).max() for dt in dts])
    order = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert order > 1.7, (order, errs)
