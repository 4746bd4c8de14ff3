"""femfib fit: the data and parameter errors (one line, exit 2), the node-position series, the naive
isolated fit on an isolated fiber (unbiased there: the paper's τ_L and L∞), a network-corrected fit
recovering the truth from 50 % off, the identifiability report refusing what the data cannot fix,
and the ablation_inference study's coarse preset."""

import math
import tomllib

import numpy as np
import pytest

import femfib
from femfib.cli import main
from femfib.tools.fit import (
    FORWARD_ACCURACY,
    FitError,
    fit,
    forward_tolerance,
    model_series,
    naive_fit,
    parse_bounds,
    read_data,
    resolve_parameters,
)
from femfib.tools.fit_report import write_fit
from femfib.tools.sweep import dask_client

PASSIVE = """name = "passive-recoil"
[network]
mu = 0.6
lam = 0.4
[[fiber]]
name = "fiber"
points = [[0.2, 0.5], [0.8, 0.5]]
n_points = 12
KE = 1.0
xi = 0.035
Fs = 0.2
v0 = 15.0
motion = "slip"
radius = 0.003
adhesion = { k = 100.0, nodes = "ends" }
[[event]]
time = 0.5
ablate = { fiber = "fiber", after_node = 5 }
[time]
dt = 0.02
end = 2.5
save_every = 0.05
adaptive = { tol = 1e-3 }
[solver]
method = "fd"
grid = 16
coupling = "implicit"
stiff_forces = "implicit"
"""


def isolated(KE=4.0, xi=0.3, Fs=1.0, end=0.5):
    """The Fig 4a fiber (no network, small drag) cut at t = 0 near one end: the long piece recoils alone."""
    return {
        "name": "isolated",
        "fiber": [
            {
                "name": "f",
                "points": [[0.25, 0.5], [0.75, 0.5]],
                "n_points": 24,
                "KE": KE,
                "xi": xi,
                "Fs": Fs,
                "v0": 15.0,
                "drag": 1e-6,
            }
        ],
        "event": [{"time": 0.0, "ablate": {"fiber": "f", "after_node": 0}}],
        "time": {"dt": 1e-3, "end": end, "save_every": 0.01},
        # forward Euler, whose dt/2 shift of τ the naive-fit test accounts for: auto would take the
        # stiff forces implicitly here (the string's transverse modes, resisted by the drag 1e-6
        # alone, have dt λ_max(M K) ≈ 7e5; a straight fiber never excites them)
        "solver": {"stiff_forces": "explicit"},
    }


@pytest.fixture
def files(tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text(PASSIVE)
    return tmp_path, scene


def _csv(path, cols):
    names = list(cols)
    n = len(cols[names[0]])
    path.write_text(
        ",".join(names) + "\n" + "\n".join(",".join(str(cols[c][i]) for c in names) for i in range(n)) + "\n"
    )
    return path


def _cli_error(capsys, argv):
    code = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1, err
    return err[0]


# ----------------------------------------------------------------------------- errors


def test_no_matching_column(files, capsys):
    d, scene = files
    data = _csv(d / "d.csv", {"time": [0.1, 0.2, 0.3, 0.4], "length:nope": [1, 1, 1, 1]})
    line = _cli_error(capsys, ["fit", str(scene), str(data), "--fit", "KE", "--out", str(d / "o")])
    assert "column 'length:nope'" in line and "no such series" in line and "length:fiber.0" in line
    only_time = _csv(d / "t.csv", {"time": [0.1, 0.2, 0.3]})
    line = _cli_error(capsys, ["fit", str(scene), str(only_time), "--fit", "KE", "--out", str(d / "o")])
    assert "no column to fit" in line
    bad_node = _csv(d / "n.csv", {"time": [0.1, 0.2, 0.3], "x:fiber.0:40": [0.1, 0.2, 0.3]})
    line = _cli_error(capsys, ["fit", str(scene), str(bad_node), "--fit", "KE", "--out", str(d / "o")])
    assert "'x:fiber.0:40'" in line and "nodes 0..5" in line
    assert not (d / "o").exists()  # no half-written output


def test_too_few_points(files, capsys):
    d, scene = files
    data = _csv(d / "d.csv", {"time": [0.1, 0.2], "length:fiber.0": [0.25, 0.24]})
    line = _cli_error(capsys, ["fit", str(scene), str(data), "--fit", "KE,Fs", "--out", str(d / "o")])
    assert "too few points" in line and "2 time(s)" in line


def test_nan_values(files, capsys):
    d, scene = files
    data = _csv(d / "d.csv", {"time": [0.1, 0.2, 0.3, 0.4], "length:fiber.0": [0.25, "nan", 0.24, 0.23]})
    line = _cli_error(capsys, ["fit", str(scene), str(data), "--fit", "KE", "--out", str(d / "o")])
    assert "column 'length:fiber.0', row 2 (time 0.2): NaN value" in line
    empty_cell = _csv(d / "e.csv", {"time": [0.1, 0.2, 0.3, 0.4], "length:fiber.0": [0.25, 0.24, "", 0.23]})
    assert "row 3" in _cli_error(capsys, ["fit", str(scene), str(empty_cell), "--fit", "KE", "--out", str(d / "o")])


def test_times_outside_the_run(files, capsys):
    d, scene = files
    # the cut is at t = 0.5 and the run ends at 2.5: data times from the cut must lie in [-0.5, 2]
    data = _csv(d / "d.csv", {"time": [0.5, 1.0, 2.5], "length:fiber.0": [0.25, 0.24, 0.23]})
    line = _cli_error(capsys, ["fit", str(scene), str(data), "--fit", "KE", "--out", str(d / "o")])
    assert "time 2.5 (row 3) is outside the run" in line and "[-0.5, 2]" in line
    # before the run began
    with pytest.raises(FitError, match="outside the run"):
        fit(str(scene), {"time": [-1.0, 0.5, 1.0], "length:fiber.0": [0.25, 0.24, 0.23]}, "KE")


def test_fitted_key_that_does_not_exist(files, capsys):
    d, scene = files
    data = _csv(d / "d.csv", {"time": [0.1, 0.2, 0.3, 0.4], "length:fiber.0": [0.25, 0.24, 0.23, 0.22]})
    for key, expect in (
        ("KX", "fitted key 'KX': no such key"),
        ("fiber.nope.KE", "no key 'fiber.nope.KE' (fibers: fiber)"),
        ("network.nu", "no key 'network.nu'"),
        ("name", "not a number"),
    ):
        line = _cli_error(capsys, ["fit", str(scene), str(data), "--fit", key, "--out", str(d / "o")])
        assert expect in line, line
    line = _cli_error(
        capsys, ["fit", str(scene), str(data), "--fit", "KE", "--bounds", "KE=2:10", "--out", str(d / "o")]
    )
    assert "outside its bounds" in line
    line = _cli_error(capsys, ["fit", str(scene), str(data), "--fit", "KE", "--bounds", "KE=2", "--out", str(d / "o")])
    assert "NAME=LO:HI" in line


def test_parameters_short_names_paths_and_bounds():
    base = femfib.scene_to_dict(
        femfib.load_scene(
            {
                **isolated(),
                "fiber": [
                    {"name": "a", "points": [[0.1, 0.5], [0.4, 0.5]], "KE": 2.0, "Fs": 0.5, "drag": 1e-3},
                    {"name": "b", "points": [[0.6, 0.5], [0.9, 0.5]], "KE": 2.0, "Fs": 0.5, "drag": 1e-3},
                ],
                "event": [],
            }
        )
    )
    ke, fs = resolve_parameters(base, "KE,fiber.b.Fs", parse_bounds("KE=0.1:10"))
    assert ke.keys == ("fiber.a.KE", "fiber.b.KE") and (ke.lower, ke.upper, ke.start) == (0.1, 10.0, 2.0)
    assert fs.keys == ("fiber.b.Fs",) and (fs.lower, fs.upper) == (0.0, math.inf)
    with pytest.raises(FitError, match="fitted already"):
        resolve_parameters(base, "KE,fiber.a.KE")
    base["fiber"][1]["KE"] = 3.0
    with pytest.raises(FitError, match="different values"):
        resolve_parameters(base, "KE")
    with pytest.raises(FitError, match="no 'time' column"):
        read_data({"length:a": [1, 2, 3]})


# ----------------------------------------------------------------------------- series, naive fit


def test_node_series_track_the_cut_end():
    run = femfib.simulate(isolated(end=0.1), progress=False)
    t = np.array([0.0, 0.05, 0.1])
    m = model_series(run, ["x:f.1:0", "x:f.1:-1", "y:f.1:0", "length:f.1"], t)
    X = run.fibers["f.1"]
    assert np.allclose(m["x:f.1:0"], X[[0, 5, 10], 0, 0]) and np.allclose(m["x:f.1:-1"], X[[0, 5, 10], -1, 0])
    assert np.allclose(m["y:f.1:0"], 0.5)
    assert np.allclose(m["x:f.1:-1"] - m["x:f.1:0"], m["length:f.1"], rtol=1e-9)  # straight fiber along x
    assert m["x:f.1:0"][2] > m["x:f.1:0"][0]  # the cut end recoils toward the far end


def test_naive_fit_is_unbiased_on_an_isolated_fiber():
    KE, xi, Fs = 4.0, 0.3, 1.0
    run = femfib.simulate(isolated(KE, xi, Fs), progress=False)
    sc = femfib.load_scene(isolated(KE, xi, Fs))
    from femfib.tools.fit import rest_length

    rest = rest_length(sc, "f.1")
    assert rest == pytest.approx(0.5 * 22 / 23)
    nv = naive_fit(run.series["time"], run.series["length:f.1"], rest, 15.0, {"KE": KE})
    # the paper's eq. (tauL) and L∞ = L_rest (1 − F_s/K_E); the drag here is negligible, and forward
    # Euler's decay rate (1 − e^{−dt/τ})/dt makes the fitted τ shorter by dt/2 (to O(dt²/τ))
    dt = 1e-3
    assert nv["tau"] == pytest.approx((xi + Fs / 15.0) / KE - dt / 2, rel=1e-3)
    assert nv["Fs_over_KE"] == pytest.approx(Fs / KE, rel=1e-3)
    assert nv["Fs"] == pytest.approx(Fs, rel=1e-3) and nv["xi"] == pytest.approx(xi - KE * dt / 2, rel=3e-3)


# ----------------------------------------------------------------------------- fits


@pytest.fixture(scope="module")
def client():

    c, cluster = dask_client(2, None)
    yield c
    c.close()
    cluster.close()


def test_isolated_fit_determines_two_combinations_and_refuses_the_third(client, tmp_path):
    """An isolated fiber's recoil is invariant under (K_E, ξ, F_s) → c (K_E, ξ, F_s): the fit must fix
    F_s/K_E and (ξ + F_s/v0)/K_E and refuse intervals for the three parameters themselves."""
    KE, xi, Fs = 4.0, 0.3, 1.0
    run = femfib.simulate(isolated(KE, xi, Fs), progress=False)
    t = np.linspace(0.02, 0.5, 25)
    L = model_series(run, ["length:f.1"], t)["length:f.1"]
    start = isolated(KE * 1.2, xi * 1.2, Fs * 1.2 * 0.9)
    res = fit(start, {"time": t, "length:f.1": L}, "KE,xi,Fs", client=client, progress=False)
    assert not res.determined.any()
    assert all(math.isnan(v) for v in res.stderr)
    assert "do not determine KE, xi, Fs" in res.message and "Fix" in res.message
    det = [c for c in res.combinations if c["determined"]]
    assert len(det) == 2 and not res.combinations[2]["determined"]
    null = np.array(res.combinations[2]["exponents"])  # the scaling direction (1, 1, 1) in log θ
    assert np.allclose(null / null[0], 1.0, atol=0.05)
    KEf, xif, Fsf = res.value
    assert Fsf / KEf == pytest.approx(Fs / KE, rel=1e-3)
    assert (xif + Fsf / 15) / KEf == pytest.approx((xi + Fs / 15) / KE, rel=2e-3)
    write_fit(res, tmp_path / "o")
    doc = tomllib.loads((tmp_path / "o" / "fit.toml").read_text())
    assert doc["parameters"]["KE"]["determined"] is False and "ci95" not in doc["parameters"]["KE"]


def test_passive_network_fit_recovers_the_truth_from_50_percent_off(client, files, tmp_path):
    _, scene = files
    run = femfib.simulate(str(scene), progress=False)
    t = np.linspace(0.1, 2.0, 20)
    L = model_series(run, ["length:fiber.0"], t + 0.5)["length:fiber.0"]
    start = femfib.scene_to_dict(femfib.load_scene(str(scene)))
    start["fiber"][0].update(KE=1.5, Fs=0.1)
    res = fit(start, {"time": t, "length:fiber.0": L}, "KE,Fs", client=client, progress=False)
    assert res.determined.all()
    assert res.value[0] == pytest.approx(1.0, rel=1e-2) and res.value[1] == pytest.approx(0.2, rel=1e-2)
    # batches of p + 1, then the p runs of the second-step check at the optimum
    assert res.forward_runs >= 5 and (res.forward_runs - 2) % 3 == 0
    # the network slows the recoil: the naive isolated fit's implied ξ is far above the true 0.035
    nv = res.naive["length:fiber.0"]
    assert nv["xi"] > 3 * 0.035
    write_fit(res, tmp_path / "o")
    doc = tomllib.loads((tmp_path / "o" / "fit.toml").read_text())
    lo, hi = doc["parameters"]["KE"]["ci95"]
    assert lo < doc["parameters"]["KE"]["value"] < hi
    assert doc["forward_runs"] == res.forward_runs and len(doc["correlation"]["matrix"]) == 2
    assert (tmp_path / "o" / "fit.png").stat().st_size > 10000
    head = (tmp_path / "o" / "fit.csv").read_text().splitlines()[0]
    assert head == "time,length:fiber.0,fit:length:fiber.0,residual:length:fiber.0,naive:length:fiber.0"


def test_cli_fit_end_to_end(files, capsys):
    d, scene = files
    run = femfib.simulate(str(scene), progress=False)
    t = np.linspace(0.1, 2.0, 12)
    L = model_series(run, ["length:fiber.0"], t + 0.5)["length:fiber.0"]
    data = _csv(d / "d.csv", {"time": list(t), "length:fiber.0": list(L), "sigma:length:fiber.0": [1e-3] * len(t)})
    assert main(["fit", str(scene), str(data), "--fit", "Fs", "--out", str(d / "o"), "--quiet", "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "Fs =" in out and "naive isolated-fiber fit" in out
    doc = tomllib.loads((d / "o" / "fit.toml").read_text())
    assert doc["parameters"]["Fs"]["value"] == pytest.approx(0.2, rel=1e-3) and doc["weighted"] is True


def test_help_has_an_example(capsys):
    with pytest.raises(SystemExit):
        main(["fit", "--help"])
    assert "example:" in capsys.readouterr().out


# ----------------------------------------------------------------------------- the study


def test_ablation_inference_coarse(tmp_path):
    from studies.ablation_inference import ablation_inference as study

    res = study.run("coarse", out=tmp_path)["femfib"]["passive"]
    clean = next(r for r in res["rows"] if r["fit"] == "noise-free")
    assert abs(clean["KE_rel_error"]) < 0.01 and abs(clean["Fs_rel_error"]) < 0.01
    cov = next(c for c in res["coverage"] if c["method"].startswith("linearised"))
    assert cov["draws"] == study.PRESETS["coarse"].draws
    assert res["naive"]["naive_xi_rel_bias"] > 1  # the network's drag, read as fiber viscosity
    for f in ("fits.csv", "coverage.csv", "naive_bias.csv", "passive.png"):
        assert (tmp_path / f).exists()


def test_profile_likelihood_interval_matches_the_linear_one_for_a_nearly_linear_parameter(client):
    """One fitted parameter (F_s of an isolated fiber, K_E and ξ known) with known noise: the
    profile-likelihood interval (Δχ² = 3.84) and the linearised one agree to a few per cent."""
    run = femfib.simulate(isolated(end=0.3), progress=False)
    t = np.linspace(0.02, 0.3, 15)
    L = model_series(run, ["length:f.1"], t)["length:f.1"]
    sd = 0.01 * (L[0] - L[-1])
    y = L + np.random.default_rng(3).normal(0, sd, len(L))
    res = fit(
        isolated(Fs=0.7, end=0.3),
        {"time": t, "length:f.1": y, "sigma:length:f.1": np.full(len(t), sd)},
        "Fs",
        client=client,
        progress=False,
        profile=True,
    )
    lo, hi = res.profile["Fs"]["ci95"]
    wlo, whi = res.ci95[0]
    assert lo < res.value[0] < hi
    assert (hi - lo) == pytest.approx(whi - wlo, rel=0.05)
    assert lo == pytest.approx(wlo, abs=0.05 * (whi - wlo)) and hi == pytest.approx(whi, abs=0.05 * (whi - wlo))


# ----------------------------------------------------------------------------- trust: smooth forward runs


def test_forward_runs_are_solved_to_what_the_step_needs():
    """min(solver.tol, FORWARD_ACCURACY h² / n): 125 steps of 0.02 at h = 5e-3 give 2e-10; a scene
    that already asks for less keeps its tolerance."""
    scene = femfib.load_scene(tomllib.loads(PASSIVE))
    assert forward_tolerance(scene, 5e-3) == pytest.approx(FORWARD_ACCURACY * 25e-6 / 125)
    assert forward_tolerance(scene, 5e-3) < scene.solver.tol
    d = tomllib.loads(PASSIVE)
    d["solver"]["tol"] = 1e-12
    assert forward_tolerance(femfib.load_scene(d), 5e-3) == 1e-12


def _recoil(adaptive=True, method="fd"):
    """The passive recoil (true K_E = 1, F_s = 0.2) at its own default tolerances, its two pieces'
    lengths at 20 times after the cut, and the scene started 50 % off."""
    d = tomllib.loads(PASSIVE)
    if not adaptive:
        d["time"].pop("adaptive")
    if method == "fem":
        d["solver"] = {
            "method": "fem",
            "mesh_size": 0.1,
            "fiber_mesh_size": 0.04,
            "coupling": "implicit",
            "stiff_forces": "implicit",
        }
    run = femfib.simulate(d, progress=False)
    t = np.round(np.arange(1, 21) * 0.1, 10)
    data = {"time": t, **model_series(run, ["length:fiber.0", "length:fiber.1"], t + 0.5)}
    d["fiber"][0].update(KE=1.5, Fs=0.1)
    return d, data


@pytest.mark.parametrize("adaptive", [False, True], ids=["fixed-dt", "adaptive"])
def test_noise_free_recoil_recovers_its_parameters(client, adaptive):
    """Noise-free data made by the scene itself: both parameters back to 1e-3 from 50 % off, and the
    estimate does not depend on the forward-difference step (no warning)."""
    start, data = _recoil(adaptive)
    res = fit(start, data, "KE,Fs", client=client, progress=False)
    assert res.determined.all()
    np.testing.assert_allclose(res.value, [1.0, 0.2], rtol=1e-3)
    assert np.all(res.step_shift <= 0.2 * res.stderr)
    assert "finite-difference step" not in res.message


@pytest.mark.slow
def test_noise_free_recoil_recovers_its_parameters_on_fem(client):
    start, data = _recoil(adaptive=False, method="fem")
    res = fit(start, data, "KE,Fs", client=client, progress=False)
    np.testing.assert_allclose(res.value, [1.0, 0.2], rtol=1e-3)


def test_a_rough_forward_model_is_named_and_its_interval_widened(client, monkeypatch):
    """Forward runs left at a loose coupling tolerance (1e-3, as if the fit did not tighten them):
    the second-step check sees the estimate move with the step, warns naming the scene keys to
    tighten, and the reported standard error includes that shift."""
    import femfib.tools.fit as fitting

    start, data = _recoil(adaptive=False)
    monkeypatch.setattr(fitting, "forward_tolerance", lambda scene, rel_step: 1e-3)
    res = fit(start, data, "KE,Fs", client=client, progress=False)
    assert "finite-difference step" in res.message and "solver.tol" in res.message and "time.dt" in res.message
    big = res.step_shift > 0.2 * res.stderr
    assert big.any()
    assert np.all(res.stderr >= res.step_shift - 1e-15)


@pytest.mark.slow
def test_intervals_cover_the_truth_with_one_percent_noise(client):
    """20 noise seeds (1 % of each length, given as sigma): each 95 % interval covers the truth in at
    least 18 of them (studies/ablation_inference/coverage.py; about 4 min here)."""
    from studies.ablation_inference.coverage import coverage

    rows = coverage(20, 0.01, client, log=None)
    for name in ("KE", "Fs"):
        assert sum(r[name][3] for r in rows) >= 18, name


def test_the_naive_fit_says_when_it_does_not_fit(tmp_path):
    """A recoil with no decay in the data (a straight line): the exponential's τ runs off to
    thousands and its L∞ below zero. The report says the naive fit does not fit instead of printing
    the F_s and ξ those would imply; a decaying recoil is read as before."""
    from types import SimpleNamespace

    from femfib.tools.fit import Data
    from femfib.tools.fit_report import summary_text
    from femfib.tools.plots import fit_figure

    t = np.linspace(0.05, 1.0, 20)
    line = 0.3 - 0.01 * t * (1 + 1e-3 * np.random.default_rng(0).standard_normal(len(t)))
    nv = naive_fit(t, line, 0.35, 15.0, {"KE": 1.0})
    assert nv["tau"] > 100 and nv["L_inf"] < 0
    assert "no decay" in nv["problem"] and "not a length" in nv["problem"]
    good = naive_fit(t, 0.22 + 0.05 * np.exp(-t / 0.3), 0.3, 15.0, {"KE": 1.0})
    assert "problem" not in good and good["tau"] == pytest.approx(0.3, rel=1e-6)
    result = SimpleNamespace(
        parameters=[SimpleNamespace(name="KE", start=1.5)],
        value=np.array([1.0]),
        stderr=np.array([0.01]),
        ci95=np.array([[0.98, 1.02]]),
        determined=np.array([True]),
        profile={},
        singular_values=np.array([0.2]),
        combinations=[],
        naive={"length:f.0": nv},
        residual_norm=1e-3,
        forward_runs=5,
        wall_time=1.0,
        data=Data(time=t, columns={"length:f.0": line}, sigma={}),
        best={"length:f.0": line},
        t_offset=0.5,
    )
    text = summary_text(result)
    naive_line = next(ln for ln in text.splitlines() if ln.startswith("naive"))
    assert "does not fit" in naive_line and "F_s =" not in naive_line and "ξ =" not in naive_line
    assert fit_figure(result, tmp_path / "fit.png").stat().st_size > 10000


def test_repeated_warnings_of_a_fit_are_shown_once_whatever_their_numbers():
    from femfib.tools.fit import warning_kind

    a = "ablation of fiber 'fiber' at t = 0.5: the cut leaves a gap of 0.0544, narrower (4.6 gaps)"
    b = "ablation of fiber 'fiber' at t = 0.5: the cut leaves a gap of 0.0541, narrower (4.6 gaps)"
    assert warning_kind(a) == warning_kind(b) != warning_kind("ablation of fiber 'other' at t = 0.5")


def test_a_local_workers_own_warning_is_a_femfib_line(client):
    """A warning raised in a worker outside a run (no run records it) would reach the terminal the
    workers share as Python prints it (file:line, source); it is a femfib line there."""

    def warn_in_the_worker():
        import io
        import sys
        import warnings

        buf, err = io.StringIO(), sys.stderr
        sys.stderr = buf
        try:
            warnings.warn("careful, a worker speaks", stacklevel=1)
        finally:
            sys.stderr = err
        return buf.getvalue()

    printed = client.run(warn_in_the_worker)
    assert len(printed) == 2
    assert all(text == "femfib: warning: careful, a worker speaks\n" for text in printed.values()), printed
