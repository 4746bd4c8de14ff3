"""Runs and their files: results in memory, output folders, checkpoints, ``simulate`` and ``restart``.

Holds: files written atomically (:mod:`~femfib.io.files`), a frame's fields for VTU files and
pictures (:mod:`~femfib.io.fields`), the restart data as data (``restart.npz``,
:mod:`~femfib.io.checkpoint`), :class:`~femfib.io.output.Run` and the output folder
(:mod:`~femfib.io.output`), the units of a run's series for a scene with ``[units]``
(:mod:`~femfib.io.units`), and the loop wrapped with checks, saving, signals and progress
(:mod:`~femfib.io.run`).

May import: everything below it (scene, geometry, fibers, network, coupling, model, stepping,
:mod:`femfib.validate`); never :mod:`femfib.tools` or the command line.
"""
