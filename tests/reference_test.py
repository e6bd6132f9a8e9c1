"""Reference values: the paper's printed numbers (to their printed digits) and those of an independent hand
derivation of the model."""
from __future__ import annotations

import json

import pytest
import sympy as sp
from numpy.testing import assert_allclose

# (quantity, printed value, printed decimals) as the paper prints them under eq. (7)
PAPER_DELTA = [(0, "8214285.7", 1), (1, "109821428.5", 1), (2, "17882500.0", 1), (3, "312571.4", 1)]
PAPER_INDICES = [
    ("s", 0, "0.45934", 5), ("s", 1, "351.3482", 4), ("s", 2, "17882500.0", 1),
    ("Omega", 0, "82.1062", 4), ("Omega", 1, "9.31579", 5), ("Omega", 2, "5463.4921", 4),
    ("W", 0, "764.8852", 4), ("W", 1, "50896.7935", 4),
]
MODEL_MD_ROOTS = [-312514.2082983, -50.23536880, -6.909175729, -0.07572934559]
MODEL_MD = {
    "Delta": [8214285.714285714, 109821428.5714285, 17882500, 312571.4285714285],
    "s": [0.4593477262, 351.3482633, 17882500], "W": [764.8851691, 50896.79350],
    "Omega": [82.10623523, 9.315798818, 5463.492127],
}


def _truncated_or_rounded(value, printed: str, decimals: int) -> bool:
    """The paper sometimes truncates (109821428.5) and sometimes rounds (8214285.7)."""
    p = sp.Rational(printed)
    ulp = sp.Rational(1, 10**decimals)
    v = sp.Rational(value)
    return abs(v - p) <= ulp / 2 or (0 <= v - p < ulp)


@pytest.mark.parametrize("k,printed,dec", PAPER_DELTA)
def test_paper_delta(paper_analysis, k, printed, dec):
    assert _truncated_or_rounded(paper_analysis.numeric.char.delta[k], printed, dec)


@pytest.mark.parametrize("name,i,printed,dec", PAPER_INDICES)
def test_paper_stability_indices(paper_analysis, name, i, printed, dec):
    assert _truncated_or_rounded(getattr(paper_analysis.stability, name)[i], printed, dec)


def test_model_md_values(paper_analysis):
    a = paper_analysis
    assert_allclose([float(x) for x in a.numeric.char.delta[:4]], MODEL_MD["Delta"], rtol=1e-15)
    for key in ("s", "W", "Omega"):
        assert_allclose([float(x) for x in getattr(a.stability, key)], MODEL_MD[key], rtol=1e-9)
    # the hand derivation prints 10 significant digits for most roots: agree to them
    assert_allclose([r.real for r in a.spectrum.roots], MODEL_MD_ROOTS, rtol=1e-9)
    assert all(r.imag == 0 for r in a.spectrum.roots)
    # the hand derivation's -312514.2082983 is off in its last digits: Vieta (sum of roots = -Delta_3) settles it
    assert sum(r.real for r in a.spectrum.roots) == pytest.approx(-float(a.numeric.char.delta[3]), rel=1e-15)
    assert a.spectrum.roots[0].real == pytest.approx(-312514.20829756, rel=1e-13)


def test_paper_coefficients(paper_analysis):
    c = paper_analysis.numeric.coefficients
    assert (c["b10"], c["b11"], c["b12"], c["b20"]) == (250000, 312500, 62500, 0)
    assert (c["c10"], c["c11"], c["c12"]) == (0, 25000, 25000)
    assert (c["b21"], c["b22"], c["c20"], c["c21"], c["c22"]) == tuple(
        sp.Rational(x, 7) for x in (500, 500, 2300, 200, 2500))


def test_verdicts_never_call_a_necessary_test_sufficient(paper_analysis):
    crit = {c.key: c for c in paper_analysis.stability.criteria}
    assert crit["paper_W_necessary"].logic == "necessary"
    assert crit["paper_s_chain"].logic == "necessary"
    assert crit["hurwitz"].logic == "necessary and sufficient"
    assert crit["paper_W_margin"].logic == "heuristic"
    assert crit["hutchinson_kurtz"].logic == "sufficient"


def test_model_md_counterexample_is_caught():
    from derive.core.stability import assess
    from derive.core.spectrum import spectrum

    a = [1, 1, sp.Rational(3, 2), 1, 1]
    st = assess(a)
    assert st.verdict("paper_W_necessary") and not st.hurwitz and not st.verdict("quartic_exact")
    roots = spectrum(a).roots
    assert max(r.real for r in roots) == pytest.approx(0.1834, abs=1e-3)


def test_hutchinson_converse_fails():
    from derive.core.stability import assess
    from derive.core.spectrum import spectrum

    a = [1, 4, 6, 4, 1]  # (l + 1)^4
    assert not assess(a).verdict("hutchinson_kurtz")
    sp_ = spectrum(a)
    assert sp_.all_real and sp_.modes[0].multiplicity == 4


@pytest.mark.slow
def test_analyze_json_document(capsys):
    from derive.cli import main  # the command in this process: what it prints is what is checked

    assert main(["analyze", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["schema"] == "derive.results/1"
    assert set(doc) >= {"model", "coefficients", "characteristic", "stability", "variants", "impedance"}
    assert set(doc["coefficients"]) == {f"{p}{i}{j}" for p in "bc" for i in (1, 2) for j in (0, 1, 2)}
    assert doc["stability"]["hurwitz"] is True and doc["stability"]["aperiodic"] is True
    assert doc["characteristic"]["Delta"][2] == 17882500.0
    t = doc["variants"]["II"]["terms"]
    assert {(x["coordinate"], x["omega"]) for x in t} == {(c, w) for c in ("x1", "x2") for w in (15.7, 5.7, 34.2)}
    imp = doc["impedance"]
    assert imp["output"] == "m2" and imp["omega"] == 62.8 and imp["m"] == 70.0
    assert imp["criterion"]["holds"] is True and imp["criterion"]["bound"] == pytest.approx(2 * (imp["c"] * 70) ** 0.5)
