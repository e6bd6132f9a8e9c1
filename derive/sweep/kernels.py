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
  condition between the grid point's neighbours.
* :func:`metrics` -- both, and the metrics of the roots, in one pass per design (a sweep's large runs: no
  array between the stages); :func:`coefficient_tests` -- the Routh-Hurwitz, W and Omega tests likewise.
  Each does the operations of its numpy twin in :mod:`.compiled` in the same order: the same numbers, but
  for a root's modulus (numba's and numpy's complex abs may differ in the last bit, and so a damping ratio).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["roots", "peak", "metrics", "coefficient_tests"]

_EPS = 2.220446049250313e-16


def _probe():  # pragma: no cover - only decorated, never run
    return 0


def _can_cache() -> bool:
    """Whether numba has a cache location for this file (beside it, NUMBA_CACHE_DIR or the user's cache
    folder): a read-only install with an unusable HOME has none, and ``cache=True`` then raises on import
    (every sweep from 200,000 designs exited 70). Without one the loops are compiled each run (about 1 s)."""
    try:
        njit(cache=True)(_probe)
        return True
    except RuntimeError:
        return False


CACHE = _can_cache()


@njit(cache=CACHE, nogil=True, error_model="numpy")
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


@njit(cache=CACHE, nogil=True, error_model="numpy")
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
            ratio = p * _inv(dp)
            s = complex(0.0, 0.0)
            for j in range(n):
                if j != i:
                    s += _inv(zi - z[j])
            w = ratio * _inv(1.0 - ratio * s)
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
def _horner_d1(c, x):
    """c'(x): Horner's scheme on the coefficients k c_k, formed on the way (as a derivative array would hold
    them: the same numbers, no array to fill per design)."""
    acc = 0.0
    for k in range(c.size - 1, 0, -1):
        acc = acc * x + k * c[k]
    return acc


@njit(cache=CACHE, nogil=True, error_model="numpy", inline="always")
def _horner_d2(c, x):
    """c''(x) likewise, on the coefficients (k - 1) (k c_k)."""
    acc = 0.0
    for k in range(c.size - 1, 1, -1):
        acc = acc * x + (k - 1) * (k * c[k])
    return acc


@njit(cache=CACHE, nogil=True, error_model="numpy")
def _refine(Pd, Rd, x, lo, hi):
    """Newton's method on h = P'R - PR' (h' = P''R - PR'') from x, kept in [lo, hi]; returns x (its value is
    :func:`_ratio`'s: the expanded P and R only locate the maximum). At most 12 steps; the iteration often
    ends in rounding's noise alternating between two numbers: then its 12th x is known without the rest."""
    before = math.nan  # the x before the current one
    for it in range(12):
        pv, rv = _horner(Pd, x), _horner(Rd, x)
        h = _horner_d1(Pd, x) * rv - pv * _horner_d1(Rd, x)
        dh = _horner_d2(Pd, x) * rv - pv * _horner_d2(Rd, x)
        if dh == 0.0:
            break
        step = h / dh
        if not math.isfinite(step):
            break
        nx = min(max(x - step, lo), hi)
        if abs(nx - x) <= 1e-15 * x:
            x = nx
            break
        if nx == before:  # x_{it+1} == x_{it-1}: the steps alternate for ever (a function of x alone)
            return nx if (11 - it) % 2 == 0 else x
        before, x = x, nx
    return x


@njit(cache=CACHE, nogil=True, error_model="numpy")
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


@njit(cache=CACHE, nogil=True, error_model="numpy")
def _grid_best(EPd, OPd, ERd, ORd, u, accP, accR, accE, accO):
    """The grid's best point of one design: (value, index), (-1, -1) without a finite one."""
    F = u.size
    # coefficients outside, frequencies inside (loops the compiler vectorises); the values from the even and
    # odd parts, |E|^2 + u |O|^2 (see _ratio)
    _parts_on_grid(EPd, OPd, u, accP, accE, accO)
    _parts_on_grid(ERd, ORd, u, accR, accE, accO)
    for f in range(F):  # the divisions apart from the search (no branch in their loop)
        accE[f] = accP[f] / accR[f]
    best, kbest = -1.0, -1
    for f in range(F):
        t = accE[f]
        if t > best and t < math.inf:  # NaN and inf never win
            best, kbest = t, f
    return best, kbest


@njit(cache=CACHE, nogil=True, error_model="numpy")
def _peak_one(Pd, Rd, EPd, OPd, ERd, ORd, u, z, accP, accR, accE, accO):
    """:func:`peak` of one design (``z`` its roots; the rest scratch arrays): (value, u) or (NaN, NaN)."""
    best, kbest = _grid_best(EPd, OPd, ERd, ORd, u, accP, accR, accE, accO)
    return _peak_from(Pd, Rd, EPd, OPd, ERd, ORd, u, z, best, kbest)


@njit(cache=CACHE, nogil=True, error_model="numpy")
def _peak_from(Pd, Rd, EPd, OPd, ERd, ORd, u, z, best, kbest):
    """:func:`peak` of one design from its grid's best point (``best``, index ``kbest``)."""
    F = u.size
    if kbest < 0:
        return math.nan, math.nan
    top, at = best, u[kbest]
    x = _refine(Pd, Rd, u[kbest], u[max(kbest - 1, 0)], u[min(kbest + 1, F - 1)])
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
    accP, accR, accE, accO = np.empty(F), np.empty(F), np.empty(F), np.empty(F)
    for d in range(size):
        value[d], where[d] = _peak_one(P[d], R[d], EP[d], OP[d], ER[d], OR[d], u, lam[d], accP, accR, accE, accO)


@njit(cache=CACHE, nogil=True, error_model="numpy")
def _abs2(c, out):
    """out[j]: the coefficient of u^j, u = w^2, in |p(i w)|^2 for the real polynomial c (lowest power first),
    summed in the order of ``compiled._abs2``."""
    m = c.size
    out[:] = 0.0
    for k in range(m):
        for l in range(m):
            if (k + l) % 2:
                continue
            sign = 1.0 if ((k - l) // 2) % 2 == 0 else -1.0
            out[(k + l) // 2] += sign * c[k] * c[l]


@njit(cache=CACHE, nogil=True, error_model="numpy")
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
    accP, accR, accE, accO = np.empty(F), np.empty(F), np.empty(F), np.empty(F)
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
        t, x = _peak_one(Pd, Rd, EP, OP, ER, OR, u, z, accP, accR, accE, accO)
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
    t, c, nxt = np.zeros(width), np.zeros(width), np.zeros(width)
    s = np.empty(max(n - 1, 1))
    for d in range(size):
        a = A[d]
        positive = True
        for k in range(m):
            if not a[k] > 0:
                positive = False
        t[:] = 0.0
        c[:] = 0.0
        for j in range(width):
            if 2 * j <= n:
                t[j] = a[n - 2 * j]
            if 2 * j + 1 <= n:
                c[j] = a[n - 2 * j - 1]
        ok = positive
        doubt = False
        for _ in range(n):
            ok = ok and c[0] > 0
            safe = c[0] if c[0] != 0 else 1.0
            for j in range(width - 1):
                nxt[j] = (c[0] * t[j + 1] - t[0] * c[j + 1]) / safe
            nxt[width - 1] = 0.0
            scale = (abs(c[0] * t[1]) + abs(t[0] * c[1])) / abs(safe) if width > 1 else 0.0
            if positive and nxt[0] != 0 and abs(nxt[0]) <= tol * scale:
                doubt = True
            t, c, nxt = c, nxt, t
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
