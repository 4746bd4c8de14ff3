"""BLAS threads while the time loop runs.

numpy and scipy ship OpenBLAS with one thread per core. In the time loop its calls are small
(GMRES's Gram–Schmidt, a 2N × k Schur complement, SuperLU's supernode kernels); splitting them
over two threads costs more than it gains, and the spare worker, which spins between calls, takes
the second core from the output writer (the likely cause; the effect is measured). Measured on
this project's 2-core machine (studies/bench_flagship.py, notes on issues 8 and 13): one BLAS
thread takes the adaptive flagship's fiber run from 58–63 s to 43 s and the 188-node ring's
Krylov step from 24.5 to 14.2–15.8 ms; a fixed FD step with FPI, which barely calls BLAS, is
unchanged. ``solver.blas_threads`` (default 1) sets the number while steps are computed; outside
them (model build, the user's own code between steps) the libraries keep theirs.
"""

from __future__ import annotations

_controller = None


def blas_threads(n: int):
    """A context manager under which the BLAS libraries numpy and scipy loaded use n threads."""
    global _controller
    if _controller is None:
        from threadpoolctl import ThreadpoolController

        _controller = ThreadpoolController()
    return _controller.limit(limits=int(n), user_api="blas")
