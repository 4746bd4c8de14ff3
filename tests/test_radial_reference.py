"""FEM on a disk against the independent 1D radial reference (femfib.radial).

Disk centre (0.5, 0.5), R = 0.5 (gmsh mesh via femfib.meshes.build_mesh), centred spot
m = exp(−r²/0.1²), λ = 2μ/3, ζ = 1. The FEM load −∫ m div v uses the exact m at the quadrature
points (order 8) or ``FEMMyosin.project_bound`` (P1-DG: same numbers to 3 digits; P0: first order).

Mesh size needed (measured, errors relative to the reference max speed; profile = max over
6 rays × 99 radii r ≤ 0.49 of |u_r − u_ref|, tangential = max |u_θ| at the nodes / max speed):

    P2, exact m or P1-DG    h = 1/16: profile 7.5e-3, max speed 1.5e-3, tangential 7.3e-4
                            h = 1/32: profile 1.1e-3, max speed 1.0e-4, tangential 5.8e-5  <- 0.5% needs 1/32
                            h = 1/64: profile 1.5e-4, max speed 1.5e-5, tangential 3.8e-6
    P2, P0 myosin           h = 1/32: profile 1.7e-2, tangential 8.6e-3;  h = 1/64: 5.0e-3, 2.2e-3
    P1 (P0 = exact for P1)  h = 1/32: profile 2.1e-2, max speed 1.8e-3, tangential 6.4e-4;
                            h = 1/64: profile 5.6e-3 (second order)
(numbers for μ = 0.06; μ = 0.6 is slightly better.)
"""

import numpy as np
import pytest
from skfem import Basis, LinearForm, asm
from skfem.helpers import div

from femfib.geometry.mesh import build_mesh
from femfib.network.fem import FEMNetwork
from femfib.network.fem_myosin import FEMMyosin
from femfib.reference.radial import gaussian_profile, radial_flow, radial_flow_bessel
from femfib.scene import Domain, Myosin, Network, Spot

C = np.array([0.5, 0.5])
R, W = 0.5, 0.1
M, DM = gaussian_profile(W)
SPOT = Spot(center=tuple(C), width=W)


# ----------------------------------------------------------------------------- the 1D reference itself


@pytest.mark.parametrize("mu", [0.006, 0.06, 0.6])
def test_radial_bvp_matches_bessel_solution(mu):
    ref = radial_flow(M, DM, R, mu, 2 * mu / 3, 1.0)
    r = np.linspace(0, R, 26)
    ub = radial_flow_bessel(M, DM, R, mu, 2 * mu / 3, 1.0)(r)
    assert np.abs(ref(r) - ub).max() < 1e-8 * ref.max_speed  # measured < 1e-11
    assert abs(ref(0.0)) < 1e-14 and abs(ref.sigma_rr(R)) < 1e-10
    assert np.all(ref(r[1:]) < 0)  # toward the spot


def test_radial_ode_residual():
    mu, lam, zeta = 0.06, 0.04, 1.0
    ref = radial_flow(M, DM, R, mu, lam, zeta)
    r = np.linspace(0.02, 0.48, 47)
    K = lam + 4 * mu / 3
    d2 = ref._du.derivative()(r)
    res = K * (d2 + ref.du(r) / r - ref(r) / r**2) + DM(r) - zeta * ref(r)
    assert np.abs(res).max() < 1e-5 * np.abs(DM(r)).max()


# ----------------------------------------------------------------------------- FEM on the disk


@pytest.fixture(scope="module")
def disk_mesh():
    return build_mesh(Domain(shape="disk", center=tuple(C), radius=R), 1 / 32).to_skfem()


def exact_load(net):
    @LinearForm
    def load(v, w):
        return -M(np.sqrt((w.x[0] - C[0]) ** 2 + (w.x[1] - C[1]) ** 2)) * div(v)

    return asm(load, Basis(net.mesh, net.basis.elem, intorder=8))


def radial_errors(net, u, ref):
    """(tangential/max at the nodes, max-speed error, profile error), relative to ref.max_speed."""
    x = net.nodes - C
    v = net.nodal_values(u)
    r = np.linalg.norm(x, axis=1)
    ok = r > 1e-12
    er = x[ok] / r[ok, None]
    tang = np.abs(er[:, 0] * v[ok, 1] - er[:, 1] * v[ok, 0]).max() / net.max_speed(u)
    th = np.linspace(0, 2 * np.pi, 7)[:-1] + 0.1
    rr = np.linspace(0, 0.49, 99)
    e = np.stack([np.cos(th), np.sin(th)], -1)  # (6, 2)
    P = (C + rr[None, :, None] * e[:, None, :]).reshape(-1, 2)
    ur = (net.sample(u, P).reshape(len(th), len(rr), 2) * e[:, None, :]).sum(-1)
    prof = np.abs(ur - ref(rr)[None, :]).max() / ref.max_speed
    return tang, abs(net.max_speed(u) - ref.max_speed) / ref.max_speed, prof


@pytest.mark.parametrize("mu", [0.06, 0.6])
def test_p2_disk_matches_radial_reference(disk_mesh, mu):
    ref = radial_flow(M, DM, R, mu, 2 * mu / 3, 1.0)
    net = FEMNetwork(disk_mesh, Network(mu, 2 * mu / 3, 1.0), order=2)
    tang, smax, prof = radial_errors(net, net.solve(exact_load(net)), ref)
    print(f"P2 h=1/32 μ={mu}: tangential {tang:.2e}, max speed {smax:.2e}, profile {prof:.2e}")
    assert tang < 1e-3  # measured 5.8e-5 (μ = 0.06), 5.2e-5
    assert smax < 5e-3  # 1.0e-4, 8.7e-5
    assert prof < 5e-3  # 1.1e-3, 9.8e-4


def test_p2_disk_project_bound_p1dg(disk_mesh):
    mu = 0.6
    ref = radial_flow(M, DM, R, mu, 2 * mu / 3, 1.0)
    net = FEMNetwork(disk_mesh, Network(mu, 2 * mu / 3, 1.0), order=2)
    myo = FEMMyosin(disk_mesh, Myosin(bound=(SPOT,)), net, dg_order=1)
    u = net.solve(net.myosin_load(myo.project_bound(SPOT)))
    tang, smax, prof = radial_errors(net, u, ref)
    assert tang < 1e-3 and smax < 5e-3 and prof < 5e-3  # same as the exact load to 3 digits


def test_p2_disk_project_bound_p0_is_first_order(disk_mesh):
    """The P0 projection limits P2: 1.7% profile error at h = 1/32 (0.5% at 1/64)."""
    mu = 0.06
    ref = radial_flow(M, DM, R, mu, 2 * mu / 3, 1.0)
    net = FEMNetwork(disk_mesh, Network(mu, 2 * mu / 3, 1.0), order=2)
    myo = FEMMyosin(disk_mesh, Myosin(bound=(SPOT,)), net, dg_order=0)
    tang, smax, prof = radial_errors(net, net.solve(net.myosin_load(myo.project_bound(SPOT))), ref)
    assert tang < 2e-2 and smax < 1e-2 and prof < 3e-2  # measured 8.6e-3, 4.8e-3, 1.7e-2


@pytest.mark.parametrize("mu", [0.06, 0.6])
def test_p1_disk_matches_radial_reference_loosely(disk_mesh, mu):
    ref = radial_flow(M, DM, R, mu, 2 * mu / 3, 1.0)
    net = FEMNetwork(disk_mesh, Network(mu, 2 * mu / 3, 1.0), order=1)
    tang, smax, prof = radial_errors(net, net.solve(exact_load(net)), ref)
    print(f"P1 h=1/32 μ={mu}: tangential {tang:.2e}, max speed {smax:.2e}, profile {prof:.2e}")
    assert tang < 1e-3  # measured 6.4e-4, 5.9e-4
    assert smax < 5e-3  # 1.8e-3, 1.2e-3
    assert prof < 3e-2  # 2.1e-2, 1.9e-2


@pytest.mark.slow
@pytest.mark.parametrize("order,bound", [(2, 5e-4), (1, 1e-2)])
def test_disk_refined_h64(order, bound):
    mesh = build_mesh(Domain(shape="disk", center=tuple(C), radius=R), 1 / 64).to_skfem()
    for mu in (0.06, 0.6):
        ref = radial_flow(M, DM, R, mu, 2 * mu / 3, 1.0)
        net = FEMNetwork(mesh, Network(mu, 2 * mu / 3, 1.0), order=order)
        tang, smax, prof = radial_errors(net, net.solve(exact_load(net)), ref)
        assert prof < bound and smax < bound and tang < 1e-3
