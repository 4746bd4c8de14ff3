"""The 3D slip law's drag on a sphere (femfib.slip.sphere_drag_3d): limits, the closed-form field
behind it, the appendix's formula beside it, and the P2 FEM drag of studies/sphere_drag_3d."""

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from femfib.fibers.slip import appendix_sphere_drag_3d, sphere_drag_3d
from studies.sphere_drag_3d import sphere_drag_3d as study


def test_limits_and_scaling():
    mu, a = 0.7, 0.3
    assert abs(sphere_drag_3d(mu, 1e9 * mu, a) / (6 * math.pi * mu * a) - 1) < 1e-8  # incompressible Stokes
    assert abs(sphere_drag_3d(mu, 0.0, a) - 48 * math.pi * mu * a / 11) < 1e-12
    lam = 0.9
    assert abs(sphere_drag_3d(2 * mu, 2 * lam, 3 * a) - 6 * sphere_drag_3d(mu, lam, a)) < 1e-12
    lams = np.linspace(0, 50, 101)
    d = [sphere_drag_3d(mu, l, a) for l in lams]
    assert np.all(np.diff(d) > 0)  # resisting compression more drags more
    for bad in [(0.0, 1.0, 1.0), (1.0, -0.1, 1.0), (1.0, 1.0, 0.0)]:
        with pytest.raises(ValueError):
            sphere_drag_3d(*bad)


def kelvin_field(mu, lam, a, U):
    """The sphere-frame flow u = 0 on r = a, u → U: U − A[(3 − 4ν)U/r + (U·x)x/r³] − B[U/r³ − 3(U·x)x/r⁵]."""
    lam_l = lam - 2 * mu / 3
    nu = lam_l / (2 * (lam_l + mu))
    A = 3 * a / (2 * (5 - 6 * nu))
    B = A * a**2 / 3

    def u(x):  # x: (..., 3)
        r = np.linalg.norm(x, axis=-1)[..., None]
        ux = (x @ U)[..., None]
        return U - A * ((3 - 4 * nu) * U / r + ux * x / r**3) - B * (U / r**3 - 3 * ux * x / r**5)

    return u


def grad_fd(u, x, h):
    """g[..., i, j] = ∂u_i/∂x_j by fourth-order central differences."""
    g = []
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        g.append((-u(x + 2 * e) + 8 * u(x + e) - 8 * u(x - e) + u(x - 2 * e)) / (12 * h))
    return np.stack(g, axis=-1)


@pytest.mark.parametrize("lam", [0.0, 2 / 3, 10.0])
def test_closed_form_field_solves_the_problem_and_its_traction_gives_the_drag(lam):
    mu, a, U = 1.0, 0.4, np.array([0.0, 0.0, 1.3])
    u = kelvin_field(mu, lam, a, U)
    rng = np.random.default_rng(0)
    # boundary conditions
    n = rng.normal(size=(50, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    assert np.abs(u(a * n)).max() < 1e-14
    assert np.abs(u(1e6 * n) - U).max() < 1e-5
    # (λ + μ/3) ∇(∇·u) + μ Δu = 0, by differences of the differenced gradient
    x = n * rng.uniform(1.2 * a, 3 * a, (50, 1))
    h = 1e-3 * a
    div = lambda y: np.trace(grad_fd(u, y, h), axis1=-2, axis2=-1)
    grad_div = np.stack([(div(x + h * e) - div(x - h * e)) / (2 * h) for e in np.eye(3)], axis=-1)
    lap = sum((u(x + h * e) - 2 * u(x) + u(x - h * e)) / h**2 for e in np.eye(3))
    res = (lam + mu / 3) * grad_div + mu * lap
    assert np.abs(res).max() < 1e-5 * np.abs(mu * lap).max()
    # drag: ∫ σ·n over the sphere (n outward from the sphere), Gauss–Legendre in cos θ × φ
    ct, wt = np.polynomial.legendre.leggauss(24)
    ph = np.linspace(0, 2 * np.pi, 48, endpoint=False)
    C, P = np.meshgrid(ct, ph, indexing="ij")
    S = np.sqrt(1 - C**2)
    nn = np.stack([S * np.cos(P), S * np.sin(P), C], axis=-1).reshape(-1, 3)
    w = (wt[:, None] * np.full(len(ph), 2 * np.pi / len(ph))).ravel() * a**2
    g = grad_fd(u, a * nn, 1e-4 * a)
    d = np.trace(g, axis1=-2, axis2=-1)
    sigma = (lam - 2 * mu / 3) * d[:, None, None] * np.eye(3) + mu * (g + np.swapaxes(g, -1, -2))
    F = ((sigma @ nn[..., None])[..., 0] * w[:, None]).sum(axis=0)
    # the network flowing past at U drags the sphere along U with F = (F/U) U
    assert np.allclose(F, sphere_drag_3d(mu, lam, a) * U, rtol=1e-6, atol=1e-9)


def test_appendix_formula_is_the_paper_number_and_differs_by_9lam_over_3lam_plus_10mu():
    paper = tomllib.loads((Path(study.__file__).with_suffix(".paper.toml")).read_text())["drag_over_pi_mu_a"]
    assert abs(paper["lam=2mu/3"] - appendix_sphere_drag_3d(1.0, 2 / 3, 1.0) / math.pi) < 1e-12
    assert abs(paper["lam=10mu"] - appendix_sphere_drag_3d(1.0, 10.0, 1.0) / math.pi) < 1e-12
    for mu, lam in [(1.0, 2 / 3), (0.6, 0.4), (1.0, 10.0)]:
        ratio = appendix_sphere_drag_3d(mu, lam, 1.0) / sphere_drag_3d(mu, lam, 1.0)
        assert abs(ratio - 9 * lam / (3 * lam + 10 * mu)) < 1e-12
    assert abs(appendix_sphere_drag_3d(1.0, 1e9, 1.0) / (6 * math.pi) - 3) < 1e-6  # not Stokes


# measured (coarse preset: radii 0.06, 0.1 in R = 1, a/3 on the sphere, linear wall fit):
# F/(πμaU) 4.771 (λ = 2μ/3, closed form 4.800, −0.6 %) and 5.817 (λ = 10μ, 5.746, +1.2 %).
def test_fem_drag_matches_the_closed_form_coarse():
    res = study.run("coarse")
    for name in study.LAMBDAS:
        fem = res["femfib-fem"][name]
        assert abs(fem["rel_error_vs_closed_form"]) < 0.02, (name, fem)
        assert abs(fem["rel_error_vs_appendix"]) > 0.4, (name, fem)


# measured (paper preset: radii 0.05–0.125, a/6 on the sphere, quadratic wall fit): −0.29 %, −0.13 %.
@pytest.mark.slow
def test_fem_drag_matches_the_closed_form_paper_preset():
    res = study.run("paper")
    for name in study.LAMBDAS:
        assert abs(res["femfib-fem"][name]["rel_error_vs_closed_form"]) < 0.005, (name, res["femfib-fem"][name])
