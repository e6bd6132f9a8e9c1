"""The report's blocks: the typed pieces a section is made of (paragraphs, displays, tables, figures, lists,
code), every text a notation string (:mod:`derive.core.notation`). :mod:`derive.outputs.sections` and
:mod:`derive.outputs.load_cases` build them; the Markdown and LaTeX templates lay them out.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["Para", "Display", "Table", "Figure", "Items", "Heading", "Code", "Section"]


@dataclass(frozen=True)
class Para:
    """A paragraph: a notation string."""

    text: str
    kind: str = "para"


@dataclass(frozen=True)
class Display:
    """Displayed mathematics: the rows of an aligned environment (each row holds its ``&``)."""

    lines: tuple[str, ...]
    small: bool = False
    kind: str = "display"


@dataclass(frozen=True)
class Table:
    """A table of notation strings; ``align`` one of l, r, p per column (p: a wrapping text column whose
    width in cm is in ``widths``)."""

    head: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    align: str
    widths: tuple[float, ...] = ()
    small: bool = False
    bold: tuple[int, ...] = ()  # columns set in bold (verdicts)
    kind: str = "table"


@dataclass(frozen=True)
class Figure:
    """A figure file (``figures/<name>.pdf`` / ``.svg``), numbered in order, with its caption."""

    name: str
    caption: str
    number: int
    kind: str = "figure"


@dataclass(frozen=True)
class Items:
    """A bulleted list of notation strings; ``leads``, when given, a bold lead word for each item."""

    items: tuple[str, ...]
    leads: tuple[str, ...] = ()
    kind: str = "items"


@dataclass(frozen=True)
class Heading:
    """An unnumbered sub-heading (plain user-safe text as a notation string)."""

    title: str
    kind: str = "heading"


@dataclass(frozen=True)
class Code:
    """Verbatim text (a parameter file)."""

    text: str
    lang: str = "toml"
    kind: str = "code"


@dataclass(frozen=True)
class Section:
    title: str
    blocks: tuple[Any, ...]
