"""Stability and aperiodicity tests on the coefficients of Q(lambda) = a_n lambda^n + ... + a_0.

Each test says what it proves: ``necessary and sufficient`` (Hurwitz, Lienard-Chipart, the exact quartic
condition), ``necessary`` (the paper's s-chain, equivalently W_i > 1; alpha_i < 1), ``sufficient``
(Xie-Nie / Lipatov-Sokolov alpha_i < 0.4655; Hutchinson-Kurtz Omega_i > 4 for real, simple, negative
roots) or ``heuristic`` (the paper's W > 3 "quality margin", for which no source is known).
A necessary test is never reported as sufficient; each test's ``source`` names where it is proved.

The paper's indices, generalised to degree n (``a`` lowest power first)::

    s_i = a_{i-1}/a_{i+1}       W_i = s_{i+1}/s_i       Omega_i = a_i^2/(a_{i-1} a_{i+1})
    alpha_i = a_{i-1} a_{i+2}/(a_i a_{i+1}) = 1/W_i

>>> st = assess([1, 1, sp.Rational(3, 2), 1, 1])   # the counter-example of docs/stability.md
>>> [float(w) for w in st.W], st.verdict("paper_W_necessary"), st.hurwitz
([1.5, 1.5], True, False)
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import sympy as sp

from .exact import leading_minors
from .formatting import json_number
from .notation import plain

__all__ = ["Criterion", "Stability", "assess", "indices", "hurwitz_matrix", "hurwitz_minors", "XIE_NIE_BOUND"]

XIE_NIE_BOUND = sp.Rational(4655, 10000)  # 1/2.1479, rounded down: conservative

NS, NEC, SUF, HEUR = "necessary and sufficient", "necessary", "sufficient", "heuristic"
STAB, APER = "asymptotic stability", "aperiodicity (all roots real, simple, negative)"


@dataclass(frozen=True)
class Criterion:
    """One test: its values, threshold, outcome and what the outcome proves (texts in :mod:`derive.core.notation`)."""

    key: str
    name: str
    property: str
    logic: str
    quantity: str
    values: tuple[sp.Expr | None, ...]
    threshold: str
    holds: bool
    source: str
    note: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "holds", bool(self.holds))  # never a SymPy boolean

    def as_dict(self) -> dict:
        """Plain data; the texts with their maths in Unicode (``name``, ``threshold``, ... hold notation
        strings, see :mod:`derive.core.notation`)."""
        return {
            "key": self.key, "name": plain(self.name), "property": self.property, "logic": self.logic,
            "quantity": plain(self.quantity), "values": [_f(v) for v in self.values],
            "threshold": plain(self.threshold), "holds": self.holds, "source": plain(self.source),
            "note": plain(self.note),
        }


@dataclass(frozen=True)
class Stability:
    """All coefficient tests of one polynomial (exact values)."""

    a: tuple[sp.Rational, ...]
    minors: tuple[sp.Rational, ...]
    s: tuple[sp.Expr | None, ...]
    W: tuple[sp.Expr | None, ...]
    Omega: tuple[sp.Expr | None, ...]
    alpha: tuple[sp.Expr | None, ...]
    criteria: tuple[Criterion, ...]

    @property
    def hurwitz(self) -> bool:
        return self.verdict("hurwitz")

    @property
    def aperiodic_sufficient(self) -> bool:
        return self.verdict("hutchinson_kurtz")

    def verdict(self, key: str) -> bool:
        return self.criterion(key).holds

    def criterion(self, key: str) -> Criterion:
        for c in self.criteria:
            if c.key == key:
                return c
        raise KeyError(key)


def hurwitz_matrix(a: Sequence[sp.Expr]) -> sp.Matrix:
    """Hurwitz matrix of ``a`` (lowest power first): H_ij = a_{n-2j+i} (1-based), zero outside 0..n."""
    n = len(a) - 1

    def coef(k: int) -> sp.Expr:
        return a[k] if 0 <= k <= n else sp.S.Zero

    return sp.Matrix(n, n, lambda i, j: coef(n - 2 * (j + 1) + (i + 1)))


def hurwitz_minors(a: Sequence[sp.Expr]) -> tuple[sp.Expr, ...]:
    """Leading principal minors H_1..H_n of the Hurwitz matrix (exact numbers: one integer Bareiss pass)."""
    if all(isinstance(x, sp.Rational) for x in a):
        return tuple(sp.Rational(m.numerator, m.denominator) for m in leading_minors(a))
    H = hurwitz_matrix(a)
    return tuple(H[:k, :k].det(method="bareiss") for k in range(1, H.shape[0] + 1))


def _ratio(p: sp.Expr, q: sp.Expr) -> sp.Expr | None:
    return None if q == 0 else p / q


def _all(values: Sequence[sp.Expr | None], test) -> bool:
    return all(v is not None and bool(test(v)) for v in values)


def _f(v):
    return json_number(v)


def indices(a: Sequence[sp.Expr]) -> tuple[tuple, tuple, tuple, tuple]:
    """The paper's s, W, Omega and the alpha_i of Xie-Nie (``None`` where a denominator is zero).

    Works on numbers and on symbols.
    """
    n = len(a) - 1
    s = tuple(_ratio(a[i - 1], a[i + 1]) for i in range(1, n))
    W = tuple(None if s[i] is None or s[i - 1] in (None, 0) else s[i] / s[i - 1] for i in range(1, len(s)))
    Om = tuple(_ratio(a[i] ** 2, a[i - 1] * a[i + 1]) for i in range(1, n))
    alpha = tuple(_ratio(a[i - 1] * a[i + 2], a[i] * a[i + 1]) for i in range(1, n - 1))
    return s, W, Om, alpha


def assess(a: Sequence[sp.Expr]) -> Stability:
    """Run every test on the exact coefficients ``a`` (lowest power first, degree n >= 1)."""
    a = tuple(sp.sympify(x) for x in a)
    n = len(a) - 1
    if n < 1:
        raise ValueError("need a polynomial of degree >= 1")
    if a[n] < 0:
        a = tuple(-x for x in a)
    minors = hurwitz_minors(a)
    s, W, Om, alpha = indices(a)
    positive = all(x > 0 for x in a)
    crit: list[Criterion] = []

    def add(*args, **kw):
        crit.append(Criterion(*args, **kw))

    add("hurwitz", "Hurwitz minors", STAB, NS, "$H_1, \\ldots, H_n$", minors, "all $> 0$",
        positive and all(m > 0 for m in minors), "Routh-Hurwitz")
    lc = [minors[k - 1] for k in range(n - 1, 0, -2)]
    add("lienard_chipart", "Liénard-Chipart", STAB, NS, "$a_0, \\ldots, a_n$ and $H_{n-1}, H_{n-3}, \\ldots$",
        (*a, *lc), "all $> 0$", positive and all(m > 0 for m in lc), "Lienard-Chipart (1914)")
    add("coefficients_positive", "All coefficients positive", STAB, NEC if n > 2 else NS, "$a_0, \\ldots, a_n$", a,
        "all $> 0$", positive, "Stodola")
    if n == 4:
        val = None if any(w in (None, 0) for w in W) else 1 / W[0] + 1 / W[1]
        add("quartic_exact", "Quartic condition $1/W_1 + 1/W_2 < 1$", STAB, NS, "$1/W_1 + 1/W_2$", (val,),
            "$< 1$ (with all $a_k > 0$)", positive and val is not None and val < 1, "Hurwitz $H_3 > 0$ for $n = 4$")
    if n >= 3:
        chain = positive and None not in s and all(s[i] < s[i + 1] for i in range(len(s) - 1))
        add("paper_s_chain", "Paper: $s_1 < s_2 < \\ldots$ (the paper's \u2018necessary\u2019 conditions)", STAB, NEC,
            "$s_1, \\ldots, s_{n-1}$", s, "increasing", chain, "equivalent to $W_i > 1$ and to $\\alpha_i < 1$")
        add("paper_W_necessary", "Paper: $W_i > 1$ (the paper calls it sufficient: it is only necessary)", STAB, NEC,
            "$W_1, \\ldots, W_{n-2}$", W, "all $> 1$", positive and _all(W, lambda v: v > 1),
            "$a_i a_{i+1} > a_{i-1} a_{i+2}$ holds for every Hurwitz polynomial",
            note="counter-example: $\\lambda^4 + \\lambda^3 + 1.5\\lambda^2 + \\lambda + 1$ has $W = 1.5, 1.5$ and roots "
                 "$0.183 \\pm 0.983i$")
        add("xie_nie", "Xie-Nie / Lipatov-Sokolov $\\alpha_i < 0.4655$", STAB, SUF, "$\\alpha_1, \\ldots, \\alpha_{n-2}$",
            alpha, "all $< 0.4655$ (with all $a_k > 0$)", positive and _all(alpha, lambda v: v < XIE_NIE_BOUND),
            "Lipatov & Sokolov 1978; Xie & Nie")
        add("paper_W_margin", "Paper: $W_i > 3$ (\u2018stability and quality margin\u2019)", STAB, HEUR,
            "$W_1, \\ldots, W_{n-2}$", W, "all $> 3$", positive and _all(W, lambda v: v > 3),
            "no source found; the paper's heuristic",
            note="$\\min W > 2$ is already sufficient for $n = 4$" if n == 4 else "")
    add("hutchinson_kurtz", "Hutchinson-Kurtz $\\Omega_i > 4$", APER, SUF, "$\\Omega_1, \\ldots, \\Omega_{n-1}$", Om,
        "all $> 4$", positive and _all(Om, lambda v: v > 4), "Hutchinson (1926), Kurtz (1992)",
        note="the converse fails: $(\\lambda+1)^4$ has $\\Omega = 2.67, 2.25, 2.67$")
    return Stability(a, minors, s, W, Om, alpha, tuple(crit))
