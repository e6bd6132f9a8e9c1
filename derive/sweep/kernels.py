"""The sweep's per-design loops, compiled by numba: the roots of Q and the transmissibility peak.

These are the two metrics numpy cannot batch well: LAPACK's eigenvalues of a companion matrix cost about
1.6 us per small matrix (mostly its own set-up), and the peak search runs over a frequency grid per design.
Here each design is one pass of plain floating-point arithmetic over its own coefficients (IEEE semantics:
a division by zero is inf or NaN, as in numpy, never an exception). The functions are
generic in the degree and compiled once per machine (numba's cache beside this file, or NUMBA_CACHE_DIR).

* :func:`roots` -- every root of every design's polynomial by the Aberth-Ehrlich iteration started on the
  Newton polygon of the coefficients' magnitudes (Bini 1996), which places one start near each root even when
  the roots are many orders of magnitude apart (the paper's are 0.076 ... 3.1e5 1/s). A design that does not
  converge is flagged; the caller gives it to LAPACK instead.
* :func:`peak` -- the largest P(u)/R(u), u = w^2, on a grid, then Newton's method on the stationarity
  condition between the grid point's neighbours, from the vertex of the parabola through the three.
* :func:`metrics` -- both, and the metrics of the roots, in one pass per design (a sweep's large runs: no
  array between the stages); :func:`coefficient_tests` -- the Routh-Hurwitz, W and Omega tests likewise.
  Each does the operations of its numpy twin in :mod:`.compiled` in the same order: the same numbers, but
  for a root's modulus (numba's and numpy's complex abs may differ in the last bit, and so a damping ratio)
  and the peak's refinement (numpy's starts at the grid point and takes its 12 steps: the same maximum to
  rounding).

The small helpers are inlined (``inline="always"``): a call with arrays costs their reference counts, which
cost more than the work of the smallest loops.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

# absolute: the file is also run copied alone (the test of an install without a cache location)
from derive.core.kernels_response import can_cache

__all__ = ["roots", "peak", "metrics", "coefficient_tests"]

_EPS = 2.220446049250313e-16


def _probe():  # pragma: no cover - only decorated, never run
    return 0


CACHE = can_cache(_probe)  # a cache location for this file


@njit(cache=CACHE, nogil=True, error_model="numpy", inline="always")
def _starts(c, z, logs, hull):
    """Aberth's starting points for the polynomial with coefficients c (lowest power first, c[n] != 0):
    on the upper convex hull of (k, log|c_k|), an edge from i to j gives j - i points of modulus
    (|c_i| / |c_j|)^(1 / (j - i)), spread in angle."""
    n = c.size - 1
    for k in range(n + 1):
        logs[k] = math.log(abs(c[k])) if c[k] != 0.0 else -1e300
    h = 0
    for k in range(n + 1):  # Andrew's monotone chain, upper hull
        if logs[k] == -1e300 and 0 < k < n:
            continue
        while h >= 2:
            i, j = hull[h - 2], hull[h - 1]
            if (logs[j] - logs[i]) * (k - i) <= (logs[k] - logs[i]) * (j - i):
                h -= 1
            else:
                break
        hull[h] = k
        h += 1
    m = 0
    for e in range(h - 1):
        i, j = hull[e], hull[e + 1]
        d = j - i
        if d <= 2 and logs[i] > -1e300:
            # well separated from the rest: the edge's own terms c_i + ... + c_j lam^d nearly vanish there,
            # so their roots start the iteration (nudged off the real axis: from real starts with real
            # coefficients the iteration would stay real, also for a pair that is not)
            if d == 1:
                z[m] = -c[i] / c[j] * complex(math.cos(0.01), math.sin(0.01))
                m += 1
                continue
            disc = c[i + 1] * c[i + 1] - 4.0 * c[i] * c[j]
            if disc < 0.0:
                re, im = -c[i + 1] / (2.0 * c[j]), math.sqrt(-disc) / (2.0 * abs(c[j]))
                z[m], z[m + 1] = complex(re, im), complex(re, -im)
            else:
                q = -0.5 * (c[i + 1] + math.copysign(math.sqrt(disc), c[i + 1]))
                r1 = q / c[j] if q != 0.0 else 0.0
                r2 = c[i] / q if q != 0.0 else 0.0
                z[m], z[m + 1] = r1 * complex(math.cos(0.01), math.sin(0.01)), r2 * complex(math.cos(0.02), -math.sin(0.02))
            m += 2
            continue
        r = math.exp((logs[i] - logs[j]) / d) if logs[i] > -1e300 else 0.0
        if r == 0.0 or not math.isfinite(r):
            r = _EPS
        for k in range(d):
            ang = 2.0 * math.pi * k / d + 2.0 * math.pi * (e + 1) / n + 0.4
            z[m] = r * complex(math.cos(ang), math.sin(ang))
            m += 1


@njit(cache=CACHE, nogil=True, error_model="numpy", inline="always")
def _inv(z):
    # 1/z without the overflow guards of complex division: |z| stays far inside the range here
    x, y = z.real, z.imag
    r = 1.0 / (x * x + y * y)
    return complex(x * r, -y * r)


@njit(cache=CACHE, nogil=True, error_model="numpy", inline="always")
def _aberth(c, z, live, iterations):
    """Refine the roots z of c in place; True when every correction fell below a few ulps of its root."""
    n = c.size - 1
    live[:] = True
    for _ in range(iterations):
        done = True
        for i in range(n):
            if not live[i]:
                continue
            zi = z[i]
            p = complex(c[n], 0.0)
            dp = complex(0.0, 0.0)
            az = math.sqrt(zi.real * zi.real + zi.imag * zi.imag)
            bound = abs(c[n])
            for k in range(n - 1, -1, -1):
                dp = dp * zi + p
                p = p * zi + c[k]
                bound = bound * az + abs(c[k])
            if p.real * p.real + p.imag * p.imag <= (4.0 * _EPS * bound) ** 2:  # as small as rounding makes it: zi is a root to working precision
                live[i] = False
                continue
            if dp == 0.0:
                dp = complex(_EPS * bound, 0.0)
            s = complex(0.0, 0.0)
            for j in range(n):
                if j != i:
                    s += _inv(zi - z[j])
            w = p * _inv(dp - p * s)  # Aberth's correction (p/p') / (1 - (p/p') s), one division
            z[i] = zi - w
            # Aberth's iteration converges cubically to a simple root: after a correction of 1e-6 the
            # next one is below rounding, so the root is final (a multiple root converges linearly, but is only
            # defined to about sqrt(eps) anyway)
            zn = z[i]
            if w.real * w.real + w.imag * w.imag > 1e-12 * (zn.real * zn.real + zn.imag * zn.imag):
                done = False
            else:
                live[i] = False
        if done:
            return True
    return False


@njit(cache=CACHE, nogil=True, error_model="numpy")
def roots(a, out, ok):
    """The roots of each design's polynomial: ``a`` has one row per design, coefficients lowest power first;
    ``out[d]`` receives design d's roots, ``ok[d]`` whether the iteration converged (rows with a
    non-finite or zero leading coefficient are not converged)."""
    size, m = a.shape
    n = m - 1
    z = np.empty(n, dtype=np.complex128)
    logs = np.empty(n + 1)
    hull = np.empty(n + 1, dtype=np.int64)
    live = np.empty(n, dtype=np.bool_)
    for d in range(size):
        c = a[d]
        good = c[n] != 0.0
        for k in range(m):
            if not math.isfinite(c[k]):
                good = False
        if not good:
            ok[d] = False
            continue
        _starts(c, z, logs, hull)
        ok[d] = _aberth(c, z, live, 80)
        for k in range(n):
            out[d, k] = z[k]


@njit(cache=CACHE, nogil=True, error_model="numpy")
def _horner(c, u):
    acc = 0.0
    for k in range(c.size - 1, -1, -1):
        acc = acc * u + c[k]
    return acc


@njit(cache=CACHE, nogil=True, error_model="numpy", inline="always")
def _ratio(EP, OP, ER, OR, u):
    """|p(i w)|^2 / |q(i w)|^2 at u = w^2 from the even and odd parts (p(i w) = E(u) + i w O(u)): the expanded
    |q|^2 cancels to its damping's share near a sharp resonance and lost 0.14 % of an undamped peak there."""
    e, o = _horner(EP, u), _horner(OP, u)
    f, g = _horner(ER, u), _horner(OR, u)
    return (e * e + u * o * o) / (f * f + u * g * g)


@njit(cache=CACHE, nogil=True, error_model="numpy", inline="always")
def _horner3(c, x):
    """c(x), c'(x) and c''(x) / 2 in one Horner pass (the value, then its derivatives carried along)."""
    n = c.size - 1
    p, d1, d2 = c[n], 0.0, 0.0
    for k in range(n - 1, -1, -1):
        d2 = d2 * x + d1
        d1 = d1 * x + p
        p = p * x + c[k]
    return p, d1, d2


@njit(cache=CACHE, nogil=True, error_model="numpy", inline="always")
def _refine(Pd, Rd, x, lo, hi):
    """Newton's method on h = P'R - PR' (h' = P''R - PR'') from x, kept in [lo, hi]; returns x (its value is
    :func:`_ratio`'s: the expanded P and R only locate the maximum). At most 12 steps; it stops when a step
    is below 1e-15 of x, or would be (quadratic convergence predicts the next from the last two), or when,
    below 1e-11 of x, a step is no smaller than the one before: then the iteration is in rounding's noise about
    the maximum (quadratic convergence makes every step until then far smaller than the one before), where any
    further x has the same value to rounding."""
    last = math.inf  # the step before
    for _ in range(12):
        pv, p1, p2 = _horner3(Pd, x)
        rv, r1, r2 = _horner3(Rd, x)
        h = p1 * rv - pv * r1
        dh = 2.0 * (p2 * rv - pv * r2)
        if dh == 0.0:
            break
        step = h / dh
        if not math.isfinite(step):
            break
        nx = min(max(x - step, lo), hi)
        moved = abs(nx - x)
        if moved <= 1e-15 * x:
            return nx
        if moved >= last and last <= 1e-11 * x:
            return x
        # converging quadratically (this step a thousandth of the last one, or less): the next one would be
        # about moved^3 / last^2, and below 1e-15 of x it leaves nx as it is
        if last < math.inf and moved <= 1e-3 * last and moved * moved * moved <= 1e-15 * x * last * last \
                and lo < nx < hi:
            return nx
        last, x = moved, nx
    return x


@njit(cache=CACHE, nogil=True, error_model="numpy", inline="always")
def _vertex(u0, u1, u2, t0, t1, t2):
    """The vertex of the parabola through the grid's best point (u1, t1) and its neighbours, inside
    [u0, u2]: Newton's start (u1 when the three do not make a maximum)."""
    a, b = (u1 - u0) * (t1 - t2), (u1 - u2) * (t1 - t0)
    den = a - b
    if not (den != 0.0 and t0 >= 0.0 and t2 >= 0.0):
        return u1
    x = u1 - 0.5 * ((u1 - u0) * a - (u1 - u2) * b) / den
    return x if u0 < x < u2 else u1


@njit(cache=CACHE, nogil=True, error_model="numpy", inline="always")
def _parts_on_grid(E, O, u, out, accE, accO):
    """out[f] = E(u_f)^2 + u_f O(u_f)^2 on the whole grid (coefficients outside, frequencies inside)."""
    F = u.size
    accE[:] = E[E.size - 1]
    for k in range(E.size - 2, -1, -1):
        ck = E[k]
        for f in range(F):
            accE[f] = accE[f] * u[f] + ck
    accO[:] = O[O.size - 1]
    for k in range(O.size - 2, -1, -1):
        ck = O[k]
        for f in range(F):
            accO[f] = accO[f] * u[f] + ck
    for f in range(F):
        out[f] = accE[f] * accE[f] + u[f] * accO[f] * accO[f]


@njit(cache=CACHE, nogil=True, error_model="numpy", inline="always")
def _coef(c, k):
    return c[k] if k < c.size else 0.0


@njit(cache=CACHE, nogil=True, error_model="numpy", inline="always")
def _store(T, f, t):
    T[f] = t if t < math.inf else -1.0  # NaN and inf never win


@njit(cache=CACHE, nogil=True, error_model="numpy", inline="always")
def _grid_ratios(EPd, OPd, ERd, ORd, u, T, accP, accR, accE, accO):
    """T[f] = P(u_f) / R(u_f) from the even and odd parts, |E|^2 + u |O|^2 (see _ratio), -1 for NaN and inf.
    Parts of up to four coefficients (Q and its numerator to degree 7): one pass over the frequencies, the
    coefficients in registers, each part padded with leading zeros to the longest one's length (Horner's
    scheme gives the same numbers: 0 * u + c is c); longer ones part by part (coefficients outside,
    frequencies inside). Either way loops the compiler vectorises."""
    F = u.size
    K = max(EPd.size, OPd.size, ERd.size, ORd.size)
    if K <= 2:
        e0, e1, o0, o1 = _coef(EPd, 0), _coef(EPd, 1), _coef(OPd, 0), _coef(OPd, 1)
        f0, f1, g0, g1 = _coef(ERd, 0), _coef(ERd, 1), _coef(ORd, 0), _coef(ORd, 1)
        for f in range(F):
            x = u[f]
            e, o, q, r = e1 * x + e0, o1 * x + o0, f1 * x + f0, g1 * x + g0
            _store(T, f, (e * e + x * o * o) / (q * q + x * r * r))
    elif K == 3:
        e0, e1, e2 = _coef(EPd, 0), _coef(EPd, 1), _coef(EPd, 2)
        o0, o1, o2 = _coef(OPd, 0), _coef(OPd, 1), _coef(OPd, 2)
        f0, f1, f2 = _coef(ERd, 0), _coef(ERd, 1), _coef(ERd, 2)
        g0, g1, g2 = _coef(ORd, 0), _coef(ORd, 1), _coef(ORd, 2)
        for f in range(F):
            x = u[f]
            e, o = (e2 * x + e1) * x + e0, (o2 * x + o1) * x + o0
            q, r = (f2 * x + f1) * x + f0, (g2 * x + g1) * x + g0
            _store(T, f, (e * e + x * o * o) / (q * q + x * r * r))
    elif K == 4:
        e0, e1, e2, e3 = _coef(EPd, 0), _coef(EPd, 1), _coef(EPd, 2), _coef(EPd, 3)
        o0, o1, o2, o3 = _coef(OPd, 0), _coef(OPd, 1), _coef(OPd, 2), _coef(OPd, 3)
        f0, f1, f2, f3 = _coef(ERd, 0), _coef(ERd, 1), _coef(ERd, 2), _coef(ERd, 3)
        g0, g1, g2, g3 = _coef(ORd, 0), _coef(ORd, 1), _coef(ORd, 2), _coef(ORd, 3)
        for f in range(F):
            x = u[f]
            e, o = ((e3 * x + e2) * x + e1) * x + e0, ((o3 * x + o2) * x + o1) * x + o0
            q, r = ((f3 * x + f2) * x + f1) * x + f0, ((g3 * x + g2) * x + g1) * x + g0
            _store(T, f, (e * e + x * o * o) / (q * q + x * r * r))
    else:
        _parts_on_grid(EPd, OPd, u, accP, accE, accO)
        _parts_on_grid(ERd, ORd, u, accR, accE, accO)
        for f in range(F):
            _store(T, f, accP[f] / accR[f])


@njit(cache=CACHE, nogil=True, error_model="numpy", inline="always")
def _grid_best(EPd, OPd, ERd, ORd, u, T, accP, accR, accE, accO):
    """The grid's best point of one design: (value, index), (-1, -1) without a finite one; T holds the grid's
    values (-1 for NaN and inf)."""
    _grid_ratios(EPd, OPd, ERd, ORd, u, T, accP, accR, accE, accO)
    F = u.size
    b0 = b1 = b2 = b3 = -1.0  # the largest in four independent runs (no chain of dependent comparisons)
    f = 0
    while f + 4 <= F:
        b0, b1, b2, b3 = max(b0, T[f]), max(b1, T[f + 1]), max(b2, T[f + 2]), max(b3, T[f + 3])
        f += 4
    while f < F:
        b0 = max(b0, T[f])
        f += 1
    best = max(max(b0, b1), max(b2, b3))
    if not best > -1.0:
        return -1.0, -1
    for f in range(F):  # its first index
        if T[f] == best:
            return best, f
    return -1.0, -1


@njit(cache=CACHE, nogil=True, error_model="numpy", inline="always")
def _peak_one(Pd, Rd, EPd, OPd, ERd, ORd, u, z, T, accP, accR, accE, accO):
    """:func:`peak` of one design (``z`` its roots; the rest scratch arrays): (value, u) or (NaN, NaN)."""
    best, kbest = _grid_best(EPd, OPd, ERd, ORd, u, T, accP, accR, accE, accO)
    F = u.size
    t0 = T[kbest - 1] if kbest > 0 else -1.0
    t2 = T[kbest + 1] if 0 <= kbest < F - 1 else -1.0
    return _peak_from(Pd, Rd, EPd, OPd, ERd, ORd, u, z, best, kbest, t0, t2)


@njit(cache=CACHE, nogil=True, error_model="numpy", inline="always")
def _peak_from(Pd, Rd, EPd, OPd, ERd, ORd, u, z, best, kbest, before, after):
    """:func:`peak` of one design from its grid's best point (``best``, index ``kbest``; ``before`` and
    ``after`` the values at its neighbours): Newton's method from the vertex of the parabola through the
    three."""
    F = u.size
    if kbest < 0:
        return math.nan, math.nan
    top, at = best, u[kbest]
    k0, k2 = max(kbest - 1, 0), min(kbest + 1, F - 1)
    x0 = _vertex(u[k0], u[kbest], u[k2], before, best, after) if 0 < kbest < F - 1 else u[kbest]
    x = _refine(Pd, Rd, x0, u[k0], u[k2])
    t = _ratio(EPd, OPd, ERd, ORd, x)
    if math.isfinite(t) and t > top:
        top, at = t, x
    for k in range(z.size):
        zk = z[k]
        if not zk.imag > 0.0:
            continue
        wd = zk.imag
        us = wd * wd
        if not u[0] < us < u[-1]:
            continue
        half = max(abs(zk.real), 1e-9 * wd)  # the resonance's half-power half-width (rad/s)
        lo, hi = max(wd - 2.0 * half, 0.5 * wd), wd + 2.0 * half
        x = _refine(Pd, Rd, us, max(lo * lo, u[0]), min(hi * hi, u[-1]))
        t = _ratio(EPd, OPd, ERd, ORd, x)
        if math.isfinite(t) and t > top:
            top, at = t, x
    return top, at


@njit(cache=CACHE, nogil=True, error_model="numpy")
def peak(P, R, EP, OP, ER, OR, u, lam, value, where):
    """For each design the largest P(u)/R(u), u = w^2, on [u[0], u[-1]] (rows of P and R: coefficients in u,
    lowest first; ``u`` ascending; EP, OP, ER, OR the even and odd parts of the polynomials in lambda whose
    |.|^2 they are, in which every value is evaluated): the grid's best point refined by Newton's method on the
    stationarity condition between its neighbours, and, for every root of Q with a frequency in the band (row of ``lam``),
    the same from that frequency within its half-power width: a peak narrower than the grid's spacing is a
    lightly damped root's, so the grid finds the broad maxima and the roots the sharp ones.
    ``value[d]`` = the largest value found, ``where[d]`` = its u."""
    size = P.shape[0]
    F = u.size
    T, accP, accR, accE, accO = np.empty(F), np.empty(F), np.empty(F), np.empty(F), np.empty(F)
    for d in range(size):
        value[d], where[d] = _peak_one(P[d], R[d], EP[d], OP[d], ER[d], OR[d], u, lam[d], T, accP, accR, accE,
                                       accO)


@njit(cache=CACHE, nogil=True, error_model="numpy", inline="always")
def _abs2(c, out):
    """out[j]: the coefficient of u^j, u = w^2, in |p(i w)|^2 for the real polynomial c (lowest power first),
    summed in the order of ``compiled._abs2``."""
    m = c.size
    out[:] = 0.0
    for k in range(m):
        for l in range(k & 1, m, 2):  # k + l even: the others cancel
            v = c[k] * c[l]
            out[(k + l) >> 1] += v if ((k - l) >> 1) & 1 == 0 else -v  # Re(i^(k - l))


@njit(cache=CACHE, nogil=True, error_model="numpy", inline="always")
def _even_odd(c, E, O):
    """E, O with p(i w) = E(w^2) + i w O(w^2) (``compiled._even_odd``; O = [0] for a constant)."""
    for i in range(E.size):
        E[i] = c[2 * i] if i % 2 == 0 else -c[2 * i]
    if c.size < 2:
        O[0] = 0.0
    for i in range(c.size // 2):
        O[i] = c[2 * i + 1] if i % 2 == 0 else -c[2 * i + 1]


@njit(cache=CACHE, nogil=True, error_model="numpy")
def metrics(A, NUM, u, w_lo, w_hi, unsure, ok, real, decay, zmin, value, where, near):
    """Every root-based metric of each design in one pass (no arrays between the stages): the roots of Q
    (row of ``A``, as :func:`roots`), from them ``real`` (all roots real, to 1e-7 of their modulus), ``decay``
    (-max Re), ``zmin`` (the smallest damping ratio of a complex root, NaN without one), ``near`` (a root on the
    imaginary axis to ``unsure`` of its modulus with |Im| in [w_lo, w_hi]), and the transmissibility peak of
    NUM/Q as :func:`peak`, ``value`` its |.| and ``where`` its w (square roots taken). ``ok[d]`` False: a
    design the iteration leaves to LAPACK (not converged, a zero or non-finite coefficient, Q(0) = 0); its
    other outputs are not set."""
    size, m = A.shape
    n = m - 1
    p = NUM.shape[1]
    z = np.empty(n, dtype=np.complex128)
    logs = np.empty(n + 1)
    hull = np.empty(n + 1, dtype=np.int64)
    live = np.empty(n, dtype=np.bool_)
    F = u.size
    EP, OP = np.empty((p + 1) // 2), np.empty(max(p // 2, 1))
    ER, OR = np.empty((m + 1) // 2), np.empty(max(m // 2, 1))
    Pd, Rd = np.empty(p), np.empty(m)
    T, accP, accR, accE, accO = np.empty(F), np.empty(F), np.empty(F), np.empty(F), np.empty(F)
    for d in range(size):
        c = A[d]
        good = c[n] != 0.0 and c[0] != 0.0  # Q(0) = 0: the iteration leaves a tiny complex root for the zero
        for k in range(m):
            if not math.isfinite(c[k]):
                good = False
        if good:
            _starts(c, z, logs, hull)
            good = _aberth(c, z, live, 80)
        if good:
            for k in range(n):
                if not (math.isfinite(z[k].real) and math.isfinite(z[k].imag)):
                    good = False
        ok[d] = good
        if not good:
            continue
        every, hi, zm, close = True, -math.inf, math.inf, False
        for k in range(n):
            re, im = z[k].real, z[k].imag
            wn = math.sqrt(re * re + im * im)  # hypot's care for the range only where a square over- or underflows
            if not 1e-150 < wn < 1e150:
                wn = math.hypot(re, im)
            if not abs(im) <= 1e-7 * max(wn, 1e-300):  # complex (as compiled._root_metrics decides)
                every = False
                zm = min(zm, -re / (wn if wn > 0 else 1.0))
            hi = max(hi, re)
            if abs(re) <= unsure * wn and w_lo <= abs(im) <= w_hi:
                close = True
        real[d], decay[d], near[d] = every, -hi, close
        zmin[d] = zm if zm < math.inf else math.nan
        num = NUM[d]
        _abs2(num, Pd)
        _abs2(c, Rd)
        _even_odd(num, EP, OP)
        _even_odd(c, ER, OR)
        t, x = _peak_one(Pd, Rd, EP, OP, ER, OR, u, z, T, accP, accR, accE, accO)
        value[d], where[d] = math.sqrt(t), math.sqrt(x)


@njit(cache=CACHE, nogil=True, error_model="numpy")
def coefficient_tests(A, tol, stable, unsure, W_min, Omega_min, W_necessary, W_margin, hurwitz):
    """``compiled._coefficient_tests`` per design (row of ``A``, lowest power first), the same operations in
    the same order: the Routh array's first column (``stable``; ``unsure`` where an entry cancels to ``tol``
    of its terms), the paper's W_i and Omega_i (their minima, NaN where none is defined) and the verdicts on
    them (an undefined index fails)."""
    size, m = A.shape
    n = m - 1
    width = max((n + 2) // 2, (n + 1) // 2)
    rows = np.zeros((3, width))  # the Routh array's last two rows and the next (rotated by index: no array
    s = np.empty(max(n - 1, 1))  # variables swapped, whose reference counts cost more than the arithmetic)
    for d in range(size):
        a = A[d]
        positive = True
        for k in range(m):
            if not a[k] > 0:
                positive = False
        it, ic, ix = 0, 1, 2  # t, c, nxt
        rows[:] = 0.0
        for j in range(width):
            if 2 * j <= n:
                rows[it, j] = a[n - 2 * j]
            if 2 * j + 1 <= n:
                rows[ic, j] = a[n - 2 * j - 1]
        ok = positive
        doubt = False
        for _ in range(n):
            c0, t0 = rows[ic, 0], rows[it, 0]
            ok = ok and c0 > 0
            safe = c0 if c0 != 0 else 1.0
            for j in range(width - 1):
                rows[ix, j] = (c0 * rows[it, j + 1] - t0 * rows[ic, j + 1]) / safe
            rows[ix, width - 1] = 0.0
            scale = (abs(c0 * rows[it, 1]) + abs(t0 * rows[ic, 1])) / abs(safe) if width > 1 else 0.0
            x0 = rows[ix, 0]
            if positive and x0 != 0 and abs(x0) <= tol * scale:
                doubt = True
            it, ic, ix = ic, ix, it
        stable[d], unsure[d] = ok, doubt
        for i in range(1, n):
            s[i - 1] = a[i - 1] / a[i + 1] if a[i + 1] != 0 else math.nan
        wmin, nec, mar = math.nan, positive, positive
        for i in range(1, n - 1):
            w = s[i] / s[i - 1] if s[i - 1] != 0 else math.nan
            if not math.isnan(w) and not w >= wmin:  # the smallest defined one (NaN: none yet)
                wmin = w
            nec = nec and w > 1.0
            mar = mar and w > 3.0
        omin, hk = math.nan, positive
        for i in range(1, n):
            den = a[i - 1] * a[i + 1]
            o = a[i] * a[i] / den if den != 0 else math.nan
            if not math.isnan(o) and not o >= omin:
                omin = o
            hk = hk and o > 4.0
        W_min[d], Omega_min[d] = wmin, omin
        W_necessary[d], W_margin[d], hurwitz[d] = nec, mar, hk
