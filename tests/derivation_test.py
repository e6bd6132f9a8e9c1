"""Symbolic identities of the derivation, exact (canonical forms compared, no floating point)."""
from __future__ import annotations

import pytest
import sympy as sp

from derive.core.derivation import (LAMBDA, OMEGA, assemble, derive, generic_characteristic, numeric,
                               paper_determinant_forms)
from derive.core.impedance import reduction_symbolic


def _zero(expr) -> bool:
    return sp.cancel(sp.expand(expr)) == 0


def test_adjugate_times_Z_is_Q_identity(paper, three_mass):
    for model in (paper, three_mass):
        d = derive(model)
        Z = d.Z(LAMBDA)
        prod = d.char.adj_matrix(LAMBDA) * Z - d.char.Q(LAMBDA) * sp.eye(model.n)
        assert all(_zero(e) for e in prod)


def test_Q_is_det_Z_by_an_independent_method(paper):
    d = derive(paper)
    assert _zero(d.Z(LAMBDA).det(method="berkowitz") - d.char.Q(LAMBDA))


def test_paper_determinant_sums_equal_the_generic_delta():
    s, ch = generic_characteristic(2)
    forms = paper_determinant_forms()
    for k, mats in forms.items():
        assert sp.expand(sum(M.det() for M in mats) - ch.delta[k]) == 0
    assert ch.delta[4] == 1


def test_paper_determinant_sums_with_the_physical_coefficients(paper):
    d = derive(paper)
    sub = {sp.Symbol(k): v for k, v in d.coefficients.items()}
    for k, mats in paper_determinant_forms().items():
        assert _zero(sum(M.det() for M in mats).xreplace(sub) - d.char.delta[k])


def test_delta_in_physical_symbols(paper):
    d = derive(paper)
    m1, m2, b, b1, c0, c1 = (d.symbols[k] for k in ("m1", "m2", "b", "b1", "c0", "c1"))
    assert _zero(d.char.delta[3] - ((b + b1) / m1 + b1 / m2))
    assert _zero(d.char.delta[0] - c0 * c1 / (m1 * m2))
    assert _zero(d.char.delta[2] - (b * b1 / (m1 * m2) + c1 / m1 + (c0 + c1) / m2))


def test_symbolic_derivation_evaluates_to_the_numeric_one(paper, three_mass):
    for model in (paper, three_mass):
        d, n = derive(model), numeric(model)
        sub = {d.symbols[k]: v for k, v in model.values().items()}
        assert [sp.cancel(x.xreplace(sub)) for x in d.char.delta] == list(n.char.delta)
        for k, v in d.coefficients.items():
            assert v.xreplace(sub) == n.coefficients[k]


def test_W1_is_Omega1_times_Omega2():
    a = sp.symbols("a0:5", positive=True)
    from derive.core.stability import indices

    s, W, Om, alpha = indices(a)
    assert sp.cancel(W[0] - Om[0] * Om[1]) == 0
    assert sp.cancel(W[1] - Om[1] * Om[2]) == 0
    assert all(sp.cancel(w * al - 1) == 0 for w, al in zip(W, alpha))


@pytest.mark.slow
def test_reduction_is_the_schur_complement(paper, three_mass):
    """Fully symbolic for the paper; for three masses with the numbers in and omega symbolic (still exact)."""
    for model in (paper, three_mass):
        d = derive(model)
        net = d.network
        sub = {} if model is paper else {d.symbols[k]: v for k, v in model.values().items()}
        K = net.C - OMEGA**2 * net.M + sp.I * OMEGA * net.B
        o = model.mass_names.index(model.impedance.output)
        rest = [i for i in range(model.n) if i != o]
        schur = K[o, o] - (K.extract([o], rest) * K.extract(rest, rest).inv(method="LU") * K.extract(rest, [o]))[0, 0]
        c, b = reduction_symbolic(model)
        m = d.mass_symbols[o]
        diff = (schur + OMEGA**2 * m - (c + sp.I * OMEGA * b)).xreplace(sub)
        assert sp.cancel(sp.together(diff)) == 0


def test_assemble_matches_the_paper_equations(paper):
    net = assemble(paper, paper.values())
    # force form: m1 x1'' = b (x0' - x1') + b1 (x2' - x1') + c1 (x2 - x1)
    assert net.B.tolist() == [[25000, -5000], [-5000, 5000]]
    assert net.C.tolist() == [[2000, -2000], [-2000, 25000]]
    assert list(net.b0) == [20000, 0] and list(net.c0) == [0, 23000]
