"""Fibers in the network: sign checks, ablation, the coupling schemes against each other."""

import numpy as np
import pytest

import femfib
from femfib.stepping.stepper import SimulationError


def fiber_scene(coupling="fpi", xi=0.018, Fs=0.5, v0=15.0, KE=2.0, end=0.1, grid=32, method="fd", tol=1e-5, **extra):
    d = {
        "name": "fig5-small",
        "network": {"mu": 0.6, "lam": 0.4},
        "fiber": [
            {
                "name": "f",
                "points": [[0.125, 0.1], [0.875, 0.1]],
                "n_points": 24,
                "KE": KE,
                "xi": xi,
                "Fs": Fs,
                "v0": v0,
            }
        ],
        "time": {"dt": 1e-3, "end": end},
        "solver": {
            "method": method,
            "grid": grid,
            "mesh_size": 0.1,
            "fiber_mesh_size": 0.04,
            "coupling": coupling,
            "tol": tol,
        },
    }
    d["solver"].update(extra)
    return d


def test_contractile_fiber_in_passive_network_shortens_and_drags_the_network():
    run = femfib.simulate(fiber_scene(end=0.05))
    L = run.series["length:f"]
    assert L[-1] < L[0] and np.all(np.diff(L) < 0)
    # the network next to the right half of the fiber moves left with it (toward the fiber's centre)
    v = run.velocity([[0.7, 0.12], [0.3, 0.12]], frame=1)
    assert v[0, 0] < 0 < v[1, 0]


def test_implicit_matches_tight_fpi_where_both_converge():
    Lf = femfib.simulate(fiber_scene("fpi", tol=1e-11)).series["length:f"]
    Li = femfib.simulate(fiber_scene("implicit", tol=1e-11)).series["length:f"]
    assert np.abs(Li - Lf).max() / Lf[0] < 1e-7


def test_fpi_divergence_is_reported_and_implicit_runs_there():
    # ξ far above the FPI limit at this resolution
    with pytest.raises(SimulationError, match="fixed-point iteration did not converge.*implicit"):
        femfib.simulate(fiber_scene("fpi", xi=2.0, end=0.01))
    run = femfib.simulate(fiber_scene("implicit", xi=2.0, end=0.05))
    L = run.series["length:f"]
    assert np.all(np.isfinite(L)) and L[-1] < L[0]


def test_explicit_without_velocity_dependent_forces_is_one_solve_per_step():
    run = femfib.simulate(fiber_scene("fpi", xi=0.0, Fs=0.0, end=0.01))
    assert np.all(run.series["iterations"] == 1)  # no FPI when nothing depends on the velocity


def test_ablation_splits_the_fiber_and_the_pieces_retract():
    d = fiber_scene("implicit", end=0.06)
    d["fiber"][0]["adhesion"] = {"k": 100.0, "nodes": "ends"}
    d["event"] = [{"time": 0.02, "ablate": {"fiber": "f", "after_node": 11}}]
    run = femfib.simulate(d)
    s = run.series
    # the original columns first, in order; the later additions after them
    assert list(s) == [
        "time",
        "max_speed",
        "iterations",
        "length:f",
        "length:f.0",
        "length:f.1",
        "dt",
        "network_speed",
        "fiber_speed",
    ]
    t = s["time"]
    before, after = t < 0.02 - 1e-9, t > 0.02 + 1e-9
    assert np.all(np.isnan(s["length:f.0"][before])) and np.all(np.isnan(s["length:f"][after]))
    assert run.fibers["f.0"].shape[1:] == (12, 2) and run.fibers["f.1"].shape[1:] == (12, 2)
    for piece in ("f.0", "f.1"):
        Lp = s[f"length:{piece}"][t >= 0.02 - 1e-9]
        assert Lp[-1] < Lp[0]  # each piece contracts after the cut
    # the pieces retract toward their adhered ends: the cut ends move apart
    X0, X1 = run.fibers["f.0"], run.fibers["f.1"]
    gap = X1[:, 0, 0] - X0[:, -1, 0]
    assert gap[-1] > gap[0]


def test_fem_fiber_runs_with_implicit_coupling_where_fpi_diverges():
    with pytest.raises(SimulationError, match="fixed-point"):
        femfib.simulate(fiber_scene("fpi", method="fem", xi=0.018, end=0.005))
    run = femfib.simulate(fiber_scene("implicit", method="fem", xi=0.018, end=0.02))
    assert run.series["length:f"][-1] < 0.75


def test_stiff_forces_implicit_allow_a_large_step_for_a_bent_fiber():
    s = np.linspace(-0.3, 0.3, 41)
    pts = [[0.5 + x, 0.5 - 0.05 * np.cos(np.pi * x / 0.6)] for x in s]
    d = {
        "network": {"mu": 0.19, "lam": 0.127},
        "fiber": [{"name": "b", "points": pts, "n_points": 30, "KE": 100.0, "KB": 0.02}],
        "time": {"dt": 2e-3, "end": 0.1},
        "solver": {"method": "fd", "grid": 32, "coupling": "implicit", "stiff_forces": "implicit"},
    }
    run = femfib.simulate(d)
    X = run.fibers["b"]
    assert np.all(np.isfinite(X))
    sag = lambda Y: Y[:, 1].max() - Y[:, 1].min()
    assert sag(X[-1]) < sag(X[0])  # it straightens
    d["solver"]["stiff_forces"] = "explicit"
    d["solver"]["coupling"] = "explicit"
    with pytest.raises(SimulationError):
        femfib.simulate(d)  # the same step with explicit forces blows up


def test_fastest_away_is_the_maximum_outside_the_near_mask():
    """network_speed's search (fastest unknowns first, nearest fiber point by a k-d tree) against
    the mask of every unknown within d of a point, by all distances, on scattered unknowns and
    clustered points."""
    from femfib.stepping.diagnostics import fastest_away

    rng = np.random.default_rng(3)
    for trial in range(20):
        xy = rng.random((4000, 2))
        pts = 0.5 + 0.1 * rng.normal(size=(rng.integers(1, 300), 2))
        # the fastest unknowns sit next to the points, as next to a point load
        dist = np.min(np.linalg.norm(xy[:, None] - pts[None], axis=2), axis=1)
        speed = np.exp(-dist / 0.05) + 1e-3 * rng.random(len(xy))
        d = float(rng.choice([0.01, 0.05, 0.2, 2.0]))
        mask = dist > d  # farther than d from every point
        ref = float(speed[mask].max()) if mask.any() else np.nan
        got = fastest_away(xy, speed, pts, d)
        assert (np.isnan(ref) and np.isnan(got)) or got == ref, (trial, d, got, ref)
