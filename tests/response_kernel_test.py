"""The frequency response's compiled loops (issue 23 item 2) against independent oracles.

The oracle assembles K_aug(i w) over [base, coordinates] from the element list (each element's incidence
vector with its ratio) in 40-digit mpmath and solves it by mpmath's LU: it shares nothing with derive's
matrices, orderings, polynomials or loops. The compiled routes are called directly on small grids (the public
function takes them only from ``COMPILED_MIN`` frequencies). Tolerances: 1e-13 of each channel's scale where
K(i w) is well conditioned, 100 u kappa beyond (a backward-stable solve allows no better).
"""
from __future__ import annotations

import subprocess
import sys

import mpmath
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import derive
from random_networks import network_toml, networks
from derive.core import response as rsp
from derive.errors import ModelError

U = np.finfo(float).eps / 2


def oracle(model, w: float) -> dict:
    """Every response at the float ``w`` in 40 digits, rounded once, in derive's layout (see accuracy_test)."""
    with mpmath.workdps(40):
        W = mpmath.mpf(w)
        names = ["base", *model.dofs]
        at = {nm: i for i, nm in enumerate(names)}
        m = len(names)
        K = mpmath.matrix(m, m)
        for nm, ms in model.masses:
            K[at[nm], at[nm]] -= W * W * mpmath.mpf(float(ms))
        elems = []
        for e in model.elements:
            v = mpmath.mpf(float(e.value))
            g = [mpmath.mpf(0)] * m
            g[at[e.nodes[1]]] += 1
            g[at[e.nodes[0]]] -= mpmath.mpf(float(e.ratio))
            z = {"spring": v, "damper": 1j * W * v, "inerter": -W * W * v}[e.kind]
            elems.append((z, g))
            for i in range(m):
                for j in range(m):
                    K[i, j] += z * g[i] * g[j]
        n = m - 1
        Kxx = mpmath.matrix([[K[i, j] for j in range(1, m)] for i in range(1, m)])
        X = mpmath.matrix(n, n + 1)
        for c in range(n + 1):  # the unit forces, then a unit base displacement
            rhs = mpmath.matrix([-K[i + 1, 0] if c == n else int(i == c) for i in range(n)])
            x = mpmath.lu_solve(Kxx, rhs)  # (mpmath keeps the factorisation of Kxx)
            for i in range(n):
                X[i, c] = x[i]
        s = -1 / (W * W)  # per unit base acceleration
        H = np.empty((n + 1, n), dtype=complex)
        ft = np.empty(n + 1, dtype=complex)
        forces = np.zeros(n + 1)
        for c in range(n + 1):
            y = [mpmath.mpf(1) if c == n else mpmath.mpf(0)] + [X[i, c] for i in range(n)]
            k = s if c == n else 1
            f = 0
            for z, g in elems:
                if g[0]:
                    e = z * sum(g[i] * y[i] for i in range(m))  # the element's force
                    f -= g[0] * e
                    forces[c] += float(abs(e * g[0] * k))
            H[c] = [complex(k * y[i]) for i in range(1, m)]
            ft[c] = complex(k * f)
        Kf = np.array(Kxx.tolist(), dtype=complex)
        kappa = np.abs(Kf).sum(axis=0).max() * np.abs(H[:n]).sum(axis=1).max()
        return {"H": H, "ft": ft, "forces": forces, "motion": np.array([complex(X[i, n]) for i in range(n)]),
                "kappa": kappa, "zscale": float(np.abs(Kf).sum(axis=1).max())}


def agrees(H, ft, motion, w: float, o: dict, n: int) -> None:
    """One frequency of a route's output (H (n+1, n), ft (n+1,), motion (n,)) against the oracle."""
    tol = max(1e-13, 100 * U * o["kappa"])
    scale = np.max(np.abs(o["H"][:n]))
    assert np.max(np.abs(H[:n] - o["H"][:n])) <= tol * scale, ("H", w)
    assert np.max(np.abs(H[n] - o["H"][n])) <= tol * (np.max(np.abs(o["H"][n])) + scale * o["zscale"] / w**2), \
        ("H base", w)
    assert np.all(np.abs(ft[:n] - o["ft"][:n]) <= tol * o["forces"][:n]), ("ft", w, ft, o["ft"])
    assert abs(ft[n] - o["ft"][n]) <= tol * o["forces"][n], ("ft base", w, ft[n], o["ft"][n])
    assert np.max(np.abs(motion - o["motion"])) <= tol * max(np.max(np.abs(o["motion"])), 1.0), ("motion", w)


def compiled(a, w: np.ndarray, route: str):
    """The compiled polynomial or solve route on ``w``, as (H, ft, motion) per frequency."""
    net, char, names = a.numeric.network, a.numeric.char, a.model.dofs
    n = net.n
    table = lambda: rsp._cached_table(char, net, tuple(names))  # noqa: E731
    if route == "polynomials":
        out, motion = rsp._compiled_polynomials(table(), w, n)
    else:
        out, motion = rsp._compiled_solves(net, w, lambda x: rsp._by_polynomials(table(), x, n))
    out = out.reshape(n + 1, n + 1, w.size)
    return out[:, :n], out[:, n], motion


def check_routes(model, w: np.ndarray, routes) -> None:
    a = derive.analyze(model)
    n = a.numeric.network.n
    for route in routes:
        H, ft, motion = compiled(a, w, route)
        for k, wk in enumerate(w):
            agrees(H[:, :, k], ft[:, k], motion[:, k], wk, oracle(model, float(wk)), n)


def chain(n: int, damping: float = 10.0, order=None) -> str:
    """A base-m1-...-mn chain of springs and dampers; ``order`` lists the masses as the file declares them."""
    order = order or list(range(1, n + 1))
    lines = ["[masses]"] + [f"m{i} = {1.0 + i}" for i in order]
    prev = "base"
    for i in range(1, n + 1):
        for kind, v in (("spring", 1e4 * i), ("damper", damping * i)):
            lines += ["[[elements]]", f'name = "{kind[0]}{i}"', f'kind = "{kind}"', f'between = ["{prev}", "m{i}"]',
                      f"value = {v}"]
        prev = f"m{i}"
    return "\n".join(lines)


W = np.concatenate([np.logspace(-3, 5, 13), [0.5, 7.0, 33.3]])


@pytest.mark.slow
@pytest.mark.parametrize("n", [5, 8])
def test_the_banded_solves_of_a_chain_agree_with_40_digit_arithmetic(n):
    model = derive.loads(chain(n))
    check_routes(model, W, ["solves"])


@pytest.mark.slow
def test_a_chain_declared_out_of_order_is_banded_by_reverse_cuthill_mckee():
    """Masses declared m3, m1, m5, m2, m4: in the file's order K is not narrow, in the RCM order tridiagonal."""
    model = derive.loads(chain(5, order=[3, 1, 5, 2, 4]))
    net = derive.analyze(model).numeric.network
    M, B, C = rsp._matrices(net)[:3]
    pattern = (M != 0) | (B != 0) | (C != 0)
    assert rsp._bandwidth(pattern, np.arange(5)) > 1
    perm, kl = rsp._band(net)
    assert kl == 1 and sorted(perm) == list(range(5))
    check_routes(model, W[::2], ["solves"])


def test_a_zero_diagonal_needs_the_pivoting(monkeypatch):
    """At w = 2 the first diagonal entry k1 + k2 - w^2 m1 is exactly 0: elimination without row exchanges
    divides by zero; K itself is well conditioned there, so the loop itself must solve it (no exact redo)."""
    def no_redo(net, w):
        raise AssertionError(f"redone exactly at {w}")

    monkeypatch.setattr(rsp, "_exact_solve", no_redo)
    model = derive.loads(network_toml({"m1": 1.0, "m2": 1.0, "m3": 2.0},
                               [("spring", "base", "m1", 1.0), ("spring", "m1", "m2", 3.0),
                                ("spring", "m2", "m3", 5.0), ("damper", "m2", "m3", 0.5)]))
    a = derive.analyze(model)
    assert float(a.numeric.network.C[0, 0]) - 4.0 * float(a.numeric.network.M[0, 0]) == 0.0
    check_routes(model, np.array([2.0, 1.0, 3.0]), ["solves"])


@pytest.mark.slow
def test_an_undamped_resonance_at_a_float_frequency_is_exact_by_both_loops():
    """Within rounding of a natural frequency the loops flag the frequency (kappa > 1e8; a cancelling
    denominator), and it is redone exactly: the exact finite value at the given float."""
    els = [("spring", "base", "m1", 1000.0)] + [("spring", f"m{i}", f"m{i + 1}", 500.0) for i in range(1, 5)]
    for n in (3, 5):
        model = derive.loads(network_toml({f"m{i}": [1.0, 2.0, 1.0, 3.0, 1.0][i - 1] for i in range(1, n + 1)}, els[:n]))
        a = derive.analyze(model)
        w0 = np.array([m.natural_frequency for m in a.spectrum.oscillatory()])
        w = np.concatenate([w0, np.nextafter(w0, 0)])
        for route in (["polynomials", "solves"] if n <= 4 else ["solves"]):
            H, ft, motion = compiled(a, w, route)
            assert np.all(np.isfinite(H)) and np.all(np.isfinite(ft)), route
            for k, wk in enumerate(w):
                o = oracle(model, float(wk))
                assert o["kappa"] > 1e8
                assert np.allclose(H[:, :, k], o["H"], rtol=1e-14, atol=0), (route, wk)
                assert np.allclose(ft[:, k], o["ft"], rtol=1e-14, atol=0), (route, wk)


def test_an_exact_pole_is_inf_where_the_polynomials_say():
    """A one-mass resonance at an exactly representable frequency (k / m = 4, w = 2): singular in doubles and
    exactly; the mass's own response is infinite, the decoupled mass's finite (as the numpy routes)."""
    model = derive.loads(network_toml({"m1": 1.0, "m2": 1.0, "m3": 1.0, "m4": 1.0, "m5": 1.0},
                               [("spring", "base", "m1", 4.0), ("spring", "base", "m2", 9.0),
                                ("damper", "base", "m2", 0.5), ("spring", "m2", "m3", 1.0),
                                ("spring", "m3", "m4", 1.0), ("spring", "m4", "m5", 1.0),
                                ("damper", "base", "m5", 1.0)]))
    a = derive.analyze(model)
    w = np.array([2.0, 3.0])
    H, ft, motion = compiled(a, w, "solves")
    net = a.numeric.network
    ref, mref = rsp._by_solves(net, w, lambda x: rsp._by_polynomials(
        rsp._cached_table(a.numeric.char, net, tuple(a.model.dofs)), x, net.n))
    ref = ref.reshape(6, 6, 2)
    assert np.isinf(H[0, 0, 0]) and np.isfinite(H[1, 1, 0]) and not np.isnan(H).any()
    np.testing.assert_array_equal(np.isinf(H), np.isinf(ref[:, :5]))
    fin = np.isfinite(ref[:, :5])
    assert np.allclose(H[fin], ref[:, :5][fin], rtol=1e-13, atol=0)
    agrees(H[:, :, 1], ft[:, 1], motion[:, 1], 3.0, oracle(model, 3.0), 5)


@pytest.mark.slow
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(networks(max_masses=5), st.lists(st.floats(-4.0, 4.0), min_size=3, max_size=3))
def test_random_networks_agree_with_40_digit_arithmetic_by_both_loops(model, logw):
    try:
        a = derive.analyze(model)
    except ModelError:  # e.g. a node whose only stiff connection cancels: not this test's concern
        return
    w = np.array(sorted(10.0 ** np.array(logw)))
    n = a.numeric.network.n
    routes = ["solves"] + (["polynomials"] if n <= rsp.POLY_MAX_N else [])
    for route in routes:
        H, ft, motion = compiled(a, w, route)
        for k, wk in enumerate(w):
            try:
                o = oracle(model, float(wk))
            except ZeroDivisionError:
                continue
            agrees(H[:, :, k], ft[:, k], motion[:, k], wk, o, n)


def test_the_polynomial_loop_agrees_with_40_digit_arithmetic():
    """The paper's two-mass preset and a damped 4-chain, by Horner's rule in the compiled loop."""
    for model in (derive.preset("paper"), derive.loads(chain(4))):
        a = derive.analyze(model)
        n = a.numeric.network.n
        H, ft, motion = compiled(a, W, "polynomials")
        for k, wk in enumerate(W):
            agrees(H[:, :, k], ft[:, k], motion[:, k], wk, oracle(model, float(wk)), n)


@pytest.mark.slow
def test_a_large_batch_takes_the_compiled_loops_and_a_report_grid_does_not(tmp_path):
    """frequency_response from COMPILED_MIN frequencies equals the numpy routes to rounding; 801 frequencies
    (a report's grid) never import numba."""
    for model in (derive.preset("paper"), derive.loads(chain(6))):
        a = derive.analyze(model)
        w = np.logspace(-1, 4, rsp.COMPILED_MIN)
        big = a.frequency_response(w)
        small = a.frequency_response(w[::997])
        assert np.allclose(big.H[:, :, ::997], small.H, rtol=1e-12, atol=0)
        assert np.allclose(big.transmitted[:, ::997], small.transmitted, rtol=1e-12, atol=0)
        assert np.allclose(big.base_motion[:, ::997], small.base_motion, rtol=1e-12, atol=0)
    code = ("import sys, derive; a = derive.analyze(derive.loads(open(sys.argv[1]).read())); "
            "a.frequency_response(); assert 'numba' not in sys.modules")
    for n in (2, 8):
        path = tmp_path / f"chain{n}.toml"
        path.write_text(chain(n))
        subprocess.run([sys.executable, "-c", code, str(path)], check=True)
