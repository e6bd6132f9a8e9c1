"""The sweep's fused compiled loops (issue 23 item 3) against independent oracles: LAPACK's eigenvalues of
the companion matrix, exact rational arithmetic for the paper's indices, a dense frequency grid for the peak,
and a plain-Python Newton iteration for the refinement's shortcut."""
from __future__ import annotations

import math
from fractions import Fraction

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


def _newton_12(P, R, x, lo, hi):
    """The refinement as it was before its shortcut: Newton's method on P'R - PR', all 12 steps unless one
    settles, in plain Python floats (the same IEEE operations in the same order)."""
    def horner(c, u):
        acc = 0.0
        for v in reversed(c):
            acc = acc * u + v
        return acc

    d1P = [k * P[k] for k in range(1, len(P))] or [0.0]
    d1R = [k * R[k] for k in range(1, len(R))] or [0.0]
    d2P = [k * d1P[k] for k in range(1, len(d1P))] or [0.0]
    d2R = [k * d1R[k] for k in range(1, len(d1R))] or [0.0]
    for _ in range(12):
        pv, rv = horner(P, x), horner(R, x)
        h = horner(d1P, x) * rv - pv * horner(d1R, x)
        dh = horner(d2P, x) * rv - pv * horner(d2R, x)
        if dh == 0.0:
            break
        step = h / dh
        if not math.isfinite(step):
            break
        nx = min(max(x - step, lo), hi)
        if abs(nx - x) <= 1e-15 * x:
            return nx
        x = nx
    return x


def test_the_refinement_shortcut_returns_the_twelfth_step_exactly():
    """The iteration ends alternating between two numbers in rounding's noise; the shortcut returns its
    12th x without taking the steps: bit for bit the plain iteration's, on the paper's designs."""
    m = derive.preset()
    cp = compile_model(m, grid_omega(m, 64))
    n = 400
    params = {"b": RNG.uniform(1e3, 1e5, n), "c1": RNG.uniform(500, 5000, n)}
    base = m.values()
    args = [np.asarray(params[k]) if k in params else float(base[k]) for k in cp.names]
    a = np.stack([np.broadcast_to(np.asarray(f(*args), float), (n,)) for f in cp.delta])
    num = np.stack([np.broadcast_to(np.asarray(f(*args), float), (n,)) for f in cp.tr_num])
    from derive.sweep.compiled import _abs2

    P, R = _abs2(num).T.copy(), _abs2(a).T.copy()
    u = cp.omega**2
    # from the grid's best point and its neighbours (where the search starts): about a third of these runs
    # end alternating, the rest settle
    H = np.abs(np.polyval(num[::-1], 1j * cp.omega[:, None]) / np.polyval(a[::-1], 1j * cp.omega[:, None]))
    for d, kb in enumerate(np.argmax(H, axis=0)):
        for k in (kb - 1, kb, kb + 1):
            x0, lo, hi = u[k], u[max(k - 1, 0)], u[min(k + 1, u.size - 1)]
            assert kernels._refine(P[d], R[d], x0, lo, hi) == _newton_12(list(P[d]), list(R[d]), x0, lo, hi), d
