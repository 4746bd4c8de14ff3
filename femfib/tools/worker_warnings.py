"""Warnings in the worker processes of a local dask cluster as ``femfib: warning: …`` lines.

A worker's run records its warnings and returns them for the calling process to show once
(:func:`femfib.tools.sweep.captured_warnings`); a warning raised anywhere else in a worker (while
a task's arguments are unpacked, between tasks) would otherwise reach the terminal the cluster
shares as Python prints it, with a file path and a source line. :class:`WarningLines` is the
worker plugin that prints those as the command line prints its own: one line each, each text once
per worker.
"""

from __future__ import annotations

import sys
import warnings

from distributed.diagnostics.plugin import WorkerPlugin

__all__ = ["WarningLines", "warning_line"]


def warning_line(message) -> str:
    """A warning's text as one ``femfib: warning: …`` line (whitespace runs folded)."""
    return "femfib: warning: " + " ".join(str(message).split())


class WarningLines(WorkerPlugin):
    """Worker plugin: ``warnings.showwarning`` prints a femfib line to stderr, each text once."""

    name = "femfib-warning-lines"

    def setup(self, worker=None):
        seen: set[str] = set()

        def show(message, category, filename, lineno, file=None, line=None):
            text = warning_line(message)
            if text not in seen:
                seen.add(text)
                print(text, file=sys.stderr, flush=True)

        warnings.showwarning = show
