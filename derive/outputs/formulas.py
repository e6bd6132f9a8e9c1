r"""Formulas for the report: a sum's terms as LaTeX, a matrix as one display row or its entries broken by width,
a coefficient's subscript, an operator's terms as an engineer writes them. Pure functions of SymPy expressions
and a :class:`~derive.core.formatting.Latexer`; :mod:`derive.outputs.sections` decides what is printed.

>>> import sympy as sp
>>> from derive.core.formatting import Latexer
>>> eta = sp.Symbol("eta")
>>> print(" ".join(num_terms(Latexer(["eta"]), eta**2 - sp.Rational(1, 4))))
\eta^{2} - 0.25
"""
from __future__ import annotations

import sympy as sp

from ..core.derivation import coefficient_key
from ..core.formatting import Latexer, num_tex
from .mathbreak import LINE, break_sum, fits, width

__all__ = ["SIG", "TERM_BUDGET", "MATRIX_BUDGET", "FORMULA_TERMS", "in_maths", "deriv", "num_terms", "sym_terms", "printable",
           "pack", "matrix_rows", "coefficient_sub", "key_sub", "inline_ratio", "operator_terms"]

SIG = 7
#: Q(lambda) is printed in the physical symbols (with the decoupled equations) up to this many terms in all.
TERM_BUDGET = 600
#: The matrices M, B, C are derived for the report up to this many coordinates.
MATRIX_BUDGET = 6
#: A printed formula (a decoupled equation, a closed form) has at most this many terms.
FORMULA_TERMS = 48


def in_maths(tex: str) -> str:
    """Maths inside a notation string."""
    return f"${tex}$"


def deriv(sym: str, k: int) -> str:
    """The k-th time derivative of the coordinate ``sym`` (LaTeX, e.g. ``x_{1}``)."""
    head, _, sub = sym.partition("_")
    sub = f"_{sub}" if sub else ""
    return {0: sym, 1: rf"\dot{{{head}}}{sub}", 2: rf"\ddot{{{head}}}{sub}", 3: rf"\dddot{{{head}}}{sub}",
            4: rf"\ddddot{{{head}}}{sub}"}.get(k, rf"{head}{sub}^{{({k})}}")


def num_terms(L: Latexer, expr: sp.Expr, digits: int = SIG) -> list[str]:
    """The terms of a sum with numeric coefficients, each ``- 3.2\\, \\eta^{2}``: numbers as a journal prints
    them (no ``.0``, a coefficient 1 dropped), in SymPy's order of terms."""
    expr = sp.expand(sp.nsimplify(expr, rational=True)) if expr.atoms(sp.Float) else sp.expand(expr)
    parts = expr.as_ordered_terms() if isinstance(expr, sp.Add) else [expr]
    out = []
    for t in parts:
        c, rest = t.as_coeff_Mul()
        if c == 0:
            continue
        mag = num_tex(abs(c), digits)
        top, bottom = sp.fraction(rest)
        if bottom != 1:  # 8214286/omega^2, not 8214286 (1/omega^2)
            head = mag if top == 1 else (L(top) if abs(c) == 1 else rf"{mag}\, {L(top)}")
            body = rf"\frac{{{head}}}{{{L(bottom)}}}"
        else:
            body = mag if rest == 1 else (L(rest) if abs(c) == 1 else rf"{mag}\, {L(rest)}")
        out.append(("- " if c < 0 else "+ ") + body)
    if out and out[0].startswith("+ "):
        out[0] = out[0][2:]
    return out or ["0"]


def sym_terms(L: Latexer, expr: sp.Expr) -> list[str]:
    """The terms of a symbolic sum, one LaTeX string each (signs kept in front)."""
    expr = sp.sympify(expr)
    parts = expr.as_ordered_terms() if isinstance(expr, sp.Add) else [expr]
    out = []
    for t in parts:
        s = L(t)
        out.append(s if s.startswith("-") or not out else "+ " + s)
    return out or ["0"]


def printable(lines_terms: list[str], limit: int = FORMULA_TERMS) -> bool:
    return len(lines_terms) <= limit and all(fits(t) for t in lines_terms)


def pack(mats: list[tuple[list[str], float | None]]) -> list[str]:
    """Matrices printed whole (their width known) side by side, as many to a display row as fit; entry lists
    on rows of their own."""
    out: list[str] = []
    used = LINE + 1
    for r, w in mats:
        if w is not None and out and used + w + 2 <= LINE:
            out[-1] += r",\qquad " + r[0].replace("&=", "=", 1)
            used += w + 2
        else:
            out += r
            used = w if w is not None else LINE + 1
    return out


def matrix_rows(L: Latexer, name: str, M: sp.Matrix) -> tuple[list[str], float | None] | None:
    """A matrix as one display row when it fits (with its estimated width), else its nonzero entries (upper
    triangle of a symmetric matrix) as rows broken by width (width None); None when an entry is wider than a
    line."""
    if M.cols == 1 and M.rows > 1:  # a column vector: printed as a transposed row
        if all(v == 0 for v in M):
            return [f"{name} &= 0"], None
        got = matrix_rows(L, name, M.T)
        if got is not None and got[1] is not None:
            return [got[0][0] + r"^{\mathsf{T}}"], got[1] + 1
        return got
    cells = [[L(M[i, j]) for j in range(M.cols)] for i in range(M.rows)]
    cw = [max(width(cells[i][j]) for i in range(M.rows)) for j in range(M.cols)]
    wide = sum(cw) + 1.5 * M.cols + width(name) + 3
    if wide <= LINE:
        body = r" \\ ".join(" & ".join(r) for r in cells)
        return [rf"{name} &= \begin{{bmatrix}} {body} \end{{bmatrix}}"], wide
    sym = M.rows == M.cols and M.is_symmetric()
    rows: list[str] = [rf"{name} &= {name}^{{\mathsf{{T}}}}:\ \text{{its entries on and above the diagonal}}"] if sym else []
    base, _, sub = name.partition("_")
    for i in range(M.rows):
        for j in range(i if sym else 0, M.cols):
            if M[i, j] == 0:
                continue
            idx = f"{i + 1}{j + 1}" if M.rows > 1 else f"{j + 1}"
            lhs = f"{base}_{{{sub.strip('{}')}{',' if sub else ''}{idx}}}" if sub else f"{base}_{{{idx}}}"
            terms = sym_terms(L, M[i, j])
            if not printable(terms):
                return None
            rows += break_sum(lhs, terms)
    return (rows or [f"{name} &= 0"]), None


def coefficient_sub(i: int, j: int, n: int) -> str:
    """The subscript of a coefficient b_ij, from its key (:func:`coefficient_key`): ``12``, or ``10,11`` from
    ten masses on (b_1011 would be ambiguous)."""
    return key_sub(coefficient_key("", i, j, n))


def key_sub(ij: str) -> str:
    """The subscript of a coefficient key without its letter: ``12`` of ``b12``, ``1,10`` of ``b1_10``."""
    return ij.replace("_", ",")


def inline_ratio(L: Latexer, expr: sp.Expr) -> str:
    """A ratio for a table cell, as a notation string: ``$(b + b_1)/m_1$`` with plain parentheses (inline maths
    breaks after a + inside a wrapping column; ``\\left(...\\right)`` would not), or its size past
    :data:`FORMULA_TERMS` terms."""
    top, bottom = sp.fraction(sp.together(expr))
    terms = sym_terms(L, sp.expand(top))
    if len(terms) > FORMULA_TERMS:
        return f"a sum of {len(terms)} terms over ${L(bottom)}$"
    body = " ".join(terms)
    if bottom == 1:
        return in_maths(body)
    den = L(bottom)
    den = f"({den})" if isinstance(bottom, (sp.Mul, sp.Add)) and not isinstance(bottom, sp.Pow) else den
    return in_maths((f"({body})" if len(terms) > 1 else body) + "/" + den)


def operator_terms(L: Latexer, op: sp.Expr, D: sp.Symbol, g: str) -> list[str]:
    """The terms of ``op(D) g`` as an engineer writes them: the coefficient, then the power of D, then g
    (``+ \\frac{b_1}{m_2} D g_1``), highest power first."""
    poly = sp.Poly(op, D)
    out = []
    for (k,), c in sorted(poly.terms(), reverse=True):
        dk = "" if k == 0 else ("D " if k == 1 else f"D^{{{k}}} ")
        for t in (c.as_ordered_terms() if isinstance(c, sp.Add) else [c]):
            coef, rest = t.as_coeff_Mul()
            neg = coef < 0
            t = -t if neg else t
            head = "" if t == 1 else L(t) + r"\, "
            out.append(("- " if neg else "+ ") + head + dk + g)
    return out

