"""Exact arithmetic for the numeric stages, in FLINT (python-flint): nothing here builds a SymPy expression.

A network's numbers are rationals; its characteristic polynomial, steady states, Hurwitz minors, roots and
the ranks that decide marginal stability are computed over QQ (and QQ(i), number fields) in C, so they
cost milliseconds where SymPy's generic objects cost minutes at N = 8 and never finish at N = 20.

>>> charpoly_coeffs([[2]], [[3]], [[1]])          # 2 l^2 + 3 l + 1, made monic
(Fraction(1, 2), Fraction(3, 2), Fraction(1, 1))
>>> leading_minors([1, 3, 3, 1])                  # (l + 1)^3: H_1 = 3, H_2 = 8, H_3 = 8
(Fraction(3, 1), Fraction(8, 1), Fraction(8, 1))
"""
from __future__ import annotations

import threading
from fractions import Fraction
from typing import Sequence

import flint
import sympy as sp

__all__ = ["FLINT_CONTEXT", "fmpq", "frac", "rational", "stiffness_parts", "charpoly_coeffs", "poly_det", "leading_minors",
           "parts_at_i_omega", "complex_solve", "integer_poly", "rank_mod", "poly_eval_i"]

#: held while flint's global working precision (ctx.prec, ctx.dps) is changed and used: threads (a sweep's
#: chunks) share it, and one restoring its own value must not lower another's mid-computation
FLINT_CONTEXT = threading.RLock()


def fmpq(x) -> flint.fmpq:
    """A FLINT rational from an int, Fraction or SymPy Rational."""
    if isinstance(x, int):
        return flint.fmpq(x)
    p, q = (x.numerator, x.denominator) if isinstance(x, Fraction) else (int(x.p), int(x.q))
    return flint.fmpq(int(p), int(q))


def frac(x) -> Fraction:
    """A FLINT or SymPy rational (anything with ``p`` and ``q``), or an int, as a Fraction."""
    return Fraction(int(x.p), int(x.q)) if hasattr(x, "p") else Fraction(x)


def rational(x: Fraction):
    """A Fraction as a SymPy Rational."""
    return sp.Rational(x.numerator, x.denominator)


def stiffness_parts(net, w: Fraction) -> tuple[list[list[Fraction]], list[list[Fraction]]]:
    """Real and imaginary parts of the dynamic stiffness K(w) = C - w^2 M + i w B of an exact numeric network."""
    n = net.n
    Kr = [[frac(net.C[i, j]) - w * w * frac(net.M[i, j]) for j in range(n)] for i in range(n)]
    Ki = [[w * frac(net.B[i, j]) for j in range(n)] for i in range(n)]
    return Kr, Ki


def charpoly_coeffs(M, B, C) -> tuple[Fraction, ...]:
    """Coefficients (lowest power first) of det(l^2 M + l B + C) / det M for diagonal positive M.

    It is the characteristic polynomial of the first-order matrix [[0, I], [-M^-1 C, -M^-1 B]].
    """
    n = len(M)
    A = flint.fmpq_mat(2 * n, 2 * n)
    for i in range(n):
        A[i, n + i] = 1
        mi = fmpq(M[i][i])
        for j in range(n):
            if C[i][j]:
                A[n + i, j] = -fmpq(C[i][j]) / mi
            if B[i][j]:
                A[n + i, n + j] = -fmpq(B[i][j]) / mi
    return tuple(frac(c) for c in A.charpoly().coeffs())


def poly_det(K: Sequence[Sequence[Sequence]]) -> tuple[Fraction, ...]:
    """det of a polynomial matrix (``K[i][j]`` its entry's coefficients, lowest first), lowest power first
    and without trailing zeros: exact values at deg + 1 integer points, interpolated over QQ (FLINT).

    For any M, singular ones included (a massless node): the degree is the true one.

    >>> poly_det([[[1, 1], [0]], [[0], [2, 0, 1]]])     # (1 + l)(2 + l^2)
    (Fraction(2, 1), Fraction(2, 1), Fraction(1, 1), Fraction(1, 1))
    """
    n = len(K)
    deg = sum(max(len(e) for e in row) - 1 for row in K)  # a bound: the product of the row degrees
    polys = [[flint.fmpq_poly([fmpq(c) for c in e]) for e in row] for row in K]
    pts = list(range(deg + 1))
    vals = [flint.fmpq_mat([[polys[i][j](flint.fmpq(x)) for j in range(n)] for i in range(n)]).det() for x in pts]
    # Newton's divided differences, then the Newton form expanded
    coef = list(vals)
    for k in range(1, deg + 1):
        for i in range(deg, k - 1, -1):
            coef[i] = (coef[i] - coef[i - 1]) / (pts[i] - pts[i - k])
    p = flint.fmpq_poly([coef[deg]])
    for k in range(deg - 1, -1, -1):
        p = p * flint.fmpq_poly([-pts[k], 1]) + coef[k]
    cs = [frac(c) for c in p.coeffs()]
    return tuple(cs) if cs else (Fraction(0),)


def integer_poly(a: Sequence) -> flint.fmpz_poly:
    """An integer polynomial with the roots of ``a`` (rationals, lowest power first): ``a`` times a common
    denominator."""
    p = flint.fmpq_poly([fmpq(x) for x in a])
    num = flint.fmpz_poly([int(c * p.denom()) for c in p.coeffs()])
    return num


def leading_minors(a: Sequence) -> tuple[Fraction, ...]:
    """Leading principal minors H_1..H_n of the Hurwitz matrix of ``a`` (lowest power first).

    From the Routh array (O(n^2) exact operations): for a_n > 0 its first column is a_n, H_1, H_2/H_1, ...,
    H_n/H_{n-1}, so H_k is a running product. Where an entry of the first column vanishes the Routh array
    stops, and the remaining minors are exact determinants (FLINT).
    """
    n = len(a) - 1
    q = [fmpq(x) for x in a]
    rows = [[q[n - k] for k in range(0, n + 1, 2)], [q[n - k] for k in range(1, n + 1, 2)]]
    width = len(rows[0])
    rows = [r + [flint.fmpq(0)] * (width - len(r)) for r in rows]
    minors: list = []
    h = flint.fmpq(1)
    for k in range(1, n + 1):
        top, cur = rows[-2], rows[-1]
        if cur[0] == 0:
            break
        h = h * cur[0]
        minors.append(h)
        nxt = [(cur[0] * top[j + 1] - top[0] * cur[j + 1]) / cur[0] for j in range(width - 1)] + [flint.fmpq(0)]
        rows = [cur, nxt]
    if len(minors) < n:
        def coef(k: int):
            return q[k] if 0 <= k <= n else flint.fmpq(0)

        H = [[coef(n - 2 * (j + 1) + (i + 1)) for j in range(n)] for i in range(n)]
        for k in range(len(minors), n):
            minors.append(flint.fmpq_mat([row[: k + 1] for row in H[: k + 1]]).det())
    return tuple(frac(m) for m in minors)


def complex_solve(K_re, K_im, rhs_re, rhs_im) -> list[tuple[Fraction, Fraction]] | None:
    """Exact solution of (K_re + i K_im) X = rhs over QQ(i) as (Re X_i, Im X_i); None when singular."""
    n = len(K_re)
    A = flint.fmpq_mat(2 * n, 2 * n)
    b = flint.fmpq_mat(2 * n, 1)
    for i in range(n):
        for j in range(n):
            r, m = K_re[i][j], K_im[i][j]
            if r:
                A[i, j] = A[n + i, n + j] = fmpq(r)
            if m:
                A[i, n + j] = -fmpq(m)
                A[n + i, j] = fmpq(m)
        b[i, 0] = fmpq(rhs_re[i])
        b[n + i, 0] = fmpq(rhs_im[i])
    try:
        x = A.solve(b)
    except ZeroDivisionError:
        return None
    return [(frac(x[i, 0]), frac(x[n + i, 0])) for i in range(n)]


def poly_eval_i(a: Sequence, w) -> tuple[Fraction, Fraction]:
    """(Re p(i w), Im p(i w)) exactly, for rational coefficients ``a`` (lowest first) and rational ``w``."""
    return parts_at_i_omega([Fraction(c) for c in a], Fraction(w), Fraction(0), Fraction(1))


def parts_at_i_omega(a: Sequence, w, zero, one):
    """(Re p(i w), Im p(i w)) for real coefficients ``a`` (lowest first) in real arithmetic, i^k cycling
    through 1, i, -1, -i: exact with Fractions, per design with numpy arrays of coefficients.

    >>> parts_at_i_omega([1, 2, 3], 2, 0, 1)   # 1 + 2 (2i) + 3 (2i)^2 = -11 + 4i
    (-11, 4)
    """
    re = im = zero
    wk = one
    for k, c in enumerate(a):
        t = c * wk
        if k % 4 == 0:
            re = re + t
        elif k % 4 == 1:
            im = im + t
        elif k % 4 == 2:
            re = re - t
        else:
            im = im - t
        wk = wk * w
    return re, im


def rank_mod(K: Sequence[Sequence[Sequence]], p: flint.fmpz_poly) -> int:
    """Rank of the polynomial matrix K(l) over the field QQ[l]/(p), p irreducible.

    ``K[i][j]`` lists the coefficients (lowest first) of entry (i, j). Gaussian elimination with
    elements reduced mod p; inverses by the extended Euclidean algorithm.
    """
    P = flint.fmpq_poly([int(c) for c in p.coeffs()])
    rows = [[flint.fmpq_poly([fmpq(c) for c in e]) % P for e in row] for row in K]
    n, m = len(rows), len(rows[0]) if rows else 0
    rank = 0
    for col in range(m):
        piv = next((r for r in range(rank, n) if not rows[r][col].is_zero()), None)
        if piv is None:
            continue
        rows[rank], rows[piv] = rows[piv], rows[rank]
        g, s, _ = rows[rank][col].xgcd(P)  # s * e = g (a nonzero constant: P is irreducible) mod P
        inv = s / g.coeffs()[0]
        for r in range(rank + 1, n):
            f = rows[r][col]
            if f.is_zero():
                continue
            f = (f * inv) % P
            rows[r] = [(x - f * y) % P for x, y in zip(rows[r], rows[rank])]
        rank += 1
    return rank
