"""One exception hierarchy: everything derive raises on purpose is a :class:`DeriveError`.

The CLI catches exactly these, prints the one-line message and exits with the class's ``exit_code``.
"""
from __future__ import annotations

__all__ = [
    "DeriveError",
    "ParameterError",
    "ModelError",
    "ResonanceError",
    "RenderError",
    "OutputError",
    "cannot_write",
]


class DeriveError(Exception):
    """Base class of every error derive reports to a user."""

    exit_code = 1


class ParameterError(DeriveError, ValueError):
    """A parameter file is unreadable or breaks a rule (names the file, the key and the rule)."""

    exit_code = 2

    def __init__(self, source: str, key: str, rule: str):
        self.source, self.key, self.rule = source, key, rule
        where = f"{source}: {key}: " if key else f"{source}: "
        super().__init__(where + rule)


class ModelError(DeriveError, ValueError):
    """The network is valid input but cannot be analysed as asked (e.g. a rigid-body mode)."""

    exit_code = 3


class ResonanceError(DeriveError, ArithmeticError):
    """A harmonic load sits exactly on an undamped natural frequency: no bounded steady state exists."""

    exit_code = 3


class RenderError(DeriveError, RuntimeError):
    """A template, figure, TeX or notebook step failed."""

    exit_code = 4


class OutputError(DeriveError, OSError):
    """The output location cannot be written as asked."""

    exit_code = 5


def cannot_write(out, what: str, exc: OSError) -> OutputError:
    """The one-line error for an output that the file system refused (``exc`` names the file it refused).

    >>> print(cannot_write("r", "the report", FileNotFoundError(2, "No such file or directory", "r/.tmp")))
    r: cannot write the report: No such file or directory (r/.tmp)
    """
    from pathlib import Path

    up = next((q for q in Path(out).parents if q.exists()), None)  # the nearest existing folder above
    if up is not None and not up.is_dir():
        return OutputError(f"{out}: cannot write {what}: {up} is not a folder")
    where = f" ({exc.filename})" if exc.filename is not None and str(exc.filename) != str(out) else ""
    return OutputError(f"{out}: cannot write {what}: {exc.strerror or exc}{where}")
