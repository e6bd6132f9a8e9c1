"""One exception hierarchy: everything derive raises on purpose is a :class:`DeriveError`.

The CLI catches exactly these, prints the one-line message and exits with the class's ``exit_code``.
"""
from __future__ import annotations

import contextlib
import errno
import unicodedata
from pathlib import Path

__all__ = [
    "DeriveError",
    "ParameterError",
    "ModelError",
    "ResonanceError",
    "RenderError",
    "OutputError",
    "writing",
    "STORAGE",
]


class DeriveError(Exception):
    """Base class of every error derive reports to a user."""

    exit_code = 1


class ParameterError(DeriveError, ValueError):
    """A parameter file is unreadable or breaks a rule (names the file, the key and the rule)."""

    exit_code = 2

    def __init__(self, source: str, key: str, rule: str):
        self.source, self.key, self.rule = source, key, rule
        where = f"{_visible(source)}: {_visible(key)}: " if key else f"{_visible(source)}: "
        super().__init__(where + rule)


def _visible(text: str) -> str:
    """``text`` with invisible and line-breaking characters written as \\uXXXX: a message stays one line.

    >>> _visible("masses.m\\n1")
    'masses.m\\\\u000a1'
    """
    return "".join(f"\\u{ord(c):04x}" if unicodedata.category(c) in ("Cc", "Cf", "Zl", "Zp") else c
                   for c in str(text))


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


@contextlib.contextmanager
def writing(out, what: str):
    """Writing ``what`` to ``out``: a refusal of the file system in the block (an OSError that names a
    file) becomes the one-line :class:`OutputError`; other errors pass as they are.

    >>> with writing("r", "the report"):
    ...     raise FileNotFoundError(2, "No such file or directory", "r/.tmp")
    Traceback (most recent call last):
    derive.errors.OutputError: r: cannot write the report: No such file or directory (r/.tmp)
    """
    try:
        yield
    except DeriveError:
        raise
    except OSError as exc:
        if exc.filename is None and exc.errno not in STORAGE:  # not about a file (a broken pipe, ...)
            raise
        raise _cannot_write(out, what, exc) from None


# the file system refused to store (a write reports these without a file name)
STORAGE = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EFBIG, errno.EIO}


def _cannot_write(out, what: str, exc: OSError) -> OutputError:
    up = next((q for q in Path(out).parents if q.exists()), None)  # the nearest existing folder above
    if up is not None and not up.is_dir():
        return OutputError(f"{out}: cannot write {what}: {up} is not a folder")
    where = f" ({exc.filename})" if exc.filename is not None and str(exc.filename) != str(out) else ""
    return OutputError(f"{out}: cannot write {what}: {exc.strerror or exc}{where}")
