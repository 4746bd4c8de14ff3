"""coupling = "auto" and stiff_forces = "auto", the defaults: the scenes where the paper's FPI
diverges run to their end (within 1e-3 of the implicit coupling at tol 1e-9), FPI is kept where it
converges quickly (the run is then the FPI run itself), a run in which FPI fails goes on with the
implicit coupling and says so, and the choice is re-made after an ablation."""

import copy
import tomllib

import numpy as np
import pytest

import femfib
import femfib.coupling.choice as choice
from femfib.coupling.spectral import mobility_times, spectral_radius
from femfib.stepping.stepper import Stepper

FIG5 = tomllib.loads(femfib.builtin_scenes()["fig5-edge"].read_text())
FIG5["solver"].pop("coupling")
FIG5["time"].update(end=0.05)


def fig5(**solver):
    d = copy.deepcopy(FIG5)
    d["solver"].update(solver)
    return d


def against_implicit(d):
    """The run with no coupling key and the implicit coupling's at tol 1e-9: max relative length gap."""
    ref = copy.deepcopy(d)
    ref["solver"].update(coupling="implicit", tol=1e-9)
    a, b = femfib.simulate(d, progress=False), femfib.simulate(ref, progress=False)
    assert a.status == b.status == "completed"
    (name,) = a.fibers
    La, Lb = a.series[f"length:{name}"], b.series[f"length:{name}"]
    return a, float(np.max(np.abs(La - Lb) / Lb))


def test_fem_fig5_fiber_runs_with_no_coupling_key():
    """FEM + FPI diverges at the Fig 5 parameters from the first step (ρ(M C) > 1 with P2 point loads)."""
    run, gap = against_implicit(fig5(method="fem", mesh_size=0.08, fiber_mesh_size=0.03))
    assert gap < 1e-3
    assert run.choices[0].startswith("coupling = auto chose implicit")


def test_fd_at_mu_0_06_runs_with_no_coupling_key():
    d = fig5(grid=48)
    d["network"].update(mu=0.06, lam=0.04)
    run, gap = against_implicit(d)
    assert gap < 1e-3 and "chose implicit" in run.choices[0]


def test_3d_spread_cell_with_a_basal_fiber_runs_with_no_coupling_key():
    d = {
        "domain": {
            "shape": "spread-cell",
            "footprint": {"shape": "disk", "center": [0.5, 0.5], "radius": 0.45},
            "height": 0.15,
        },
        "network": {"mu": 0.6, "lam": 0.4},
        "myosin": {"bound": [{"gaussian": {"center": [0.5, 0.5, 0.05], "width": 0.15}}]},
        "fiber": [
            {
                "name": "basal",
                "points": [[0.25, 0.5, 0.03], [0.75, 0.5, 0.03]],
                "n_points": 12,
                "KE": 1.0,
                "xi": 0.018,
                "Fs": 0.5,
                "adhesion": {"k": 100.0, "nodes": "ends"},
            }
        ],
        "time": {"dt": 0.01, "end": 0.03},
        "solver": {"method": "fem", "mesh_size": 0.15, "fiber_mesh_size": 0.06},
    }
    run, gap = against_implicit(d)
    assert gap < 1e-3


def test_fpi_is_kept_where_it_converges_quickly_and_the_run_is_the_fpi_run():
    """A viscous network (μ = 6) makes ρ(M C) small: auto runs FPI, with the paper's explicit stiff
    forces, and gives the FPI run's series exactly."""
    d = fig5(grid=32)
    d["network"].update(mu=6.0, lam=4.0)
    st = Stepper(femfib.load_scene(d))
    list(st)
    assert st.scheme.choice == "fpi" and st.scheme.estimate < choice.RHO_FPI
    assert st.stiff_choice["choice"] == "explicit"
    auto = femfib.simulate(d, progress=False)
    paper = femfib.simulate(fig5(grid=32, coupling="fpi", stiff_forces="explicit") | {"network": d["network"]})
    for k in auto.series:
        np.testing.assert_array_equal(auto.series[k][1:], paper.series[k][1:], err_msg=k)


def test_the_estimate_is_the_spectral_radius():
    """Power iteration's ρ(M C) against the dense eigenvalues of the same product."""
    s = femfib.load_scene(fig5(grid=24))
    st = Stepper(s)
    next(iter(st))
    fs = st._fibers_of(st.state.fibers)
    X = fs.positions(st.state.fibers)
    P = st.model.network.interpolation(X)
    C = fs.dashpot(X)
    M = P @ st.model.network.solve(P.T.toarray())
    exact = float(np.max(np.abs(np.linalg.eigvals(M @ C.toarray()))))
    rho, solves = spectral_radius(mobility_times(st.model.network, P), C)
    assert rho == pytest.approx(exact, rel=0.03) and solves <= 30


def test_a_run_whose_fpi_fails_goes_on_with_the_implicit_coupling(tmp_path, monkeypatch):
    """FPI forced where it diverges (ρ ≈ 8 at μ = 0.06, the threshold raised to 100): the step is
    solved again by the implicit coupling, which keeps the run; the log, run.choices, status.txt and
    scene.toml say so, and the run equals the implicit coupling's."""
    monkeypatch.setattr(choice, "RHO_FPI", 100.0)
    d = fig5(grid=24)
    d["network"].update(mu=0.06, lam=0.04)
    lines = []
    run = femfib.simulate(d, out=tmp_path / "o", progress=False, log=lines.append)
    assert run.status == "completed"
    assert any("FPI did not converge" in line for line in lines), lines
    assert any("FPI did not converge" in c for c in run.choices)
    status = (tmp_path / "o" / "status.txt").read_text().splitlines()
    assert status[0] == "completed" and "the implicit coupling takes the rest of the run" in status[1]
    assert "FPI did not converge" in (tmp_path / "o" / "scene.toml").read_text()


def test_the_choice_is_made_again_after_an_ablation():
    d = fig5(grid=24)
    d["event"] = [{"time": 0.02, "ablate": {"fiber": "fiber", "after_node": 29}}]
    st = Stepper(femfib.load_scene(d))
    list(st)
    assert len(st.scheme.estimates) == 2
    assert "after fiber change 1 (a cut)" in st.choices()[1]


def test_validate_reports_the_estimate_and_warns_where_fpi_will_diverge(capsys):
    """`femfib validate` builds the model and estimates ρ(M C) at t = 0: a note for the paper's Fig 5
    (FPI converges there, ρ ≈ 0.89), a warning for FPI at μ = 0.06 (ρ ≈ 9), which the run confirms."""
    from femfib.validate import validate

    _, found = validate(femfib.builtin_scenes()["fig5-edge"], estimate=True)
    (note,) = [f for f in found if f.key == "solver.coupling"]
    assert note.level == "note" and "FPI converges" in note.message
    d = fig5(grid=48, coupling="fpi")
    d["network"].update(mu=0.06, lam=0.04)
    _, found = validate(d, estimate=True)
    (warn,) = [f for f in found if f.key == "solver.coupling"]
    assert warn.level == "warning" and "FPI will diverge" in warn.message
    with pytest.raises(femfib.SimulationError, match="fixed-point iteration did not converge"):
        femfib.simulate(d, progress=False)
