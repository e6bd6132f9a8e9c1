"""Particular solutions: exact residuals in the coupled and the decoupled equations."""
from __future__ import annotations

import pytest
import sympy as sp

from derive.core.derivation import T, derive, numeric
from derive.errors import ResonanceError
from derive.core.model import loads
from derive.core.solution import per_mass_amplitudes, steady_state



def _x(terms, coordinate, w_of):
    return sum((t.sin * sp.sin(w_of(t) * T) + t.cos * sp.cos(w_of(t) * T) for t in terms if t.coordinate == coordinate),
               sp.S.Zero)


def _loads_signal(model, net, variant, w_of):
    """g_j(t), the whole per-mass right-hand side, built independently from the loads."""
    n = model.n
    g = [sp.S.Zero] * n
    idx = {m: i for i, m in enumerate(model.mass_names)}
    for ld in variant.loads:
        w = w_of(ld)
        f = sp.sin if ld.shape == "sin" else sp.cos
        sig = ld.amplitude * f(w * T + ld.phase)
        if ld.kind == "base_acceleration":
            x0 = sp.integrate(sp.integrate(sig, T), T)  # zero mean: no constants for a pure harmonic
            x0d = sp.diff(x0, T)
            for j in range(n):
                g[j] += (net.b0[j] * x0d + net.c0[j] * x0) / net.M[j, j]
        else:
            j = idx[ld.on]
            g[j] += sig / (net.M[j, j] if ld.kind == "force" else 1)
    return g


def _coupled_residual(model, net, terms, variant, w_of):
    x = [_x(terms, c, w_of) for c in model.coordinates]
    g = _loads_signal(model, net, variant, w_of)
    out = []
    for i in range(model.n):
        m = net.M[i, i]
        lhs = sp.diff(x[i], T, 2) + sum(net.B[i, j] / m * sp.diff(x[j], T) + net.C[i, j] / m * x[j]
                                         for j in range(model.n))
        out.append(sp.expand(lhs - g[i]))
    return out


def _canonical_zero(expr) -> bool:
    """Zero as a function of t: the coefficient of every sin(w t), cos(w t) cancels to 0 exactly.

    The expression is linear in those functions, so each coefficient is a derivative after replacing them
    by placeholders; a remainder free of them must cancel too.
    """
    expr = expr.replace(lambda e: isinstance(e, (sp.sin, sp.cos)) and e.args[0].is_Add, sp.expand_trig)
    trig = sorted((a for a in expr.atoms(sp.sin, sp.cos) if a.has(T)), key=str)
    marks = [sp.Dummy() for _ in trig]
    lin = expr.xreplace(dict(zip(trig, marks)))
    rest = lin.xreplace({m: 0 for m in marks})
    return all(sp.cancel(sp.together(sp.diff(lin, m))) == 0 for m in marks) and sp.cancel(rest) == 0


def test_numeric_steady_state_has_exact_zero_residual(paper, three_mass):
    for model in (paper, three_mass):
        n = numeric(model)
        for v in model.variants:
            ss = steady_state(model, n.network, n.char, v)
            for r in _coupled_residual(model, n.network, ss.terms, v, lambda t: t.omega):
                assert _canonical_zero(r)


@pytest.mark.slow
def test_symbolic_steady_state_has_exact_zero_residual(paper):
    d = derive(paper)
    v = paper.variants[1]
    ss = steady_state(paper, d.network, d.char, v, symbolic_frequency=True)
    w_of = lambda t: sp.Symbol(t.symbol, positive=True)  # noqa: E731
    for r in _coupled_residual(paper, d.network, ss.terms, v, w_of):
        assert _canonical_zero(r)


@pytest.mark.slow
def test_Q_of_D_on_the_solution_is_the_decoupled_rhs(paper):
    d = derive(paper)
    v = paper.variants[1]
    ss = steady_state(paper, d.network, d.char, v, symbolic_frequency=True)
    w_of = lambda t: sp.Symbol(t.symbol, positive=True)  # noqa: E731
    for c in paper.coordinates:
        x = _x(ss.terms, c, w_of)
        Qx = sum(d.char.delta[k] * sp.diff(x, T, k) for k in range(5))
        rhs = _x(ss.rhs, c, w_of)
        assert _canonical_zero(Qx - rhs)


def test_decoupled_rhs_is_adjugate_applied_to_the_loads(paper):
    """sum_j adj(Z(D))_ij g_j computed by differentiating the load signals (an independent route)."""
    n = numeric(paper)
    v = paper.variants[1]
    ss = steady_state(paper, n.network, n.char, v)
    g = _loads_signal(paper, n.network, v, lambda ld: ld.omega)
    for i, c in enumerate(paper.coordinates):
        r = sum(coef * sp.diff(g[j], T, k) for j in range(2) for k, coef in enumerate(n.char.adj[i][j]))
        assert _canonical_zero(r - _x(ss.rhs, c, lambda t: t.omega))


def test_paper_eq7_rhs_coefficients(paper):
    """(7): x1 rhs = (-10 eta^2 + 25000/7) sin + (5000/7) eta cos + 125000 mu sin - 50000 cos (exact)."""
    n = numeric(paper)
    ss = steady_state(paper, n.network, n.char, paper.variants[0], symbolic_frequency=True)
    eta, mu = sp.symbols("eta mu", positive=True)
    got = {(t.coordinate, t.symbol): (sp.expand(t.sin), sp.expand(t.cos)) for t in ss.rhs}
    assert got[("x1", "eta")] == (-10 * eta**2 + sp.Rational(25000, 7), sp.Rational(5000, 7) * eta)
    assert got[("x1", "mu")] == (125000 * mu, -50000)
    assert got[("x2", "mu")] == (625000 * mu, 2 * mu**2 - 50000)


UNDAMPED = """
[masses]
m = 1.0
[[elements]]
name = "k"
kind = "spring"
between = ["base", "m"]
value = 4.0
[[variants]]
name = "on resonance"
loads = [ { kind = "force", on = "m", amplitude = 1.0, omega = 2.0 } ]
"""


def test_resonance_is_a_clear_error_not_a_zero_division():
    model = loads(UNDAMPED)
    n = numeric(model)
    with pytest.raises(ResonanceError, match="natural frequency"):
        steady_state(model, n.network, n.char, model.variants[0])
    import derive

    a = derive.analyze(model)  # the rest of the analysis still stands
    assert a.steady["on resonance"] is None and "grows without bound" in a.resonance["on resonance"]
    assert a.spectrum.marginal and not a.stability.hurwitz


def test_phase_and_amplitudes(paper):
    n = numeric(paper)
    Gr, Gi = per_mass_amplitudes(paper, n.network, paper.variants[0].loads[:1], sp.Rational(157, 10))
    assert (Gr[0], Gi[0]) == (0, -10)  # 10 sin(wt) = Re(-10 i e^{iwt})
