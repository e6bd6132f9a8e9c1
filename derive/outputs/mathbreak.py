"""Long mathematics on a page: the width of a LaTeX formula estimated from its source, sums broken into lines
of an aligned display by a width budget, and the verdict when a single term cannot fit.

Widths are in *ems of the report's 10 pt maths* (about 10 pt each), estimated from what is printed: a letter or
digit is about half an em, an operator with its spacing a whole em, sub- and superscripts at 70 %, a fraction
as wide as its wider part. :data:`LINE` is the budget of one display line on the report's A4 page with 2 cm
margins (48 em of text width, less the room for the ``&=`` column and a safety margin); the corpus test
holds it to the LaTeX log (no Overfull box wider than 2 pt).

>>> round(width(r"k_{\\mathrm{rubber}} x_{1}"), 1)
3.8
>>> rows = break_sum("Q", ["a_{%d} x^{%d}" % (k, k) for k in range(40)], budget=20)
>>> len(rows) > 4 and rows[0].startswith("Q &= ")
True
"""
from __future__ import annotations

import re

__all__ = ["LINE", "width", "break_sum", "fits"]

#: The budget of one line of a display (in ems, see the module's note); \\small displays get 10 % more.
LINE = 40.0

_CMD = re.compile(r"\\([A-Za-z]+)|\\(.)")
_ZERO = {"left", "right", "big", "Big", "bigg", "Bigg", "displaystyle", "textstyle", "scriptstyle", "limits",
         "nolimits", "mathrm", "mathit", "mathbf", "operatorname", "text", "quad", "qquad", "mathbin", "mathrel",
         "lvert", "rvert"}
_OPS = {"cdot": 1.0, "times": 1.0, "pm": 1.0, "mp": 1.0, "leq": 1.0, "geq": 1.0, "neq": 1.0, "approx": 1.0,
        "to": 1.0, "quad": 1.0, "qquad": 2.0, "sum": 1.2, "prod": 1.2, "sqrt": 0.8, "ldots": 1.2, "cdots": 1.2,
        "dot": 0.0, "ddot": 0.0, "dddot": 0.0, "ddddot": 0.0, "hat": 0.0, "tilde": 0.0, "bar": 0.0}


def _group(s: str, i: int) -> tuple[str, int]:
    """The braced group (or single token) starting at ``s[i]``: (its content, the index after it)."""
    while i < len(s) and s[i] == " ":
        i += 1
    if i >= len(s):
        return "", i
    if s[i] != "{":
        m = _CMD.match(s, i)
        if m:
            return m.group(0), m.end()
        return s[i], i + 1
    depth, j = 0, i
    while j < len(s):
        if s[j] == "\\":
            j += 2
            continue
        if s[j] == "{":
            depth += 1
        elif s[j] == "}":
            depth -= 1
            if depth == 0:
                return s[i + 1:j], j + 1
        j += 1
    return s[i + 1:], len(s)


def width(tex: str) -> float:
    """The estimated printed width of a LaTeX maths string, in ems (see the module's note)."""
    w, i = 0.0, 0
    while i < len(tex):
        ch = tex[i]
        if ch == "\\":
            m = _CMD.match(tex, i)
            name = m.group(1) or m.group(2)
            i = m.end()
            if name in ("frac", "dfrac", "tfrac"):
                a, i = _group(tex, i)
                b, i = _group(tex, i)
                w += max(width(a), width(b)) + 0.4
            elif name in ("mathrm", "mathit", "mathbf", "operatorname", "text"):
                a, i = _group(tex, i)
                w += 0.5 * len(a.replace("\\", "")) if name == "text" else width(a) * 1.0
            elif name in ("sqrt",):
                a, i = _group(tex, i)
                w += width(a) + 0.8
            elif name in ("begin", "end"):
                _, i = _group(tex, i)
            elif name in _OPS:
                w += _OPS[name]
            elif name in _ZERO:
                pass
            elif name in (",", ";", ":", "!", " "):
                w += 0.2
            else:  # \lambda, \omega, \Delta ...
                w += 0.6
        elif ch in "^_":
            a, i = _group(tex, i + 1)
            w += 0.7 * width(a)
        elif ch in "{}":
            i += 1
        elif ch in "+-=<>":
            w += 1.0
            i += 1
        elif ch in "()[]|,.;":
            w += 0.3
            i += 1
        elif ch in " &~":
            i += 1
        else:
            w += 0.55
            i += 1
    return w


def fits(tex: str, budget: float = LINE) -> bool:
    """Does the formula fit one display line?"""
    return width(tex) <= budget


def break_sum(lhs: str, terms: list[str], budget: float = LINE, rel: str = "=") -> list[str]:
    """Rows of an aligned display, ``lhs &= t1 + t2 ...`` then ``&\\quad + t3 ...``, each within ``budget``.

    ``terms`` are LaTeX terms; a term without a sign gets ``+``. The first row also holds ``lhs``; a single
    term wider than the budget gets a row of its own (the caller decides whether to print it at all, see
    :func:`fits`).
    """
    rows: list[list[str]] = [[]]
    room = budget - width(lhs) - 1.5
    used = 0.0
    for k, t in enumerate(terms):
        t = t.strip()
        if k and not t.startswith(("-", "+")):
            t = "+ " + t
        tw = width(t)
        if rows[-1] and used + tw > room:
            rows.append([])
            room, used = budget - 2.5, 0.0  # continuation rows start after \quad
        rows[-1].append(t)
        used += tw
    if not rows[0]:
        rows[0] = ["0"]
    out = [f"{lhs} &{rel} {' '.join(rows[0])}"]
    out += [f"&\\quad {' '.join(r)}" for r in rows[1:]]
    return out
