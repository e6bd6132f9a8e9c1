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
