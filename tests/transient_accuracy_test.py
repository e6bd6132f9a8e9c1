"""Accuracy of the exact response to a measured record (issue 21), against oracles independent of derive:
mpmath at 30 digits on the state space written here by hand from the file's numbers, exact rational
arithmetic (fractions) for the recurrence, mpmath's exponential for the step matrix."""
from __future__ import annotations

from fractions import Fraction

import mpmath as mp
import numpy as np
import pytest
from scipy.signal import lsim

from derive import loads
from derive.core import derivation as dv
from derive.core.transient import shocks
from derive.core.transient.shocks import Excitation, histories, simulate
from derive.core.transient.signals import Record


def _chain(n: int) -> tuple[str, list[float], list[float], list[float]]:
    m = [1.0 + i for i in range(1, n + 1)]
    k = [1e4 * i for i in range(1, n + 1)]
    c = [10.0 * i for i in range(1, n + 1)]
    lines = ["[masses]"] + [f"m{i + 1} = {m[i]}" for i in range(n)]
    prev = "base"
    for i in range(n):
        for kind, v in (("spring", k[i]), ("damper", c[i])):
            lines += ["[[elements]]", f'name = "{kind[0]}{i + 1}"', f'kind = "{kind}"',
                      f'between = ["{prev}", "m{i + 1}"]', f"value = {v}"]
        prev = f"m{i + 1}"
    return "\n".join(lines), m, k, c


def _state_matrix(m, k, c, num) -> list[list]:
    """A of ``[x, v, x0, v0]' = A [x, v, x0, v0] + [0, 0, 0, 1] u`` (u the base acceleration), its entries in
    the arithmetic ``num`` (mpmath from the decimals, or float): mass i is held by element i to the mass
    below it (the base for the first) and by element i + 1 to the mass above."""
    n = len(m)
    mm, kk, cc = ([num(v) for v in vec] for vec in (m, k, c))
    A = [[num(0)] * (2 * n + 2) for _ in range(2 * n + 2)]
    for i in range(n):
        A[i][n + i] = num(1)
        links = [(kk[i], cc[i], (2 * n, 2 * n + 1) if i == 0 else (i - 1, n + i - 1))]
        if i + 1 < n:
            links.append((kk[i + 1], cc[i + 1], (i + 1, n + i + 1)))
        for spr, dmp, (jx, jv) in links:
            A[n + i][i] -= spr / mm[i]
            A[n + i][n + i] -= dmp / mm[i]
            A[n + i][jx] += spr / mm[i]
            A[n + i][jv] += dmp / mm[i]
    A[2 * n][2 * n + 1] = num(1)
    return A


def _exact(m, k, c, t, u, dt) -> np.ndarray:
    """x at every sample at 30 digits: Z = [x, v, x0, v0, u, u'] with Z' = [[A, B, 0], [0, 0, 1], [0, 0, 0]] Z,
    exact for an input linear between the samples (taken on the uniform grid s dt); one exponential steps a
    sample."""
    mp.mp.dps = 30
    n = len(m)
    D = 2 * n + 2
    A = _state_matrix(m, k, c, lambda v: mp.mpf(str(v)))
    Aug = mp.zeros(D + 2, D + 2)
    for i in range(D):
        for j in range(D):
            Aug[i, j] = A[i][j]
    Aug[D - 1, D] = 1  # v0' = u
    Aug[D, D + 1] = 1
    h = mp.mpf(dt)
    E = mp.expm(Aug * h)
    z = mp.zeros(D + 2, 1)
    out = np.zeros((t.size, n))
    for s in range(t.size - 1):
        z[D] = mp.mpf(u[s])
        z[D + 1] = (mp.mpf(u[s + 1]) - mp.mpf(u[s])) / h
        z = E * z
        out[s + 1] = [float(z[i]) for i in range(n)]
    return out


def _lsim(m, k, c, t, u) -> np.ndarray:
    n = len(m)
    A = np.array(_state_matrix(m, k, c, float))
    B = np.zeros((2 * n + 2, 1))
    B[2 * n + 1, 0] = 1.0
    C = np.hstack([np.eye(n), np.zeros((n, n + 2))])
    return lsim((A, B, C, np.zeros((n, 1))), u, t, interp=True)[1]


@pytest.mark.slow
def test_a_measured_record_is_at_least_as_accurate_as_lsim_against_mpmath():
    """Issue 21's accuracy floor on a small case: 4 masses, 2500 samples of a smoothed random record (times
    k 1e-4 as a file gives them, not exactly uniform). Before the fix derive's error was about 1.3 times
    lsim's (the step matrix rounded to double, a million steps accumulating it, k / m rounded twice, the slope
    taken over the sample's float interval); now it carries the exact step's solution to about one rounding."""
    text, m, k, c = _chain(4)
    model = loads(text)
    num = dv.numeric(model)
    N, dt = 2500, 1e-4
    t = dt * np.arange(N)
    u = np.convolve(np.random.default_rng(7).standard_normal(N), np.ones(8) / 8, mode="same")
    u[0] = 0.0
    ex = [Excitation("base_acceleration", None, "signal", 1.0, record=Record("r", t, u))]
    solver, runs, _ = simulate(model, num.network, num.char.degree, ex, t_end=float(t[-1]))
    tt, x = histories(solver, runs, solver.aug.X[: model.n])
    x = x[:, np.concatenate([[True], np.diff(tt) > 0])].T
    ref = _exact(m, k, c, t, u, dt)
    scale = np.max(np.abs(ref))
    err = np.max(np.abs(x - ref)) / scale
    err_lsim = np.max(np.abs(_lsim(m, k, c, t, u) - ref)) / scale
    assert err <= err_lsim
    assert err < 1e-15, (err, err_lsim)


def test_the_refined_recurrence_carries_the_exact_recurrence_to_one_rounding():
    """``_refined(_recurrence(...))`` against the same recurrence in exact rationals (the step matrix and the
    inputs taken as the exact doubles they are): a lightly damped rotation, 600 steps."""
    rng = np.random.default_rng(3)
    D, N = 4, 600
    th = 0.3
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    Phi = np.zeros((D, D))
    Phi[:2, :2] = 0.9995 * R
    Phi[2:, 2:] = 0.999 * R.T
    Phi[0, 2] = 1e-3  # coupled, not normal
    Gam = rng.standard_normal((D, 2)) * 1e-2
    w = rng.standard_normal((N, 2))
    E = np.hstack([Phi, Gam])
    Y = shocks._recurrence(Phi, np.zeros(D), w @ Gam.T, N)
    plain = Y.copy()
    Y = shocks._refined(E, np.zeros_like(E), Y, w)
    F = [[Fraction(float(v)) for v in row] for row in E]
    y = [Fraction(0)] * D
    exact = np.zeros((N + 1, D))
    for s in range(N):
        z = y + [Fraction(float(w[s, 0])), Fraction(float(w[s, 1]))]
        y = [sum((F[i][j] * z[j] for j in range(D + 2)), Fraction(0)) for i in range(D)]
        exact[s + 1] = [float(v) for v in y]
    scale = np.max(np.abs(exact))
    assert np.max(np.abs(Y - exact)) <= 2 * np.finfo(float).eps * scale
    assert np.max(np.abs(plain - exact)) > np.max(np.abs(Y - exact))  # the refinement did something


@pytest.mark.parametrize("long_double", [True, False])
def test_the_step_matrix_is_exact_to_far_below_double_rounding(monkeypatch, long_double):
    """``expm_pair`` (hi + lo) against mpmath's exponential of the same matrix at 40 digits: the long-double
    Taylor polynomial and the arb fallback (where long double is double) both, on a chain's augmented matrix
    (unbalanced: displacement columns 1e4 times the velocity ones) and on a stiff one (arb either way)."""
    monkeypatch.setattr(shocks, "_LONG", long_double and shocks._LONG)
    text, *_ = _chain(3)
    model = loads(text)
    num = dv.numeric(model)
    ex = [Excitation("base_acceleration", None, "half_sine", 1.0, 0.01)]
    A = shocks._augment(model, num.network, shocks.system(num.network, num.char.degree), ex).A
    stiff = A.copy()
    stiff[0, 0] = -3e5  # a 3 us time constant: ||A h|| in the thousands
    mp.mp.dps = 40
    for M, h in ((A, 1e-4), (stiff, 0.0165)):
        hi, lo = shocks.expm_pair(M, h)
        ref = mp.expm(mp.matrix(M.tolist()) * mp.mpf(h))
        err = max(abs(ref[i, j] - mp.mpf(hi[i, j]) - mp.mpf(lo[i, j])) for i in range(M.shape[0])
                  for j in range(M.shape[1]))
        assert float(err) <= 1e-18 * float(mp.mnorm(ref, 1)), (h, float(err))


def test_the_arb_step_matrix_waits_for_another_threads_flint_precision():
    """flint's working precision is global: a thread restoring its own (here 53 bits, held under the shared
    lock) must not lower the 128 bits of an arb exponential computed meanwhile in another (a sweep's chunk
    threads run transient metrics side by side). The exponential waits for the lock, then is exact."""
    import threading

    import flint

    from derive.core.exact import FLINT_CONTEXT

    A = np.array([[0.0, 1.0], [-4.0, -0.1]])
    got: list = []
    with FLINT_CONTEXT:
        before, flint.ctx.prec = flint.ctx.prec, 53
        t = threading.Thread(target=lambda: got.append(shocks._arb_expm(A, 0.37)))
        t.start()
        t.join(0.3)
        assert t.is_alive() and not got  # waiting for the lock, not computing at 53 bits
        flint.ctx.prec = before
    t.join(30)
    hi, lo = got[0]
    mp.mp.dps = 40
    E = mp.expm(mp.matrix(A.tolist()) * mp.mpf(0.37))  # the float h the exponential was given
    err = max(abs(mp.mpf(hi[i, j]) + mp.mpf(lo[i, j]) - E[i, j]) for i in range(2) for j in range(2))
    assert err < 1e-30
