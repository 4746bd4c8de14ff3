"""Coupling of the fibers to the network: one solve of the fiber velocity per time step.

The force a fiber exerts on the network splits into a part that depends on positions only,
F_pos(X) (elastic, bending, myosin stall part, adhesion), and a part linear in the fiber
velocity U, F_vel = −C(X) U (Kelvin–Voigt and the force–velocity term; C is the symmetric
positive semidefinite dashpot matrix). With P = P(Xⁿ) the interpolation matrix, the network
velocity solves

    A u = b_m + Pᵀ (F_pos − C U),      U = P u,

where b_m is the myosin load. The schemes differ in how they treat U:

explicit
    U lagged from the previous step: one network solve (the traditional IBM when C = 0).
fpi
    the paper's fixed-point iteration U⁽ᵏ⁺¹⁾ = P A⁻¹ (b_m + Pᵀ(F_pos − C U⁽ᵏ⁾)), stopped when the
    relative change of Xⁿ⁺¹ = Xⁿ + dt U is below tol. It converges only when the spectral radius of
    P A⁻¹ Pᵀ C (mobility × dashpot) is below one.
implicit
    the linear system solved to a tight tolerance: (I + M C) U = P A⁻¹ b_m + M F_pos with the
    mobility M = P A⁻¹ Pᵀ, then u = A⁻¹(b_m + Pᵀ(F_pos − C U)). No condition on ξ/μ. Two solvers
    (``solver.implicit_solver``): "direct", Newton on a stored dense mobility (:class:`Implicit`);
    "krylov", matrix-free GMRES in fiber space, one network solve per product
    (:class:`femfib.coupling.krylov.Krylov`); "auto" (default) tries both on the first steps where
    the direct set-up can pay, and keeps the cheaper by counted work (solves, dense flops;
    :class:`AutoImplicit`).
auto
    (the default) FPI while the estimated ρ(M̃ C) < 0.5, the implicit coupling elsewhere,
    re-estimated after every ablation; a run in which FPI stalls or diverges goes on with the
    implicit coupling (:class:`~femfib.coupling.choice.AutoCoupling`).

Isolated fibers (no network) have a linear drag ν per node instead: (ν I + C) U = F_pos,
solved directly.

Every scheme takes an optional ``slip`` (1/γ per dof): the paper's modified IBM,
U = P u + F/γ, for fibers thinner than the discretisation's hydrodynamic radius
(:mod:`femfib.fibers.slip`). The implicit scheme then uses the mobility M + diag(1/γ).

Holds: :mod:`~femfib.coupling.base` (what every scheme shares), :mod:`~femfib.coupling.fpi`,
:mod:`~femfib.coupling.direct`, :mod:`~femfib.coupling.krylov`, :mod:`~femfib.coupling.auto`,
:mod:`~femfib.coupling.choice` (coupling = "auto"), :mod:`~femfib.coupling.spectral` (the estimates
it is chosen from), and here the registry of schemes (:func:`coupler`, :func:`solve_coupled`).

May import: nothing of femfib but what a network solver and a fiber dashpot are (it works on
their matrices); it never imports the scene, the time loop or files.
"""

from __future__ import annotations

from femfib.coupling.auto import AutoImplicit
from femfib.coupling.base import Coupled, DataState, explicit
from femfib.coupling.choice import AutoCoupling
from femfib.coupling.direct import Implicit
from femfib.coupling.fpi import FPI, fpi
from femfib.coupling.krylov import Krylov

__all__ = [
    "coupler",
    "solve_coupled",
    "AutoCoupling",
    "COUPLING_SCHEMES",
    "IMPLICIT_SOLVERS",
    "COUPLER_KINDS",
    "coupler_kind",
    "coupler_state",
    "load_coupler_state",
]


IMPLICIT_SOLVERS = {"auto": AutoImplicit, "direct": Implicit, "krylov": Krylov}


COUPLING_SCHEMES = {
    "explicit": lambda: explicit,
    "fpi": lambda: fpi,
    "implicit": AutoImplicit,
    "auto": lambda: AutoCoupling(AutoImplicit()),
}


def coupler(scheme, implicit_solver: str | None = None, tol_measure: str | None = None):
    """A fresh coupling object for one run (the implicit solvers keep stored state).

    ``scheme`` is a coupling name or a scene's :class:`femfib.scene.Solver`, whose ``coupling``,
    ``implicit_solver``, ``tol_measure`` and ``tol`` it then uses. With a bare name, the implicit
    coupling is "auto" and FPI's stopping measure "position" unless given here. "auto" is FPI or the
    implicit coupling, chosen from ρ(M C) (:class:`~femfib.coupling.choice.AutoCoupling`).
    """
    tol = None
    if not isinstance(scheme, str):
        solver = scheme
        scheme = solver.coupling
        implicit_solver = implicit_solver or getattr(solver, "implicit_solver", None)
        tol_measure = tol_measure or getattr(solver, "tol_measure", None)
        tol = getattr(solver, "tol", None)
    if scheme not in COUPLING_SCHEMES:
        raise ValueError(f"unknown coupling scheme '{scheme}'; known: {', '.join(COUPLING_SCHEMES)}")
    if scheme in ("implicit", "auto"):
        name = implicit_solver or "auto"
        if name not in IMPLICIT_SOLVERS:
            raise ValueError(f"unknown implicit solver '{name}'; known: {', '.join(IMPLICIT_SOLVERS)}")
        implicit = IMPLICIT_SOLVERS[name](tol) if tol is not None else IMPLICIT_SOLVERS[name]()
        return implicit if scheme == "implicit" else AutoCoupling(implicit, tol_measure or "position")
    if scheme == "fpi" and tol_measure not in (None, "position"):
        return FPI(tol_measure)
    return COUPLING_SCHEMES[scheme]()


#: every coupler a run can hold, by the name a restart file gives its kind: the schemes without
#: state (plain functions) and the classes whose state is data (:class:`~femfib.coupling.base.DataState`)
COUPLER_KINDS = {c.__name__: c for c in (explicit, fpi, FPI, Implicit, Krylov, AutoImplicit, AutoCoupling)}


def coupler_kind(scheme) -> str | None:
    """The name of `scheme` in :data:`COUPLER_KINDS` (None: not a coupler)."""
    for name, kind in COUPLER_KINDS.items():
        if scheme is kind or type(scheme) is kind:
            return name
    return None


def coupler_state(scheme) -> dict | None:
    """A coupler's state as data (:meth:`~femfib.coupling.base.DataState.state_arrays`); None for a
    scheme without state."""
    return scheme.state_arrays() if isinstance(scheme, DataState) else None


def load_coupler_state(scheme, state: dict | None) -> None:
    """Give a coupler built from the scene the state :func:`coupler_state` took from another."""
    if state is not None:
        if not isinstance(scheme, DataState):
            raise ValueError(f"the coupler {coupler_kind(scheme)} has no state to load")
        scheme.load_state(state)


def solve_coupled(scheme, network, base, P, F_pos, C, U_prev, **options) -> Coupled:
    """Network and fiber velocities at one time level by a coupling scheme (a name or a coupler)."""
    method = coupler(scheme) if isinstance(scheme, str) else scheme
    return method(network, base, P, F_pos, C, U_prev, **options)
