"""Files written whole or not at all."""

from __future__ import annotations

import io
import os
import sys
from importlib import metadata
from pathlib import Path

import numpy as np

# ----------------------------------------------------------------------------- files


def atomic_write(path: Path, data, durable: bool = True):
    """Write `path` whole or not at all (a temporary file renamed over it); ``durable``: on disk
    (fsync) before the rename — not needed for files rewritten at every frame from state the
    checkpoint keeps (the .pvd index). `data`: bytes, or a function that writes into the open file."""
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "wb") as fh:
        if callable(data):
            data(fh)
        else:
            fh.write(data)
        if durable:
            fh.flush()
            os.fsync(fh.fileno())
    os.replace(tmp, path)


def npz_bytes(**arrays) -> bytes:
    """The bytes of an uncompressed .npz (float fields hardly compress, and it is rewritten at
    every checkpoint)."""
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def atomic_savez(path: Path, **arrays):
    """An uncompressed .npz written atomically, streamed into the file (no copy of it in memory)."""
    atomic_write(path, lambda fh: np.savez(fh, **arrays))


def package_versions() -> dict[str, str]:
    out = {"python": sys.version.split()[0]}
    for pkg in ("femfib", "numpy", "scipy", "scikit-fem", "meshio", "gmsh"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out
