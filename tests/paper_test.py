"""check-paper: the search recovers synthetic typos of every kind; the real table is regenerated."""
from __future__ import annotations

import json
from dataclasses import replace

import pytest
import sympy as sp

from derive.core.model import preset
from derive.audit.paper import Item, _Eval, check_paper, closed_form_check, evaluate, load_items, typos

QUANTITIES = ["x:I:x1:eta:sin", "x:I:x1:mu:cos", "x:I:x2:mu:sin", "x:I:x2:eta:cos", "delta:1", "index:W:0"]


def _printed(model, quantities, where="synthetic"):
    """'Print' the numbers of a (mutated) model to 10 significant digits, as the paper does."""
    out = []
    for q in quantities:
        v = evaluate(model, q)
        out.append(Item(where, q, f"{v:.9e}"))
    return out


def _explained(checks):
    return {c.item.quantity: c.as_dict()["explanation"] for c in checks if c.verdict == "mismatch"}  # in Unicode


def test_items_are_transcribed_data():
    items = load_items()
    assert len(items) >= 60
    assert all(isinstance(i.printed, str) for i in items)
    assert {i.where for i in items} >= {"eq. (6)", "eq. (7)", "eq. (8)", "eq. (10)", "stability parameters"}


def test_typos_generates_each_kind():
    t = dict(typos("15.7"))
    assert t["157.7"].startswith("digit") and "1.7" in t and "51.7" in t and "16.7" in t


@pytest.mark.parametrize("element,typo", [("c0", "2300"), ("b1", "50000"), ("c1", "2200")])
def test_recovers_a_digit_typo_in_an_element(element, typo):
    paper = preset()
    es = [replace(e, value=sp.Rational(typo)) if e.name == element else e for e in paper.elements]
    wrong = replace(paper, elements=tuple(es))
    ex = _explained(check_paper(paper, _printed(wrong, QUANTITIES)))
    assert ex and all(f"element {element} = {typo} instead of" in e for e in ex.values()), ex


def test_recovers_a_typo_in_a_load_frequency():
    paper = preset()
    wrong = replace(paper, variants=tuple(
        replace(v, loads=tuple(replace(ld, omega=sp.Rational("15.2")) if ld.symbol == "eta" else ld
                               for ld in v.loads)) for v in paper.variants))
    ex = _explained(check_paper(paper, _printed(wrong, ["x:I:x1:eta:sin", "x:I:x2:eta:cos"])))
    assert ex and all("ω of the load" in e and "15.2 instead of 15.7" in e for e in ex.values()), ex


@pytest.mark.parametrize("edit,expect", [("shape", "taken as sin instead of cos"), ("sign", "opposite sign")])
def test_recovers_a_load_swap_or_sign_flip(edit, expect):
    paper = preset()

    def mutate(ld):
        if ld.symbol != "mu":
            return ld
        return replace(ld, shape="sin") if edit == "shape" else replace(ld, amplitude=-ld.amplitude)

    wrong = replace(paper, variants=tuple(replace(v, loads=tuple(mutate(ld) for ld in v.loads)) for v in paper.variants))
    ex = _explained(check_paper(paper, _printed(wrong, ["x:I:x1:mu:sin", "x:I:x2:mu:cos"])))
    assert ex and all(expect in e for e in ex.values()), ex


def test_recovers_rounded_intermediate_coefficients():
    paper = preset()
    items = [i for i in load_items() if i.quantity.startswith("coef:")]
    rounded = next(ev for lvl, d, ev in __import__("derive.audit.paper", fromlist=["_hypotheses"])._hypotheses(paper, items + [
        Item("s", "delta:0", "1")]) if lvl == 1)
    synthetic = [Item("synthetic", q, f"{rounded(q):.9e}") for q in ("x:I:x2:mu:sin", "delta:2")]
    checks = check_paper(paper, items + synthetic)
    ex = {c.item.quantity: c.explanation for c in checks if c.item.where == "synthetic"}
    assert all(e and "printed (rounded) coefficients" in e for e in ex.values()), ex


def test_a_printed_misprint_is_named():
    paper = preset()
    assert evaluate(paper, "delta:2") == 17882500
    checks = check_paper(paper, [Item("synthetic", "delta:2", "71882500.0")])  # two digits swapped
    assert checks[0].verdict == "mismatch" and "adjacent digits swapped" in checks[0].explanation
    checks = check_paper(paper, [Item("synthetic", "coef:b12", "63500.0")])
    assert checks[0].verdict == "mismatch" and "misprint" in checks[0].explanation
    checks = check_paper(paper, [Item("synthetic", "delta:2", "17832500.0")])  # 2.5 digits: rounding, no search
    assert checks[0].verdict == "rounding" and checks[0].explanation is None


def test_unexplainable_values_say_so():
    checks = check_paper(preset(), [Item("synthetic", "x:I:x1:eta:sin", "0.123456789e-3")])
    assert checks[0].verdict == "mismatch" and checks[0].explanation == "unexplained"


def test_the_paper_table():
    checks = check_paper()
    by = {(c.item.where, c.item.quantity): c for c in checks}
    assert by[("eq. (7)", "delta:2")].verdict == "match"
    assert by[("text after (5)", "coef:b12")].verdict == "mismatch"
    assert "misprint" in by[("text after (5)", "coef:b12")].explanation
    for q in ("x:II:x1:mu:cos", "x:II:x2:mu:sin"):
        assert "taken as sin instead of cos" in by[("eq. (10)", q)].explanation
    for q in ("x:I:x1:mu:sin", "x:I:x2:mu:cos"):
        assert by[("eq. (8)", q)].explanation != "unexplained"
    assert all(c.verdict != "mismatch" or c.explanation for c in checks)


def test_printed_closed_forms_differ_from_the_condensation():
    cf = closed_form_check()
    assert not cf["same_b"] and cf["derived"]["holds"] and not cf["printed"]["holds"]
    assert cf["arrangement"] is None  # no arrangement of the four elements reproduces them


def test_the_printed_closed_forms_belong_to_an_arrangement_with_a_massless_node():
    """Issue 11 item 5: the search with one extra massless node finds where the forms under (11) come from;
    its parameter file, derived by the network pipeline, gives the printed forms symbolically."""
    from derive.core import derivation as dv
    from derive.core.impedance import paper_printed_reduction, reduction_symbolic
    from derive.core.model import loads

    found = closed_form_check()["node_arrangement"]
    assert found is not None
    assert "b between m1 and n" in found["text"] and "c0 between base and m2" in found["text"], found["text"]
    m = loads(found["toml"], source="found.toml")
    assert m.nodes == ("n",)
    c, b = reduction_symbolic(m)
    s = dv.derive(m).symbols
    pc, pb = paper_printed_reduction(*[s[k] for k in ("m1", "b", "b1", "c0", "c1")], dv.OMEGA)
    assert sp.cancel(sp.together(c - pc)) == 0 and sp.cancel(sp.together(b - pb)) == 0


@pytest.mark.parametrize("element,nodes", [("b", ("base", "m2")), ("c1", ("base", "m1")), ("c0", ("m1", "m2"))])
def test_arrangement_search_recovers_a_rewired_element(element, nodes):
    from derive.core.impedance import reduction_symbolic
    from derive.audit.paper import _arrangement_search

    paper = preset()
    es = [replace(e, nodes=nodes) if e.name == element else e for e in paper.elements]
    c, b = reduction_symbolic(replace(paper, elements=tuple(es)))
    found = _arrangement_search(paper, c, b)
    assert found and f"{element}" in found and " and ".join(sorted(nodes)) in found, found


def test_arrangement_search_recovers_a_series_pair():
    """Printed forms made from c1 and b1 in series (a Maxwell element) between m1 and m2."""
    from derive.core import derivation as dv
    from derive.audit.paper import _arrangement_search

    paper = preset()
    s = dv.derive(paper).symbols
    m1, b, b1, c0, c1, w = (*(s[k] for k in ("m1", "b", "b1", "c0", "c1")), dv.OMEGA)
    z = c1 * sp.I * w * b1 / (c1 + sp.I * w * b1)
    k11 = -w**2 * m1 + sp.I * w * b + z
    ks = sp.expand_complex(sp.together(c0 + z - z**2 / k11))
    re, im = ks.as_real_imag()
    found = _arrangement_search(paper, re, im / w)
    assert found and "b1 -- c1" in found.replace("c1 -- b1", "b1 -- c1"), found


@pytest.mark.slow
def test_check_paper_cli_json(capsys):
    from derive.cli import main  # the command in this process: what it prints is what is checked

    assert main(["check-paper", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    keys = {"where", "quantity", "printed", "derived", "rel_error", "digits", "verdict", "explanation"}
    assert all(keys <= set(i) for i in doc["items"])
    assert {i["verdict"] for i in doc["items"]} <= {"match", "rounding", "mismatch"}
    assert len(doc["claims"]) >= 5


def test_eval_rejects_unknown_locators():
    with pytest.raises(KeyError):
        _Eval(preset())("nonsense:1")


@pytest.mark.slow
def test_the_typo_screen_agrees_with_exact_evaluation():
    """The vectorised float pre-filter of the digit-typo search, against the exact value of the same edits."""
    from derive.audit.paper import _hypotheses, _Screen

    paper = preset()
    hyps = [ev for lvl, d, ev in _hypotheses(paper, load_items()) if ev.edit is not None]
    assert len(hyps) > 500
    sample = hyps[::25]
    qs = ["x:I:x1:mu:sin", "x:II:x2:eta:cos", "rhs:I:x1:mu:cos:2", "delta:1", "index:W:0", "coef:b12", "force:II:1:dx0"]
    screen = _Screen(paper, qs, [ev.edit for ev in sample])
    assert set(screen.values) == set(qs)
    for h, ev in enumerate(sample):
        for q in qs:
            try:
                exact = ev(q)
            except ZeroDivisionError:
                continue
            assert screen.values[q][h] == pytest.approx(exact, rel=1e-10, abs=1e-300), (ev.edit, q)
            # and the screen lets the exact value's own printed form through
            assert screen.maybe(Item("s", q, f"{exact:.9e}"), h)


@pytest.mark.slow
def test_the_typo_screen_decides_nothing_itself():
    """check-paper with and without the screen gives the same findings (the screen only skips hopeless edits)."""
    import derive.audit.paper as P

    items = _printed(replace(preset(), elements=tuple(replace(e, value=e.value * 10) if e.name == "c1" else e
                                                      for e in preset().elements)), ["x:I:x1:eta:sin", "delta:1"])
    fast = check_paper(preset(), items)
    real = P._Screen.maybe
    try:
        P._Screen.maybe = lambda self, item, h: True
        slow = check_paper(preset(), items)
    finally:
        P._Screen.maybe = real
    assert [c.as_dict() for c in fast] == [c.as_dict() for c in slow]
    assert all("element c1" in c.explanation for c in fast), [c.explanation for c in fast]
