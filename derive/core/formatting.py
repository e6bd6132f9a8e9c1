"""Output-only formatting: LaTeX of expressions, numbers, user text, per target format (``tex`` or ``md``).

User text is never trusted: it is escaped for the target, and user names inside maths are printed through
placeholders that each format fills with its own escaping, so one ``sympy.latex`` call serves both formats.

>>> latex_name("m1"), latex_name("eta"), latex_name("omega_2"), latex_name("b12")
('m_{1}', '\\\\eta', '\\\\omega_{2}', 'b_{12}')
>>> tex_escape("50% of $x_1 & {y}")
'50\\\\% of \\\\$x\\\\_1 \\\\& \\\\{y\\\\}'
"""
from __future__ import annotations

import math
from typing import Iterable, Mapping

import sympy as sp

from .names import mass_tex, tex_name

__all__ = ["latex_name", "tex_escape", "md_escape", "Latexer", "num_tex", "sig", "json_number"]

_TEX = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_", "{": r"\{",
        "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}", "<": r"\textless{}", ">": r"\textgreater{}",
        "|": r"\textbar{}", "`": r"\textasciigrave{}"}
_MD_SPECIAL = set("\\`*_{}[]#|$~^")


def tex_escape(text: str) -> str:
    """Escape text for LaTeX text mode: every special character prints literally."""
    return "".join(_TEX.get(ch, ch) for ch in str(text))


def md_escape(text: str) -> str:
    """Escape text for Markdown (GitHub): punctuation that could start markup gets a backslash; HTML is neutralised."""
    out = []
    for ch in str(text):
        if ch == "<":
            out.append("&lt;")
        elif ch == ">":
            out.append("&gt;")
        elif ch == "&":
            out.append("&amp;")
        elif ch in _MD_SPECIAL:
            out.append("\\" + ch)
        else:
            out.append(ch)
    return "".join(out)


def _math_text_md(text: str) -> str:
    """A user name inside Markdown maths: ``\\mathrm{}`` with MathJax escapes, and nothing that Markdown or HTML
    could read first (``<`` ``>`` would open a tag, ``[`` ``]`` a link, ``|`` ends a table cell)."""
    repl = {"\\": r"\backslash ", "{": r"\{", "}": r"\}", "$": r"\$", "%": r"\%", "&": r"\&", "#": r"\#",
            "_": r"\_", "~": r"\sim ", "^": r"\hat{}", "<": r"\lt ", ">": r"\gt ", "|": r"\vert ",
            "[": r"\lbrack ", "]": r"\rbrack ", "*": r"\ast ", "`": r"\grave{}", '"': r"''"}
    return r"\mathrm{" + "".join(repl.get(ch, ch) for ch in text) + "}"


def latex_name(name: str) -> str | None:
    """LaTeX for a name that is maths (see :mod:`derive.core.names`: one symbol each), or None when it needs
    escaping.

    >>> print(latex_name("k_r"), latex_name("b_f2"), latex_name("omega_2"), latex_name("k_rubber"))
    k_{\\mathrm{r}} b_{\\mathrm{f2}} \\omega_{2} k_{\\mathrm{rubber}}
    """
    return tex_name(name)


class Latexer:
    """``sympy.latex`` with the model's names, finished per format.

    Unsafe user names become placeholders ``\\mathrm{DERIVEPH<k>X}`` in the shared LaTeX and are replaced
    by :meth:`finish` with the escaping of the target format.
    """

    def __init__(self, names: Iterable[str], masses: Iterable[str] = ()):
        self.symbol_names: dict[sp.Symbol, str] = {}
        self.raw: dict[str, str] = {}
        self.place: dict[str, str] = {}
        names = list(dict.fromkeys(names))
        masses = set(masses)
        taken = {tex_name(n) for n in names if n not in masses}
        for k, n in enumerate(names):
            safe = latex_name(n)
            if n in masses:  # a mass named by a word gets the mass letter: engine -> m_engine
                cand = mass_tex(n)
                safe = cand if cand not in taken else safe
            token = safe if safe is not None else rf"\mathrm{{DERIVEPH{k}X}}"
            if safe is None:
                self.place[token] = n
            self.raw[n] = token
            for assume in ({"positive": True}, {"real": True}, {}):
                self.symbol_names[sp.Symbol(n, **assume)] = token

    def __call__(self, expr, **kw) -> str:
        return sp.latex(expr, symbol_names=self.symbol_names, **kw)

    @classmethod
    def for_model(cls, model) -> "Latexer":
        """The Latexer of a model's names: its values (masses and elements), load symbols and nodes."""
        names = list(model.values()) + [ld.symbol for v in model.variants for ld in v.loads] + list(model.nodes)
        return cls(names, masses=model.mass_names)

    def tex(self, expr, **kw) -> str:
        """Finished LaTeX (for a notebook's ``Math``): names as the report prints them."""
        return self.finish(self(expr, **kw), "tex")

    def mass(self, n: str) -> str:
        """Maths for a mass's name (``engine`` -> m_engine; placeholder where needed)."""
        return self.raw.get(n) or mass_tex(n) or self._add(n)

    def name(self, n: str) -> str:
        """Maths for a user name (placeholder where needed)."""
        return self.raw.get(n) or latex_name(n) or self._add(n)

    def _add(self, n: str) -> str:
        token = rf"\mathrm{{DERIVEPH{len(self.raw)}X}}"
        self.raw[n] = token
        self.place[token] = n
        return token

    def finish(self, latex: str, fmt: str) -> str:
        for token, n in self.place.items():
            latex = latex.replace(token, r"\text{" + tex_escape(n) + "}" if fmt == "tex" else _math_text_md(n))
        return latex

    def finish_all(self, obj, fmt: str):
        """Apply :meth:`finish` to every string inside nested dicts/lists (the report context)."""
        if isinstance(obj, str):
            return self.finish(obj, fmt) if "DERIVEPH" in obj else obj
        if isinstance(obj, Mapping):
            return {k: self.finish_all(v, fmt) for k, v in obj.items()}
        if isinstance(obj, (list, tuple)):
            return [self.finish_all(v, fmt) for v in obj]
        return obj


def sig(x: float, digits: int = 6) -> tuple[str, int]:
    """(mantissa, exponent) with ``digits`` significant digits; exponent 0 for 1e-4 <= |x| < 1e9."""
    if x == 0 or not math.isfinite(x):
        return (f"{x:g}", 0)
    e = math.floor(math.log10(abs(x)))
    if -4 <= e < 9:
        decimals = max(0, digits - 1 - e)
        s = f"{x:.{decimals}f}"
        if "." in s:
            s = s.rstrip("0").rstrip(".")
        return s, 0
    m = f"{x / 10**e:.{digits - 1}f}"
    if float(m) >= 10:  # rounding carried into a new digit
        e += 1
        m = f"{x / 10**e:.{digits - 1}f}"
    if "." in m:
        m = m.rstrip("0").rstrip(".")
    return m, e


def _beyond_doubles(x) -> bool:
    return isinstance(x, sp.Rational) and x != 0 and not (1e-300 < abs(x) < 1e300)


def _exact_sig(x: sp.Rational, digits: int) -> tuple[str, int]:
    """(mantissa, exponent) of an exact number beyond the double range (e.g. a Hurwitz minor at N = 12)."""
    mant, exp = f"{sp.Float(x, digits):e}".split("e")
    if "." in mant:
        mant = mant.rstrip("0").rstrip(".")
    return mant, int(exp)


def num_tex(x, digits: int = 6) -> str:
    """A number in LaTeX maths: ``8.21429 \\cdot 10^{6}``; exact numbers beyond the double range keep their exponent."""
    if x is None:
        return r"\text{--}"
    m, e = _exact_sig(x, digits) if _beyond_doubles(x) else sig(float(x), digits)
    return m if e == 0 else rf"{m} \cdot 10^{{{e}}}"


def json_number(x) -> float | str | None:
    """A number for JSON: a float, or for an exact number beyond the double range a string in e-notation
    with 17 significant digits (``"3.3333333333333333e+399"``); JSON has no infinity.

    >>> json_number(sp.Rational(1, 4)), json_number(sp.Rational(10**400, 3)), json_number(None)
    (0.25, '3.3333333333333333e+399', None)
    """
    if x is None:
        return None
    if _beyond_doubles(x):
        return f"{sp.Float(x, 17):.16e}"
    return float(x)
