"""Scene errors: a :class:`SceneError` names the scene key at fault, one line per error."""

from __future__ import annotations

from collections.abc import Iterable

__all__ = ["SceneError", "fail"]


class SceneError(ValueError):
    """A scene that cannot be run; the message names the offending key, one line per error.

    ``problems`` holds every error found as (key, reason) pairs, in the order found (the message's
    first line is the first of them); empty for an error that names no key (a missing file).
    """

    def __init__(self, message: str, problems: Iterable[tuple[str, str]] = ()):
        super().__init__(message)
        self.problems = tuple(problems)

    @classmethod
    def of(cls, problems: Iterable[tuple[str, str]]) -> SceneError:
        """The error listing `problems`, (key, reason) pairs: ``scene key 'key': reason`` a line."""
        problems = tuple(problems)
        return cls("\n".join(line(k, r) for k, r in problems), problems)


def line(key: str, reason: str) -> str:
    """One error as its line: ``scene key 'network.mu': must be > 0, got -1.0``."""
    return f"scene key '{key}': {reason}" if key else reason


def fail(key: str, reason: str):
    raise SceneError.of([(key, reason)])
