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
    "ask_to_stop",
    "checkpoint",
    "stop_asked",
]

_STOPPED_BY: int | None = None  # the signal that asked this process to stop, once one has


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


def _stop_exception(signum: int) -> BaseException:
    import signal

    return KeyboardInterrupt() if signum == signal.SIGINT else SystemExit(128 + signum)


def ask_to_stop(signum: int) -> None:
    """Stop this process for ``signum`` (Ctrl-C, SIGTERM): raise now, and again at the next :func:`checkpoint`.

    The CLI's signal handlers call it. Raising alone is not enough: a signal that arrives while Python runs a
    finaliser or a weakref callback (matplotlib and SymPy have many) has its exception printed as "Exception
    ignored in ..." and dropped, and the program would go on as if nothing had been asked.
    """
    global _STOPPED_BY
    _STOPPED_BY = signum
    raise _stop_exception(signum)


def stop_asked() -> int | None:
    """The signal that asked this process to stop, or None."""
    return _STOPPED_BY


def checkpoint() -> None:
    """Raise the stop that was asked for, if any; called before anything is published (a report moved in place).

    >>> checkpoint()   # nothing asked: nothing happens
    """
    if _STOPPED_BY is not None:
        raise _stop_exception(_STOPPED_BY)
