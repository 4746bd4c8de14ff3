"""Fig 4 (isolated stress fiber under linear drag): the coarse preset of the study, checked
against the paper's closed forms τ_L = (ξ + F_s/v0)/K_E, L∞ = L0(1 − F_s/K_E), τ_C ∝ ν L⁴/K_B."""

import numpy as np
import pytest

import femfib
from studies.fig4_isolated_fiber import fig4_isolated_fiber as study


@pytest.fixture(scope="module")
def coarse(tmp_path_factory):
    out = tmp_path_factory.mktemp("fig4")
    results = study.main(["--preset", "coarse", "--out", str(out)])
    return results, out


def test_coarse_preset_runs_and_writes(coarse):
    results, out = coarse
    assert set(results) == {"paper", "femfib"}
    assert results["paper"]["fig4a"]["tau_L"] == pytest.approx(0.092)
    assert set(results["femfib"]) == {"fig4a", "fig4b", "fig4cd"}
    for name in (
        "fig4a.png",
        "fig4b.png",
        "fig4c.png",
        "fig4d.png",
        "fig4a_length.csv",
        "fig4b_tau.csv",
        "fig4d_tau.csv",
    ):
        assert (out / name).stat().st_size > 0, name


def test_tau_L_on_theory_line_over_fig4b_sweep(coarse):
    b = coarse[0]["femfib"]["fig4b"]
    rows = b["by_KE"] + b["by_xi"]
    assert len({(r["KE"], r["xi"]) for r in rows}) >= 5  # a real sweep of K_E and ξ
    for r in rows:
        assert r["tau_L"] == pytest.approx((r["xi"] + r["Fs"] / r["v0"]) / r["KE"], rel=0.02), r
    assert b["slope_tau_vs_KE"] == pytest.approx(-1.0, abs=0.02)
    assert b["slope_tau_vs_xi_eff"] == pytest.approx(1.0, abs=0.02)


def test_fig4a_time_scale_and_telescopic_profile(coarse):
    a = coarse[0]["femfib"]["fig4a"]["main"]
    assert a["tau_L_theory"] == pytest.approx(0.0917, abs=1e-4)
    assert a["tau_L"] == pytest.approx(a["tau_L_theory"], rel=0.02)
    assert a["profile_r2"] > 0.99


def test_final_length(coarse):
    ours = coarse[0]["femfib"]
    a = ours["fig4a"]["main"]
    assert a["L_final"] == pytest.approx(0.5 * (1 - 1.0 / 4.0), rel=0.01)
    for r in ours["fig4b"]["by_KE"] + ours["fig4b"]["by_xi"]:
        assert r["L_final"] == pytest.approx(0.5 * (1 - r["Fs"] / r["KE"]), rel=0.01), r


def test_tau_C_slopes(coarse):
    c = coarse[0]["femfib"]["fig4cd"]
    assert c["slope_tau_vs_KB"] == pytest.approx(-1.0, abs=0.15)
    assert c["slope_tau_vs_nu"] == pytest.approx(1.0, abs=0.15)
    for r in c["by_KB"] + c["by_nu"]:
        assert r["C_max_end"] < 0.5 * r["C_max_0"]  # it did straighten
        assert r["dt"] <= r["dt_stable"]


def test_drag_slows_contraction_as_estimated():
    """With the authors' default drag (ν = 1 per length) τ_L misses the ν → 0 formula by more
    than 2 %; the slowest-mode estimate (ξ + F_s/v0 + ν L²/π²)/K_E accounts for it."""
    p = study.PRESETS["coarse"]
    r = study.contract(4.0, 0.05, 0.5, p, drag_per_length=1.0)
    assert abs(r["rel_dev"]) > 0.02
    assert r["tau_L"] == pytest.approx(r["tau_L_drag_estimate"], rel=0.02)


def test_relax_matches_femfib_simulate():
    """The study's fast loop for the bending fiber makes femfib's own update."""
    scene = study.bending_scene(KB=0.02, nu=3.0, n_points=12, dt=1e-5, end=300 * 1e-5)
    run = femfib.simulate(scene, progress=False)
    _, frames = study.relax(scene, every=1)
    assert frames.shape == run.fibers["fiber"].shape
    np.testing.assert_allclose(frames, run.fibers["fiber"], rtol=0, atol=1e-12)


def test_stable_dt_is_the_forward_euler_limit():
    """Below the computed limit the explicit run converges to the small-dt answer; above it a
    node-scale zigzag grows (it saturates nonlinearly rather than overflowing) and spoils it."""
    p = study.PRESETS["coarse"]
    dt = study.stable_dt(study.bending_scene(0.02, 3.0, p.bend_points, 1.0, 1.0))
    T = 3000 * dt

    def final(factor):
        n = int(round(T / (factor * dt)))
        with np.errstate(all="ignore"):
            _, frames = study.relax(study.bending_scene(0.02, 3.0, p.bend_points, T / n, T), every=n)
        return frames[-1]

    ref = final(0.5)
    assert np.abs(final(0.95) - ref).max() < 1e-3
    assert not np.abs(final(1.3) - ref).max() < 1e-2
