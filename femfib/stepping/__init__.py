"""The time loop, written once for every discretisation and coupling.

Holds: the state and the stepper (:mod:`~femfib.stepping.stepper`: a generator of states that
knows nothing of files), what the loop reads off a state (:mod:`~femfib.stepping.diagnostics`) and
the BLAS threads while it runs (:mod:`~femfib.stepping.threads`).

May import: :mod:`femfib.scene`, :mod:`femfib.fibers`, :mod:`femfib.network`,
:mod:`femfib.coupling`, :mod:`femfib.model`.
"""
