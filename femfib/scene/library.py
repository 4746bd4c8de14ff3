"""The scenes shipped with femfib (``femfib scenes`` lists them; ``femfib run NAME`` runs one)."""

from __future__ import annotations

from pathlib import Path

__all__ = ["BUILTIN_FOLDER", "builtin_scenes"]

#: the folder of the built-in scene files (and the files they refer to, such as a sample mask)
BUILTIN_FOLDER = Path(__file__).resolve().parent / "builtin"


def builtin_scenes() -> dict[str, Path]:
    """Scenes shipped with femfib, by name."""
    return {p.stem: p for p in sorted(BUILTIN_FOLDER.glob("*.toml"))}
