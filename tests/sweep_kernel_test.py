"""The sweep's fused compiled loops (issue 23 item 3) against independent oracles: LAPACK's eigenvalues of
the companion matrix, exact rational arithmetic for the paper's indices, a dense frequency grid and the exact
maximum (mpmath) for the peak, and numpy's evaluation of the grid's values."""
from __future__ import annotations

import math
from fractions import Fraction

import mpmath
import numpy as np
import pytest

import derive
from derive.sweep import kernels
from derive.sweep.compiled import UNSURE, _coefficient_tests, compile_model
from derive.sweep.run import grid_omega

RNG = np.random.default_rng(23)


def _polys(count: int, degree: int) -> np.ndarray:
    """Real polynomials (rows, lowest power first) with random roots over six decades: stable ones, a few
    unstable, some with real roots only."""
    rows = []
    for k in range(count):
        roots = []
        while len(roots) < degree:
            scale = 10 ** RNG.uniform(-2, 4)
            if len(roots) <= degree - 2 and RNG.random() < 0.6:
                zeta = 10 ** RNG.uniform(-4, -0.1)
                roots += [scale * complex(-zeta, math.sqrt(1 - zeta * zeta)),
                          scale * complex(-zeta, -math.sqrt(1 - zeta * zeta))]
            else:
                roots.append(-scale)
        if k % 7 == 0:  # every root in the right half plane
            roots = [complex(-r.real, r.imag) for r in roots]
        rows.append(np.real(np.poly(roots))[::-1] * 10 ** RNG.uniform(-3, 3))
    return np.array(rows)


def _metrics(A: np.ndarray, NUM: np.ndarray, omega: np.ndarray):
    size = A.shape[0]
    ok, real, near = (np.empty(size, dtype=bool) for _ in range(3))
    decay, zmin, value, where = (np.empty(size) for _ in range(4))
    kernels.metrics(np.ascontiguousarray(A), np.ascontiguousarray(NUM), omega**2, omega[0], omega[-1], UNSURE, ok,
                    real, decay, zmin, value, where, near)
    return ok, real, decay, zmin, value, where, near


@pytest.mark.parametrize("degree", [2, 3, 4, 6])
def test_the_fused_root_metrics_are_lapacks(degree):
    A = _polys(300, degree)
    NUM = A[:, :2].copy()  # any numerator
    omega = np.geomspace(1e-3, 1e5, 64)
    ok, real, decay, zmin, _, _, _ = _metrics(A, NUM, omega)
    assert np.all(ok)
    for d in range(A.shape[0]):
        c = A[d]
        comp = np.zeros((degree, degree))
        comp[0, :] = -c[:degree][::-1] / c[degree]
        comp[np.arange(1, degree), np.arange(degree - 1)] = 1.0
        lam = np.linalg.eigvals(comp)
        assert decay[d] == pytest.approx(-max(lam.real), rel=1e-7, abs=1e-9 * max(abs(lam)))
        osc = [-z.real / abs(z) for z in lam if abs(z.imag) > 1e-7 * abs(z)]
        assert real[d] == (not osc)
        if osc:
            assert zmin[d] == pytest.approx(min(osc), rel=1e-6, abs=1e-12)
        else:
            assert math.isnan(zmin[d])


def test_designs_the_fused_pass_cannot_take_are_left_to_lapack():
    c = np.real(np.poly([-1.0, -2.0 + 3j, -2.0 - 3j, -50.0]))[::-1]
    A = np.stack([c] * 4)
    A[1, 2] = np.nan  # a non-finite coefficient
    A[2, 4] = 0.0  # the top power lost
    A[3, 0] = 0.0  # Q(0) = 0: a zero root the iteration would leave tiny and complex
    ok = _metrics(A, A[:, :2].copy(), np.geomspace(0.1, 100, 64))[0]
    assert ok.tolist() == [True, False, False, False]


def test_the_fused_peak_is_the_maximum_of_a_dense_grid():
    """|N(i w) / Q(i w)| on 200,001 log points (refined twice around the best): the fused peak is at least as
    high, and no more than rounding higher (the maximum of the band)."""
    A = _polys(60, 4)
    NUM = np.stack([A[:, 0], 0.3 * A[:, 1], np.zeros(60)], axis=1)  # N = Q(0) + 0.3 Q'(0) lambda
    omega = np.geomspace(1e-2, 1e4, 64)
    ok, *_, value, where, _ = _metrics(A, NUM, omega)
    assert np.all(ok)
    for d in range(A.shape[0]):
        w = np.geomspace(omega[0], omega[-1], 200_001)
        best = 0.0
        for _ in range(3):
            h = np.abs(np.polyval(NUM[d][::-1], 1j * w) / np.polyval(A[d][::-1], 1j * w))
            j = int(np.argmax(h))
            best = max(best, float(h[j]))
            w = np.geomspace(w[max(j - 1, 0)], w[min(j + 1, w.size - 1)], 2001)
        assert value[d] == pytest.approx(best, rel=1e-9), d
        assert omega[0] <= where[d] <= omega[-1]


def _exact_indices(c):
    """W_i and Omega_i (derive.core.stability's definitions) in rational arithmetic; None where undefined."""
    a = [Fraction(float(x)) for x in c]
    n = len(a) - 1
    s = [a[i - 1] / a[i + 1] if a[i + 1] != 0 else None for i in range(1, n)]
    W = [s[i] / s[i - 1] if s[i] is not None and s[i - 1] not in (None, 0) else None for i in range(1, len(s))]
    Om = [a[i] ** 2 / (a[i - 1] * a[i + 1]) if a[i - 1] * a[i + 1] != 0 else None for i in range(1, n)]
    return W, Om


@pytest.mark.parametrize("degree", [2, 3, 4, 5, 8])
def test_the_compiled_coefficient_tests_are_the_numpy_ones_and_exact(degree):
    A = _polys(400, degree)
    A[::11, 1] = 0.0  # an undefined index
    size = A.shape[0]
    stable, unsure, nec, mar, hk = (np.empty(size, dtype=bool) for _ in range(5))
    W, Om = np.empty(size), np.empty(size)
    kernels.coefficient_tests(np.ascontiguousarray(A), UNSURE, stable, unsure, W, Om, nec, mar, hk)
    ref = _coefficient_tests(np.ascontiguousarray(A.T))
    got = {"stable": stable, "unsure": unsure, "W_min": W, "Omega_min": Om, "paper_W_necessary": nec,
           "paper_W_margin": mar, "hutchinson_kurtz": hk}
    for key, v in got.items():  # the same numbers as the numpy path's
        assert np.array_equal(v, ref[key], equal_nan=True), key
    for d in range(size):
        roots = np.roots(A[d][::-1])
        if not unsure[d] and np.all(A[d] > 0):
            assert stable[d] == bool(np.all(roots.real < 0)), d
        Wx, Ox = _exact_indices(A[d])
        for x, xs in ((W[d], Wx), (Om[d], Ox)):
            defined = [float(v) for v in xs if v is not None]
            assert (math.isnan(x) and not defined) or x == pytest.approx(min(defined), rel=1e-12)
        positive = bool(np.all(A[d] > 0))
        assert nec[d] == (positive and all(v is not None and v > 1 for v in Wx))
        assert hk[d] == (positive and all(v is not None and v > 4 for v in Ox))


def _exact_peak(c, num, u0: float, u1: float):
    """The largest |num(i w) / c(i w)| for u = w^2 in [u0, u1], and its u, in mpmath at 60 digits: the band's ends
    and every real root of h = P'R - PR' inside it (mpmath's polyroots), P and R the expanded |.|^2 of the
    float coefficients (exact in rationals)."""
    mpmath.mp.dps = 60
    c = [mpmath.mpf(float(x)) for x in c]
    num = [mpmath.mpf(float(x)) for x in num]

    def abs2(p):
        out = [mpmath.mpf(0)] * len(p)
        for k in range(len(p)):
            for l in range(k % 2, len(p), 2):
                out[(k + l) // 2] += (1 if ((k - l) // 2) % 2 == 0 else -1) * p[k] * p[l]
        return out

    def der(p):
        return [k * p[k] for k in range(1, len(p))] or [mpmath.mpf(0)]

    def mul(a, b):
        out = [mpmath.mpf(0)] * (len(a) + len(b) - 1)
        for i, x in enumerate(a):
            for j, y in enumerate(b):
                out[i + j] += x * y
        return out

    def ratio(x):
        z = mpmath.mpc(0, mpmath.sqrt(x))
        return abs(mpmath.polyval(num[::-1], z) / mpmath.polyval(c[::-1], z))

    P, R = abs2(num), abs2(c)
    h1, h2 = mul(der(P), R), mul(P, der(R))
    h = [(h1[i] if i < len(h1) else 0) - (h2[i] if i < len(h2) else 0) for i in range(max(len(h1), len(h2)))]
    while len(h) > 1 and h[-1] == 0:
        h.pop()
    cands = [mpmath.mpf(u0), mpmath.mpf(u1)]
    if len(h) > 1:
        for r in mpmath.polyroots(h[::-1], maxsteps=400, extraprec=400):
            r = mpmath.mpc(r)
            if abs(r.imag) <= mpmath.mpf(10) ** -40 * abs(r) and u0 <= r.real <= u1:
                cands.append(r.real)
    best = max(cands, key=ratio)
    return ratio(best), best, ratio


@pytest.mark.parametrize("degree", [2, 3, 4, 6])
def test_the_refined_peak_is_the_exact_maximum(degree):
    """The peak's refinement (Newton's method from the vertex of the grid's parabola, stopped in rounding's
    noise) against the exact maximum (mpmath): the exact value at the frequency found is the maximum to 1e-15
    (where the maximum is), and the value reported is it to rounding (its evaluation in floats)."""
    A = _polys(40, degree)
    NUM = np.stack([A[:, 0], 0.3 * A[:, 1], np.zeros(40)], axis=1)
    omega = np.geomspace(1e-2, 1e4, 64)
    ok, *_, value, where, _ = _metrics(A, NUM, omega)
    assert np.all(ok)
    for d in range(A.shape[0]):
        top, at, ratio = _exact_peak(A[d], NUM[d], float(omega[0] ** 2), float(omega[-1] ** 2))
        assert float((top - ratio(mpmath.mpf(float(where[d])) ** 2)) / top) <= 1e-15, d
        assert value[d] == pytest.approx(float(top), rel=1e-11), d


def test_the_refined_peak_of_the_paper_designs_is_the_exact_maximum():
    """As above on the paper's topology over its sweep's plane, sharp resonances included (dampers to 0.1 N s/m)."""
    m = derive.preset()
    cp = compile_model(m, grid_omega(m, 64))
    n = 60
    params = {"b": 10 ** RNG.uniform(-1, 5, n), "b1": 10 ** RNG.uniform(-1, 4, n), "m1": 10 ** RNG.uniform(-3, 0, n),
              "c1": RNG.uniform(500, 5000, n)}
    base = m.values()
    args = [np.asarray(params[k]) if k in params else float(base[k]) for k in cp.names]
    a = np.stack([np.broadcast_to(np.asarray(f(*args), float), (n,)) for f in cp.delta]).T.copy()
    num = np.stack([np.broadcast_to(np.asarray(f(*args), float), (n,)) for f in cp.tr_num]).T.copy()
    ok, *_, value, where, _ = _metrics(a, num, cp.omega)
    for d in np.flatnonzero(ok):
        top, at, ratio = _exact_peak(a[d], num[d], float(cp.omega[0] ** 2), float(cp.omega[-1] ** 2))
        assert float((top - ratio(mpmath.mpf(float(where[d])) ** 2)) / top) <= 1e-15, d
        assert value[d] == pytest.approx(float(top), rel=1e-11), d


@pytest.mark.parametrize("sizes", [(1, 1, 1, 1), (2, 1, 3, 2), (3, 2, 3, 3), (4, 4, 4, 4), (2, 1, 5, 4), (5, 5, 6, 5)])
def test_the_grid_values_are_numpys_bit_for_bit(sizes):
    """The grid's values (one pass with the coefficients padded with zeros up to four per part, part by part
    beyond) are numpy's evaluation of (E_P^2 + u O_P^2) / (E_R^2 + u O_R^2) by Horner's scheme, exactly; NaN
    and inf as -1; and the best point is numpy's first maximum."""
    u = np.geomspace(1e-3, 1e6, 64) ** 2
    F = u.size
    for _ in range(30):
        parts = [RNG.standard_normal(k) * 10 ** RNG.uniform(-3, 3) for k in sizes]
        vals = []
        for c in parts:
            acc = np.full(F, c[-1])
            for ck in c[-2::-1]:
                acc = acc * u + ck
            vals.append(acc)
        e, o, g, h = vals
        with np.errstate(all="ignore"):
            want = (e * e + u * o * o) / (g * g + u * h * h)
        want = np.where(want < np.inf, want, -1.0)
        T, scratch = np.empty(F), [np.empty(F) for _ in range(4)]
        best, k = kernels._grid_best(*parts, u, T, *scratch)
        assert np.array_equal(T, want)
        assert (best, k) == (want.max(), int(np.argmax(want)))
    T, scratch = np.empty(F), [np.empty(F) for _ in range(4)]
    zero = [np.zeros(k) for k in sizes]  # 0/0 everywhere: no finite value
    assert kernels._grid_best(*zero, u, T, *scratch) == (-1.0, -1)
