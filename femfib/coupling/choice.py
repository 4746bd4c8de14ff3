"""``coupling = "auto"`` (the default): the paper's FPI where it converges quickly, the implicit
coupling elsewhere, and never a run stopped by FPI.

At the first step, whenever the fibers change (an ablation changes the dashpot's pattern) and after
a free outline's remesh, the spectral radius ρ(M̃ C) of mobility × dashpot is estimated by power
iteration (a few network solves, :func:`femfib.coupling.spectral.spectral_radius`). FPI, whose error
shrinks by about ρ per iteration, is used while ρ < RHO_FPI; above it the implicit coupling (its
solver by ``solver.implicit_solver``) takes over, whatever ξ/μ. If FPI nevertheless stalls or
diverges in the middle of a run (ρ grows as fibers move, or with the slip law), the step is solved
again by the implicit coupling, which keeps the rest of the run: :attr:`AutoCoupling.switched` says
when and why, and the run's log and status say so.
"""

from __future__ import annotations

from femfib.coupling.base import CouplingError, DataState, no_dashpot
from femfib.coupling.fpi import FPI
from femfib.coupling.spectral import mobility_times, spectral_radius

__all__ = ["RHO_FPI", "AutoCoupling", "SolveCounter"]

#: FPI is chosen while the estimated ρ(M̃ C) is below this (its error shrinks by ρ per iteration:
#: 0.5 gains a digit every 3.3 iterations; the implicit coupling costs about two solves a step)
RHO_FPI = 0.5


class SolveCounter:
    """A network solver that counts its solves (and is otherwise the network it wraps)."""

    def __init__(self, network):
        self.network, self.solves = network, 0

    def solve(self, load):
        self.solves += 1
        return self.network.solve(load)

    def __getattr__(self, name):
        return getattr(self.network, name)


class AutoCoupling(DataState):
    """FPI or the implicit coupling, chosen from ρ(M̃ C) (see the module docstring).

    ``choice`` is "fpi" or "implicit"; ``estimate`` the last ρ(M̃ C) estimated; ``estimates``
    every (estimate, choice) made, with the network solves each took and why it was made
    (``reason``: "start", "fibers" after the fibers changed, "mesh" after a remesh); ``switched`` a one-line
    account of a switch from FPI to the implicit coupling in mid-run (None if there was none).
    """

    NESTED = ("fpi", "implicit")

    def __init__(self, implicit, tol_measure: str = "position", rho_fpi: float | None = None):
        self.fpi = FPI(tol_measure)
        self.implicit = implicit
        self.rho_fpi = RHO_FPI if rho_fpi is None else rho_fpi
        self.choice: str | None = None
        self.estimate: float | None = None
        self.estimates: list[dict] = []
        self.switched: str | None = None
        self.estimate_solves = 0
        self._pattern = None

    @property
    def expected_calls(self):
        """The calls the run will make, when known: the implicit solver weighs its set-up by it."""
        return getattr(self.implicit, "expected_calls", None)

    @expected_calls.setter
    def expected_calls(self, n):
        if hasattr(self.implicit, "expected_calls"):
            self.implicit.expected_calls = n

    @property
    def method_used(self) -> str:
        """The scheme that solves the present steps: "fpi" or the implicit solver's own name."""
        if self.choice == "fpi":
            return "fpi"
        return getattr(self.implicit, "method_used", "implicit")

    def _choose(self, network, P, C, slip, reason: str = "start") -> None:
        rho, solves = spectral_radius(
            mobility_times(network, P, slip), C, stop_above=self.rho_fpi, stop_below=0.5 * self.rho_fpi
        )
        self.estimate_solves += solves
        self.estimate = rho
        if self.switched is None:  # after a switch the implicit coupling keeps the run
            self.choice = "fpi" if rho < self.rho_fpi else "implicit"
        self.estimates.append({"rho": rho, "choice": self.choice, "solves": solves, "reason": reason})

    def __call__(self, network, base, P, F_pos, C, U_prev, **options):
        if no_dashpot(C):  # nothing to iterate on: one network solve, whichever scheme
            return self.fpi(network, base, P, F_pos, C, U_prev, **options)
        pattern = (P.shape, C.shape, C.nnz)
        extra = 0
        if pattern != self._pattern:
            # why the estimate is made again: the fibers changed (a cut: other nodes, another dashpot),
            # or only the network's unknowns (a free outline remeshed)
            if self._pattern is None:
                reason = "start"
            elif (pattern[0][0], *pattern[1:]) != (self._pattern[0][0], *self._pattern[1:]):
                reason = "fibers"
            else:
                reason = "mesh"
            before = self.estimate_solves
            self._choose(network, P, C, options.get("slip"), reason)
            extra = self.estimate_solves - before
            self._pattern = pattern
        if self.choice == "fpi":
            counted = SolveCounter(network)
            try:
                out = self.fpi(counted, base, P, F_pos, C, U_prev, **options)
            except CouplingError as e:
                self.choice = "implicit"
                self.switched = (
                    f"FPI did not converge (ρ(M C) was estimated at {self.estimate:.3g}): "
                    f"{str(e).split(';')[0]}; the implicit coupling takes the rest of the run"
                )
                out = self.implicit(network, base, P, F_pos, C, U_prev, **options)
                extra += counted.solves  # the iterations FPI spent before it gave up
        else:
            out = self.implicit(network, base, P, F_pos, C, U_prev, **options)
        if extra:
            out.iterations += extra
        return out
