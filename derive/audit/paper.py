"""``derive check-paper``: every number the paper prints, reproduced, or its error found by a search.

The printed values are data (``data/paper_values.toml``); every comparison value is derived from the paper
preset by the core. For each mismatch a search runs over simple hypotheses, simplest first:

1. the paper computed from its own rounded intermediate coefficients (b_ij, c_ij as printed);
2. one load with sin and cos swapped, or its sign flipped;
3. one decimal digit inserted, deleted or changed, or two adjacent digits swapped, in one stated input;

and, for the printed closed forms of the reduction, one element attached to another pair of nodes,
compared symbolically. The first hypothesis class that reproduces the printed value to its printed
precision wins; among its members the one that also reproduces most other numbers of the same equation.
"""
from __future__ import annotations

import itertools
import math
import re
import textwrap
import tomllib
from fractions import Fraction
from dataclasses import dataclass, replace
from decimal import Decimal
from functools import lru_cache
from importlib import resources
from typing import Any, Callable, Iterator

import numpy as np
import sympy as sp

from ..core import derivation as dv
from ..core.cache import MISSING, cached, lookup
from ..core.analysis import analyze
from ..core.impedance import paper_printed_reduction, reduction, reduction_symbolic
from ..core.formatting import latex_name, md_escape, num_tex
from ..core.model import Element, Load, Model, dumps, preset
from ..core.notation import plain, quote
from ..core.solution import steady_state
from ..core.stability import indices
from ..core.verdicts import peaks

__all__ = ["Item", "Check", "load_items", "check_paper", "evaluate", "typos"]


@dataclass(frozen=True)
class Item:
    """One printed number: where it stands, what it is, and the string as printed."""

    where: str
    quantity: str
    printed: str
    factor: int = 1

    @property
    def value(self) -> float:
        return self.factor * float(self.printed)

    @property
    def digits(self) -> int:
        """Significant digits as printed (trailing zeros after the point count)."""
        mant = self.printed.lower().split("e")[0].lstrip("-+").replace(".", "").lstrip("0")
        return max(1, len(mant))

    @property
    def ulp(self) -> float:
        """One unit in the last printed place."""
        mant, _, exp = self.printed.lower().partition("e")
        dec = len(mant.split(".")[1]) if "." in mant else 0
        return 10.0 ** (-dec + (int(exp) if exp else 0))


@dataclass(frozen=True)
class Check:
    """The verdict on one printed number."""

    item: Item
    derived: float
    rel_error: float
    digits: float
    verdict: str
    explanation: str | None
    explains_also: tuple[str, ...] = ()

    def as_dict(self, notation: bool = False) -> dict:
        """Plain data: ``quantity`` the machine key, ``label`` what it is in words; the texts with their maths in
        Unicode, or as :mod:`derive.core.notation` strings with ``notation`` (for the report's own typesetting)."""
        text = (lambda x: x) if notation else (lambda x: None if x is None else plain(x))
        return {"where": self.item.where, "quantity": self.item.quantity, "label": text(label(self.item.quantity)),
                "printed": self.item.printed, "printed_value": self.item.value, "derived": self.derived,
                "rel_error": self.rel_error, "digits": self.digits, "verdict": self.verdict,
                "explanation": text(self.explanation), "explains_also": list(self.explains_also)}


def _sym(name: str) -> str:
    """A name of the paper's data as maths (``x1`` -> ``$x_{1}$``), or quoted text if it has no safe form."""
    tex = latex_name(name)
    return f"${tex}$" if tex else quote(name)


def label(quantity: str) -> str:
    """What a machine key of the paper's data stands for, in words and maths (a notation string).

    >>> print(label("x:I:x1:mu:sin"), label("index:W:0"), label("eq6:1:2:1"), sep="; ")
    variant I, $x_{1}$: amplitude of $\\sin \\mu t$; $W_{1}$; $\\dot x_{2}$ in the $x_{1}$ equation (6)
    """
    kind, *a = quantity.split(":")
    if kind == "coef":
        return f"coefficient ${latex_name(a[0]) or quote(a[0])}$"
    if kind == "eq6":
        x = ("\\dot " if a[2] == "1" else "") + latex_name(f"x{a[1]}")
        return f"${x}$ in the ${latex_name(f'x{a[0]}')}$ equation (6)"
    if kind == "force":
        base = "\\dot x_0" if a[2] == "dx0" else "x_0"
        return f"variant {quote(a[0])}, ${base}$ term of the ${latex_name(f'x{a[1]}')}$ equation"
    if kind == "delta":
        return f"$\\Delta_{{{a[0]}}}$"
    if kind == "index":
        return f"${latex_name(a[0])}_{{{int(a[1]) + 1}}}$"
    if kind == "rhs":
        variant, coord, sym, trig, power = a
        w = latex_name(sym) or "w"
        return (f"variant {quote(variant)}, {_sym(coord)}: ${w}^{{{power}}}$ in the $\\{trig} {w} t$ term of the "
                "right side")
    if kind == "x":
        variant, coord, sym, trig = a
        return f"variant {quote(variant)}, {_sym(coord)}: amplitude of $\\{trig} {latex_name(sym) or 'w'} t$"
    return quote(quantity)


def _load(ld: Load) -> str:
    """A load in words and maths, e.g. ``specific force on m1: $10 \\sin(15.7\\,t)$``."""
    what = {"force": "force", "specific_force": "specific force", "base_acceleration": "base acceleration"}
    where = f" on {quote(ld.on)}" if ld.on else ""
    ph = f" + {float(ld.phase):g}" if ld.phase else ""
    return f"{what[ld.kind]}{where}: ${float(ld.amplitude):g} \\{ld.shape}({float(ld.omega):g}\\,t{ph})$"


@lru_cache(maxsize=1)
def _data() -> dict:
    return tomllib.loads(resources.files("derive").joinpath("data/paper_values.toml").read_text(encoding="utf-8"))


def load_items() -> list[Item]:
    return [Item(d["where"], d["quantity"], d["printed"], int(d.get("factor", 1))) for d in _data()["item"]]


# --------------------------------------------------------------------------- evaluation

class _Eval:
    """Lazily derived quantities of one model (or of printed per-mass coefficients).

    ``edit = (k, x)`` records that the model is the checked one with its k-th stated input set to x (see
    :func:`_inputs`); nothing is derived until a quantity is asked for.
    """

    def __init__(self, model: Model, net: dv.Network | None = None, char: dv.Characteristic | None = None,
                 edit: tuple[int, sp.Rational] | None = None):
        self.model = model
        self.edit = edit
        self._net, self._char = net, char
        self._ss: dict = {}

    @property
    def net(self) -> dv.Network:
        if self._net is None:
            self._net = dv.assemble(self.model, self.model.values())
        return self._net

    @property
    def char(self):
        if self._char is None:
            self._char = dv.characteristic(self.net)
        return self._char

    def steady(self, variant: str, symbolic: bool):
        key = (variant, symbolic)
        if key not in self._ss:
            v = next(v for v in self.model.variants if v.name == variant)
            self._ss[key] = steady_state(self.model, self.net, self.char, v, symbolic_frequency=symbolic)
        return self._ss[key]

    def __call__(self, q: str) -> float:
        return float(self.exact(q))

    def exact(self, q: str) -> sp.Expr:
        """The quantity exactly: a rational for a numeric model, a closed form for a symbolic one."""
        kind, *a = q.split(":")
        if kind == "coef":
            return dv.coefficients(self.net)[a[0]]
        if kind == "eq6":
            i, j, order = int(a[0]) - 1, int(a[1]) - 1, int(a[2])
            mat = self.net.B if order == 1 else self.net.C
            return -mat[i, j] / self.net.M[i, i]
        if kind == "force":
            # b_i0 x0' + c_i0 x0 with x0'' = A sin(wt): -(A b_i0) cos(wt)/w and -(A c_i0) sin(wt)/w^2
            v = next(v for v in self.model.variants if v.name == a[0])
            amp = sum((ld.amplitude for ld in v.loads if ld.kind == "base_acceleration"), sp.S.Zero)
            i = int(a[1]) - 1
            return -amp * (self.net.b0 if a[2] == "dx0" else self.net.c0)[i] / self.net.M[i, i]
        if kind == "delta":
            return self.char.delta[int(a[0])]
        if kind == "index":
            s, W, Om, _ = indices(self.char.delta)
            return {"s": s, "W": W, "Omega": Om}[a[0]][int(a[1])]
        if kind == "rhs":
            variant, coord, sym, trig, power = a
            ss = self.steady(variant, True)
            t = next(t for t in ss.rhs if t.coordinate == coord and t.symbol == sym)
            expr = sp.expand(t.sin if trig == "sin" else t.cos)
            w = sp.Symbol(sym, positive=True)
            return sp.Poly(expr, w).coeff_monomial(w ** int(power))
        if kind == "x":
            variant, coord, sym, trig = a
            ss = self.steady(variant, False)
            t = next(t for t in ss.terms if t.coordinate == coord and t.symbol == sym)
            return t.sin if trig == "sin" else t.cos
        raise KeyError(q)


def evaluate(model: Model, quantity: str) -> float:
    """The derived value of a quantity locator (see ``data/paper_values.toml``)."""
    return _Eval(model)(quantity)


def _agrees(item: Item, value: float) -> bool:
    """Within half a unit of the last printed digit, or truncated (the paper does both)."""
    p = item.value
    d = value - p
    tol = item.ulp * (1 + 1e-9)
    return abs(d) <= tol / 2 or (0 <= d * math.copysign(1, p) < tol)


def _close(item: Item, value: float) -> bool:
    """A hypothesis reproduces a printed value: to its printed precision, or to 6 digits where the paper's own
    arithmetic is visibly noisier than its printed digits (its matching numbers agree to 9 of 10)."""
    p = item.value
    return _agrees(item, value) or (p != 0 and abs(value - p) <= 1e-6 * abs(p))


def _misprint(item: Item, value: float) -> str | None:
    """The printed string itself one typo away from a string that agrees with the derived value."""
    for new, how in typos(item.printed.lower().split("e")[0]):
        exp = item.printed.lower().partition("e")[2]
        try:
            alt = Item(item.where, item.quantity, new + (f"e{exp}" if exp else ""), item.factor)
            if _agrees(alt, value):
                return f"misprint: the printed {item.printed} is one typo from {alt.printed} ({how}), which agrees"
        except ValueError:
            continue
    return None


def _verdict(item: Item, value: float) -> tuple[float, float, str]:
    p = item.value
    rel = abs(value - p) / abs(p) if p != 0 else abs(value)
    digits = 16.0 if rel < 1e-16 else max(0.0, -math.log10(rel))  # 16: exact to double precision
    if _agrees(item, value):
        return rel, digits, "match"
    if digits >= 2.5:
        return rel, digits, "rounding"
    return rel, digits, "mismatch"


# --------------------------------------------------------------------------- hypotheses

def typos(text: str) -> Iterator[tuple[str, str]]:
    """Every string one typo away from a decimal ``text``: (new text, description)."""
    digits = "0123456789"
    seen = {text}
    for i in range(len(text) + 1):
        for d in digits:
            s = text[:i] + d + text[i:]
            if s not in seen:
                seen.add(s)
                yield s, f"digit {d} inserted"
    for i, ch in enumerate(text):
        if ch.isdigit():
            s = text[:i] + text[i + 1:]
            if s and s not in seen and s not in ("-", ".", "-."):
                seen.add(s)
                yield s, f"digit {ch} deleted"
            for d in digits:
                s = text[:i] + d + text[i + 1:]
                if d != ch and s not in seen:
                    seen.add(s)
                    yield s, f"digit {ch} changed to {d}"
    for i in range(len(text) - 1):
        a, b = text[i], text[i + 1]
        if a.isdigit() and b.isdigit() and a != b:
            s = text[:i] + b + a + text[i + 2:]
            if s not in seen:
                seen.add(s)
                yield s, "adjacent digits swapped"


def _dec(x: sp.Rational) -> str:
    s = format(Decimal(int(x.p)) / Decimal(int(x.q)), "f")
    return s.rstrip("0").rstrip(".") if "." in s else s


def _inputs(model: Model) -> Iterator[tuple[str, sp.Rational, Callable[[Model, sp.Expr], Model]]]:
    """(description, value, set) for every stated input of the model; ``set(m, x)`` puts x in its place in m."""
    for k, (n, v) in enumerate(model.masses):
        def put(m, x, k=k, n=n):
            ms = list(m.masses)
            ms[k] = (n, x)
            return replace(m, masses=tuple(ms))
        yield f"mass {quote(n)}", v, put
    for k, e in enumerate(model.elements):
        def put(m, x, k=k):
            es = list(m.elements)
            es[k] = replace(es[k], value=x)
            return replace(m, elements=tuple(es))
        yield f"element {quote(e.name)}", e.value, put
    for ld, where in _load_groups(model):
        for attr in ("amplitude", "omega"):
            def put(m, x, where=where, attr=attr):
                return _edit_loads(m, where, lambda l: replace(l, **{attr: x}))
            what = "$\\omega$" if attr == "omega" else attr
            yield f"{what} of the load {_load(ld)}", getattr(ld, attr), put


def _load_groups(model: Model) -> list[tuple[Load, list[tuple[int, int]]]]:
    """Each load as the text states it (once, applying to every variant that has it), with its (variant,
    load) positions."""
    seen: dict[tuple, list] = {}
    for vi, v in enumerate(model.variants):
        for li, ld in enumerate(v.loads):
            seen.setdefault((ld.kind, ld.on, ld.symbol), []).append((vi, li))
    return [(model.variants[where[0][0]].loads[where[0][1]], where) for where in seen.values()]


def _edit_loads(model: Model, where, fn: Callable[[Load], Load]) -> Model:
    vs = [list(v.loads) for v in model.variants]
    for vi, li in where:
        vs[vi][li] = fn(vs[vi][li])
    return replace(model, variants=tuple(replace(v, loads=tuple(ls)) for v, ls in zip(model.variants, vs)))


def _hypotheses(model: Model, items: list[Item]) -> Iterator[tuple[int, str, _Eval]]:
    """(complexity, description, evaluator), simplest first."""
    printed = {it.quantity.split(":")[1]: it for it in items if it.quantity.startswith("coef:")}
    if printed and not all(it.quantity.startswith("coef:") for it in items):
        n = model.n
        M = sp.eye(n)
        B = sp.Matrix(n, n, lambda i, j: (1 if i == j else -1) * sp.Rational(printed[f"b{i + 1}{j + 1}"].printed))
        C = sp.Matrix(n, n, lambda i, j: (1 if i == j else -1) * sp.Rational(printed[f"c{i + 1}{j + 1}"].printed))
        b0 = sp.Matrix([sp.Rational(printed[f"b{i + 1}0"].printed) for i in range(n)])
        c0 = sp.Matrix([sp.Rational(printed[f"c{i + 1}0"].printed) for i in range(n)])
        net = dv.Network(*(sp.ImmutableMatrix(x) for x in (M, B, C, b0, c0)))
        yield 1, "computed from the paper's printed (rounded) coefficients $b_{ij}$, $c_{ij}$", _Eval(model, net)
    for ld, where in _load_groups(model):
        other = "cos" if ld.shape == "sin" else "sin"
        yield 2, f"the load {_load(ld)} taken as {other} instead of {ld.shape}", _Eval(
            _edit_loads(model, where, lambda l, o=other: replace(l, shape=o)))
        yield 2, f"the load {_load(ld)} taken with the opposite sign", _Eval(
            _edit_loads(model, where, lambda l: replace(l, amplitude=-l.amplitude)))
        for vi, li in where:  # the swap in one variant only
            if len(where) > 1:
                v = model.variants[vi]
                yield 3, f"in variant {quote(v.name)} only, the load {_load(ld)} taken as {other}", _Eval(
                    _edit_loads(model, [(vi, li)], lambda l, o=other: replace(l, shape=o)))
    for k, (desc, value, put) in enumerate(_inputs(model)):
        text = _dec(value)
        for new, how in typos(text):
            try:
                x = sp.Rational(new)
            except (TypeError, ValueError):
                continue
            if x == value or x == 0:
                continue
            yield 4, f"{desc} = {new} instead of {text} ({how})", _Eval(put(model, x), edit=(k, x))


class _Screen:
    """Float values of some quantities for many one-input edits of a model, from one vectorised evaluation.

    Each quantity is derived once in closed form (every stated input a symbol, on the topology's cached
    derivation) and lambdified. Only a pre-filter for the digit-typo search: an edit whose float value is
    nowhere near the printed number is not worth an exact evaluation; every edit it lets through is decided
    exactly, so the verdicts do not depend on it (its margin is 2 printed units plus 1e-9 relative, against
    double-precision errors of ~1e-13 in these rational functions).
    """

    def __init__(self, model: Model, quantities: list[str], edits: list[tuple[int, sp.Rational]]):
        d = dv.derive(model)
        inputs = list(_inputs(model))
        names = [*model.mass_names, *(e.name for e in model.elements)]
        syms = [d.symbols[names[k]] if k < len(names) else sp.Dummy(positive=True) for k in range(len(inputs))]
        sym_model = model
        for (_, _, put), x in zip(inputs, syms):
            sym_model = put(sym_model, x)
        ev = _Eval(sym_model, d.network, d.char)
        exprs = {}
        for q in quantities:
            try:
                exprs[q] = ev.exact(q)
            except (KeyError, TypeError, ValueError, ZeroDivisionError, StopIteration, sp.PolynomialError):
                continue  # not screened: decided exactly for every edit
        cols = np.tile(np.array([float(v) for _, v, _ in inputs])[:, None], (1, len(edits)))
        for h, (k, x) in enumerate(edits):
            cols[k, h] = float(x)
        self.values: dict[str, np.ndarray] = {}
        if exprs:
            # rational functions need no module; "math" spares "from numpy import *", a tenth of a second
            f = sp.lambdify(syms, list(exprs.values()), modules="math", cse=True)
            try:
                with np.errstate(all="ignore"):
                    out = f(*cols)
            except TypeError:  # a function of math met an array: no screening
                out = []
            for q, v in zip(exprs, out):
                self.values[q] = np.broadcast_to(np.asarray(v, dtype=float), (len(edits),))
        # an edited load frequency equal to another load's merges two frequency groups: decide those exactly
        omega_inputs = {k for k, (desc, _, _) in enumerate(inputs) if desc.startswith("omega of")}
        omegas = {ld.omega for v in model.variants for ld in v.loads}
        self.exempt = {h for h, (k, x) in enumerate(edits) if k in omega_inputs and x in omegas}

    def maybe(self, item: Item, h: int) -> bool:
        """Could edit ``h`` reproduce the printed ``item``?"""
        v = self.values.get(item.quantity)
        if v is None or h in self.exempt or not math.isfinite(v[h]):
            return True
        p = item.value
        return abs(v[h] - p) <= 2 * max(item.ulp, 1e-6 * abs(p)) + 1e-9 * abs(v[h])


def check_paper(model: Model | None = None, items: list[Item] | None = None, *, search: bool = True) -> list[Check]:
    """Compare every printed number with the derived one; explain each mismatch by the hypothesis search.

    ``items`` defaults to the paper's transcribed numbers; tests pass synthetic ones.
    """
    model = model or preset("paper")
    items = load_items() if items is None else items
    base = _Eval(model)
    results = {}
    for it in items:
        v = base(it.quantity)
        results[it.quantity + it.where] = (it, v, *_verdict(it, v))
    bad = [it for it, v, rel, dg, vd in results.values() if vd != "match"]
    explanations: dict[str, tuple[int, str, tuple[str, ...]]] = {}  # key -> (level, description, also)
    for it in bad:
        if results[it.quantity + it.where][4] == "mismatch":
            m = _misprint(it, results[it.quantity + it.where][1])
            if m:
                explanations[it.quantity + it.where] = (0, m, ())
    rounding = {it.quantity + it.where for it in bad if results[it.quantity + it.where][4] == "rounding"}
    bad = [it for it in bad if it.quantity + it.where not in explanations]
    if search and bad:
        by_where: dict[str, list[Item]] = {}
        for it in items:
            by_where.setdefault(it.where, []).append(it)
        hyps = list(_hypotheses(model, items))  # cheap: nothing is derived until asked for
        edited = {h: r for r, h in enumerate(h for h, (_, _, ev) in enumerate(hyps) if ev.edit is not None)}
        # only mismatches are searched among the typos (a rounding is explained by the rounded coefficients)
        typo_search = sorted({it.quantity for it in bad if it.quantity + it.where not in rounding})
        screen = _Screen(model, typo_search, [hyps[h][2].edit for h in edited])
        for h, (level, desc, ev) in enumerate(hyps):
            # rounding: only "computed from the rounded coefficients" may explain it, and exactly
            todo = [it for it in bad if explanations.get(it.quantity + it.where, (99,))[0] >= level
                    and not (level == 1 and it.quantity.startswith("coef:"))
                    and (level == 1 or it.quantity + it.where not in rounding)]
            if not todo:
                break
            for it in todo:
                key = it.quantity + it.where
                if h in edited and not screen.maybe(it, edited[h]):
                    continue
                try:
                    close = _agrees if key in rounding else _close
                    if not close(it, ev(it.quantity)):
                        continue
                    also = tuple(o.quantity for o in by_where[it.where]
                                 if o is not it and results[o.quantity + o.where][4] != "match"
                                 and _close(o, ev(o.quantity)))
                except (ZeroDivisionError, ArithmeticError, ValueError, StopIteration):
                    continue
                old = explanations.get(key)
                if old is None or (level, -len(also)) < (old[0], -len(old[2])):
                    explanations[key] = (level, desc, also)
    out = []
    for key, (it, v, rel, dg, vd) in results.items():
        ex = explanations.get(key)
        out.append(Check(it, v, rel, dg, vd, ex[1] if ex else ("unexplained" if vd == "mismatch" else None),
                         ex[2] if ex else ()))
    return out


# --------------------------------------------------------------------------- claims and the closed form

def _screen_point(symbols) -> dict:
    """A fixed point of rationals with no special relations, for exact screening of rational identities."""
    vals = [sp.Rational(3, 7), sp.Rational(5, 2), sp.Rational(7, 5), sp.Rational(13, 4), sp.Rational(2, 9),
            sp.Rational(17, 6), sp.Rational(11, 3), sp.Rational(19, 8)]
    return {x: vals[k % len(vals)] + k for k, x in enumerate(symbols)}


class _G:
    """A Gaussian rational (exact complex with Fraction parts): fast exact screening arithmetic."""

    __slots__ = ("re", "im")

    def __init__(self, re, im=0):
        self.re, self.im = Fraction(re), Fraction(im)

    def __add__(self, o):
        return _G(self.re + o.re, self.im + o.im)

    def __sub__(self, o):
        return _G(self.re - o.re, self.im - o.im)

    def __mul__(self, o):
        return _G(self.re * o.re - self.im * o.im, self.re * o.im + self.im * o.re)

    def inv(self):
        d = self.re * self.re + self.im * self.im
        return _G(self.re / d, -self.im / d)


def _reduced(model: Model, pairs: dict, point: dict) -> tuple[Fraction, Fraction]:
    """(c, b) of the reduction onto the output mass at ``point`` for elements grouped on node pairs.

    ``pairs`` maps a node pair to ("par" | "ser", elements); a series spring and damper is a Maxwell element.
    Exact arithmetic; Gaussian elimination of every coordinate but the output one (dynamic condensation).
    """
    return _condensed(model, list(model.mass_names), pairs, set(model.mass_names), point, _G)


def _arrangement_search(model: Model, pc: sp.Expr, pb: sp.Expr) -> str | None:
    """Every attachment of every element to a pair of nodes, parallel or series where elements share a pair.

    Compared exactly at two unrelated rational points (an identity of rational functions must hold at both;
    a coincidence at both is vanishingly unlikely); returns the first arrangement reproducing both printed forms.
    """
    d = dv.derive(model)
    syms = [*d.symbols.values(), dv.OMEGA]
    points = [_screen_point(syms), _screen_point(syms[::-1])]
    want, fpoints = [], []
    for ps in points:
        fpoints.append({str(k): Fraction(int(v.p), int(v.q)) for k, v in ps.items()})
        want.append(tuple(Fraction(int(x.p), int(x.q)) for x in (pc.xreplace(ps), pb.xreplace(ps))))
    nodes = ("base", *model.mass_names)
    node_pairs = [frozenset(p) for p in itertools.combinations(nodes, 2)]
    stated = {e.name: frozenset(e.nodes) for e in model.elements}
    for att in itertools.product(node_pairs, repeat=len(model.elements)):
        groups: dict[frozenset, list] = {}
        for e, pair in zip(model.elements, att):
            groups.setdefault(pair, []).append(e)
        touched = set().union(*groups)
        if not set(model.mass_names) <= touched:
            continue
        multi = [k for k, v in groups.items() if len(v) > 1]
        for modes in itertools.product(("par", "ser"), repeat=len(multi)):
            pairs = {k: ("par", v) for k, v in groups.items()}
            pairs.update({k: (m, groups[k]) for k, m in zip(multi, modes)})
            if all(m == "par" for m, _ in pairs.values()) and all(stated[e.name] == k for k, (_, es) in pairs.items()
                                                                for e in es):
                continue  # the stated arrangement itself
            try:
                if _reduced(model, pairs, fpoints[0]) != want[0] or _reduced(model, pairs, fpoints[1]) != want[1]:
                    continue
            except ZeroDivisionError:  # a degenerate arrangement (e.g. a mass left floating) is no match
                continue
            desc = "; ".join(f"{' || ' if m == 'par' else ' -- '}".join(e.name for e in es)
                             + f" between {' and '.join(sorted(k))}" for k, (m, es) in pairs.items())
            return f"the arrangement {desc} (|| parallel, -- series)"
    return None


NODE = "n"  # the extra massless junction of the extended search


def _node_search(model: Model, pc: sp.Expr, pb: sp.Expr) -> dict | None:
    """Arrangements with one extra massless node ``n``: every element, and the mass m1 as an inerter (or kept as
    the mass on m1), on any pair of {base, m1, m2, n}, elements sharing a pair in parallel or in series.

    The same exact screening as :func:`_arrangement_search` (two rational points, exact complex arithmetic);
    returns the first arrangement that reproduces both printed forms, as ``{"text", "toml"}``, or None.
    """
    d = dv.derive(model)
    syms = [*d.symbols.values(), dv.OMEGA]
    points = [_screen_point(syms), _screen_point(syms[::-1])]
    fpoints, want = [], []
    for ps in points:
        fpoints.append({str(k): Fraction(int(v.p), int(v.q)) for k, v in ps.items()})
        want.append(tuple(Fraction(int(x.p), int(x.q)) for x in (pc.xreplace(ps), pb.xreplace(ps))))
    fl_point = {k: float(v) for k, v in fpoints[0].items()}
    fl_want = tuple(float(x) for x in want[0])
    out_mass = model.impedance.output
    movable = [m for m, _ in model.masses if m != out_mass]
    junctions = ("base", *model.mass_names, NODE)
    pairs = [frozenset(p) for p in itertools.combinations(junctions, 2)]
    for mass_on in [None, *pairs] if movable else [None]:  # None: the mass stays a mass on its junction
        parts = list(model.elements) + ([("mass", movable[0])] if mass_on is not None else [])
        for att in itertools.product(pairs, repeat=len(model.elements)):
            places = list(att) + ([mass_on] if mass_on is not None else [])
            if not any(NODE in p for p in places):
                continue  # no extra node: the plain search's ground
            groups: dict[frozenset, list] = {}
            for e, pair in zip(parts, places):
                groups.setdefault(pair, []).append(e)
            if sum(1 for p in places if NODE in p) < 2:
                continue  # a node on one element only is no junction
            multi = [k for k, v in groups.items() if len(v) > 1]
            for modes in itertools.product(("par", "ser"), repeat=len(multi)):
                arr = {k: ("par", v) for k, v in groups.items()}
                arr.update({k: (m, groups[k]) for k, m in zip(multi, modes)})
                try:  # floats first (a screen ten times faster than exact arithmetic), then exactly
                    c, b = _reduced_nodes(model, arr, mass_on is None, fl_point, exact=False)
                    if not (_near(c, fl_want[0]) and _near(b, fl_want[1])):
                        continue
                    if (_reduced_nodes(model, arr, mass_on is None, fpoints[0]) != want[0]
                            or _reduced_nodes(model, arr, mass_on is None, fpoints[1]) != want[1]):
                        continue
                except ZeroDivisionError:
                    continue
                return _describe(model, arr, mass_on is None)
    return None


def _near(x: float, y: float) -> bool:
    return abs(x - y) <= 1e-7 * max(abs(x), abs(y), 1e-300)


class _F(complex):
    """A float complex with the interface of :class:`_G` (``re``, ``im``, ``inv``): the screen's numbers."""

    re = property(lambda self: self.real)
    im = property(lambda self: self.imag)

    def __add__(self, o):
        return _F(complex(self) + complex(o))

    def __sub__(self, o):
        return _F(complex(self) - complex(o))

    def __mul__(self, o):
        return _F(complex(self) * complex(o))

    def inv(self):
        return _F(1 / complex(self))


def _imp(e, w, point: dict, G) -> "_G":
    if isinstance(e, tuple):  # the mass as an inerter
        return G(-w * w * point[e[1]])
    return G(0, w * point[e.name]) if e.kind == "damper" else G(point[e.name])


def _reduced_nodes(model: Model, arr: dict, mass_kept: bool, point: dict, exact: bool = True) -> tuple:
    """(c, b) onto the output mass for an arrangement over {base, masses, n}; massless junctions condensed.
    Exact (Fractions) or, with ``exact=False``, in floats for the screen."""
    massive = set(model.mass_names) if mass_kept else {model.impedance.output}
    return _condensed(model, [*model.mass_names, NODE], arr, massive, point, _G if exact else _F)


def _condensed(model: Model, names: list, arr: dict, massive: set, point: dict, G) -> tuple:
    """(c, b) of the condensation onto the output mass of the junctions ``names`` joined as ``arr`` (node pair
    -> ("par" | "ser", elements)); ``massive`` carry their masses. A zero pivot is a ZeroDivisionError."""
    w = point["omega"]
    idx = {m: i for i, m in enumerate(names)}
    n = len(names)
    K = [[G(0) for _ in range(n)] for _ in range(n)]
    for mname, _ in model.masses:
        if mname in massive:
            K[idx[mname]][idx[mname]] = K[idx[mname]][idx[mname]] - G(w * w * point[mname])
    for key, (mode, els) in arr.items():
        zs = [_imp(e, w, point, G) for e in els]
        if mode == "par":
            z = zs[0]
            for x in zs[1:]:
                z = z + x
        else:
            acc = zs[0].inv()
            for x in zs[1:]:
                acc = acc + x.inv()
            z = acc.inv()
        a, b = tuple(key)
        ia, ib = idx.get(a), idx.get(b)
        for i in (ia, ib):
            if i is not None:
                K[i][i] = K[i][i] + z
        if ia is not None and ib is not None:
            K[ia][ib] = K[ia][ib] - z
            K[ib][ia] = K[ib][ia] - z
    o = idx[model.impedance.output]
    keep = list(range(n))
    for p in [i for i in range(n) if i != o]:
        keep.remove(p)
        if K[p][p].re == 0 and K[p][p].im == 0:
            raise ZeroDivisionError
        piv = K[p][p].inv()
        for i in keep:
            f = K[i][p] * piv
            for j in keep:
                K[i][j] = K[i][j] - f * K[p][j]
    ks = K[o][o] + G(w * w * point[model.impedance.output])
    return ks.re, ks.im / w


def _describe(model: Model, arr: dict, mass_kept: bool) -> dict:
    """An arrangement in words and as a parameter file a user can run (``derive report FILE``): the paper's
    loads too when its masses are kept."""
    words = []
    masses = dict(model.masses)
    elements: list[Element] = []
    for key, (mode, els) in arr.items():
        a, b = sorted(key, key=lambda x: (x != "base", x))
        label = (" || " if mode == "par" else " -- ").join(e[1] + " (as an inerter)" if isinstance(e, tuple) else e.name
                                                          for e in els)
        words.append(f"{label} between {a} and {b}")
        ends = ([a] + [f"{NODE}_{a}_{b}_{k}" for k in range(1, len(els))] + [b] if mode == "ser" and len(els) > 1
                else None)  # a series chain runs through fresh massless nodes
        for k, e in enumerate(els):
            p, q = (ends[k], ends[k + 1]) if ends else (a, b)
            elements.append(Element(e[1], "inerter", (p, q), masses[e[1]]) if isinstance(e, tuple)
                            else Element(e.name, e.kind, (p, q), e.value))
    kept = tuple((n, v) for n, v in model.masses if mass_kept or n == model.impedance.output)
    extra = sorted({n for e in elements for n in e.nodes} - {"base", NODE, *dict(kept)})
    found = replace(model, title=f"The paper's elements rearranged with a massless node {NODE}", masses=kept,
                    nodes=(NODE, *extra), elements=tuple(elements), variants=model.variants if mass_kept else (),
                    sweep=None)
    return {"text": f"the arrangement {'; '.join(words)} (|| parallel, -- series; {NODE} a massless node)",
            "toml": dumps(found)}


def closed_form_check(model: Model | None = None) -> dict[str, Any]:
    """The paper's printed c and b under (11) against the condensation, and a search over arrangements."""
    return _closed_form_check(model or preset("paper"))


@lru_cache(maxsize=4)
def _closed_form_check(model: Model) -> dict[str, Any]:
    d = dv.derive(model)
    s = d.symbols
    args = [s[k] for k in ("m1", "b", "b1", "c0", "c1")] + [dv.OMEGA]
    pc, pb = paper_printed_reduction(*args)
    c, b = reduction_symbolic(model)
    vals = {s[k]: v for k, v in model.values().items()} | {dv.OMEGA: model.impedance.omega}
    point = _screen_point([*s.values(), dv.OMEGA])

    def same(x: sp.Expr, y: sp.Expr) -> bool:  # a rational function nonzero at one point is not zero
        at = (x - y).xreplace(point)
        if at.is_Rational and at != 0:
            return False
        return sp.cancel(sp.together(x - y)) == 0  # zero there, or a pole: decide symbolically

    same_c, same_b = same(pc, c), same(pb, b)
    found = with_node = None
    if not (same_c and same_b):
        found = _arrangement_search(model, pc, pb)
        if found is None:
            with_node = _node_search(model, pc, pb)
    r = reduction(model)
    pcv, pbv = float(pc.xreplace(vals)), float(pb.xreplace(vals))
    bound_printed = 2 * math.sqrt(pcv * float(r.m)) if pcv > 0 else None
    return {
        "same_c": same_c, "same_b": same_b, "arrangement": found,
        "node_arrangement": with_node,  # the search with one extra massless node (None: nothing found)
        "printed": {"c": pcv, "b": pbv, "bound": bound_printed,
                    "holds": bound_printed is not None and pbv > bound_printed},
        "derived": {"c": float(r.c), "b": float(r.b), "bound": r.bound, "holds": r.holds},
    }


def claims(analysis=None) -> list[dict]:
    """The paper's qualitative claims with verdicts from the core's criteria."""
    a = analysis or analyze(preset("paper"))
    st = a.stability
    out = []
    cf = None
    for c in _data()["claim"]:
        chk = c["check"]
        if chk == "W_sufficient":
            holds = st.verdict("paper_W_necessary")
            verdict = ("partly true: $W_i > 1$ holds, but it is only a necessary condition, not sufficient "
                       "($\\lambda^4 + \\lambda^3 + 1.5\\lambda^2 + \\lambda + 1$ has $W = 1.5, 1.5$ and is unstable); "
                       "stability itself is true "
                       f"by the Hurwitz test ({'holds' if st.hurwitz else 'fails'})")
            ok = holds and st.hurwitz
        elif chk == "no_resonance":
            pk = [p for p in peaks(a) if p["peaks"]]
            ok = not pk and a.spectrum.all_real
            verdict = ("true: all roots are real (no oscillatory mode) and no receptance has a peak on the analysed "
                       "range" if ok else f"false: peaks at {quote(pk)}")
        elif chk == "criterion_11_printed":
            cf = cf or closed_form_check(a.model)
            ok = cf["derived"]["holds"]
            verdict = (f"with the exact condensation (11) {'holds' if ok else 'fails'}: $b = {cf['derived']['b']:.6g}$ "
                       f"against $2\\sqrt{{c m}} = {cf['derived']['bound']:.6g}$; with the paper's printed closed forms "
                       f"it {'holds' if cf['printed']['holds'] else 'fails'}: $b = {cf['printed']['b']:.4g}$ against "
                       f"$2\\sqrt{{c m}} = {cf['printed']['bound']:.6g}$")
        else:
            crit = st.criterion(chk)
            ok = crit.holds
            verdict = f"{'true' if ok else 'false'} ({crit.logic} for {crit.property}; values " + ", ".join(
                f"${num_tex(x)}$" for x in crit.values if x is not None) + ")"
        out.append({"where": c["where"], "claim": quote(c["text"]), "holds": bool(ok), "verdict": verdict})
    return out


def report_data(analysis=None, notation: bool = False) -> dict[str, Any]:
    """Everything check-paper says, as plain data (the JSON document and the report section); the texts in
    Unicode, or as :mod:`derive.core.notation` strings with ``notation``.

    Kept on disk between runs (:mod:`derive.core.cache`, keyed by the claims' model and derive's code): the typo
    search is a pure function of the two, and most of a cold report's own work otherwise."""
    model = analysis.model if analysis is not None else preset("paper")
    return cached(*_report_key(model, notation), lambda: _report_data(analysis, notation))


def _report_key(model, notation: bool) -> tuple[str, str]:
    return "check-paper", f"{notation}|{model!r}"


def report_data_cached(model, notation: bool = False) -> bool:
    """Whether :func:`report_data` of an analysis of ``model`` is in the disk cache (no computing it then)."""
    return lookup(*_report_key(model, notation)) is not MISSING


def _report_data(analysis, notation: bool) -> dict[str, Any]:
    checks = check_paper()
    text = (lambda x: x) if notation else plain
    cls = [{**c, "claim": text(c["claim"]), "verdict": text(c["verdict"])} for c in claims(analysis)]
    return {"schema": "derive.check-paper/1", "items": [c.as_dict(notation) for c in checks],
            "closed_form": closed_form_check(), "claims": cls,
            "summary": {v: sum(1 for c in checks if c.verdict == v) for v in ("match", "rounding", "mismatch")}}




_INLINE_ARRAY = re.compile(r"^(\w+ = \[) (\{[^{}]*\}(?:, \{[^{}]*\})*) \]$")


def _toml_lines(line: str, width: int) -> list[str]:
    """A TOML line longer than ``width`` that is an array of inline tables, as one table a line (the same TOML).

    >>> _toml_lines('loads = [ { a = 1 }, { b = "x" } ]', 20)
    ['loads = [', '  { a = 1 },', '  { b = "x" },', ']']
    """
    m = _INLINE_ARRAY.match(line)
    if len(line) <= width or m is None:
        return [line]
    return [m.group(1), *(f"  {t}," for t in re.findall(r"\{[^{}]*\}", m.group(2))), "]"]


def table(data: dict[str, Any], fmt: str = "text", width: int = 100) -> str:
    """The check-paper findings for a reader: a terminal listing wrapped to ``width`` columns (``text``), or a
    Markdown table (``md``). Each number is named in words (``label``; the machine key ``quantity`` is in the JSON)."""
    out = []
    fill = (lambda text, indent="": textwrap.fill(text, width=max(width, 40), initial_indent=indent,
                                                  subsequent_indent=indent or "    ", break_on_hyphens=False,
                                                  break_long_words=True))
    if fmt == "md":
        head = ("where", "what", "printed", "derived", "digits", "verdict", "explanation")
        rows = [(c["where"], c["label"], c["printed"], f"{c['derived']:.10g}", f"{c['digits']:.1f}", c["verdict"],
                 c["explanation"] or "") for c in data["items"]]
        out.append("| " + " | ".join(head) + " |")
        out.append("|" + " --- |" * len(head))
        out += ["| " + " | ".join(md_escape(x) for x in r) + " |" for r in rows]
    else:
        pad = " " * 10
        for c in data["items"]:
            verdict = c["verdict"] if c["verdict"] != "mismatch" else "MISMATCH"
            out.append(textwrap.fill(f"{c['where']}: {c['label']}: printed {c['printed']}, derived "
                                     f"{c['derived']:.10g} ({c['digits']:.1f} digits agree)",
                                     width=max(width, 40), initial_indent=f"{verdict:<10}", subsequent_indent=pad,
                                     break_on_hyphens=False))
            if c["explanation"]:
                out.append(fill(c["explanation"], pad))
    sm = data["summary"]
    out += ["", f"{sm['match']} match, {sm['rounding']} agree to fewer digits than printed, {sm['mismatch']} mismatch.",
            ""]
    cf = data["closed_form"]
    closed = ("Closed forms for c and b under (11): "
               + ("identical to the condensation" if cf["same_c"] and cf["same_b"] else
                  "they differ from the exact condensation" + (
                      f"; reproduced by {cf['arrangement']}" if cf["arrangement"] else
                      f"; no arrangement on the stated node pairs reproduces them, but one with an extra massless node "
                      f"does, exactly: {cf['node_arrangement']['text']}" if cf.get("node_arrangement") else
                      "; no arrangement of the elements on the node pairs, parallel or series, reproduces them "
                      "(unexplained)"))
               + f". At omega = 62.8: printed c = {cf['printed']['c']:.6g}, b = {cf['printed']['b']:.4g}; "
               f"derived c = {cf['derived']['c']:.6g}, b = {cf['derived']['b']:.6g}.")
    out.append(closed if fmt == "md" else fill(closed))
    if cf.get("node_arrangement") and fmt != "md":
        out += ["", "That arrangement as a parameter file (save it and run 'derive report FILE'):", "",
                *(x for ln in cf["node_arrangement"]["toml"].rstrip().splitlines() for x in _toml_lines(ln, width))]
    elif cf.get("node_arrangement"):
        out += ["", "```toml", cf["node_arrangement"]["toml"].rstrip(), "```"]
    out.append("")
    for cl in data["claims"]:
        line = f"[{'true' if cl['holds'] else 'FALSE'}] {cl['where']}: \"{cl['claim']}\": {cl['verdict']}"
        out.append(("- " + md_escape(line)) if fmt == "md" else fill(line))
    return "\n".join(out) + "\n"
