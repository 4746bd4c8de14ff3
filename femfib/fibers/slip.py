"""The paper's modified IBM (appendix "Modified IBM for 3D networks"), in 2D: U = P u + F/γ.

An immersed point force, spread and interpolated by the discretisation's own P, moves like a
rigid disk of the discretisation's hydrodynamic radius r_h = c h (h the grid spacing or the local
mesh size; c measured in studies/hydrodynamic_radius, see :data:`RH_RATIO`), not like the fiber of
physical radius a it stands for. In 2D the drag of a disk of radius a translating in the
unbounded, drag-screened compressible network is D(a) (:func:`femfib.hydro.disk_drag`; mobility
1/D ≈ (1 + β) ln(1/a)/(4πμ) for a ≪ ℓ). As in the paper's 3D appendix, split the true mobility into
the IBM part and a local correction:

    1/D(a) = 1/D(r_h) + 1/γ,     i.e.    1/γ = 1/D(a) − 1/D(r_h),

the 2D counterpart of the paper's γ = 108πη r_h a/(r_h − a) (3D: 1/D = 1/(108πη a), linear in
1/a; 2D: logarithmic). γ > 0 needs r_h > a: the slip law only makes a fiber *thinner* than the
discretisation resolves; a fiber thicker than r_h needs a coarser grid (or refinement chosen from
its radius, see studies/fem_fd_fiber_crosscheck), not a negative slip.

Point or line mobility? A fiber is a line of nodes spaced Δq, not a single point. We match the
*per-node point self-mobility* (the diagonal of M = P A⁻¹ Pᵀ), for three reasons:

1. The diagonal is where the whole radius dependence sits. The off-diagonal entries M_ij, for
   nodes |X_i − X_j| ≥ Δq ≳ r_h apart, are the resolved far field of the Green's function and do
   not depend on r_h to leading order; only the self term grows like log(1/h). Adding 1/γ to the
   diagonal makes every node's self-mobility that of a disk of radius a, whatever h.
2. In 2D the mobility of a straight fiber under a smooth (uniform or long-wave) force density is
   itself almost independent of the fiber's radius: the line integral of the logarithmic Green's
   function converges, so a mode of wavenumber k has mobility ~ 1/(4μk) (1 + O(k a)). Matching a
   line mobility would give no unique γ (it would depend on Δq and on the force pattern), and the
   uniform-load line mobility hardly needs correcting. The per-node law changes it by Δq/γ per
   unit force density, which is O(Δq ln(r_h/a)) and vanishes as Δq → 0
   (studies/hydrodynamic_radius measures both with and without slip).
3. It is the paper's choice (a sphere per Lagrangian node), and it is local: γ needs only a, r_h
   and the network's viscosities, and is the same in every coupling scheme (femfib.coupling).

The slip law assumes Δq ≳ r_h (nodes farther apart than their blobs) and the fiber away from the
domain edges by more than r_h; the finite-domain part of the mobility cancels in 1/γ because both
terms of the split see the same domain.
"""

from __future__ import annotations

import math

from femfib.fibers.drag import disk_drag

__all__ = [
    "RH_RATIO",
    "slip_coefficient",
    "hydrodynamic_radius",
    "node_slip",
    "sphere_drag_3d",
    "appendix_sphere_drag_3d",
    "RH_RATIO_3D",
    "rh_ratio_3d",
    "slip_coefficient_3d",
]

# r_h / h measured on the unit square (μ = 0.6, λ = 0.4, ζ = 1), point mobility averaged over 32
# random sub-cell positions and both directions, finite-domain part removed
# (studies/hydrodynamic_radius, preset paper; mean over sizes, ± std over positions):
#   FD 4-point delta, h = 1/32, 1/64, 1/128:  1.050 ± 0.005 (range 1.038–1.061; h = grid spacing)
#   FEM P2 point load, h = 1/16, 1/32, 1/64:  0.19 ± 0.03 (range 0.086–0.224; h = mean edge near x)
#   FEM P1 point load, h = 1/16, 1/32, 1/64:  0.44 ± 0.08 (range 0.22–0.56)
# (without removing the finite-domain part the fits would read 0.023, 0.0042, 0.0096: the free
# edges of the unit square add Δ = 0.760 to the mobility at its centre.)
RH_RATIO = {"fd": 1.05, "fem2": 0.19, "fem1": 0.44}

# 3D, P2 point loads on tetrahedra (studies/hydrodynamic_radius_3d.py, notes/3d.md: a ball R = 1,
# h = 0.1, 0.07, 0.05, 6 points × 3 directions, wall part removed; h = mean edge of the tets
# holding the point): r_h/h = 0.219 at λ = 2μ/3 and 0.246 at λ = 10μ, independent of h. Between
# and beyond the two measured points rh_ratio_3d interpolates linearly in λ/(λ + μ), clamped.
RH_RATIO_3D = ((2.0 / 5.0, 0.219), (10.0 / 11.0, 0.246))


def rh_ratio_3d(mu: float, lam: float) -> float:
    """r_h / h of P2 point loads on tetrahedra (RH_RATIO_3D)."""
    (x0, r0), (x1, r1) = RH_RATIO_3D
    x = min(max(float(lam) / (float(lam) + float(mu)), x0), x1)
    return r0 + (r1 - r0) * (x - x0) / (x1 - x0)


def _slip_radii(a: float, r_h: float, discretisation: str) -> tuple[float, float]:
    """(a, r_h) as floats, or the error the slip law gives unless r_h > a > 0."""
    a, r_h = float(a), float(r_h)
    if not a > 0:
        raise ValueError(f"fiber.radius must be > 0 for the slip law, got {a}")
    if not r_h > a:
        raise ValueError(
            f"fiber.radius = {a:.4g} is not below the discretisation's hydrodynamic radius "
            f"r_h = {r_h:.4g}: the slip law U = P u + F/γ needs r_h > a (γ > 0). Refine the "
            f'{discretisation} near the fiber so that r_h ≈ a and use motion = "no-slip", '
            f"or coarsen it"
        )
    return a, r_h


def slip_coefficient(a: float, r_h: float, mu: float, lam: float, zeta: float) -> float:
    """γ with 1/γ = 1/D(a) − 1/D(r_h): the slip drag of a fiber node of physical radius a
    represented by a discretisation of hydrodynamic radius r_h (requires r_h > a > 0)."""
    a, r_h = _slip_radii(a, r_h, "grid/mesh")
    inv = 1.0 / disk_drag(a, mu, lam, zeta) - 1.0 / disk_drag(r_h, mu, lam, zeta)
    return 1.0 / inv


def _method(solver) -> str:
    if hasattr(solver, "grid") and hasattr(solver.grid, "hx"):
        return "fd"
    order = getattr(solver, "order", None)
    if order in (1, 2) and hasattr(solver, "mesh") and solver.mesh.p.shape[0] == 3:
        return f"fem3d{order}"
    if order in (1, 2) and hasattr(solver, "mesh"):
        return f"fem{order}"
    raise TypeError(f"no measured hydrodynamic radius for network solver {type(solver).__name__}")


def hydrodynamic_radius(solver, X=None) -> float:
    """r_h = RH_RATIO[method] × h: h the grid spacing (FD) or the mean edge length of the triangles
    holding the points X (FEM, FEMNetwork.spacing_near; the whole mesh's mean edge without X)."""
    method = _method(solver)
    if method.startswith("fem3d"):
        if method != "fem3d2":
            raise TypeError("no measured hydrodynamic radius for P1 tetrahedra: use solver.order = 2 with the slip law")
        h = float(solver.spacing if X is None else solver.spacing_near(X))
        return rh_ratio_3d(solver.network.mu, solver.network.lam) * h
    if method == "fd" or X is None:
        h = float(solver.spacing)
    else:
        h = float(solver.spacing_near(X))
    return RH_RATIO[method] * h


def node_slip(fiber_state, network, solver) -> float:
    """1/γ for the nodes of a fiber whose motion law is "slip" (network: the scene's Network with
    mu, lam, zeta; solver: the network discretisation)."""
    p = fiber_state.params
    a = getattr(p, "radius", None)
    if a is None:
        raise ValueError(
            f"fiber '{fiber_state.name}': fiber.radius (the physical radius a) is needed for the slip motion law"
        )
    r_h = hydrodynamic_radius(solver, fiber_state.X)
    try:
        if fiber_state.X.shape[1] == 3:
            gamma = slip_coefficient_3d(a, r_h, network.mu, network.lam)
        else:
            gamma = slip_coefficient(a, r_h, network.mu, network.lam, network.zeta)
    except ValueError as e:
        raise ValueError(f"fiber '{fiber_state.name}': {e}") from None
    return 1.0 / gamma if math.isfinite(gamma) else 0.0


# ----------------------------------------------------------------------------- 3D: the drag on a sphere


def sphere_drag_3d(mu: float, lam: float, a: float) -> float:
    """Drag force per unit velocity, F/U, of a rigid sphere of radius a translating in the unbounded
    compressible network (λ + μ/3)∇(∇·u) + μΔu = 0 (ζ neglected: a ≪ ℓ = √(μ/ζ)), u = U on the
    sphere, u → 0 at infinity:

        F/U = 12π μ a (3λ + 4μ) / (6λ + 11μ).

    Derivation (notes/3d.md; checked against a 3D P2 FEM solve in studies/sphere_drag_3d). The
    operator is the Navier–Cauchy operator of linear elasticity with shear modulus μ and Lamé
    constant λ_L = λ − 2μ/3 (Poisson ratio ν = λ_L / (2(λ_L + μ))). In the sphere's frame
    u = U − A[(3 − 4ν) U/r + (U·x) x/r³] − B[U/r³ − 3 (U·x) x/r⁵]: a Kelvin point force (the first
    bracket, the Green's function times 16πμ(1 − ν)) and a potential dipole (harmonic and
    divergence-free, no force); u = 0 at r = a gives B = A a²/3, A = 3a / (2(5 − 6ν)), and the force
    is the Kelvin strength, F = 16πμ(1 − ν) A U = 24πμ a U (1 − ν)/(5 − 6ν). With ν in terms of λ
    this is the formula above. Limits: λ → ∞ gives Stokes' 6πμa; λ = 0 gives 48πμa/11.

    The paper's appendix prints F = 108π a U μλ(3λ + 4μ)/((3λ + 10μ)(6λ + 11μ))
    (:func:`appendix_sphere_drag_3d`): the correct law times 9λ/(3λ + 10μ), a factor that its flow
    field f(r), g(r) carries too (its f → 3λU/(λ + 10μ/3) ≠ U at infinity); it gives 18πμa as
    λ → ∞ and no drag at λ = 0. femfib uses the formula here.
    """
    mu, lam, a = float(mu), float(lam), float(a)
    if not mu > 0:
        raise ValueError(f"network.mu must be > 0, got {mu}")
    if not lam >= 0:
        raise ValueError(f"network.lam must be >= 0, got {lam}")
    if not a > 0:
        raise ValueError(f"the sphere radius a must be > 0, got {a}")
    return 12.0 * math.pi * mu * a * (3.0 * lam + 4.0 * mu) / (6.0 * lam + 11.0 * mu)


def appendix_sphere_drag_3d(mu: float, lam: float, a: float) -> float:
    """The paper's appendix formula 108π a μλ(3λ + 4μ)/((3λ + 10μ)(6λ + 11μ)), kept for
    comparison only (it is not the drag: see :func:`sphere_drag_3d`)."""
    return 108.0 * math.pi * a * mu * lam * (3.0 * lam + 4.0 * mu) / ((3.0 * lam + 10.0 * mu) * (6.0 * lam + 11.0 * mu))


def slip_coefficient_3d(a: float, r_h: float, mu: float, lam: float) -> float:
    """3D: γ with 1/γ = 1/D(a) − 1/D(r_h), D = sphere_drag_3d (linear in the radius), i.e.
    γ = D(1) r_h a / (r_h − a): the appendix's split with the correct drag D(1) =
    12πμ(3λ + 4μ)/(6λ + 11μ) in place of its 108πη (requires r_h > a > 0)."""
    a, r_h = _slip_radii(a, r_h, "mesh")
    return 1.0 / (1.0 / sphere_drag_3d(mu, lam, a) - 1.0 / sphere_drag_3d(mu, lam, r_h))
