"""A free outline: scene keys, ALE mesh motion, conservative myosin on the moving mesh,
outputs and remeshing. Every test here is fast (a coarse disk)."""

from __future__ import annotations

import numpy as np
import pytest

import femfib
from femfib.model import build_model
from femfib.network import ale, moving_mesh
from femfib.scene.checks import SceneError
from femfib.stepping.stepper import Stepper


def free_disk(**over) -> dict:
    scene = dict(
        name="free-disk",
        domain=dict(shape="disk", center=[0.0, 0.0], radius=1.0, boundary="free"),
        network=dict(mu=0.6, lam=0.4, zeta=1.0),
        myosin=dict(
            alpha=1.0,
            beta=1.0,
            d0=0.01,
            bound=[{"gaussian": {"center": [0.0, 0.0], "width": 0.4, "amplitude": 1.0}}],
            free=[{"uniform": {"amplitude": 0.5}}],
        ),
        time=dict(dt=0.02, end=0.2),
        solver=dict(method="fem", mesh_size=0.15),
    )
    for k, v in over.items():
        scene[k] = {**scene[k], **v} if isinstance(v, dict) and isinstance(scene.get(k), dict) else v
    return scene


# ----------------------------------------------------------------------------- scene keys


def interrupted_at_step(d, step, out):
    """Run scene dict `d` into `out`, interrupted (SIGINT) as the outline's `step`-th move starts;
    returns the model it ran on."""
    import os
    import signal

    from femfib.io.run import Interrupted

    sc = femfib.load_scene(d)
    model = build_model(sc)
    advance, calls = model.motion.advance, []

    def interrupting(*a, **k):
        calls.append(1)
        if len(calls) == step:
            os.kill(os.getpid(), signal.SIGINT)
        return advance(*a, **k)

    model.motion.advance = interrupting
    with pytest.raises(Interrupted):
        femfib.simulate(sc, out=out, progress=False, model=model)
    return model


def test_free_boundary_keys_load_and_write_back():
    from femfib.scene.toml import scene_to_dict

    d = free_disk(domain=dict(protrusion={"speed": 0.1, "center": [1.0, 0.0], "width": 0.3}, pins=[[0.0, 1.0]]))
    s = femfib.load_scene(d)
    assert s.domain.free and s.domain.protrusion.speed == 0.1 and s.domain.pins == ((0.0, 1.0),)
    back = scene_to_dict(s)
    assert back["domain"]["boundary"] == "free" and back["domain"]["pins"] == [[0.0, 1.0]]
    assert back["solver"]["remesh_quality"] == 0.3
    assert femfib.load_scene(back) == s
    fixed = scene_to_dict(femfib.load_scene(free_disk(domain=dict(boundary="fixed"))))
    assert "boundary" not in fixed["domain"] and "remesh_quality" not in fixed["solver"]  # unchanged files


@pytest.mark.parametrize(
    "over, key, words",
    [
        (dict(solver=dict(method="fd")), "solver.method", "the FD grid is fixed"),
        (dict(domain=dict(boundary="fixed", tension=0.1)), "domain.tension", "free outline only"),
        (dict(domain=dict(boundary="fixed", pins=[[0.0, 1.0]])), "domain.pins", "free outline only"),
        (dict(domain=dict(protrusion={"speed": 1.0, "center": [1.0, 0.0]})), "domain.protrusion.width", "both"),
        (
            dict(domain=dict(shape="ball", center=[0, 0, 0], radius=1.0, boundary="free")),
            "domain.boundary",
            "2D only",
        ),
        (dict(solver=dict(remesh_quality=1.0)), "solver.remesh_quality", "radius ratio"),
    ],
)
def test_free_boundary_refusals_name_the_key(over, key, words):
    with pytest.raises(SceneError) as e:
        femfib.load_scene(free_disk(**over))
    assert f"'{key}'" in str(e.value) and words in str(e.value)


def test_a_pin_off_the_outline_is_refused_by_name():
    """A pin farther than a mesh cell (0.15) from the unit circle: validate, simulate and build_model
    refuse it naming domain.pins[i]; one on the outline, or within a cell of it, is taken."""
    from femfib.validate import validate

    d = free_disk(domain=dict(pins=[[1.0, 0.0], [2.0, 2.0], [0.5, 0.0], [0.0, -1.1]]))
    _, findings = validate(d)
    errors = {f.key: f.message for f in findings if f.level == "error"}
    assert set(errors) == {"domain.pins[1]", "domain.pins[2]"}, errors
    assert "0.5 from the outline" in errors["domain.pins[2]"] and "solver.mesh_size = 0.15" in errors["domain.pins[2]"]
    with pytest.raises(SceneError, match=r"domain\.pins\[1\]"):
        femfib.simulate(d, progress=False)
    with pytest.raises(SceneError, match=r"domain\.pins\[1\]"):
        femfib.build_model(femfib.load_scene(d))
    good = free_disk(domain=dict(pins=[[1.0, 0.0], [0.0, -1.1]]))
    assert not [f for f in validate(good)[1] if f.level == "error"]
    assert len(femfib.build_model(femfib.load_scene(good)).motion.pin_points) == 2


def test_a_free_outline_on_a_mesh_file_and_on_a_mask(tmp_path):
    """A mesh file's cell moves as a shape's does, and remeshes at its own size (its median edge); a
    mesh with a hole is refused naming solver.mesh_file; a mask domain (traced, meshed as an outline)
    moves too."""
    from femfib.geometry.mesh import CellMesh, mesh_for_scene, write_mesh

    disk = mesh_for_scene(femfib.load_scene(free_disk(solver=dict(mesh_size=0.2))))
    path = write_mesh(disk, tmp_path / "disk.msh")
    d = free_disk(solver=dict(mesh_file=str(path), remesh_quality=0.9), time=dict(dt=0.02, end=0.06))
    d["domain"]["protrusion"] = {"speed": 0.5, "center": [1.0, 0.0], "width": 0.5}
    model = build_model(femfib.load_scene(d))
    assert abs(model.motion.remesh_size - 0.2) < 0.05  # the file's size, not solver.mesh_size's default
    states = list(Stepper(femfib.load_scene(d), model))
    assert model.motion.remeshes >= 1 and states[-1].m.shape != states[0].m.shape
    # a square with a square hole
    x = np.array([0.0, 1.0, 1.0, 0.0, 0.3, 0.7, 0.7, 0.3])
    y = np.array([0.0, 0.0, 1.0, 1.0, 0.3, 0.3, 0.7, 0.7])
    tri = [[0, 1, 5], [0, 5, 4], [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]]
    holed = write_mesh(CellMesh(np.column_stack([x, y]), np.array(tri)), tmp_path / "holed.msh")
    with pytest.raises(SceneError, match="'solver.mesh_file': a free outline moves one closed outline"):
        build_model(femfib.load_scene(free_disk(solver=dict(mesh_file=str(holed)))))
    scene = femfib.builtin_scenes()["mask-cell"]
    import tomllib

    m = tomllib.loads(scene.read_text())
    m["domain"].update(file=str(scene.parent / m["domain"]["file"]), boundary="free")
    m["time"] = {"dt": 0.01, "end": 0.02}
    m["solver"]["mesh_size"] = 0.08
    with pytest.warns(UserWarning, match="mask"):
        run = femfib.simulate(m, progress=False)
    assert run.status == "completed" and run.series["area"][-1] < run.series["area"][0]


# ----------------------------------------------------------------------------- mesh motion


def affine_dofs(network, A, c):
    """The P2 dofs of u(x) = A x + c (exact in P2)."""
    u = np.zeros(network.n_dofs)
    X = network.nodes
    vals = X @ np.asarray(A).T + np.asarray(c)
    u[network.component_dofs] = vals
    return u


def test_harmonic_extension_is_exact_for_affine_fields():
    model = build_model(femfib.load_scene(free_disk()))
    mesh, loop = model.grid, model.motion.loop
    A, c = np.array([[0.3, -0.2], [0.1, 0.25]]), np.array([0.05, -0.1])
    exact = mesh.p.T @ A.T + c
    w = ale.harmonic_extension(mesh, loop, exact[loop])
    assert np.abs(w - exact).max() < 1e-13


def test_affine_mesh_velocity_moves_the_mesh_by_the_exact_map():
    """Prescribed w = u = A x + c: the vertices follow forward Euler's affine map to round-off, hence
    the exact flow map exp(A t) to first order in dt (the integrator's order); bound myosin is carried
    with the mesh (no relative flux) and a uniform m stays uniform."""
    A, c = np.array([[0.3, -0.2], [0.1, 0.25]]), np.array([0.05, -0.1])
    T = 0.4
    errors = []
    for n in (4, 8, 16):
        sc = femfib.load_scene(free_disk(myosin=dict(bound=[{"uniform": {"amplitude": 1.0}}], alpha=0.0, beta=0.0)))
        model = build_model(sc)
        motion = model.motion
        p0 = model.grid.p.copy()
        m, b = model.transport.initial()
        total = model.transport.total(m, b)
        dt = T / n
        for _ in range(n):
            u = affine_dofs(model.network, A, c)
            w = model.grid.p.T @ A.T + c
            m, b, _ = motion.advance(m, b, u, dt, w=w)
        # forward Euler: x ↦ (I + dt A) x + dt c, n times
        x = p0.T.copy()
        for _ in range(n):
            x = x + dt * (x @ A.T + c)
        assert np.abs(model.grid.p.T - x).max() < 1e-13
        assert np.abs(m - m.mean()).max() < 1e-12 * m.mean()
        assert abs(model.transport.total(m, b) - total) < 1e-12 * total
        # the exact map: x(T) = e^{AT} x0 + A⁻¹(e^{AT} − I) c
        from scipy.linalg import expm

        E = expm(A * T)
        exact = p0.T @ E.T + np.linalg.solve(A, (E - np.eye(2)) @ c)
        errors.append(np.abs(model.grid.p.T - exact).max())
    order = np.polyfit(np.log([4, 8, 16]), np.log(errors), 1)[0]
    assert -1.15 < order < -0.85, errors  # first order in dt
    assert errors[-1] < 5e-3


def test_outline_moves_with_the_normal_velocity_of_an_affine_flow():
    """The outline moved by u·n only (tangential part left out) stays on the exact image of the circle
    under the affine flow, to the time integrator's O(dt) and the vertex normals' O(h²)."""
    from scipy.linalg import expm

    A = np.array([[0.2, 0.1], [0.1, -0.15]])  # symmetric: a pure strain
    T, n = 0.4, 20
    model = build_model(femfib.load_scene(free_disk(myosin=dict(alpha=0.0, beta=0.0))))
    m, b = model.transport.initial()
    for _ in range(n):
        m, b, _ = model.motion.advance(m, b, affine_dofs(model.network, A, [0.0, 0.0]), T / n)
    xy = model.motion.outline()
    # the image of the unit circle is the ellipse |E⁻¹ x| = 1
    r = np.linalg.norm(xy @ np.linalg.inv(expm(A * T)).T, axis=1)
    assert np.abs(r - 1.0).max() < 0.01


@pytest.mark.parametrize("order", [0, 1])
def test_uniform_myosin_stays_uniform_under_interior_mesh_motion(order):
    """u = 0, w a bump inside (zero on the outline): A_K changes only by the mesh's own fluxes
    (GCL; P1-DG: its operator at each substep's midpoint configuration), so uniform m and b stay
    uniform to round-off."""
    sc = femfib.load_scene(
        free_disk(
            solver=dict(myosin_order=order),
            myosin=dict(
                bound=[{"uniform": {"amplitude": 1.0}}],
                free=[{"uniform": {"amplitude": 0.5}}],
                alpha=0.0,
                beta=0.0,
                d0=0.01,
            ),
        )
    )
    model = build_model(sc)
    m, b = model.transport.initial()
    for _ in range(5):
        p = model.grid.p
        r2 = (p**2).sum(axis=0)
        w = np.column_stack([(1 - r2) * 0.3, (1 - r2) * (0.2 + 0.1 * p[0])])
        w[model.motion.loop] = 0.0
        m, b, _ = model.motion.advance(m, b, np.zeros(model.network.n_dofs), 0.05, w=w)
    assert np.abs(m - 1.0).max() < 1e-13 and np.abs(b - 0.5).max() < 1e-13


@pytest.mark.parametrize("order", [0, 1])
def test_free_run_conserves_myosin_to_round_off(order):
    """A free run with a protrusion and a pin (P0 and limited P1-DG bound myosin): ∫(m + b) kept to
    round-off, bound myosin ≥ 0, the outline moved."""
    sc = femfib.load_scene(
        free_disk(
            domain=dict(protrusion={"speed": 0.2, "center": [1.0, 0.0], "width": 0.5}, pins=[[-1.0, 0.0]]),
            solver=dict(myosin_order=order),
        )
    )
    model = build_model(sc)
    states = list(Stepper(sc, model))
    totals = np.array([model.at(s.mesh).transport.total(s.m, s.b) for s in states])
    assert np.abs(totals - totals[0]).max() < 1e-12 * totals[0]
    assert min(s.m.min() for s in states) >= 0.0
    xy0, xy1 = model.motion.outline(states[0].mesh), model.motion.outline(states[-1].mesh)
    pin = np.argmin(np.linalg.norm(xy0 - [-1.0, 0.0], axis=1))
    assert np.array_equal(xy0[pin], xy1[pin])  # the pinned vertex did not move
    front = np.argmax(xy0[:, 0])
    assert xy1[front, 0] > xy0[front, 0] + 0.01  # the protruding front moved out


# ----------------------------------------------------------------------------- outputs and restart


def test_free_run_outputs_the_outline_and_restarts_on_the_moved_mesh(tmp_path):
    """series.csv gains area, centroid_x, centroid_y, perimeter (free runs only); outline.npz holds each
    saved frame's outline; run.outline(frame) and run.area; the VTU frames are on the moved mesh (the
    pictures draw its outline); a run interrupted and restarted ends as an uninterrupted one."""

    from femfib.io.run import restart
    from femfib.tools.plots import read_frame, read_series

    d = free_disk(
        domain=dict(protrusion={"speed": 0.2, "center": [1.0, 0.0], "width": 0.5}),
        time=dict(dt=0.02, end=0.16, save_every=0.04),
    )
    ref = femfib.simulate(d, out=tmp_path / "ref", progress=False)
    series = read_series(tmp_path / "ref")
    for c in ("area", "centroid_x", "centroid_y", "perimeter"):
        assert c in series and np.allclose(series[c], ref.series[c])
    assert np.allclose(ref.area, ref.series["area"]) and ref.area[-1] < ref.area[0]  # the spot contracts the cell
    assert ref.series["centroid_x"][-1] > 0.0  # the front protrudes
    o = np.load(tmp_path / "ref" / "outline.npz")
    assert len(o["time"]) == len(ref.times) == 5
    last = o["points"][o["offsets"][-2] : o["offsets"][-1]]
    assert np.array_equal(last, ref.outline(-1))
    assert abs(ale.outline_measures(last)["area"] - ref.area[-1]) < 1e-14
    _, pts, cells, _, _, _ = read_frame(tmp_path / "ref", -1)
    assert np.abs(pts[:, :2].max(axis=0)[0] - ref.outline(-1)[:, 0].max()) < 1e-12
    from femfib.tools import plots
    from femfib.tools.plots.view import RunView

    view = RunView.of_folder(tmp_path / "ref")
    assert np.array_equal(view.initial_outline, ref.outline(0))  # drawn dashed under every frame
    assert plots.panel_kinds(ref.series)[-1] == "outline"
    assert plots.overview(ref, tmp_path / "ov.png").exists()
    assert plots.overview_from_folder(tmp_path / "ref").exists()
    fixed = femfib.simulate(free_disk(domain=dict(boundary="fixed"), time=dict(end=0.04)), progress=False)
    assert "area" not in fixed.series
    with pytest.raises(ValueError, match="fixed"):
        fixed.outline(0)

    # interrupted after the 5th step, then restarted: the same series and outline
    interrupted_at_step(d, 5, tmp_path / "cut")
    again = restart(tmp_path / "cut", progress=False)
    for c in ("total_myosin", "area", "perimeter", "max_bound_myosin"):
        assert np.allclose(again.series[c], ref.series[c], rtol=1e-12, atol=1e-14), c
    assert np.allclose(again.outline(-1), ref.outline(-1), atol=1e-14)
    assert np.allclose(again.velocity([[0.3, 0.2]]), ref.velocity([[0.3, 0.2]]), atol=1e-13)


# ----------------------------------------------------------------------------- remeshing


def test_triangle_intersection_areas():
    from femfib.network.remap import triangle_intersection_areas

    S = np.array([[[0, 0], [1, 0], [0, 1]], [[0, 0], [1, 0], [0, 1]], [[0, 0], [1, 0], [0, 1]]], float)
    C = np.array([[[0, 0], [1, 1], [0, 1]], [[2, 2], [3, 2], [2, 3]], [[0, 0], [0, 1], [1, 0]]], float)
    assert np.allclose(triangle_intersection_areas(S, C), [0.25, 0.0, 0.5], atol=1e-15)


def test_remesh_of_an_unchanged_outline_keeps_myosin_and_converges():
    """A remesh of the initial outline (at 0.77 of the mesh size): ∫ m and ∫ b kept to round-off; the
    transferred fields against the new mesh's own projection (m) and interpolant (b) of the initial
    spots converge at the transfers' orders (measured: m 0.032, 0.015, 0.0072, order 1.08; b 0.0186,
    0.0057, 0.0014, order 1.85 in L2)."""
    errors = []
    for h in (0.2, 0.1, 0.05):
        free = [{"gaussian": {"center": [0.2, 0.0], "width": 0.4, "amplitude": 1.0}}]
        model = build_model(femfib.load_scene(free_disk(solver=dict(mesh_size=h), myosin=dict(free=free))))
        tr = model.transport
        m, b = tr.initial()
        m1, b1 = model.motion.remesh(m, b, mesh_size=0.77 * h)
        tr1 = model.transport
        assert tr1.n_cells != tr.n_cells
        assert abs(tr1.wm @ m1 - tr.wm @ m) < 1e-14 * (tr.wm @ m)
        assert abs(tr1.wb @ b1 - tr.wb @ b) < 1e-14 * (tr.wb @ b)
        assert np.array_equal(model.motion.outline()[:, 0].max(), model.motion.outline(tr.mesh)[:, 0].max())
        me, be = tr1.initial()
        errors.append((np.sqrt(tr1.areas @ (m1 - me) ** 2), np.sqrt((b1 - be) @ (tr1.Mb @ (b1 - be)))))
    e = np.array(errors)
    hs = np.log([0.2, 0.1, 0.05])
    assert np.polyfit(hs, np.log(e[:, 0]), 1)[0] > 0.9 and e[-1, 0] < 0.01
    assert np.polyfit(hs, np.log(e[:, 1]), 1)[0] > 1.6 and e[-1, 1] < 0.002


def test_remesh_carries_limited_p1dg_at_second_order():
    """Limited P1-DG through a remesh of the initial outline: the exact L2 projection of its linear
    pieces, ∫ m kept to round-off, the error against the new mesh's own projection second order
    (measured 5.2e-3, 1.4e-3, 3.5e-4: order 1.96), and the jump of max m at the remesh shrinking faster
    than the error (measured +5 %, +1.3 %, +0.06 %)."""
    errors, jumps = [], []
    for h in (0.2, 0.1, 0.05):
        free = [{"gaussian": {"center": [0.2, 0.0], "width": 0.4, "amplitude": 1.0}}]
        sc = femfib.load_scene(free_disk(solver=dict(mesh_size=h, myosin_order=1), myosin=dict(free=free)))
        model = build_model(sc)
        tr = model.transport
        m, b = tr.initial()
        m1, _ = model.motion.remesh(m, b, mesh_size=0.77 * h)
        tr1 = model.transport
        assert abs(tr1.wm @ m1 - tr.wm @ m) < 1e-14 * (tr.wm @ m) and m1.min() >= 0.0
        d = m1 - tr1.initial()[0]
        errors.append(np.sqrt(d @ (tr1.Mm @ d)))
        jumps.append(m1.max() / m.max() - 1.0)
    assert np.polyfit(np.log([0.2, 0.1, 0.05]), np.log(errors), 1)[0] > 1.8 and errors[-1] < 5e-4
    assert abs(jumps[-1]) < 2e-3 and abs(jumps[-1]) < abs(jumps[0]) / 10


def test_a_remesh_keeps_the_grading_toward_the_fibers():
    """A free outline with a fiber and solver.fiber_mesh_size: the remeshed mesh is graded toward the
    fiber where it is at the time (the edges near it as short as the first mesh's), not uniform."""
    d = free_disk(
        solver=dict(mesh_size=0.2, fiber_mesh_size=0.05, coupling="implicit"),
        time=dict(dt=0.01, end=0.02),
    )
    d["fiber"] = [dict(name="f", points=[[-0.5, 0.3], [0.5, 0.3]], n_points=20, Fs=0.5, KE=2.0)]
    sc = femfib.load_scene(d)
    model = build_model(sc)
    states = list(Stepper(sc, model))

    def near(mesh, X):
        from scipy.spatial import cKDTree

        mid = 0.5 * (mesh.p[:, mesh.facets[0]] + mesh.p[:, mesh.facets[1]]).T
        L = np.linalg.norm(mesh.p[:, mesh.facets[1]] - mesh.p[:, mesh.facets[0]], axis=0)
        dist, _ = cKDTree(X).query(mid)
        return L[dist < 0.05].mean(), L[dist > 0.4].mean()

    before = near(model.grid, states[-1].fibers[0].X)
    model.motion.remesh(states[-1].m, states[-1].b, fibers=states[-1].fibers)
    after = near(model.grid, states[-1].fibers[0].X)
    assert after[0] < 0.1 and abs(after[0] / before[0] - 1) < 0.3  # graded near the fiber, as before
    assert after[1] > 2 * after[0]  # and coarse far from it


@pytest.mark.parametrize("order", [0, 1])
def test_free_run_through_remeshes_conserves_myosin(order):
    """remesh_quality above the mesh's own: remeshes, ∫(m + b) kept to round-off (P1-DG: through its
    cell means)."""
    sc = femfib.load_scene(
        free_disk(
            domain=dict(protrusion={"speed": 0.3, "center": [1.0, 0.0], "width": 0.5}),
            solver=dict(remesh_quality=0.9, myosin_order=order),
            time=dict(dt=0.02, end=0.1),
        )
    )
    model = build_model(sc)
    states = list(Stepper(sc, model))
    assert model.motion.remeshes >= 1
    assert len({s.m.shape for s in states}) > 1  # the meshes changed
    totals = np.array([model.at(s.mesh).transport.total(s.m, s.b) for s in states])
    assert np.abs(totals - totals[0]).max() < 1e-12 * totals[0]


def test_a_remesh_is_not_called_a_change_of_the_fibers_and_the_console_says_the_choice_once():
    """A ring in a free disk that remeshes: coupling = "auto" estimates again after each remesh (the
    network's unknowns change), run.choices says "after remesh k", and the log says the coupling once."""
    d = free_disk(
        domain=dict(protrusion={"speed": 0.3, "center": [1.0, 0.0], "width": 0.5}),
        solver=dict(remesh_quality=0.9),
        time=dict(dt=0.02, end=0.1),
    )
    d["fiber"] = [{"name": "ring", "boundary": {"offset": 0.2}, "n_points": 24, "xi": 0.1, "Fs": 0.1}]
    lines = []
    run = femfib.simulate(d, progress=False, log=lines.append)
    later = run.choices[1:]
    assert later and all("after remesh" in c for c in later if c.startswith("at t")), run.choices
    assert not any("fiber change" in c for c in run.choices), run.choices
    coupling = [ln for ln in lines if "coupling" in ln]
    assert len(coupling) == 1 and "ρ" not in coupling[0] and coupling[0].startswith("femfib: fiber–network coupling")
    verbose = []
    femfib.simulate(d, progress=False, log=verbose.append, verbose=True)
    assert [ln for ln in verbose if "coupling" in ln] == [f"femfib: {c}" for c in run.choices if "coupling" in c]


# ----------------------------------------------------------------------------- the moved network's cost


def test_moving_operator_and_warm_factor_match_a_fresh_assembly_and_solve():
    """The closed-form reassembly on moved vertices is scikit-fem's matrix to round-off; CG
    preconditioned by the unmoved factorisation solves it to the direct solve's accuracy."""
    from femfib.network.fem import FEMNetwork

    model = build_model(femfib.load_scene(free_disk()))
    net = model.network
    op = moving_mesh.MovingOperator(net)
    p = net.mesh.p
    w = np.column_stack([0.2 * p[0] * p[1], 0.1 - 0.15 * p[0] ** 2])
    moved = ale.moved_mesh(net.mesh, w, 0.2)
    assert np.array_equal(moved.t, net.mesh.t)
    fresh = FEMNetwork(moved, net.network, order=2)
    A = op(moved.p)
    assert abs(A - fresh.operator).max() < 1e-13 * abs(fresh.operator).max()
    solver = moving_mesh.WarmFactor(net.operator, lu=net.lu).with_operator(A)
    rhs = np.random.default_rng(1).normal(size=net.n_dofs)
    x, x0 = solver.solve(rhs), fresh.solve(rhs)
    assert np.linalg.norm(x - x0) < 1e-10 * np.linalg.norm(x0) and solver.refactors == 0 and solver.iterations > 0


@pytest.mark.parametrize("order", [0, 1])
def test_a_network_and_transport_moved_in_closed_form_are_the_fresh_ones(order):
    """On moved vertices: the myosin's coupling B (P0, P1-DG), the P1 mass, stiffness, coupling and
    Schur parts, the mesh-advection matrix of the free-myosin step, the network's nodes and
    interpolation, and the transport's steps are scikit-fem's fresh assembly to round-off."""
    from femfib.network.fem import FEMNetwork
    from femfib.network.fem_myosin import FEMMyosin
    from femfib.network.moving_mesh import ElementGeometry, MovingP1

    sc = femfib.load_scene(free_disk(solver=dict(myosin_order=order)))
    model = build_model(sc)
    net, tr = model.network, model.transport
    p = net.mesh.p
    w = np.column_stack([0.2 * p[0] * p[1], 0.1 - 0.15 * p[0] ** 2])
    moved = ale.moved_mesh(net.mesh, w, 0.2)
    fresh = FEMNetwork(moved, net.network, order=2)
    ftr = FEMMyosin(moved, sc.myosin, fresh, dg_order=order)
    op = moving_mesh.MovingOperator(net)
    B = op.myosin_coupling(moved.p, order)
    assert abs(B - fresh.coupling_matrix(order)).max() < 1e-13 * abs(B).max()
    g = ElementGeometry(moved.p, moved.t)
    P1 = MovingP1(moved.t, moved.p.shape[1])
    for data, ref in ((P1.mass(g), ftr.Mb), (P1.stiffness(g), ftr.Kb)):
        assert abs(P1.matrix(data) - ref).max() < 1e-13 * abs(ref).max()
    mb = FEMNetwork.on_moved_mesh(net, moved, op(moved.p), fresh.lu, {order: B})
    assert np.abs(mb.nodes - fresh.nodes).max() < 1e-15
    X = np.array([[0.1, 0.2], [-0.5, 0.3], [0.0, -0.7]])
    assert abs(mb.interpolation(X) - fresh.interpolation(X)).max() < 1e-13
    m, b = ftr.initial()
    assert np.abs(mb.myosin_load(m) - fresh.myosin_load(m)).max() < 1e-13
    wmid = np.column_stack([0.3 - 0.1 * p[1], 0.2 * p[0]])  # a mesh velocity on the moved mesh
    skfem_step = ale.ale_free_step(moved, b, wmid, 0.05, ftr.Mb, ftr.Mb)
    closed_step = ale.ale_free_step(moved, b, wmid, 0.05, ftr.Mb, ftr.Mb, p1=P1)
    assert np.abs(closed_step - skfem_step).max() < 1e-12
    if order == 0:
        Q = ftr._schur_parts()
        mt = tr.on_moved_mesh(
            moved,
            ftr.Mb,
            ftr.Kb,
            P1.p0_coupling(g),
            (P1.pattern, P1.mass(g), P1.stiffness(g), P1.p0_schur(g), P1.diagonal),
        )
        assert abs(P1.p0_coupling(g) - ftr.Cmb).max() < 1e-14
        assert np.abs(np.sort(P1.p0_schur(g)) - np.sort(Q[3])).max() < 1e-13
        u = np.random.default_rng(2).normal(size=net.n_dofs) * 0.1
        for a_, b_ in zip(mt.step(m, b, u, 0.01), ftr.step(m, b, u, 0.01)):
            assert np.abs(a_ - b_).max() < 1e-10


def test_fibers_in_a_free_outline_and_a_model_run_twice():
    """A fiber in a free outline: the implicit coupling's two solvers agree (the mesh, its operator and
    the point locator rebuilt every step); a model run a second time starts again on its initial mesh."""
    d = free_disk(time=dict(dt=0.01, end=0.06), solver=dict(coupling="implicit", implicit_solver="direct"))
    d["fiber"] = [dict(name="f", points=[[-0.5, 0.3], [0.5, 0.3]], n_points=20, Fs=0.5, xi=0.05, KE=2.0)]
    sc = femfib.load_scene(d)
    model = build_model(sc)
    a = femfib.simulate(sc, model=model, progress=False)
    again = femfib.simulate(sc, model=model, progress=False)
    assert np.array_equal(a.series["length:f"], again.series["length:f"])
    assert np.array_equal(a.outline(-1), again.outline(-1))
    d["solver"]["implicit_solver"] = "krylov"
    b = femfib.simulate(d, progress=False)
    assert a.series["length:f"][-1] < 0.97  # the contractile fiber shortens
    assert np.allclose(a.series["length:f"], b.series["length:f"], rtol=1e-4)
    assert np.abs(a.series["total_myosin"] - a.series["total_myosin"][0]).max() < 1e-12


def test_krylov_coupling_through_a_remesh():
    """A remesh changes the network's size: the Krylov coupling's kept velocities (of the old mesh) are
    dropped, not applied to the new one (they raised a dimension mismatch); it agrees with the direct
    solver through the remeshes."""
    d = free_disk(
        domain=dict(protrusion={"speed": 0.3, "center": [1.0, 0.0], "width": 0.5}),
        time=dict(dt=0.01, end=0.06),
        solver=dict(coupling="implicit", implicit_solver="krylov", remesh_quality=0.9),
    )
    d["fiber"] = [dict(name="f", points=[[-0.5, 0.3], [0.5, 0.3]], n_points=20, Fs=0.5, xi=0.05, KE=2.0)]
    sc = femfib.load_scene(d)
    model = build_model(sc)
    a = femfib.simulate(sc, model=model, progress=False)
    assert model.motion.remeshes >= 1
    d["solver"]["implicit_solver"] = "direct"
    b = femfib.simulate(d, progress=False)
    assert np.allclose(a.series["length:f"], b.series["length:f"], rtol=1e-4)


def test_outline_crossing():
    th = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    assert ale.outline_crossing(np.column_stack([np.cos(th), np.sin(th)])) is None
    assert np.allclose(ale.outline_crossing(np.array([[0, 0], [1, 1], [1, 0], [0, 1.0]])), [0.5, 0.5])


def test_an_outline_drawn_through_itself_stops_the_run_with_its_place():
    """A myosin spot at the rear of a protruding disk draws the rear into a cusp whose sides pass
    through each other while every triangle keeps its orientation; the run used to go on with the
    mesh overlapping itself until a remesh failed in gmsh (or hung). It now stops, naming the place."""
    spot = [{"gaussian": {"center": [-0.15, 0.0], "width": 0.1, "amplitude": 1.0}}, {"uniform": {"amplitude": 0.2}}]
    d = free_disk(
        domain=dict(radius=0.3, protrusion={"speed": 0.15, "center": [0.3, 0.0], "width": 0.4}),
        myosin=dict(alpha=0.5623, beta=0.5623, d0=0.01, bound=spot, free=spot),
        time=dict(dt=0.01, end=2.0),
        solver=dict(mesh_size=0.05),
    )
    with pytest.raises(femfib.SimulationError, match=r"the outline crosses itself near \(-0\.0"):
        femfib.simulate(d, progress=False)


def test_contracting_disk_study_coarse():
    """studies/free_boundary/contracting_disk.py, coarse preset: the FEM free disk against the 1D
    radial reference (same no-flux condition for b on the moving outline); with adaptive steps it
    agrees with the same disk at a short fixed step to a small part of their common error against the
    reference, in fewer steps."""
    from studies.free_boundary.contracting_disk import run

    res = run("coarse")
    rows = res["femfib-fem"]
    assert all(r["drift"] < 1e-12 for r in rows)
    assert rows[-1]["max_rel_error_R"] < 1e-3 and rows[-1]["error_Rv_end"] < 1e-5
    assert rows[-1]["error_m_peak_end"] < rows[0]["error_m_peak_end"] / 3  # max m converges
    a, f = res["adaptive"]
    assert a["steps"] < f["steps"] / 3 and a["drift"] < 1e-12
    assert abs(a["rel_error_contraction_end"] - f["rel_error_contraction_end"]) < 2e-4
    assert abs(a["rel_error_m_end"] - f["rel_error_m_end"]) < 0.01


# ----------------------------------------------------------------------------- line tension


def test_tension_load_is_laplace_s_pressure_on_a_regular_polygon():
    """On a regular N-gon inscribed in a circle of radius R the recovered curvature is exactly 1/R, the
    tension's load sums to zero, and it is the load of a uniform myosin m = γ/R (−∫ m div v: the traction
    −m n on the outline) to O(h²): at the vertices times 1/cos(π/N), at the edges' midpoints times
    cos(π/N) (the vertex curvature's directions against the edges' normals)."""
    from femfib.network.free_outline import curvature_vectors, tension_load

    R, gamma, N = 0.7, 0.3, 24
    th = 2 * np.pi * np.arange(N) / N
    xy = R * np.column_stack([np.cos(th), np.sin(th)])
    H = curvature_vectors(xy)
    assert np.allclose(np.linalg.norm(H, axis=1), 1 / R, rtol=1e-13) and np.allclose((H * xy).sum(axis=1), -1.0)
    vertex, mid = tension_load(xy, gamma)
    assert np.abs(vertex.sum(axis=0) + mid.sum(axis=0)).max() < 1e-14
    L = 2 * R * np.sin(np.pi / N)
    n_edge = np.column_stack([np.cos(th + np.pi / N), np.sin(th + np.pi / N)])  # edge i's outward normal
    m = gamma / R
    myo_vertex = -m * L / 6 * (n_edge + np.roll(n_edge, 1, axis=0))
    myo_mid = -m * 2 * L / 3 * n_edge
    c = np.cos(np.pi / N)
    assert np.abs(vertex - myo_vertex / c).max() < 1e-15 and np.abs(mid - c * myo_mid).max() < 1e-15


def test_the_implicit_tension_s_stiffness_bounds_the_load_s_from_above():
    """The implicit part's K (the perimeter's Hessian on normal motion) against the recovered-curvature
    load's own stiffness G, mode by mode on a regular polygon: 1 ≤ K/G ≤ 3 (1 for long waves, 3 for the
    zigzag), so the linearised implicit step's stiff amplification 1 − G/K lies in [0, 2/3]."""
    from femfib.network.ale import vertex_normals
    from femfib.network.free_outline import normal_stiffness, tension_load

    N = 48
    th = 2 * np.pi * np.arange(N) / N
    xy = np.column_stack([np.cos(th), np.sin(th)])
    n = vertex_normals(xy)
    rows, cols, vals = normal_stiffness(xy, n, 1.0)
    K = np.zeros((2 * N, 2 * N))
    np.add.at(K, (rows, cols), vals)
    base, eps, ratios = tension_load(xy, 1.0), 1e-7, []
    for k in range(1, N // 2 + 1):
        d = np.cos(2 * np.pi * k * np.arange(N) / N)[:, None] * n
        v, mid = tension_load(xy + eps * d, 1.0)
        G = -((v - base[0]) * d).sum() / eps - ((mid - base[1]) * 0.5 * (d + np.roll(d, -1, axis=0))).sum() / eps
        ratios.append(d.ravel() @ K @ d.ravel() / G)
    assert 1.0 <= min(ratios) and max(ratios) <= 3.0 + 1e-6 and ratios[-1] > 2.9


def test_tension_disk_study_coarse():
    """studies/free_boundary/tension_disk.py, coarse preset: a passive disk under its line tension alone
    against the closed form (the contraction within 1 % at t = 0.5 and 1: measured 0.40 % at h = 0.1,
    0.11 % at 0.05), second order in h and in dt, and the explicit step stable below its limit 1/λ_max
    and not above it."""
    from studies.free_boundary.tension_disk import run

    res = run("coarse")
    for r in res["space"] + res["in_time"]:
        assert abs(r["rel_error_0.5"]) < 0.01 and abs(r["rel_error_1"]) < 0.01, r
    o = res["orders"]
    assert o["h_0.5"] > 1.7 and o["h_1"] > 1.7
    assert min(o["dt_1"]) > 1.8
    st = res["stability"][0]
    assert st["growth_0.8"] < 1.5 and st["growth_1.5"] > 10


def test_the_tension_s_stiffest_rate_is_measured_and_sets_the_treatment(tmp_path):
    """FreeOutline.tension_rate (Arnoldi) is the Jacobian's largest eigenvalue (the tension disk
    study's finite differences) to 1e-3; auto takes the tension explicitly below 0.8/λ_max and implicitly
    above (the choice in run.choices); at 1.5/λ_max the outline's zigzag grows from round-off a
    hundredfold in 7 explicit steps (measured 213) and stays at round-off implicitly (×1.4), and an
    implicit run interrupted and restarted ends as an uninterrupted one."""
    from femfib.io.run import restart
    from studies.free_boundary.tension_disk import scene, stiffest_rate, zigzag_growth

    lam, _ = stiffest_rate(0.1)
    model = build_model(femfib.load_scene(scene(0.1, 0.01)))
    assert model.motion.tension_rate() == pytest.approx(lam, rel=1e-3)
    run = femfib.simulate(scene(0.1, 0.5 / lam, t_end=2 / lam), progress=False)
    assert "line tension explicit" in run.choices[-1]
    run = femfib.simulate(scene(0.1, 1.5 / lam, t_end=6 / lam), progress=False)
    assert "line tension linearised implicit" in run.choices[-1]
    grows = zigzag_growth(0.1, 1.5 / lam)
    d = scene(0.1, 1.5 / lam, t_end=8 * 1.5 / lam, save_every=1.5 / lam, scheme="implicit")
    d["domain"]["radius"] = 1.0
    calm = femfib.simulate(d, out=tmp_path / "ref", progress=False)
    zig = []
    for k in (1, -1):
        xy = calm.outline(k)
        r = np.linalg.norm(xy - xy.mean(axis=0), axis=1)
        zig.append(np.sqrt(np.mean((np.roll(r, -1) - 2 * r + np.roll(r, 1)) ** 2)))
    assert grows > 30 and zig[1] / zig[0] < 3  # tenfold and more against round-off's drift
    interrupted_at_step(d, 4, tmp_path / "cut")
    again = restart(tmp_path / "cut", progress=False)
    assert np.allclose(again.series["area"], calm.series["area"], rtol=1e-10)


def test_tension_keys_write_back_and_a_tension_alone_is_something_to_simulate():
    from femfib.scene.toml import scene_to_dict

    d = free_disk(domain=dict(tension=0.2))
    del d["myosin"]
    s = femfib.load_scene(d)
    assert s.domain.tension == 0.2 and scene_to_dict(s)["domain"]["tension"] == 0.2
    assert femfib.load_scene(scene_to_dict(s)) == s
    assert "tension" not in scene_to_dict(femfib.load_scene(free_disk()))["domain"]  # absent: unchanged files
    with pytest.raises(SceneError, match="'domain.tension'"):
        femfib.load_scene(free_disk(domain=dict(tension=-1.0)))


# ----------------------------------------------------------------------------- adaptive steps


def test_an_adaptive_free_run_with_remeshes_restarts_as_it_runs(tmp_path):
    """time.adaptive on a free outline (the error control includes the outline's motion): rejected steps
    leave the mesh where it was (each saved outline encloses the series' area), remeshes happen between
    accepted steps, and a run interrupted and restarted ends as an uninterrupted one."""
    from femfib.io.run import restart

    d = free_disk(
        domain=dict(protrusion={"speed": 0.6, "center": [1.0, 0.0], "width": 0.5}, tension=0.05),
        time=dict(dt=0.05, end=0.2, save_every=0.05, adaptive={"tol": 3e-4}),
        solver=dict(mesh_size=0.15, remesh_quality=0.9),
    )
    ref = femfib.simulate(d, out=tmp_path / "ref", progress=False)
    assert ref.final.rejected >= 1  # the first step, dt = 0.05, is too long
    model = interrupted_at_step(d, 5, tmp_path / "cut")
    assert model.motion.remeshes >= 1
    for k in range(len(ref.times)):
        assert abs(ale.outline_measures(ref.outline(k))["area"] - ref.series["area"][k]) < 1e-13
    again = restart(tmp_path / "cut", progress=False)
    for c in ("time", "total_myosin", "area", "max_bound_myosin", "dt"):
        assert np.allclose(again.series[c], ref.series[c], rtol=1e-9, atol=1e-12), c


def test_free_myosin_stays_positive_at_a_fast_protrusion():
    """A front protruding at 0.8 with d0 = 0.01 (mesh Péclet ≈ 10): the no-flux wall leaves a layer
    thinner than the mesh; the ALE step's discrete upwinding keeps b ≥ 0 (the Galerkin form dipped to
    −0.034 by t = 0.2 here) and ∫(m + b) to round-off."""
    d = free_disk(
        domain=dict(protrusion={"speed": 0.8, "center": [1.0, 0.0], "width": 0.4}),
        time=dict(dt=0.02, end=0.2, save_every=0.1),
        solver=dict(mesh_size=0.12),
    )
    run = femfib.simulate(d, progress=False)
    assert min(s.b.min() for s in run.states) > 0.0 and min(s.m.min() for s in run.states) > 0.0
    total = run.series["total_myosin"]
    assert np.abs(total - total[0]).max() < 1e-12 * total[0]


def test_coarsened_outline_keeps_pins_and_drops_crowded_vertices():
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [1.01, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.995]])
    out = ale.coarsened_outline(xy, 0.05, keep=[2])
    assert len(out) == 4 and [1.01, 0.0] in out.tolist() and [1.0, 0.0] not in out.tolist()


def test_restart_after_a_remesh_and_a_pin_that_pinches(tmp_path):
    """A checkpoint taken after remeshes restarts on the remeshed mesh with its remeshing record: the
    restarted run ends as the uninterrupted one. An outline pinched to a spike at a pin stops the run
    with a line naming the pin."""

    from femfib.io.run import restart
    from femfib.stepping.stepper import SimulationError

    d = free_disk(
        domain=dict(protrusion={"speed": 0.8, "center": [1.0, 0.0], "width": 0.4}),
        time=dict(dt=0.02, end=0.2, save_every=0.04),
        solver=dict(mesh_size=0.12, remesh_quality=0.9),
    )
    ref = femfib.simulate(d, out=tmp_path / "ref", progress=False)
    model = interrupted_at_step(d, 6, tmp_path / "cut")
    assert model.motion.remeshes >= 1
    again = restart(tmp_path / "cut", progress=False)
    for c in ("total_myosin", "area", "max_bound_myosin", "max_free_myosin"):
        assert np.allclose(again.series[c], ref.series[c], rtol=1e-9, atol=1e-12), c

    pinned = free_disk(
        domain=dict(protrusion={"speed": 0.6, "center": [1.0, 0.0], "width": 0.4}, pins=[[-1.0, 0.3], [-1.0, -0.3]]),
        time=dict(dt=0.02, end=1.6),
        solver=dict(mesh_size=0.12),
    )
    with pytest.raises(SimulationError, match=r"pinched to a spike at the pin domain\.pins\[\d\]"):
        femfib.simulate(pinned, progress=False)


def test_a_sweep_point_of_a_free_scene_moves_its_own_mesh():
    from femfib.geometry.mesh import mesh_for_scene
    from femfib.tools.sweep import run_point

    d = free_disk(time=dict(dt=0.02, end=0.06))
    mesh = mesh_for_scene(femfib.load_scene(d))
    first, second = run_point(d, None, mesh=mesh), run_point(d, None, mesh=mesh)
    assert first["status"] == "completed" and first["final_area"] < np.pi * 0.999
    assert first["final_area"] == second["final_area"]  # the shared mesh did not move
    adaptive = free_disk(time=dict(dt=0.02, end=0.06, adaptive={"tol": 1e-3}))  # and with adaptive steps
    point = run_point(adaptive, None, mesh=mesh)
    assert point["status"] == "completed" and abs(point["final_area"] / first["final_area"] - 1) < 1e-3
