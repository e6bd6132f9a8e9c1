"""derive's own formulas inside its texts: written once, as text with ``$...$`` LaTeX maths, shown per target.

A criterion's name, a threshold, a verdict or an erratum is a *notation* string: plain words with maths
between dollars, e.g. ``"Hutchinson-Kurtz $\\Omega_i > 4$"``. :func:`tex` typesets it (the PDF),
:func:`md` keeps GitHub-renderable ``$...$`` maths (the Markdown report), :func:`plain` writes the maths
in Unicode (the terminal and the JSON). User text put into a notation string goes through :func:`quote`
first, so that a ``$`` in a name stays a dollar and never opens maths.

>>> s = "Paper: $W_i > 3$, " + quote("m$1") + r" and $2\\sqrt{c m}$"
>>> plain(s)
'Paper: Wᵢ > 3, m$1 and 2√(c m)'
>>> tex(s)
'Paper: $W_i > 3$, m\\\\$1 and $2\\\\sqrt{c m}$'
>>> md(s)
'Paper: $W_i \\\\gt 3$, m\\\\$1 and $2\\\\sqrt{c m}$'
"""
from __future__ import annotations

import re
from typing import Iterator

from .formatting import md_escape, tex_escape

__all__ = ["quote", "parts", "tex", "md", "plain"]

_SEGMENT = re.compile(r"\\([\\$`])|\$((?:[^$\\]|\\.)+)\$|`((?:[^`\\]|\\.)*)`")


def quote(text: str) -> str:
    """``text`` as literal words inside a notation string (a user's name, a number printed as text)."""
    return str(text).replace("\\", "\\\\").replace("$", "\\$").replace("`", "\\`")


def _parts(s: str) -> Iterator[tuple[str, str]]:
    """``(kind, piece)`` in order, kind ``text``, ``math`` or ``code`` (a `code span`); text and code unquoted."""
    text: list[str] = []
    pos = 0
    for m in _SEGMENT.finditer(s):
        text.append(s[pos:m.start()])
        pos = m.end()
        if m.group(1) is not None:  # \$, \` or \\ : a literal character
            text.append(m.group(1))
            continue
        if "".join(text):
            yield "text", "".join(text)
        text = []
        if m.group(2) is not None:
            yield "math", m.group(2)
        else:
            yield "code", re.sub(r"\\(.)", r"\1", m.group(3))
    text.append(s[pos:])
    if "".join(text):
        yield "text", "".join(text)


def parts(s: str) -> Iterator[tuple[bool, str]]:
    """``(is_maths, piece)`` in order; text pieces are unquoted (a code span is text, in backticks).

    >>> list(parts(r"a \\$ $x_1$"))
    [(False, 'a $ '), (True, 'x_1')]
    """
    for kind, p in _parts(s):
        yield kind == "math", f"`{p}`" if kind == "code" else p


def tex(s: str) -> str:
    """For LaTeX: words escaped, maths typeset, `code` in typewriter type.

    >>> tex("run `derive check-paper` on " + quote("a`b"))
    'run \\\\texttt{derive check-paper} on a\\\\textasciigrave{}b'
    """
    return "".join(f"${p}$" if kind == "math" else r"\texttt{" + _breakable_code(tex_escape(p)) + "}"
                   if kind == "code" else tex_escape(p) for kind, p in _parts(s))



def _breakable_code(escaped: str) -> str:
    """Typewriter text that may break after a dot or an opening parenthesis (an API path is long)."""
    return re.sub(r"([.(/])(?=.)", r"\1\\allowbreak{}", escaped)


# what GitHub's Markdown would read before MathJax sees the maths: a tag, a table cell's end
_MD_MATH = {"<": r"\lt ", ">": r"\gt ", "|": r"\vert "}


def md(s: str) -> str:
    """For Markdown (GitHub): words escaped, maths as ``$...$`` with nothing HTML or a table could take."""
    out = []
    for kind, p in _parts(s):
        if kind == "code":
            out.append("`" + p.replace("`", "'") + "`")
        elif kind == "math":
            out.append("$" + re.sub(r"\s*([<>|])\s*", lambda m: " " + _MD_MATH[m.group(1)], p).replace("  ", " ")
                       .strip() + "$")
        else:
            out.append(md_escape(p))
    return "".join(out)


_SYMBOLS = {
    "alpha": "α", "beta": "β", "gamma": "γ", "delta": "δ", "eta": "η", "lambda": "λ", "mu": "μ", "nu": "ν",
    "omega": "ω", "pi": "π", "sigma": "σ", "tau": "τ", "zeta": "ζ", "Delta": "Δ", "Omega": "Ω", "Lambda": "Λ",
    "pm": "±", "ldots": "…", "dots": "…", "cdots": "⋯", "cdot": "·", "times": "×", "le": "≤", "leq": "≤",
    "ge": "≥", "geq": "≥", "ne": "≠", "approx": "≈", "to": "→", "infty": "∞", "sin": "sin", "cos": "cos",
    "ln": "ln", "max": "max", "min": "min", "lt": "<", "gt": ">", "quad": "  ", "Re": "Re", "Im": "Im",
}
_SPACES = {",": " ", ";": " ", " ": " ", "!": ""}
_SUB = dict(zip("0123456789+-=()aehijklmnoprstuvx", "₀₁₂₃₄₅₆₇₈₉₊₋₌₍₎ₐₑₕᵢⱼₖₗₘₙₒₚᵣₛₜᵤᵥₓ"))
_SUP = dict(zip("0123456789+-=()in", "⁰¹²³⁴⁵⁶⁷⁸⁹⁺⁻⁼⁽⁾ⁱⁿ"))
_ACCENT = {"dot": "\u0307", "ddot": "\u0308", "hat": "\u0302", "bar": "\u0304", "tilde": "\u0303"}
_TOKEN = re.compile(r"\\([A-Za-z]+|.)|([_^])|(\{)|(\})|(\s+)|(.)", re.S)


def _group(toks: list, i: int) -> tuple[list, int]:
    """The argument starting at ``toks[i]``: a ``{...}`` group or one token; and the index after it."""
    while i < len(toks) and toks[i] == ("sp",):  # \dot x: the argument after the space
        i += 1
    if i >= len(toks):
        return [], i
    if toks[i] == ("{",):
        depth, j = 1, i + 1
        while j < len(toks) and depth:
            depth += {("{",): 1, ("}",): -1}.get(toks[j], 0)
            j += 1
        return toks[i + 1:j - 1], j
    return [toks[i]], i + 1


def _tokens(s: str) -> list[tuple]:
    out = []
    for m in _TOKEN.finditer(s):
        cmd, script, lb, rb, space, ch = m.groups()
        out.append(("cmd", cmd) if cmd is not None else (script,) if script else ("{",) if lb else ("}",) if rb
                   else ("sp",) if space else ("ch", ch))
    return out


def _unicode(toks: list) -> str:
    out: list[str] = []
    i = 0
    while i < len(toks):
        t = toks[i]
        i += 1
        if t[0] == "cmd":
            name = t[1]
            if name in ("sqrt",):
                arg, i = _group(toks, i)
                inner = _unicode(arg)
                out.append("√" + (inner if len(inner) == 1 else f"({inner})"))
            elif name in ("mathrm", "text", "mathit", "operatorname"):
                arg, i = _group(toks, i)
                out.append(_unicode(arg))
            elif name in ("frac",):
                num, i = _group(toks, i)
                den, i = _group(toks, i)
                out.append(f"({_unicode(num)})/({_unicode(den)})")
            elif name in _ACCENT:
                arg, i = _group(toks, i)
                inner = _unicode(arg)
                out.append(inner + _ACCENT[name] if len(inner) == 1 else f"{name}({inner})")
            elif name in _SYMBOLS:
                out.append(_SYMBOLS[name])
                if name.isalpha() and len(_SYMBOLS[name]) > 1 and i < len(toks) and toks[i][0] == "sp":
                    out.append(" ")  # sin x: the space after an operator name stays
            elif name in _SPACES:
                out.append(_SPACES[name])
            elif len(name) == 1:  # \{ \} \% ...: the character
                out.append(name)
            else:
                raise ValueError(f"no Unicode form for \\{name}")
        elif t[0] in ("_", "^"):
            arg, i = _group(toks, i)
            inner = _unicode(arg)
            table = _SUB if t[0] == "_" else _SUP
            if inner and all(c in table for c in inner):
                out.append("".join(table[c] for c in inner))
            else:
                out.append(t[0] + (inner if len(inner) == 1 else f"({inner})"))
        elif t[0] == "{":
            arg, i = _group(toks, i - 1)
            out.append(_unicode(arg))
        elif t[0] == "sp":
            out.append(" ")
        elif t[0] == "ch":
            out.append(t[1])
    return "".join(out)


def plain(s: str) -> str:
    """For a terminal or JSON: the words as they are, the maths in Unicode (Wᵢ, Ω, √(c m), λ⁴, ±)."""
    return "".join(re.sub(r" {2,}", " ", _unicode(_tokens(p))) if is_math else p for is_math, p in parts(s))
