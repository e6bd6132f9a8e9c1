"""The frequency response's per-frequency loops, compiled by numba: the large-batch path of
:mod:`derive.core.response`, which imports this module lazily (numba's import and the cached loops' load
cost about 0.8 s, paid only from a batch large enough to earn it back; see that module's docstring).

Both loops use plain IEEE arithmetic (a division by zero is inf or NaN, never an exception) and give the same
results as the numpy route to rounding; what they cannot decide they flag, and the caller redoes those
frequencies by the numpy route's own safeguards (double-double, exact FLINT).

* :func:`polynomials` -- every reduced numerator and distinct denominator at ``i w`` by Horner's rule in
  ``t = -w^2`` on the even and the odd coefficients (``p(i w) = E(t) + i w O(t)``), vectorised over a block of
  frequencies, each response one reciprocal of its denominator times its numerator (numpy's ``u *= 1 / d``).
  A frequency where a denominator's value is small against the sum of its terms' moduli (``_COND_DD``, the
  numpy route's test with max(|Re|, |Im|) for the modulus: a little wider) is flagged.
* :func:`solves` -- ``K(i w) X = [I, z0, z0 - K v_1, ...]`` per frequency by Gaussian elimination with partial
  pivoting (the pivot of largest ``|Re| + |Im|``, as LAPACK's ``zgesv``), restricted to the band of the
  matrix in the caller's ordering (reverse Cuthill-McKee): rows are exchanged only inside the band, so U
  keeps upper bandwidth ``2 kl`` and L lower bandwidth ``kl``, and the work is O(N kl^2) for the
  factorisation and O(N^2 kl) for the N + 2 right-hand sides (LAPACK's ``gbsv``; backward stable like
  ``gesv``: the complex symmetric K(i w) is not positive definite, so pivoting is required). K is symmetric
  (reciprocity), so is K^-1: the back substitution computes its lower triangle only (row i of the lower
  triangle needs only lower-triangle entries of the rows below) and writes each entry as both receptances.
  :func:`lanes` frequencies run side by side, each with its own pivots, so that the row operations are vector
  instructions. A frequency with a zero pivot or kappa_1 > ``kappa_max`` (the numpy route's estimate) is
  flagged.
"""
from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["polynomials", "solves", "lanes", "can_cache", "CACHE"]


def _probe():  # pragma: no cover - only decorated, never run
    return 0


def can_cache(probe) -> bool:
    """Whether numba has a cache location for the file that defines ``probe`` (a function never run): beside
    it, NUMBA_CACHE_DIR or the user's cache folder. A read-only install with an unusable HOME has none, and
    ``cache=True`` then raises on import (every sweep from 200,000 designs exited 70); without one the loops
    are compiled each run instead (here about 2 s; the sweep's, :mod:`derive.sweep.kernels`, about 20 s of
    one core)."""
    try:
        njit(cache=True)(probe)
        return True
    except RuntimeError:
        return False


CACHE = can_cache(_probe)
_BLOCK = 256  # frequencies per pass of the polynomial loop: its scratch rows stay in L1
_LANE_BYTES = 2 << 20  # the solve loop's right-hand sides of all lanes (re and im): about the size of L2


def lanes(n: int) -> int:
    """How many frequencies the solve loop eliminates side by side for N = n: the more the better (each
    row operation is one longer vector loop: measured 0.20, 0.12, 0.105, 0.10 s for 8, 16, 32, 64 lanes at
    N = 8, 2e5 frequencies) while the lanes' right-hand sides (n (n + 2) lanes 16 bytes) stay near L2."""
    fit = _LANE_BYTES // (16 * n * (n + 2))
    return int(max(8, min(64, 1 << max(fit, 1).bit_length() - 1)))




@njit(cache=CACHE, nogil=True, error_model="numpy")
def polynomials(num_e, num_o, den_e, den_o, den_abs, den_of, where, n, cond, w, out, motion, ill):
    """Fill ``out`` (rows, frequencies) and ``motion`` (n, frequencies); ``ill[k]`` where frequency k needs care.

    ``num_e``/``num_o`` (unique numerators) and ``den_e``/``den_o`` hold the even and odd coefficients,
    lowest first, signs as they are (Horner runs in ``t = -w^2``); ``den_abs`` every denominator coefficient's
    modulus (lowest first, in powers of ``w``); ``den_of[u]`` unique numerator u's denominator; ``where[r]``
    output row r's unique numerator. Base rows ``n (n + 1) ...`` keep ``X_i / X_0`` in ``motion`` and are
    rescaled by ``-1 / w^2`` (real and imaginary parts apart, so that ``inf * 0`` makes no NaN).
    """
    nu, nd, nw = num_e.shape[0], den_e.shape[0], w.size
    rows = where.size
    base = n * (n + 1)
    B = _BLOCK
    t = np.empty(B)
    inv = np.empty(B)
    er = np.empty(B)
    od = np.empty(B)
    sc = np.empty(B)
    ur = np.empty((nu, B))
    ui = np.empty((nu, B))
    dr = np.empty((nd, B))
    di = np.empty((nd, B))
    for lo in range(0, nw, B):
        m = min(B, nw - lo)
        for k in range(m):
            t[k] = -w[lo + k] * w[lo + k]
            inv[k] = -1.0 / (w[lo + k] * w[lo + k])  # per unit base acceleration
            ill[lo + k] = False
        for d in range(nd):
            _horner(den_e[d], t, er, m)
            _horner(den_o[d], t, od, m)
            # sum |c_k| |w|^k, Horner in |w|
            na = den_abs.shape[1]
            for k in range(m):
                sc[k] = den_abs[d, na - 1]
            for j in range(na - 2, -1, -1):
                c = den_abs[d, j]
                for k in range(m):
                    sc[k] = sc[k] * abs(w[lo + k]) + c
            for k in range(m):
                x, y = er[k], w[lo + k] * od[k]
                # max(|x|, |y|) <= |x + i y|: flags a little more than the numpy route's test, which then
                # decides (the flagged frequencies go through it)
                if sc[k] > cond * max(abs(x), abs(y)):
                    ill[lo + k] = True
                dr[d, k], di[d, k] = _recip1(x, y)
        for u in range(nu):
            _horner(num_e[u], t, er, m)
            _horner(num_o[u], t, od, m)
            d = den_of[u]
            for k in range(m):
                a, b = er[k], w[lo + k] * od[k]
                c, e = dr[d, k], di[d, k]
                ur[u, k] = a * c - b * e
                ui[u, k] = a * e + b * c
        for r in range(rows):
            u = where[r]
            if r >= base:
                i = r - base
                if i < n:
                    for k in range(m):
                        motion[i, lo + k] = complex(ur[u, k], ui[u, k])
                for k in range(m):
                    out[r, lo + k] = complex(ur[u, k] * inv[k], ui[u, k] * inv[k])
            else:
                for k in range(m):
                    out[r, lo + k] = complex(ur[u, k], ui[u, k])


@njit(cache=CACHE, nogil=True, error_model="numpy", inline="always")
def _horner(c, t, acc, m):
    """acc[:m] = sum_j c[j] t^j (c lowest first; an empty c gives 0)."""
    nc = c.size
    if nc == 0:
        for k in range(m):
            acc[k] = 0.0
        return
    top = c[nc - 1]
    for k in range(m):
        acc[k] = top
    for j in range(nc - 2, -1, -1):
        cj = c[j]
        for k in range(m):
            acc[k] = acc[k] * t[k] + cj


@njit(cache=CACHE, nogil=True, error_model="numpy")
def solves(C, M, B, kl, perm, c0, b0, m0, rc, rb, rm, r0, norms, kappa_max, w, out, motion, flag, L):
    """Every response at every frequency of ``w`` by banded LU with partial pivoting; ``flag[k]`` where the
    frequency is singular in doubles or kappa_1 > ``kappa_max`` (then ``out`` there is to be replaced).

    ``C``, ``M``, ``B`` and the base vectors are in the band ordering: coordinate ``a`` there is ``perm[a]``
    of the network. ``K = C - w^2 M + i w B`` has lower and upper bandwidth ``kl``. The right-hand sides are
    the unit forces, ``z0`` (the absolute base motion) and per trial motion t ``-(rc[t] + i w rb[t] - w^2 rm[t])``
    (the motion U relative to the exact trial motion, whose transmitted force is
    ``z0 . U - (r0[t, 0] + i w r0[t, 1] - w^2 r0[t, 2])``; of several, per frequency that of the split whose
    terms are smaller, as the numpy route's ``_base_force``).
    ``out`` is (channel (n + 1) + coordinate or transmitted force, frequency) in the network's order, as the
    numpy route's; ``norms`` = (|C|_1, |M|_1, |B|_1).

    ``L`` frequencies are eliminated side by side (each with its own pivots), real and imaginary parts apart:
    the innermost loops run over the lanes as vector instructions (``L`` is an argument, not a constant: a
    loop of a known short length is unrolled, and numba leaves unrolled code scalar: it disables LLVM's SLP
    vectoriser). Row ``a`` of K is stored as its band, columns ``a - kl ... a + 2 kl`` (room for the fill-in
    of the row exchanges).
    """
    n = C.shape[0]
    T = rc.shape[0]
    nr = n + 1 + T
    n1 = n + 1
    ub = 2 * kl  # U's upper bandwidth after row exchanges inside the band
    wd = 3 * kl + 1
    Ar = np.zeros((n, wd, L))
    Ai = np.zeros((n, wd, L))
    Fr = np.zeros((n, nr, L))
    Fi = np.zeros((n, nr, L))
    zr = np.empty((n, L))
    zi = np.empty((n, L))
    Sr = np.empty((n, L))
    Si = np.empty((n, L))
    x = np.empty(L)
    pr = np.empty(L)
    pi = np.empty(L)
    vr = np.empty(L)
    vi = np.empty(L)
    singular = np.empty(L, dtype=np.bool_)
    nz = 0
    zidx = np.empty(n, dtype=np.int64)
    for a in range(n):
        if c0[a] != 0.0 or b0[a] != 0.0 or m0[a] != 0.0:
            zidx[nz] = a
            nz += 1
    nw = w.size
    for k0 in range(0, nw, L):
        m = min(L, nw - k0)
        for q in range(L):  # a short last block repeats its last frequency
            x[q] = w[k0 + min(q, m - 1)]
            singular[q] = False
        for a in range(n):
            for d in range(wd):
                b = a - kl + d
                if d <= 2 * kl and 0 <= b < n:
                    for q in range(L):
                        Ar[a, d, q] = C[a, b] - x[q] * x[q] * M[a, b]
                        Ai[a, d, q] = x[q] * B[a, b]
                else:
                    for q in range(L):
                        Ar[a, d, q] = 0.0
                        Ai[a, d, q] = 0.0
            for c in range(min(n, a + kl + 1)):  # what the elimination reads of the unit forces' rows
                for q in range(L):
                    Fr[a, c, q] = 0.0
                    Fi[a, c, q] = 0.0
            for q in range(L):
                Fr[a, a, q] = 1.0
                zr[a, q] = c0[a] - x[q] * x[q] * m0[a]
                zi[a, q] = x[q] * b0[a]
                Fr[a, n, q] = zr[a, q]
                Fi[a, n, q] = zi[a, q]
            for t in range(T):
                for q in range(L):
                    Fr[a, n + 1 + t, q] = -(rc[t, a] - x[q] * x[q] * rm[t, a])
                    Fi[a, n + 1 + t, q] = -x[q] * rb[t, a]
        for j in range(n):
            last = min(n - 1, j + kl)
            hi = min(n - 1, j + ub)
            # row j of the eliminated unit forces is zero beyond column j + kl (exchanges stay in the band)
            fc = min(n, j + kl + 1)
            for q in range(L):
                p = j
                big = abs(Ar[j, kl, q]) + abs(Ai[j, kl, q])  # the pivot of largest |Re| + |Im|, as zgesv
                for i in range(j + 1, last + 1):
                    v = abs(Ar[i, j - i + kl, q]) + abs(Ai[i, j - i + kl, q])
                    if v > big:
                        big, p = v, i
                if not big > 0.0:  # zero (or NaN) pivot: singular in doubles, redone by the caller
                    singular[q] = True
                    continue
                if p != j:
                    for b in range(j, hi + 1):
                        dj, dp = b - j + kl, b - p + kl
                        Ar[j, dj, q], Ar[p, dp, q] = Ar[p, dp, q], Ar[j, dj, q]
                        Ai[j, dj, q], Ai[p, dp, q] = Ai[p, dp, q], Ai[j, dj, q]
                    for c in range(nr):
                        if c >= fc and c < n:
                            continue
                        Fr[j, c, q], Fr[p, c, q] = Fr[p, c, q], Fr[j, c, q]
                        Fi[j, c, q], Fi[p, c, q] = Fi[p, c, q], Fi[j, c, q]
            _recip(Ar, Ai, j, kl, pr, pi, L)
            for i in range(j + 1, last + 1):
                e = j - i + kl
                if _mul(Ar, Ai, i, e, pr, pi, vr, vi, L):  # nothing to eliminate (a chain, mostly)
                    continue
                for b in range(j + 1, hi + 1):
                    _sub(Ar, Ai, i, b - i + kl, j, b - j + kl, vr, vi, L)
                for c in range(fc):
                    _sub(Fr, Fi, i, c, j, c, vr, vi, L)
                _sub(Fr, Fi, i, n, j, n, vr, vi, L)
                _sub(Fr, Fi, i, n + 1, j, n + 1, vr, vi, L)
                for c in range(n + 2, nr):  # a second trial motion
                    _sub(Fr, Fi, i, c, j, c, vr, vi, L)
        for i in range(n - 1, -1, -1):
            for j in range(i + 1, min(n, i + ub + 1)):
                d = j - i + kl
                zero = True
                for q in range(L):
                    vr[q], vi[q] = Ar[i, d, q], Ai[i, d, q]
                    zero = zero and vr[q] == 0.0 and vi[q] == 0.0
                if zero:  # fill-in that did not happen
                    continue
                for c in range(i + 1):  # K^-1 is symmetric: its lower triangle only (closed under this step)
                    _sub(Fr, Fi, i, c, j, c, vr, vi, L)
                _sub(Fr, Fi, i, n, j, n, vr, vi, L)
                _sub(Fr, Fi, i, n + 1, j, n + 1, vr, vi, L)
                for c in range(n + 2, nr):  # a second trial motion
                    _sub(Fr, Fi, i, c, j, c, vr, vi, L)
            _recip(Ar, Ai, i, kl, pr, pi, L)
            for c in range(i + 1):
                _scale(Fr, Fi, i, c, pr, pi, L)
            _scale(Fr, Fi, i, n, pr, pi, L)
            _scale(Fr, Fi, i, n + 1, pr, pi, L)
            for c in range(n + 2, nr):
                _scale(Fr, Fi, i, c, pr, pi, L)
        for c in range(n):
            for q in range(L):
                Sr[c, q] = 0.0
                Si[c, q] = 0.0
        for a in range(n):  # the lower triangle, each entry twice (reciprocity makes them equal)
            for c in range(a + 1):
                r1 = perm[c] * n1 + perm[a]
                r2 = perm[a] * n1 + perm[c]
                for q in range(m):
                    v = complex(Fr[a, c, q], Fi[a, c, q])
                    out[r1, k0 + q] = v
                    out[r2, k0 + q] = v
                _abs(Fr, Fi, a, c, Sr, Si, c, L)
                if c != a:
                    _abs(Fr, Fi, a, c, Sr, Si, a, L)
        for q in range(m):
            # kappa_1 within a factor 2: the numpy route's estimate (|Re| and |Im| column sums of K^-1)
            kinv = 0.0
            for c in range(n):
                kinv = max(kinv, Sr[c, q], Si[c, q])
            kappa = (norms[0] + x[q] * x[q] * norms[1] + x[q] * norms[2]) * kinv
            flag[k0 + q] = singular[q] or not kappa <= kappa_max
        for c in range(n):
            j = perm[c] * n1
            for q in range(m):
                fr = 0.0
                fi = 0.0
                for t in range(nz):
                    a = zidx[t]
                    e, g = (a, c) if a >= c else (c, a)
                    fr += zr[a, q] * Fr[e, g, q] - zi[a, q] * Fi[e, g, q]
                    fi += zr[a, q] * Fi[e, g, q] + zi[a, q] * Fr[e, g, q]
                out[j + n, k0 + q] = complex(fr, fi)
        j = n * n1
        for a in range(n):
            r = perm[a]
            for q in range(m):
                s = -1.0 / (x[q] * x[q])  # per unit base acceleration
                motion[r, k0 + q] = complex(Fr[a, n, q], Fi[a, n, q])
                out[j + r, k0 + q] = complex(Fr[a, n, q] * s, Fi[a, n, q] * s)
        for q in range(m):
            s = -1.0 / (x[q] * x[q])
            best = np.inf
            for t in range(T):
                c = n + 1 + t
                fr = -(r0[t, 0] - x[q] * x[q] * r0[t, 2])
                fi = -x[q] * r0[t, 1]
                for p in range(nz):
                    a = zidx[p]
                    fr += zr[a, q] * Fr[a, c, q] - zi[a, q] * Fi[a, c, q]
                    fi += zr[a, q] * Fi[a, c, q] + zi[a, q] * Fr[a, c, q]
                if T > 1:  # the split whose terms are smaller (the bound on its rounding error)
                    size = abs(r0[t, 0] - x[q] * x[q] * r0[t, 2]) + abs(x[q] * r0[t, 1])
                    for p in range(nz):
                        a = zidx[p]
                        size += (abs(zr[a, q] * Fr[a, c, q] - zi[a, q] * Fi[a, c, q])
                                 + abs(zr[a, q] * Fi[a, c, q] + zi[a, q] * Fr[a, c, q]))
                    if t > 0 and not size < best:
                        continue
                    best = size
                out[j + n, k0 + q] = complex(fr * s, fi * s)


@njit(cache=CACHE, nogil=True, error_model="numpy", inline="always")
def _sub(Xr, Xi, i, ci, j, cj, vr, vi, L):
    """X[i, ci] -= v X[j, cj] on the lanes."""
    for q in range(L):
        a, b = Xr[j, cj, q], Xi[j, cj, q]
        Xr[i, ci, q] -= vr[q] * a - vi[q] * b
        Xi[i, ci, q] -= vr[q] * b + vi[q] * a


@njit(cache=CACHE, nogil=True, error_model="numpy", inline="always")
def _scale(Xr, Xi, i, c, vr, vi, L):
    """X[i, c] *= v on the lanes."""
    for q in range(L):
        a, b = Xr[i, c, q], Xi[i, c, q]
        Xr[i, c, q] = a * vr[q] - b * vi[q]
        Xi[i, c, q] = a * vi[q] + b * vr[q]


@njit(cache=CACHE, nogil=True, error_model="numpy", inline="always")
def _mul(Xr, Xi, i, d, pr, pi, vr, vi, L):
    """v = X[i, d] p on the lanes; whether v is zero on every lane."""
    zero = True
    for q in range(L):
        a, b = Xr[i, d, q], Xi[i, d, q]
        vr[q] = a * pr[q] - b * pi[q]
        vi[q] = a * pi[q] + b * pr[q]
    for q in range(L):
        zero = zero and vr[q] == 0.0 and vi[q] == 0.0
    return zero


@njit(cache=CACHE, nogil=True, error_model="numpy", inline="always")
def _abs(Xr, Xi, i, c, Sr, Si, t, L):
    """S[t] += |Re X[i, c]|, |Im X[i, c]| on the lanes."""
    for q in range(L):
        Sr[t, q] += abs(Xr[i, c, q])
        Si[t, q] += abs(Xi[i, c, q])


@njit(cache=CACHE, nogil=True, error_model="numpy", inline="always")
def _recip(Xr, Xi, i, d, pr, pi, L):
    """p = 1 / X[i, d] on the lanes, scaled by s = |Re| + |Im| first (no overflow in the sum of squares, as
    Smith's rule): conj(z / s) / (s |z / s|^2). A zero lane (a singular, flagged frequency) gives inf or NaN."""
    for q in range(L):
        x, y = Xr[i, d, q], Xi[i, d, q]
        s = abs(x) + abs(y)
        x, y = x / s, y / s
        r = 1.0 / (s * (x * x + y * y))
        pr[q], pi[q] = x * r, -y * r


@njit(cache=CACHE, nogil=True, error_model="numpy", inline="always")
def _recip1(x, y):
    """1 / (x + i y) by Smith's rule (numpy's complex division): no overflow in x^2 + y^2."""
    if abs(x) >= abs(y):
        r = y / x
        q = 1.0 / (x + y * r)
        return q, -r * q
    r = x / y
    q = 1.0 / (x * r + y)
    return r * q, -q
