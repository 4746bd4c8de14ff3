"""The built-in scenes: every one loads and validates, the paper's carry the studies' parameters,
and the default (FEM on a cell outline with peripheral fibers and a myosin spot) runs end to end
(shortened) and draws the outline and a colour per fiber. Only the default is run."""

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

import femfib
from femfib import load_scene
from femfib.cli import _resolve_scene

PAPER = ("fig2-spot-flow", "fig5-edge", "fig5-centre", "fig6-bending", "fig7-fig8-peripheral")
CELL_OUTLINES = ("default", "disk-ring", "motile-cell", "mask-cell")


def test_every_builtin_scene_loads_by_name():
    scenes = femfib.builtin_scenes()
    assert set(PAPER + CELL_OUTLINES + ("square-fiber-fd",)) <= set(scenes)
    for name, path in scenes.items():
        first = path.read_text().splitlines()[0]
        assert first.startswith("# ") and len(first) > 20, name  # `femfib scenes` shows this line
        with pytest.warns(UserWarning) if name == "mask-cell" else _no_warning():
            s, stem = _resolve_scene(name)
        assert s.name == name == stem


class _no_warning:
    def __enter__(self):
        import warnings

        self._cm = warnings.catch_warnings()
        self._cm.__enter__()
        warnings.simplefilter("error")

    def __exit__(self, *exc):
        self._cm.__exit__(*exc)
        return False


def test_the_paper_scenes_carry_the_studies_parameters():
    from studies.fig5_fiber_in_network import fig5_fiber_in_network as fig5
    from studies.fig7_fig8_peripheral_fibers import fig7_fig8_peripheral_fibers as fig78

    for pos in ("edge", "centre"):
        s = load_scene(femfib.builtin_scenes()[f"fig5-{pos}"])
        (f,) = s.fibers
        assert f.points[0][1] == fig5.POSITIONS[pos] and f.rest_length == fig5.L0
        assert (f.xi, f.Fs, f.v0) == (fig5.XI, fig5.FS, fig5.V0)
        assert s.network.lam == pytest.approx(2 * s.network.mu / 3)
    s = load_scene(femfib.builtin_scenes()["fig7-fig8-peripheral"])
    expected = {f["name"]: f for f in fig78.peripheral_fibers(64)}
    for f in s.fibers:
        e = expected[f.name]
        assert f.points == tuple(map(tuple, e["points"])) and f.n_points == 64
        assert {k: getattr(f, k) for k in fig78.FIBER} == fig78.FIBER
        assert f.adhesion.k == 100.0 and f.adhesion.nodes == "ends"
    assert (s.myosin.alpha, s.myosin.beta, s.myosin.d0) == tuple(fig78.MYOSIN.values())
    assert s.events[0].time == 30.0 and s.events[0].ablate.fiber == "left" and s.events[0].ablate.after_node == 31
    assert s.myosin.from_file is None  # the from_file-less variant: it starts from the spot
    fig6 = load_scene(femfib.builtin_scenes()["fig6-bending"])
    assert fig6.fibers[0].KB == 0.02 and fig6.network.mu == pytest.approx(0.6 / np.sqrt(10), rel=1e-3)


def test_the_old_default_stays_runnable_by_name():
    s = load_scene(femfib.builtin_scenes()["square-fiber-fd"])
    assert s.solver.method == "fd" and s.domain.is_rectangle and [f.name for f in s.fibers] == ["bottom"]


def test_default_is_fem_on_a_cell_outline_with_peripheral_fibers_and_runs(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from femfib.tools.plots import overview

    s = femfib.default_scene()
    assert s.solver.method == "fem" and not s.domain.is_rectangle and s.myosin is not None
    assert s.solver.coupling == "implicit"  # FPI diverges with P2 point loads
    assert len(s.fibers) == 4 and all(f.boundary is not None for f in s.fibers)
    short = dataclasses.replace(s, time=dataclasses.replace(s.time, end=0.05, save_every=0.025))
    run = femfib.simulate(short, out=tmp_path)
    assert run.status == "completed"
    # the network flows toward the spot (later, the fibers straightening between their adhered ends
    # push it outward near them), and every fiber stays inside the cell
    assert run.velocity([[0.7, 0.5]], frame=0)[0, 0] < 0 and run.velocity([[0.6, 0.5]])[0, 0] < 0
    mesh = run.model.mesh
    assert all(np.all(mesh.contains(X[-1])) for X in run.fibers.values())
    png = overview(run, tmp_path / "overview.png")
    assert png.stat().st_size > 20_000


def test_draw_frame_shows_the_outline_and_a_colour_per_fiber():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    from femfib.tools.plots import FIBER_COLOURS, draw_frame

    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    cells = [("triangle", np.array([[0, 1, 2], [0, 2, 3]]))]
    fibers = [
        np.array([[0.1, 0.1], [0.9, 0.1]]),
        np.array([[0.1, 0.9], [0.9, 0.9]]),
        np.array([[0.1, 0.2], [0.1, 0.5]]),
        np.array([[0.1, 0.5], [0.1, 0.8]]),
    ]
    fig, ax = plt.subplots()
    draw_frame(ax, pts, cells, {}, {}, fibers, fiber_names=["bottom", "top", "left.0", "left.1"])
    outline = [c for c in ax.collections if isinstance(c, LineCollection)]
    assert outline and sum(len(c.get_segments()) for c in outline) == 4  # the square's four edges
    lines = [ln for ln in ax.lines if ln.get_linestyle() == "-" and ln.get_color() in FIBER_COLOURS]
    colours = [ln.get_color() for ln in lines]
    assert len(set(colours[:3])) == 3 and colours[2] == colours[3]  # pieces keep their fiber's colour
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["bottom", "top", "left"]
    plt.close(fig)


def test_cli_runs_a_builtin_scene_by_name(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "femfib.cli", "check", "fig5-edge"], capture_output=True, text=True, cwd=tmp_path
    )
    assert r.returncode == 0, r.stderr
    assert 'name = "fig5-edge"' in r.stdout
    r = subprocess.run([sys.executable, "-m", "femfib.cli", "scenes"], capture_output=True, text=True, cwd=tmp_path)
    assert all(name in r.stdout for name in PAPER + CELL_OUTLINES)
