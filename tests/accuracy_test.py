"""Accuracy at the edges (issue 20): frequency responses against exact rational arithmetic.

The oracle builds K_aug(i w) over [base, coordinates] straight from the element list (each element's
incidence vector with its ratio) in exact rationals, at the given float frequency (a rational), and solves it
over QQ(i) with FLINT; it shares nothing with derive's assembly, polynomials or solves. The tolerances are
what a backward-stable evaluation allows: about u kappa(K) against the scale of the quantity's own parts
(the receptances' largest entry; the base elements' forces for a transmitted force), never the scale of a
difference of near-equal terms.
"""
from __future__ import annotations

import re
from fractions import Fraction

import flint
import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

import derive
from random_networks import network_toml, networks
from derive.core import response as rsp
from derive.errors import ModelError
from derive.outputs import sections
from derive.outputs.report import render

U = np.finfo(float).eps / 2

# --------------------------------------------------------------------------- the exact oracle


def _q(x) -> flint.fmpq:
    x = Fraction(x)
    return flint.fmpq(x.numerator, x.denominator)


def _c(re, im) -> complex:
    return complex(int(re.p) / int(re.q), int(im.p) / int(im.q))


def exact_responses(model, w: float) -> dict:
    """Every response at the float ``w`` exactly, rounded once, in derive's layout, with conditioning data.

    ``H[j, i]``: X_i for a unit force on coordinate j; ``ft[j]`` the force on the base for it; ``ft_base`` the
    force on the base per unit base acceleration; ``motion`` X_i / X_0; ``kappa`` = kappa_1(K(i w));
    ``forces[j]``: the sum of the moduli of the base elements' forces in channel j (the last: base channel).
    """
    W = Fraction(w)
    names = ["base", *model.dofs]
    at = {nm: i for i, nm in enumerate(names)}
    m = len(names)
    Re = [[Fraction(0)] * m for _ in range(m)]
    Im = [[Fraction(0)] * m for _ in range(m)]
    for nm, ms in model.masses:
        Re[at[nm]][at[nm]] -= W * W * Fraction(ms)
    elems = []
    for e in model.elements:
        v = Fraction(e.value)
        g = [Fraction(0)] * m
        g[at[e.nodes[1]]] += 1
        g[at[e.nodes[0]]] -= Fraction(e.ratio)
        z = {"spring": (v, 0), "damper": (0, W * v), "inerter": (-W * W * v, 0)}[e.kind]
        elems.append((z, g))
        for i in range(m):
            for j in range(m):
                Re[i][j] += z[0] * g[i] * g[j]
                Im[i][j] += z[1] * g[i] * g[j]
    n = m - 1
    A = flint.fmpq_mat(2 * n, 2 * n)
    for i in range(n):
        for j in range(n):
            A[i, j] = A[n + i, n + j] = _q(Re[i + 1][j + 1])
            A[i, n + j], A[n + i, j] = -_q(Im[i + 1][j + 1]), _q(Im[i + 1][j + 1])
    rhs = flint.fmpq_mat(2 * n, n + 1)
    for i in range(n):
        rhs[i, i] = 1
        rhs[i, n], rhs[n + i, n] = -_q(Re[i + 1][0]), -_q(Im[i + 1][0])  # K X = -K_x0 (unit base displacement)
    X = A.solve(rhs)
    col = lambda c: [(flint.fmpq(1) if c == n else flint.fmpq(0), flint.fmpq(0))] + [  # noqa: E731
        (X[i, c], X[n + i, c]) for i in range(n)]  # [x0, x] of channel c
    s = _q(-1 / (W * W))  # per unit base acceleration
    out = {"H": np.empty((n + 1, n), dtype=complex), "ft": np.empty(n, dtype=complex),
           "forces": np.zeros(n + 1), "motion": np.empty(n, dtype=complex)}
    for c in range(n + 1):
        y = col(c)
        fr = fi = flint.fmpq(0)  # the force on the base: -(row 0 of K_aug) . y
        for (zr, zi), g in elems:
            if g[0] == 0:
                continue
            dr = sum((_q(g[i]) * y[i][0] for i in range(m) if g[i]), flint.fmpq(0))
            di = sum((_q(g[i]) * y[i][1] for i in range(m) if g[i]), flint.fmpq(0))
            er, ei = _q(zr) * dr - _q(zi) * di, _q(zr) * di + _q(zi) * dr  # the element's force z d
            fr, fi = fr - _q(g[0]) * er, fi - _q(g[0]) * ei
            out["forces"][c] += abs(_c(er, ei)) * abs(float(g[0]))
        k = s if c == n else flint.fmpq(1)
        out["H"][c] = [_c(k * y[i][0], k * y[i][1]) for i in range(1, m)]
        if c < n:
            out["ft"][c] = _c(fr, fi)
        else:
            out["ft_base"] = _c(k * fr, k * fi)
            out["motion"] = np.array([_c(y[i][0], y[i][1]) for i in range(1, m)])
            out["forces"][c] *= abs(float(s))
    Kf = np.array([[complex(float(Re[i][j]), float(Im[i][j])) for j in range(1, m)] for i in range(1, m)])
    out["kappa"] = np.abs(Kf).sum(axis=0).max() * np.abs(out["H"][:n]).sum(axis=1).max()
    out["zscale"] = float(np.abs(Kf).sum(axis=1).max())
    return out


def check(fr, k: int, o: dict, c: float = 100.0) -> None:
    """derive's responses at grid point k against the oracle, within c u kappa of their parts' scale."""
    n = len(fr.names)
    tol = c * U * max(o["kappa"], 1.0)
    H = fr.H[:, :, k]
    assert np.max(np.abs(H[:n] - o["H"][:n])) <= tol * np.max(np.abs(o["H"][:n])), ("H", fr.omega[k])
    assert np.max(np.abs(H[n] - o["H"][n])) <= tol * np.max(np.abs(o["H"][n])) + tol * np.max(
        np.abs(o["H"][:n])) * o["zscale"] / fr.omega[k] ** 2, ("H base", fr.omega[k])
    ft = fr.transmitted[:, k]
    assert np.all(np.abs(ft[:n] - o["ft"]) <= tol * o["forces"][:n]), ("ft", fr.omega[k], ft[:n], o["ft"])
    assert abs(ft[n] - o["ft_base"]) <= tol * o["forces"][n], ("ft base", fr.omega[k], ft[n], o["ft_base"])


# --------------------------------------------------------------------------- networks of the issue


MAXWELL_CHAIN = network_toml({f"m{i}": 10.0 for i in range(1, 5)},
                      [("spring", "base", "m1", 1000.0), ("spring", "base", "q", 500.0), ("damper", "q", "m1", 50.0),
                       ("spring", "m1", "m2", 1000.0), ("spring", "m2", "m3", 1000.0),
                       ("spring", "m3", "m4", 1000.0)], nodes=["q"])


def _undamped(n: int, damper: float | None = None) -> str:
    els = [("spring", "base", "m1", 1000.0)] + [("spring", f"m{i}", f"m{i + 1}", 500.0) for i in range(1, n)]
    if damper is not None:
        els.append(("damper", "m1", "m2", damper))
    return network_toml({f"m{i}": [1.0, 2.0, 1.0, 3.0, 1.0][(i - 1) % 5] for i in range(1, n + 1)}, els)


def test_transmitted_force_of_a_maxwell_chain_is_exact_at_low_frequency():
    """Before: z0 . X - z00 lost accuracy as 1/w^2 (N = 5 solves): -40.0000317 at 1e-4, -40.245 at 1e-6
    against the exact -40.00000003 and -40.000000000003."""
    model = derive.loads(MAXWELL_CHAIN)
    fr = derive.analyze(model).frequency_response(np.array([1e-6, 1e-4, 1e-3, 1.0, 30.0, 1e6]))
    for k, w in enumerate(fr.omega):
        o = exact_responses(model, w)
        assert abs(fr.transmitted[-1, k] - o["ft_base"]) <= 1e-14 * abs(o["ft_base"]), (w, fr.transmitted[-1, k])
        check(fr, k, o)


@pytest.mark.parametrize("n", [2, 5])  # the polynomial route and the solves route
def test_an_undamped_resonance_at_a_float_frequency_is_the_exact_finite_value(n):
    """Before: within rounding of a natural frequency, inf (N = 2) or O(1) errors; now the exact value at the
    given float (finite: it is no exact pole)."""
    model = derive.loads(_undamped(n))
    a = derive.analyze(model)
    w0 = np.array([m.natural_frequency for m in a.spectrum.oscillatory()])
    w = np.concatenate([w0, np.nextafter(w0, 0), np.nextafter(w0, np.inf), w0 * (1 + 1e-9)])
    fr = a.frequency_response(w)
    assert np.all(np.isfinite(fr.H)) and np.all(np.isfinite(fr.transmitted))
    for k, wk in enumerate(w):
        o = exact_responses(model, wk)
        assert o["kappa"] > 1e8  # ill-conditioned: a backward-stable solve alone would be good to u kappa only
        assert np.allclose(fr.H[:, :, k], o["H"], rtol=1e-14, atol=0), wk
        assert np.allclose(fr.transmitted[:n, k], o["ft"], rtol=1e-14, atol=0)
        assert np.allclose(fr.transmitted[n, k], o["ft_base"], rtol=1e-14, atol=0)


LIGHT_ONE = network_toml({"m1": 45.4}, [("spring", "base", "m1", 64800.0), ("damper", "m1", "base", 1.2e-7)])


@pytest.mark.parametrize("text", [LIGHT_ONE, _undamped(2, damper=1e-6), _undamped(5, damper=1e-6)])
def test_a_lightly_damped_resonance_is_as_accurate_as_its_conditioning_allows(text):
    """Modes with damping ratios 3.5e-11 .. 1e-8: at and around resonance within 100 u kappa; by the
    polynomials (N <= 4) the exact value at the float (before: 1.2e-6 relative at the one-mass resonance, the
    float sum c - w^2 m + i w b cancelling)."""
    model = derive.loads(text)
    a = derive.analyze(model)
    modes = a.spectrum.oscillatory()
    assert max(m.damping_ratio for m in modes) < 1e-7
    w0 = np.array([m.natural_frequency for m in modes])
    w = np.concatenate([w0, w0 * (1 + 1e-8), w0 * (1 - 1e-6), w0 * (1 + 1e-4)])
    fr = a.frequency_response(w)
    n = model.n
    for k, wk in enumerate(w):
        o = exact_responses(model, wk)
        check(fr, k, o)
        if n <= 4:
            assert np.allclose(fr.H[:, :, k], o["H"], rtol=1e-13, atol=0), wk
            assert np.allclose(fr.transmitted[:, k], [*o["ft"], o["ft_base"]], rtol=1e-13, atol=0), wk


LEVERS_APART = network_toml({f"m{i}": 1.0 for i in range(1, 5)},
                            [("spring", "base", f"m{i}", 100.0) for i in range(1, 5)]
                            + [("spring", "base", "q1", 100.0), ("inerter", "base", "q1", 1.0, 0.3)], nodes=["q1"])


@pytest.mark.parametrize("compiled", [False, True])
def test_transmitted_force_where_levers_disagree_is_exact_at_high_frequency(compiled, monkeypatch):
    """The spring moves q1 with the base, the inerter (ratio 0.3) with 0.3 of it: no rigid trial motion.
    Before, by both solve routes: the static trial motion left z0 . U and the inerter's residual cancelling
    as w^2: 4.49e-10 at 1e6 against the exact 4.490000000449e-10 (hypothesis' falsifying example of the
    random-network test below), 1e-10 of the force scale off at 1e5 and 1e6."""
    if compiled:
        monkeypatch.setattr(rsp, "COMPILED_MIN", 1)
    model = derive.loads(LEVERS_APART, source="random.toml")
    fr = derive.analyze(model).frequency_response(np.array([1e-6, 1e-2, 1.0, 30.0, 1e3, 1e5, 1e6]))
    for k, w in enumerate(fr.omega):
        o = exact_responses(model, w)
        check(fr, k, o)
        assert abs(fr.transmitted[-1, k] - o["ft_base"]) <= 1e-14 * o["forces"][-1], (w, fr.transmitted[-1, k])


# --------------------------------------------------------------------------- random networks


@pytest.mark.slow
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(networks(max_masses=4, damping_scales=(1.0, 1.0, 1e-4, 1e-8)),  # lightly damped modes too
       st.lists(st.floats(-6.0, 6.0), min_size=4, max_size=4), st.sampled_from([0.0, 1e-12, 1e-6]))
def test_random_networks_agree_with_exact_rational_arithmetic_from_1e_6_to_1e6(model, logw, near):
    agree_with_the_oracle(model, logw, near)


def agree_with_the_oracle(model, logw, near) -> None:
    """On log-spaced random frequencies, both ends and at (or ``near``, relatively) every natural frequency."""
    try:
        a = derive.analyze(model)
    except ModelError:  # e.g. a node whose only stiff connection cancels: not this test's concern
        return
    modes = [m.natural_frequency * (1 + near) for m in a.spectrum.oscillatory()]
    w = np.array(sorted(10.0 ** np.array(logw + [-6.0, 6.0]))
                 + [x for x in modes if 1e-6 <= x <= 1e6])
    fr = a.frequency_response(w)
    for k, wk in enumerate(w):
        try:
            o = exact_responses(model, wk)
        except ZeroDivisionError:  # an exact pole at this float
            continue
        check(fr, k, o)


# --------------------------------------------------------------------------- NaN where numbers belong


def test_a_lever_ratio_of_1e15_gives_a_finite_general_solution():
    """Before: the modal form was refused (eigenvectors scaled by 1e15 rad/s looked ill-conditioned) and the
    matrix exponential of the unbalanced state matrix overflowed to NaN, while the report exited 0."""
    model = derive.loads(_hydromount_text().replace("ratio = 60.0", "ratio = 1e15"))
    a = derive.analyze(model)
    net = a.numeric.network
    lam = sp.Symbol("lam")
    K = net.M * lam**2 + net.B * lam + net.C
    for v in model.variants:
        gs = a.general_solution(v.name)
        assert np.all(np.isfinite(gs.x)) and np.all(np.isfinite(gs.v))
        scale = np.max(np.abs(gs.x))
        assert np.max(np.abs(gs.x[: model.n, 0] - [float(x) for x in v.x_init])) <= 1e-12 * scale
        # each free mode solves K(lambda) w = 0 (the exact K at 30 digits): the modal form is a true one
        for root, vec in gs.modal:
            Kl = np.array(sp.N(K.subs(lam, sp.Float(root.real, 30) + sp.I * sp.Float(root.imag, 30)), 30)
                          .evalf(30).tolist(), dtype=complex)
            wv = np.array(vec)
            if np.max(np.abs(wv)) > 0:
                assert np.max(np.abs(Kl @ wv)) <= 1e-6 * np.max(np.abs(Kl)) * np.max(np.abs(wv))


def _hydromount_text() -> str:
    from importlib.resources import files
    return (files("derive") / "presets" / "hydromount.toml").read_text()


def test_a_mass_on_an_inerter_of_value_zero_puts_no_nan_in_the_report():
    """Before: |K*| of both schemes is 0 at the output there, and 0/0 printed "agrees to nan"."""
    text = network_toml({"m1": 10.0, "m2": 1.0}, [("spring", "base", "m1", 1000.0), ("damper", "base", "m1", 10.0),
                                          ("inerter", "base", "m2", 0.0)])
    a = derive.analyze(derive.loads(text))
    md = render(a, "md", ctx=sections.build(a))
    assert not re.search(r"\bnan\b", md, flags=re.I)
    assert "they agree too" in md and "differs by up to" not in md  # not "it does not: differs by up to 0 %"


@pytest.mark.slow
def test_the_matrix_exponential_route_is_balanced_and_matches_an_ode_solver():
    """A critically damped mode (a defective double root) takes the matrix-exponential route, now applied to
    the balanced state matrix; against scipy's Radau on the same equations of motion."""
    text = network_toml({"m1": 1.0}, [("spring", "base", "m1", 1.0e4), ("damper", "base", "m1", 200.0)]) + (
        '\n[[variants]]\nname = "I"\nloads = [ { kind = "force", on = "m1", amplitude = 50.0, omega = 15.7 } ]\n'
        'initial = { x = [0.01], v = [-0.3] }\n')
    model = derive.loads(text)
    a = derive.analyze(model)
    t = np.linspace(0.0, 0.2, 101)
    gs = a.general_solution("I", t)
    assert gs.method == "expm"

    def f(tt, y):  # m x'' + b x' + k x = 50 sin(15.7 t)
        return [y[1], 50.0 * np.sin(15.7 * tt) - 200.0 * y[1] - 1.0e4 * y[0]]

    ref = solve_ivp(f, (0.0, 0.2), [0.01, -0.3], method="Radau", t_eval=t, rtol=1e-12, atol=1e-14)
    assert np.allclose(gs.x[0], ref.y[0], rtol=0, atol=1e-9 * np.max(np.abs(ref.y[0])))
