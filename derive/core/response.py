"""Frequency responses (the paper's amplitude-frequency characteristics), vectorised over frequency.

Load channels: a unit force on each mass (receptance in m/N) and a unit base acceleration (m per m/s^2).
Transmitted force is the force the mount puts on the base; transmissibility is |F_T / F| for a force channel
and the motion transmissibility |X_i / X_0| for the base channel.

Two routes, chosen by size, the same results:

* **polynomials** (N <= ``POLY_MAX_N``): every response is a ratio of exact polynomials whose common factor
  is cancelled exactly (FLINT gcd) before anything is rounded: a resonance of a part of the network that an
  output does not see is not in that output's denominator, so it costs no accuracy, and an output that truly
  goes to infinity is ``inf``, never ``nan``. Per block of frequencies one real matrix product gives the real
  and imaginary parts of every numerator and distinct denominator; the block is small enough that BLAS runs
  it on one thread (two threads collapse when the other core is busy). Where a denominator's value is small
  against the sum of its terms' moduli (near a lightly damped resonance, where the float sums cancel) the
  responses at that frequency are evaluated in double-double arithmetic from double-double coefficients,
  and nearer still exactly at the given float frequency (FLINT rationals, rounded once): finite there,
  ``inf`` only at an exact pole.
* **solves** (larger N): one batched complex LU solve ``K(i w) X = F`` per frequency (numpy), backward
  stable (relative error about u kappa(K)). Where K(i w) is singular in doubles or kappa_1 > 1e8 the
  frequency is solved exactly over QQ(i) at that float frequency; only at an exact pole do the exact
  polynomials decide which outputs are infinite.

**Large batches** (the lazy boundary): from ``COMPILED_MIN`` frequencies, or for the solves from
``COMPILED_WORK`` frequencies times N^3 (where numpy's LU alone takes about a second), both routes run as
compiled loops (:mod:`derive.core.kernels_response`, numba, imported there and only there: its import and
the cached loops' load cost about 0.8 s, which a report's grid of 801 frequencies would never earn back).
The polynomial loop evaluates the same table by Horner's rule, block by block, without complex temporaries;
the solve loop is Gaussian elimination with partial pivoting inside the band of K(i w) in a reverse
Cuthill-McKee ordering of the network's graph (O(N^2 b) per frequency for bandwidth b: a chain has b = 1);
even a dense network is faster so than by LAPACK (measured: 22 coordinates all coupled, 0.06 s against
numpy's batched inverse alone 0.11 s for 5000 frequencies), since K^-1 is symmetric and computed by halves.
Each loop flags what it cannot decide (a cancelling denominator; a zero pivot or kappa_1 > 1e8) and those
frequencies go through the safeguards above, so the results are those of the numpy routes to rounding.

The transmitted force of the base channel is never the difference z0 . X - z00 of near-equal terms: the
base motion is split into an exact trial motion ``v`` (the motion of the network as a lever system that
moves with the base without deforming any element, when there is one; else the static and the
high-frequency motion, per frequency the one whose split has the smaller terms) and the relative motion
``U`` solved for directly, so that it is accurate from 1e-6 to 1e6 rad/s (see :func:`_relative`).
"""
from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from functools import lru_cache

import flint
import numpy as np
import sympy as sp

from .curves import Channel, FrequencyResponse
from .derivation import Characteristic, Network
from .exact import fmpq

__all__ = ["Channel", "FrequencyResponse", "frequency_response", "polynomial_table", "POLY_MAX_N",
           "COMPILED_MIN", "COMPILED_WORK"]

POLY_MAX_N = 4
# The compiled loops from this many frequencies (any N), or for the solves from frequencies * N^3 this large
# (numpy's batched LU then takes about a second): below, numba's import (~0.8 s) would not pay for itself.
COMPILED_MIN = 100_000
COMPILED_WORK = 1e8
_GEMM_SINGLE_THREAD = 262144  # OpenBLAS runs a GEMM with m n k at most this on the calling thread
# A denominator evaluated in floats loses about deg * u * (sum |c_k| w^k) / |p(i w)|: beyond this ratio
# (2e-13 relative at degree 8) the frequency is evaluated in double-double arithmetic (coefficients too),
# beyond _COND_DD even so (within ~1e-15 of an undamped pole) exactly.
_COND_DD = 256.0
_COND_EXACT = 1e15
# Where kappa_1(K(i w)) exceeds this (within about 1e-8 of an undamped resonance) the LU solution, good to
# u kappa, is replaced by the exact one at that float frequency.
_KAPPA_EXACT = 1e8


@dataclass(frozen=True)
class _Table:
    """Float coefficients (lowest first) of every response's reduced numerator, and its denominator's index."""

    chans: tuple[Channel, ...]
    num: np.ndarray  # (rows, deg): rows are channel-major, N coordinates then the base force
    den: np.ndarray  # (distinct denominators, deg)
    den_of: np.ndarray  # (rows,) index into den
    num_lo: np.ndarray  # the rounding errors of ``num``: num + num_lo is the exact coefficient to u^2
    den_lo: np.ndarray
    num_parts: tuple  # per row: the exact (E, O) with p(i w) = E(-w^2) + i w O(-w^2)
    den_parts: tuple  # the same per distinct denominator


def _fq(x) -> "object":
    return flint.fmpq(int(x.p), int(x.q))


def _exact_rows(char: Characteristic, net: Network) -> list[tuple]:
    """Every response as an exact rational polynomial over Q: (numerator, denominator = Q), as fmpq_poly."""
    n = net.n
    P = lambda cs: flint.fmpq_poly([_fq(sp.Rational(c)) for c in cs])  # noqa: E731
    Q = P(char.delta)
    adj = [[P(char.adj[i][j]) for j in range(n)] for i in range(n)]
    m0 = net.base_inertance
    z0 = [flint.fmpq_poly([_fq(net.c0[i]), _fq(net.b0[i]), _fq(m0[i])]) for i in range(n)]
    c00, b00, m00 = net.base_stiffness
    z00 = flint.fmpq_poly([_fq(c00), _fq(b00), _fq(m00)])
    minv = [1 / _fq(net.load_scale(j)) for j in range(n)]
    rows = []
    for j in range(n):  # unit force on mass j: X_i = adj_ij / m_j / Q
        x = [adj[i][j] * minv[j] for i in range(n)]
        rows += x + [sum((z0[i] * x[i] for i in range(n)), flint.fmpq_poly([]))]
    # unit base displacement: X_i = sum_j adj_ij z0_j / m_j / Q, transmitted = sum z0_i X_i - sum z0_i
    x = [sum((adj[i][j] * z0[j] * minv[j] for j in range(n)), flint.fmpq_poly([])) for i in range(n)]
    rows += x + [sum((z0[i] * x[i] for i in range(n)), flint.fmpq_poly([])) - z00 * Q]
    return [_cancel(r, Q) for r in rows]


def _cancel(num, den) -> tuple:
    """num/den in lowest terms, the denominator monic."""
    if num.is_zero():
        return num, den.__class__([1])
    g = num.gcd(den)
    num, den = num / g if g.degree() > 0 else num, den / g if g.degree() > 0 else den
    lead = den.coeffs()[-1]
    return num / lead, den / lead


def _channels(names: tuple[str, ...]) -> tuple[Channel, ...]:
    """A unit force on each mass, then a unit base acceleration."""
    return tuple([Channel("force", nm) for nm in names] + [Channel("base_acceleration", None)])


def polynomial_table(char: Characteristic, net: Network, names: tuple[str, ...]) -> _Table:
    """The exact, cancelled response polynomials of a network, rounded to floats once."""
    chans = _channels(names)
    rows = _exact_rows(char, net)
    dens: dict[tuple, int] = {}
    den_of = []
    for _, d in rows:
        den_of.append(dens.setdefault(tuple(d.coeffs()), len(dens)))
    deg = max(max(len(r.coeffs()) for r, _ in rows), max(len(d) for d in dens))
    num, num_lo = np.zeros((len(rows), deg)), np.zeros((len(rows), deg))
    for a, (r, _) in enumerate(rows):
        cs = r.coeffs()
        num[a, : len(cs)], num_lo[a, : len(cs)] = zip(*map(_hi_lo, cs)) if cs else ((), ())
    den, den_lo = np.zeros((len(dens), deg)), np.zeros((len(dens), deg))
    den_parts = [None] * len(dens)
    for d, k in dens.items():
        den[k, : len(d)], den_lo[k, : len(d)] = zip(*map(_hi_lo, d))
        den_parts[k] = _split(list(d))
    return _Table(chans, num, den, np.array(den_of), num_lo, den_lo, tuple(_split(r.coeffs()) for r, _ in rows),
                  tuple(den_parts))


def _hi_lo(c: flint.fmpq) -> tuple[float, float]:
    """c = hi + lo to about u^2 relative (hi the rounded value)."""
    hi = _float(c)
    if not np.isfinite(hi):
        return hi, 0.0
    return hi, _float(c - flint.fmpq(*hi.as_integer_ratio()))


def _two_sum(a, b):
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


def _two_prod(a, b):
    """a b = p + e exactly (Dekker's splitting: numpy has no fused multiply-add)."""
    p = a * b
    ca, cb = 134217729.0 * a, 134217729.0 * b
    ah, bh = ca - (ca - a), cb - (cb - b)
    al, bl = a - ah, b - bh
    return p, ((ah * bh - p) + ah * bl + al * bh) + al * bl


def _dd_values(hi: np.ndarray, lo: np.ndarray, w: np.ndarray) -> np.ndarray:
    """p(i w) for every row of coefficients hi + lo (lowest first), in double-double arithmetic, rounded once
    per part: Horner in t = -w^2 on the even and the odd coefficients, p(i w) = E(t) + i w O(t)."""
    th, tl = _two_prod(w, w)
    th, tl = -th, -tl
    parts = []
    for k0 in (0, 1):
        ch, cl = hi[:, k0::2], lo[:, k0::2]
        ah = np.repeat(ch[:, -1:], w.size, axis=1) if ch.shape[1] else np.zeros((hi.shape[0], w.size))
        al = np.repeat(cl[:, -1:], w.size, axis=1) if ch.shape[1] else np.zeros_like(ah)
        for j in range(ch.shape[1] - 2, -1, -1):
            p, e = _two_prod(ah, th)  # (ah + al)(th + tl) + c_j
            e = e + (ah * tl + al * th)
            s, f = _two_sum(p, ch[:, j: j + 1])
            f = f + e + cl[:, j: j + 1]
            ah, al = _two_sum(s, f)
        parts.append((ah, al))
    (eh, el), (oh, ol) = parts
    p, e = _two_prod(oh, w[None, :])
    return (eh + el) + 1j * (p + (e + ol * w[None, :]))


def _split(cs: list) -> tuple:
    """(E, O), exact, with p(l) = E(l^2) + l O(l^2): then p(i w) = E(-w^2) + i w O(-w^2)."""
    return flint.fmpq_poly(cs[0::2]), flint.fmpq_poly(cs[1::2])


def _float(x: flint.fmpq) -> float:
    """A rational rounded once (Python's int division rounds correctly); beyond the double range, +-inf."""
    try:
        return int(x.p) / int(x.q)
    except OverflowError:
        return float("inf") if x > 0 else float("-inf")


def _exact_values(num_parts, den_parts, den_of, w: float) -> np.ndarray:
    """Every response num/den at i w exactly (w the given float, a rational), rounded once; inf at a pole."""
    W = flint.fmpq(*Fraction(w).as_integer_ratio())
    t = -W * W
    dens = [(E(t), W * O(t)) for E, O in den_parts]
    out = np.empty(len(num_parts), dtype=complex)
    for r, (E, O) in enumerate(num_parts):
        a, b = E(t), W * O(t)
        c, d = dens[den_of[r]]
        q = c * c + d * d
        if q == 0:  # an exact pole (the reduced numerator is not zero there)
            out[r] = np.inf
        else:
            out[r] = complex(_float((a * c + b * d) / q), _float((b * c - a * d) / q))
    return out


def _parts_matrix(coeffs: np.ndarray) -> np.ndarray:
    """Real matrix R with [Re p(i w); Im p(i w)] = R @ [1, w, w^2, ...] for every polynomial row of ``coeffs``.

    i^k cycles 1, i, -1, -i: even powers go to the real part with sign (-1)^(k/2), odd ones to the imaginary.
    """
    k = np.arange(coeffs.shape[1])
    sign = np.where((k // 2) % 2 == 0, 1.0, -1.0)
    re = np.where(k % 2 == 0, coeffs * sign, 0.0)
    im = np.where(k % 2 == 1, coeffs * sign, 0.0)
    return np.vstack([re, im])


def _finish(blk: np.ndarray, w: np.ndarray, n: int, motion: np.ndarray) -> None:
    """The base channel of a block: keep X_i / X_0 (per unit displacement), then rescale to unit acceleration."""
    base = slice(n * (n + 1), (n + 1) * (n + 1))
    motion[:] = blk[base.start: base.start + n]
    scale = -1.0 / (w * w)  # x0 = -a / w^2; real and imaginary parts apart, so that inf * 0 makes no nan
    part = blk[base]
    np.multiply(part.real, scale, out=part.real)
    np.multiply(part.imag, scale, out=part.imag)


def _by_polynomials(tab: _Table, w_all: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(rows, frequencies) complex responses from the table, and the motion transmissibility (n, frequencies)."""
    rows, deg = tab.num.shape
    # reciprocity: receptance (i, j) and (j, i) are one polynomial; evaluate each distinct row once
    keyed = np.hstack([tab.num, tab.den_of[:, None].astype(float)])  # same numerator over another denominator
    _, first, where = np.unique(keyed, axis=0, return_index=True, return_inverse=True)
    where = where.reshape(-1)
    uniq, den_of = tab.num[first], tab.den_of[first]
    nu, nd = uniq.shape[0], tab.den.shape[0]
    R = _parts_matrix(np.vstack([uniq, tab.den]))
    Rabs = np.abs(tab.den)  # sum |c_k| w^k: the scale of each denominator's terms
    uniq_parts = [tab.num_parts[k] for k in first]
    uniq_lo = tab.num_lo[first]
    tot = nu + nd
    chunk = max(1 << 8, min(1 << 13, _GEMM_SINGLE_THREAD // (R.shape[0] * deg)))
    out = np.empty((rows, w_all.size), dtype=complex)
    motion = np.empty((n, w_all.size), dtype=complex)
    V = np.empty((deg, min(chunk, w_all.size)))
    U = np.empty((nu, min(chunk, w_all.size)), dtype=complex)
    with np.errstate(divide="ignore", invalid="ignore"):
        for lo in range(0, w_all.size, chunk):
            w = w_all[lo: lo + chunk]
            m = w.size
            Vb = V[:, :m]
            Vb[0] = 1.0
            for k in range(1, deg):
                np.multiply(Vb[k - 1], w, out=Vb[k])
            P = R @ Vb  # real parts of all polynomials, then imaginary parts
            u = U[:, :m]
            u.real = P[:nu]
            u.imag = P[tot: tot + nu]
            d = P[nu:tot] + 1j * P[tot + nu:]
            if nd == 1:
                u *= 1.0 / d[0]
            else:
                u *= (1.0 / d)[den_of]
            scale = Rabs @ Vb
            ill = np.flatnonzero(np.any(scale > _COND_DD * np.abs(d), axis=0))
            if ill.size:  # near a pole the float sums cancel: double-double, and exact nearer still
                wi = w[ill]
                dd = _dd_values(tab.den, tab.den_lo, wi)
                u[:, ill] = _dd_values(uniq, uniq_lo, wi) / dd[den_of]
                for k in ill[np.any(scale[:, ill] > _COND_EXACT * np.abs(dd), axis=0)]:
                    u[:, k] = _exact_values(uniq_parts, tab.den_parts, den_of, float(w[k]))
            blk = out[:, lo: lo + m]
            for r, k in enumerate(where):  # row by row: a gather into a strided block is slow
                blk[r] = u[k]
            _finish(blk, w, n, motion[:, lo: lo + m])
    return out, motion


@dataclass(frozen=True)
class _Relative:
    """The base channel's splits X = v + U (see :func:`_relative`): float coefficients of the exact parts, one
    row per trial motion v (one where the network has a rigid lever motion, else the static and the
    high-frequency one)."""

    v: tuple  # the exact trial motions (a tuple of fmpq per coordinate, each)
    r: np.ndarray  # (T, 3, n): K(l) v - z0(l) = r[t, 0] + l r[t, 1] + l^2 r[t, 2]
    r0: np.ndarray  # (T, 3): z00(l) - z0(l) . v


def _qmat(m) -> flint.fmpq_mat:
    return flint.fmpq_mat([[fmpq(m[i, j]) for j in range(m.shape[1])] for i in range(m.shape[0])])


@lru_cache(maxsize=16)
def _relative(net: Network) -> _Relative:
    """Exact trial motions v of the coordinates for a unit base displacement, and the residuals each leaves.

    With y = [1, X] and K_aug y = [S, 0] (S the base's dynamic stiffness, the transmitted force is -S), any
    v gives X = v + U with K U = -(K v - z0) and S = (z00 - z0 . v) - z0 . U, both residuals exact polynomials.
    Summed in floats, S is off by about u (|z00 - z0 . v| + sum |z0_i| |U_i|), and each term z0_i U_i is the
    forces of the base elements at coordinate i less those the trial motion alone puts in them: the split
    costs no accuracy where v deforms the base elements no more than the true motion does.
    v is the network moving with the base as a rigid lever system (no element deformed: C v = c0, B v = b0
    and the inerters' M v = m0, from (C + B + M_inerters) v = c0 + b0 + m0 over QQ), when there is one: then
    z00 - z0 . v = 0, K v - z0 = l^2 (masses) v, U is O(w^2) and the force per unit base acceleration has no
    1/w^2 cancellation, at any frequency. Otherwise (levers that do not agree) there are two: the motion at
    the real l = eps = 2^-64, K(eps) v = z0(eps), the static motion within eps (also where C alone is
    singular: a mass on dampers only), and the motion at l = 1 / eps, the high-frequency one (a node held by
    an inerter moves as the inerter's lever, not the spring's: the static v deforms the inerter and leaves a
    residual l^2 m that z0 . U cancels, 1e-10 of S lost at 1e6 rad/s); per frequency the split whose terms
    are smaller gives S (:func:`_base_force`).
    """
    n = net.n
    M, B, C = (_qmat(x) for x in (net.M, net.B, net.C))
    col = lambda xs: flint.fmpq_mat([[fmpq(x)] for x in xs])  # noqa: E731
    c0, b0, m0 = col(net.c0), col(net.b0), col(net.base_inertance)
    Mi = M - flint.fmpq_mat([[fmpq(net.mass(i)) if i == j else 0 for j in range(n)] for i in range(n)])
    v = None
    try:
        v = (C + B + Mi).solve(c0 + b0 + m0)
        if not (C * v == c0 and B * v == b0 and Mi * v == m0):
            v = None
    except ZeroDivisionError:
        pass
    if v is not None:
        trials = [v]
    else:  # the motions at l = eps and 1 / eps, exact (K(l) is positive definite for a real l > 0)
        trials = []
        for lam in (flint.fmpq(1, 2**64), flint.fmpq(2**64)):
            try:
                trials.append((C + B * lam + M * (lam * lam)).solve(c0 + b0 * lam + m0 * (lam * lam)))
            except ZeroDivisionError:
                trials.append(flint.fmpq_mat(n, 1))
    c00, b00, m00 = (fmpq(x) for x in net.base_stiffness)
    rs, r0s = [], []
    for v in trials:
        dot = lambda a: sum((a[i, 0] * v[i, 0] for i in range(n)), flint.fmpq(0))  # noqa: E731
        r = [C * v - c0, B * v - b0, M * v - m0]
        rs.append([[_float(x[i, 0]) for i in range(n)] for x in r])
        r0s.append([_float(x) for x in (c00 - dot(c0), b00 - dot(b0), m00 - dot(m0))])
    return _Relative(tuple(tuple(v[i, 0] for i in range(n)) for v in trials), np.array(rs).reshape(-1, 3, n),
                     np.array(r0s))


def _base_force(z0: np.ndarray, U: np.ndarray, r0: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The base channel's transmitted force per unit base displacement, z0 . U - r0(i w), at the frequencies
    ``w`` (m,) from z0 (m, n) and the relative motions U (m, n, T) of the T trial motions of :func:`_relative`
    (residuals r0 (T, 3)): per frequency by the split whose terms are smaller (the bound on its rounding
    error, |r0(i w)| + sum |z0_i U_i|, in |Re| + |Im|)."""
    f = [np.einsum("mi,mi->m", z0, U[:, :, t]) - (r0[t, 0] + 1j * w * r0[t, 1] - w**2 * r0[t, 2])
         for t in range(U.shape[2])]
    if len(f) == 1:
        return f[0]
    size = [np.abs((z0 * U[:, :, t]).view(float)).sum(axis=1) + np.abs(r0[t, 0] - w**2 * r0[t, 2])
            + np.abs(w * r0[t, 1]) for t in range(U.shape[2])]
    return np.choose(np.argmin(size, axis=0), f)


def _exact_solve(net: Network, w: float) -> tuple[np.ndarray, np.ndarray] | None:
    """Every response at one frequency exactly over QQ(i) (w the given float), rounded once: the (n + 1, n + 1)
    block of :func:`_by_solves` and the motion; None where K(i w) is exactly singular (a pole)."""
    n = net.n
    W = flint.fmpq(*Fraction(w).as_integer_ratio())
    A = flint.fmpq_mat(2 * n, 2 * n)
    for i in range(n):
        for j in range(n):
            re = fmpq(net.C[i, j]) - W * W * fmpq(net.M[i, j])
            im = W * fmpq(net.B[i, j])
            A[i, j] = A[n + i, n + j] = re
            A[i, n + j], A[n + i, j] = -im, im
    z0 = [(fmpq(net.c0[i]) - W * W * fmpq(net.base_inertance[i]), W * fmpq(net.b0[i])) for i in range(n)]
    rhs = flint.fmpq_mat(2 * n, n + 1)
    for i in range(n):
        rhs[i, i] = 1
        rhs[i, n], rhs[n + i, n] = z0[i]
    try:
        X = A.solve(rhs)
    except ZeroDivisionError:
        return None
    c00, b00, m00 = (fmpq(x) for x in net.base_stiffness)
    s = -1 / (W * W)  # per unit base acceleration
    out = np.empty((n + 1, n + 1), dtype=complex)
    cx = lambda a, b: complex(_float(a), _float(b))  # noqa: E731
    for j in range(n + 1):
        fr = sum((z0[i][0] * X[i, j] - z0[i][1] * X[n + i, j] for i in range(n)), flint.fmpq(0))
        fi = sum((z0[i][0] * X[n + i, j] + z0[i][1] * X[i, j] for i in range(n)), flint.fmpq(0))
        k = s if j == n else flint.fmpq(1)
        if j == n:
            fr, fi = fr - (c00 - W * W * m00), fi - W * b00
        out[j, :n] = [cx(k * X[i, j], k * X[n + i, j]) for i in range(n)]
        out[j, n] = cx(k * fr, k * fi)
    return out, np.array([cx(X[i, n], X[n + i, n]) for i in range(n)])


def _by_solves(net: Network, w_all: np.ndarray, exact) -> tuple[np.ndarray, np.ndarray]:
    """(rows, frequencies) complex responses by batched LU solves, and the motion transmissibility.

    The base channel is solved with the same factorisation for the absolute motion, K X = z0 (accurate where
    the masses stand still, X -> 0), and for the motion U relative to each trial motion of :func:`_relative`,
    whose transmitted force (z0 . U - the exact residual, :func:`_base_force`) is no difference of near-equal
    terms.
    ``exact(w)`` gives the responses at exact poles (the reduced polynomials decide which outputs are infinite).
    """
    n = net.n
    M, B, C = (np.array(x.tolist(), dtype=float) for x in (net.M, net.B, net.C))
    c0 = np.array([float(x) for x in net.c0])
    b0 = np.array([float(x) for x in net.b0])
    m0 = np.array([float(x) for x in net.base_inertance])
    rel = _relative(net)
    T = len(rel.v)
    nC, nM, nB = (np.abs(x).sum(axis=0).max() for x in (C, M, B))
    out = np.empty((n + 1, n + 1, w_all.size), dtype=complex)
    motion = np.empty((n, w_all.size), dtype=complex)
    step = 4096
    eye = np.eye(n)
    redo = []  # frequencies singular or nearly so in doubles
    for lo in range(0, w_all.size, step):
        w = w_all[lo: lo + step]
        K = np.empty((w.size, n, n), dtype=complex)  # real and imaginary parts in place: no complex temporaries
        np.subtract(C[None], (w**2)[:, None, None] * M[None], out=K.real)
        np.multiply(w[:, None, None], B[None], out=K.imag)
        z0 = c0[None] + 1j * w[:, None] * b0[None] - (w**2)[:, None] * m0[None]  # (m, n)
        F = np.empty((w.size, n, n + 1 + T), dtype=complex)
        F[:, :, :n] = eye
        F[:, :, n] = z0
        for t, (rc, rb, rm) in enumerate(rel.r):  # K U = z0 - K v: for a plain network (v = 1) w^2 M 1
            F[:, :, n + 1 + t] = -(rc[None] + 1j * w[:, None] * rb[None] - (w**2)[:, None] * rm[None])
        try:
            X = np.linalg.solve(K, F)
        except np.linalg.LinAlgError:
            X = np.empty_like(F)
            for k in range(w.size):
                try:
                    X[k] = np.linalg.solve(K[k], F[k])
                except np.linalg.LinAlgError:  # singular in doubles: marked, solved exactly below
                    X[k] = np.inf
        with np.errstate(invalid="ignore", over="ignore"):  # rows marked inf: solved exactly below
            # kappa_1 = |K|_1 |K^-1|_1 (the inverse: the unit-force columns; inf where singular), bounded above by
            # |C|_1 + w^2 |M|_1 + w |B|_1 and, within a factor 2, by |Re| + |Im| (no square roots)
            kappa = (nC + w * w * nM + w * nB) * np.abs(X[:, :, :n].view(float)).sum(axis=1).max(axis=1)
            redo.extend(lo + np.flatnonzero(~(kappa <= _KAPPA_EXACT)))
            ft = np.einsum("mi,mij->mj", z0, X[:, :, : n + 1])
            ft[:, n] = _base_force(z0, X[:, :, n + 1:], rel.r0, w)
            motion[:, lo: lo + w.size] = X[:, :, n].T
            scale = (-1.0 / (w * w))[:, None]  # per unit base acceleration
            out[:, :n, lo: lo + w.size] = np.transpose(X[:, :, : n + 1], (2, 1, 0))
            out[n, :n, lo: lo + w.size] *= scale.T
            out[:, n, lo: lo + w.size] = ft.T
            out[n, n, lo: lo + w.size] *= scale[:, 0]
    _redo(net, w_all, redo, out, motion, exact)
    return out.reshape((n + 1) * (n + 1), w_all.size), motion


def _redo(net: Network, w_all: np.ndarray, redo, out: np.ndarray, motion: np.ndarray, exact) -> None:
    """The frequencies ``redo`` of a solve route, singular or nearly so in doubles: exact at that float
    frequency, and at an exact pole from ``exact(w)`` (the reduced polynomials decide what is infinite)."""
    n = net.n
    poles = []
    for k in redo:  # the exact solution at this float frequency
        got = _exact_solve(net, float(w_all[k]))
        if got is None:
            poles.append(k)
        else:
            out[:, :, k], motion[:, k] = got
    if poles:
        o, mo = exact(w_all[poles])
        out[:, :, poles] = o.reshape(n + 1, n + 1, -1)
        motion[:, poles] = mo


def _matrices(net: Network) -> tuple[np.ndarray, ...]:
    """M, B, C, c0, b0, m0 in floats."""
    M, B, C = (np.array(x.tolist(), dtype=float) for x in (net.M, net.B, net.C))
    return (M, B, C) + tuple(np.array([float(x) for x in v]) for v in (net.c0, net.b0, net.base_inertance))


def _bandwidth(pattern: np.ndarray, order: np.ndarray) -> int:
    i, j = np.nonzero(pattern[np.ix_(order, order)])
    return int(np.abs(i - j).max()) if i.size else 0


def _rcm(pattern: np.ndarray) -> np.ndarray:
    """A reverse Cuthill-McKee ordering of the symmetric pattern's graph: breadth first from a node of least
    degree in each component, neighbours by increasing degree, then reversed."""
    n = pattern.shape[0]
    adj = [np.flatnonzero(pattern[i] & (np.arange(n) != i)) for i in range(n)]
    deg = np.array([a.size for a in adj])
    seen = np.zeros(n, dtype=bool)
    order: list[int] = []
    for start in np.argsort(deg, kind="stable"):
        if seen[start]:
            continue
        seen[start] = True
        queue = [int(start)]
        while queue:
            i = queue.pop(0)
            order.append(i)
            for j in sorted((int(j) for j in adj[i] if not seen[j]), key=lambda j: (deg[j], j)):
                seen[j] = True
                queue.append(j)
    return np.array(order[::-1])


@lru_cache(maxsize=16)
def _band(net: Network) -> tuple[np.ndarray, int]:
    """An ordering of the coordinates that makes K(i w) narrow-banded, and its bandwidth: the network's own
    order or a reverse Cuthill-McKee one, whichever is narrower. The compiled loop relies on K being
    symmetric (reciprocity: every element adds z g g^T): were it not, the bandwidth returned is N (numpy)."""
    M, B, C = _matrices(net)[:3]
    if not all(np.array_equal(x, x.T) for x in (M, B, C)):
        return np.arange(net.n), net.n
    pattern = (M != 0) | (B != 0) | (C != 0)
    pattern |= pattern.T
    own = np.arange(net.n)
    rcm = _rcm(pattern)
    kl, kr = _bandwidth(pattern, own), _bandwidth(pattern, rcm)
    return (own, kl) if kl <= kr else (rcm, kr)


def _compiled_solves(net: Network, w_all: np.ndarray, exact) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_by_solves` by the compiled banded LU (see :func:`derive.core.kernels_response.solves`)."""
    from . import kernels_response as kr  # the lazy boundary: numba only for large batches (module docstring)

    n = net.n
    M, B, C, c0, b0, m0 = _matrices(net)
    perm, kl = _band(net)
    rel = _relative(net)
    P = np.ix_(perm, perm)
    norms = np.array([np.abs(x).sum(axis=0).max() for x in (C, M, B)])
    out = np.empty(((n + 1) * (n + 1), w_all.size), dtype=complex)
    motion = np.empty((n, w_all.size), dtype=complex)
    flag = np.zeros(w_all.size, dtype=bool)
    rc, rb, rm = (np.ascontiguousarray(rel.r[:, k][:, perm]) for k in range(3))  # (T, n) each
    kr.solves(np.ascontiguousarray(C[P]), np.ascontiguousarray(M[P]), np.ascontiguousarray(B[P]), kl,
              perm.astype(np.int64), c0[perm], b0[perm], m0[perm], rc, rb, rm, rel.r0, norms, _KAPPA_EXACT,
              w_all, out, motion, flag, kr.lanes(n))
    _redo(net, w_all, np.flatnonzero(flag), out.reshape(n + 1, n + 1, -1), motion, exact)
    return out, motion


def _compiled_polynomials(tab: _Table, w_all: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_by_polynomials` by the compiled Horner loop; the frequencies it flags by the numpy route."""
    from . import kernels_response as kr  # the lazy boundary: numba only for large batches (module docstring)

    keyed = np.hstack([tab.num, tab.den_of[:, None].astype(float)])  # as in _by_polynomials
    _, first, where = np.unique(keyed, axis=0, return_index=True, return_inverse=True)
    uniq = tab.num[first]
    c = lambda x: np.ascontiguousarray(x)  # noqa: E731
    rows = tab.num.shape[0]
    out = np.empty((rows, w_all.size), dtype=complex)
    motion = np.empty((n, w_all.size), dtype=complex)
    ill = np.empty(w_all.size, dtype=bool)
    kr.polynomials(c(uniq[:, 0::2]), c(uniq[:, 1::2]), c(tab.den[:, 0::2]), c(tab.den[:, 1::2]), np.abs(tab.den),
                   tab.den_of[first].astype(np.int64), where.reshape(-1).astype(np.int64), n, _COND_DD, w_all,
                   out, motion, ill)
    k = np.flatnonzero(ill)
    if k.size:  # near a pole: the numpy route's double-double and exact evaluations
        out[:, k], motion[:, k] = _by_polynomials(tab, w_all[k], n)
    return out, motion


@lru_cache(maxsize=16)
def _cached_table(char: Characteristic, net: Network, names: tuple[str, ...]) -> _Table:
    return polynomial_table(char, net, names)


def frequency_response(char: Characteristic, net: Network, names: tuple[str, ...], omega: np.ndarray
                       ) -> FrequencyResponse:
    """Receptances, transmitted base force and motion transmissibility on the grid ``omega`` (rad/s)."""
    w_all = np.ascontiguousarray(omega, dtype=float)
    n = net.n
    chans = _channels(tuple(names))
    table = lambda: _cached_table(char, net, tuple(names))  # noqa: E731
    big = w_all.size >= COMPILED_MIN
    if n <= POLY_MAX_N:
        out, motion = (_compiled_polynomials if big else _by_polynomials)(table(), w_all, n)
    else:
        exact = lambda w: _by_polynomials(table(), w, n)  # noqa: E731
        if (big or w_all.size * n**3 >= COMPILED_WORK) and _band(net)[1] < n:  # (n: not symmetric)
            out, motion = _compiled_solves(net, w_all, exact)
        else:
            out, motion = _by_solves(net, w_all, exact)
    out = out.reshape(n + 1, n + 1, w_all.size)
    return FrequencyResponse(w_all, tuple(names), chans, out[:, :n], out[:, n], motion)
