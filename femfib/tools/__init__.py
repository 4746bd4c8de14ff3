"""Tools built on runs: sweeps, fits, FEM-vs-FD comparison, pictures, measured mobilities, analysis,
and scenes made from actin images.

Holds: :mod:`~femfib.tools.sweep` (dask), :mod:`~femfib.tools.fit` and its report
(:mod:`~femfib.tools.fit_report`), :mod:`~femfib.tools.compare`, :mod:`~femfib.tools.plots` (the
only module of femfib that imports matplotlib), :mod:`~femfib.tools.mobility` and
:mod:`~femfib.tools.analysis`, :mod:`~femfib.tools.trace_scene` (``femfib trace``).

May import: everything but the command line.
"""
