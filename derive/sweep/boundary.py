"""The verdicts' boundaries in the plane of two parameters, from their closed forms.

Each verdict of the region map changes where a closed-form function of the two parameters changes sign:
criterion (11) where b(w0)^2 - 4 c(w0) m = 0 (with b, c > 0), the paper's margin where some W_i = 3,
aperiodicity where the discriminant of Q vanishes (two roots meet on the real axis), and stability where the
last Hurwitz determinant H_(n-1) or a_0 vanishes. With the other values fixed at the file's (exactly), the
numerator of each is a polynomial in the second parameter whose coefficients are SymPy expressions in the
first: for every first-parameter value its real roots in range are the curve's points (and the other way
round where the second parameter does not appear). These are drawn over the sampled map, an independent
picture of the same boundaries.

>>> import derive
>>> m = derive.preset()
>>> [c.text for c in boundaries(m, ("b", 1e3, 1e5, True), ("c1", 500.0, 5000.0, False), n=40)]
['(11): b = 2√(c m)', 'aperiodic boundary (a double real root)']
"""
from __future__ import annotations

import numpy as np
import sympy as sp

from ..core.analysis import analyze
from ..core.curves import Boundary
from ..core.derivation import LAMBDA, OMEGA
from ..core.impedance import reduction_symbolic
from ..core.model import Model
from ..core.notation import plain
from ..core.stability import hurwitz_matrix, indices
from .compiled import all_roots

__all__ = ["Boundary", "boundaries"]

MAX_DEGREE = 6  # the discriminant of Q: of higher degrees too large to be worth its time


def boundaries(model: Model, ax1: tuple, ax2: tuple, n: int = 300) -> list[Boundary]:
    """The closed-form boundaries crossing the rectangle of ``ax1`` x ``ax2`` (each ``(name, lo, hi, log)``)."""
    d = analyze(model).derivation
    (n1, lo1, hi1, log1), (n2, lo2, hi2, log2) = ax1, ax2
    P1, P2 = d.symbols[n1], d.symbols[n2]
    fix = {d.symbols[k]: v for k, v in model.values().items() if k not in (n1, n2)}
    a = [sp.sympify(x).xreplace(fix) for x in d.char.delta]  # a_k of lambda^k
    deg = len(a) - 1
    found: list[Boundary] = []

    def add(key: str, label: str, expr, side) -> None:
        x, y = _curve(expr, P1, P2, (lo1, hi1, log1), (lo2, hi2, log2), n, side)
        if x.size and np.any(np.isfinite(x)):
            found.append(Boundary(label, plain(label), key, x, y))

    c, b = (e.subs(OMEGA, model.impedance.omega).xreplace(fix) for e in reduction_symbolic(model))
    m = d.symbols[model.impedance.output]
    m = fix.get(m, m)
    fb, fc = _fn(b, P1, P2), _fn(c, P1, P2)
    add("criterion_11", r"(11): $b = 2\sqrt{c m}$", b**2 - 4 * c * m,
        lambda x, y: (fb(x, y) > 0) & (fc(x, y) > 0))
    coeffs = [_fn(x, P1, P2) for x in a]

    def positive(x, y):
        return np.all([np.broadcast_to(f(x, y), np.shape(x)) > 0 for f in coeffs], axis=0)

    for i, w in enumerate(indices(a)[1]):  # the paper's W_i, as the single-design analysis defines them
        if w is not None:
            add("margin", rf"$W_{{{i + 1}}} = 3$", w - 3, positive)
    if deg >= 2:
        H = hurwitz_matrix(a)[: deg - 1, : deg - 1].det(method="berkowitz")
        add("stable", rf"$H_{{{deg - 1}}} = 0$", H, lambda x, y: np.ones(np.shape(x), bool))
        add("stable", r"$a_0 = 0$", a[0], lambda x, y: np.ones(np.shape(x), bool))
    if 2 <= deg <= MAX_DEGREE:
        disc = sp.discriminant(sp.Add(*[ak * LAMBDA**k for k, ak in enumerate(a)]), LAMBDA)

        def others_real(x, y):
            # disc = 0 wherever two roots meet; it bounds aperiodicity only where the other roots are real
            # too (the meeting pair is split by rounding to about sqrt of the point's error: 1e-4 allows it)
            lam = all_roots(np.stack([np.broadcast_to(f(x, y), np.shape(x)) for f in coeffs]))
            return positive(x, y) & np.all(np.abs(lam.imag) <= 1e-4 * np.abs(lam), axis=1)

        add("aperiodic", "aperiodic boundary (a double real root)", disc, others_real)
    return found


def _fn(expr, P1, P2):
    """``expr`` (rational in P1, P2) as a numpy function, through its numerator and denominator polynomials."""
    num, den = (sp.Poly(t, P1, P2) for t in sp.fraction(sp.together(expr)))
    return lambda x, y: _eval(num, x, y) / _eval(den, x, y)


def _eval(poly: sp.Poly, x, y):
    x, y = np.asarray(x, float), np.asarray(y, float)
    out = np.zeros(np.broadcast(x, y).shape)
    for (i, j), c in poly.terms():
        out = out + float(c) * x**i * y**j
    return out


def _curve(expr, P1, P2, r1, r2, n: int, side) -> tuple[np.ndarray, np.ndarray]:
    num = sp.Poly(sp.fraction(sp.together(expr))[0], P1, P2)
    if num.total_degree() <= 0:
        return np.array([]), np.array([])
    # along both axes: a steep stretch of the curve has few points as y(x) and many as x(y)
    parts = []
    if num.degree(P2) > 0:
        parts.append(_solve(num, 1, r1, r2, n))
    if num.degree(P1) > 0:
        parts.append(_solve(num, 0, r2, r1, n)[::-1])
    xs = np.concatenate([x for x, _ in parts], axis=1)
    ys = np.concatenate([y for _, y in parts], axis=1)
    keep = np.isfinite(xs) & np.isfinite(ys)
    with np.errstate(all="ignore"):
        ok = np.zeros(xs.shape, bool)
        ok[keep] = side(xs[keep], ys[keep])
    xs, ys = np.where(ok, xs, np.nan), np.where(ok, ys, np.nan)
    if not np.any(ok):
        return np.array([]), np.array([])
    # branches: the k-th root of every x as one line; NaN where it does not exist
    return (np.concatenate([np.append(xs[:, k], np.nan) for k in range(xs.shape[1])]),
            np.concatenate([np.append(ys[:, k], np.nan) for k in range(ys.shape[1])]))


def _solve(num: sp.Poly, var: int, rp, rq, n: int) -> tuple[np.ndarray, np.ndarray]:
    """For n values of the other variable in its range ``rp``, the real roots of ``num`` in variable ``var``
    (0: P1, 1: P2) within ``rq``: arrays (n, degree), roots ascending, NaN where there are fewer."""
    lo, hi, log = rp
    ps = np.geomspace(lo, hi, n) if log else np.linspace(lo, hi, n)
    deg = num.degree(num.gens[var])
    cf = np.zeros((deg + 1, n))  # cf[k]: the coefficient of var^k at every value of the other one
    for mono, c in num.terms():
        cf[mono[var]] += float(c) * ps ** mono[1 - var]
    lam = all_roots(cf)  # every value at once; NaN rows where the leading coefficient vanishes
    real = np.abs(lam.imag) <= 1e-9 * np.maximum(np.abs(lam), 1e-300)
    r = np.where(real & (lam.real >= rq[0]) & (lam.real <= rq[1]), lam.real, np.nan)
    out = np.sort(r, axis=1)  # ascending, NaN last
    return np.repeat(ps[:, None], out.shape[1], axis=1), out
