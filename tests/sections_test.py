"""The report's content (derive.outputs.sections): chosen from what the network is, long mathematics broken by
width, names as one symbol each, numbers as a journal prints them. The PDFs of the corpus are checked against
the LaTeX log in corpus_test.py; these tests check the content itself, without TeX."""
from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import derive
from derive.core.formatting import Latexer
from derive.core.names import coordinate_sub, mass_tex, tex_name
from derive.outputs import formulas, sections
from derive.outputs.mathbreak import break_sum, width
from derive.outputs.report import render

CORPUS = Path(__file__).parent / "data" / "corpus"


def _analysis(name: str):
    return derive.analyze(derive.preset(name) if name in ("paper", "hydromount") else derive.load(CORPUS / f"{name}.toml"))


@pytest.fixture(scope="module")
def rendered():
    out = {}
    for name in ("paper", "hydromount", "chain3", "two_stage_mount", "vehicle_3mass", "names"):
        a = _analysis(name)
        rep = sections.build(a)
        out[name] = (a, rep, {fmt: render(a, fmt, ctx=rep) for fmt in ("md", "tex")})
    return out


@pytest.mark.slow
def test_the_paper_s_two_by_two_forms_appear_exactly_for_the_plain_two_mass_network(rendered):
    for name, (a, _, text) in rendered.items():
        plain2 = a.model.is_plain and a.model.n == 2
        for fmt in ("md", "tex"):
            assert ("vmatrix" in text[fmt]) == plain2, (name, fmt)
            assert ("sums of $2\\times2$ determinants" in text[fmt]) == plain2, (name, fmt)


def test_the_per_mass_form_only_for_plain_networks(rendered):
    for name, (a, _, text) in rendered.items():
        for fmt in ("md", "tex"):
            assert ("Divided by the masses, in the paper's form (1)-(2)" in text[fmt]) == a.model.is_plain, name
            assert ("there is no per-mass form" in text[fmt]) == (not a.model.is_plain), name
            assert (r"\det K(\lambda)/\kappa" in text[fmt]) == (not a.model.is_plain), name


def test_markdown_and_latex_have_the_same_sections_in_the_same_order(rendered):
    for name, (_, rep, text) in rendered.items():
        md = re.findall(r"^## \d+\. (.+)$", text["md"], re.M)
        tex = re.findall(r"^\\section\{(.+)\}$", text["tex"], re.M)
        assert len(md) == len(tex) == len(rep.sections) >= 8, name
        norm = lambda t: re.sub(r"[\\{}$]", "", t)  # noqa: E731 - the escapes differ, the words not
        assert [norm(t) for t in md] == [norm(t) for t in tex], name
        sub_md = re.findall(r"^### (.+)$", text["md"], re.M)
        sub_tex = re.findall(r"^\\subsection\*\{(.+)\}$", text["tex"], re.M)
        assert [norm(t) for t in sub_md] == [norm(t) for t in sub_tex], name


def test_every_figure_is_numbered_captioned_and_referred_to(rendered):
    for name, (_, rep, text) in rendered.items():
        figs = [b for s in rep.sections for b in s.blocks if isinstance(b, sections.Figure)]
        assert [f.number for f in figs] == list(range(1, len(figs) + 1)), name
        assert text["tex"].count(r"\includegraphics") == text["tex"].count(r"\caption{") == len(figs)
        prose = re.sub(r"\*Figure \d+\. .*", "", text["md"])  # the text without the captions
        cited = {int(x) for x in re.findall(r"Figure (\d+)", prose)}
        for lo, hi in re.findall(r"Figures (\d+)-(\d+)", prose):
            cited |= set(range(int(lo), int(hi) + 1))
        for f in figs:
            assert f"*Figure {f.number}. " in text["md"], (name, f.name)
            assert f.number in cited, (name, f.name)


def test_no_trailing_point_zero_and_no_coefficient_one_in_the_maths(rendered):
    for name, (_, _, text) in rendered.items():
        maths = re.findall(r"\$[^$]+\$|\\begin\{align\*\}.*?\\end\{align\*\}", text["tex"], re.S)
        for m in maths:
            assert not re.search(r"(?<![\d.])\d+\.0(?![\d])", m), (name, m[:120])
            assert not re.search(r"(?<![\d.])1\\, \\lambda", m), (name, m[:120])


def test_multi_letter_names_are_one_symbol_everywhere(rendered):
    _, _, text = rendered["two_stage_mount"]
    tex = text["tex"]
    assert r"m_{\mathrm{engine}}" in tex and r"x_{\mathrm{fluid}}" in tex and r"k_{\mathrm{rubber}}" in tex
    assert "f_{luid}" not in tex and "enginem" not in tex and r"\text{k\_rubber}" not in tex
    for word in ("engine", "fluid", "subframe"):  # in maths a word is always upright, inside \mathrm
        for m in re.findall(r"\$[^$]+\$", tex):
            assert not re.search(rf"(?<!\\mathrm{{){word}", m) or r"\mathrm{" + word in m, (word, m)


@pytest.mark.parametrize("name,symbol", [
    ("m1", "m_{1}"), ("b12", "b_{12}"), ("c0", "c_{0}"), ("k_rubber", r"k_{\mathrm{rubber}}"),
    ("k_front_left", r"k_{\mathrm{front,left}}"), ("omega_2", r"\omega_{2}"), ("Omega", r"\Omega"),
    ("eta_road", r"\eta_{\mathrm{road}}"), ("k_mu", r"k_{\mu}"), ("K_Rubber", r"K_{\mathrm{Rubber}}"),
    ("M2", "M_{2}"), ("tyre", r"\mathrm{tyre}"), ("kr2", r"\mathrm{kr2}"), ("b_12", "b_{12}"),
    ("my mass", None), ("a/b", None), ("x)[c](javascript:y)", None)])
def test_one_function_decides_each_name_s_symbol(name, symbol):
    assert tex_name(name) == symbol


def test_masses_and_nodes_get_their_letters():
    assert mass_tex("engine") == r"m_{\mathrm{engine}}" and mass_tex("m2") == "m_{2}"
    assert coordinate_sub("engine", 1) == r"\mathrm{engine}" and coordinate_sub("m2", 2) == "2"
    assert coordinate_sub("m_engine", 1) == r"\mathrm{engine}" and coordinate_sub("fluid", None) == r"\mathrm{fluid}"
    L = Latexer(["engine", "k_rubber"], masses=["engine"])
    e, k = sp.symbols("engine k_rubber", positive=True)
    assert L(e * k) in (r"m_{\mathrm{engine}} k_{\mathrm{rubber}}", r"k_{\mathrm{rubber}} m_{\mathrm{engine}}")


def test_numbers_as_a_journal_prints_them():
    L = Latexer(["eta"])
    eta = sp.Symbol("eta", positive=True)
    assert formulas.num_terms(L, sp.Float(-10.0) * eta**2 + 62000.0) == [r"- 10\, \eta^{2}", "+ 62000"] or \
        formulas.num_terms(L, sp.Float(-10.0) * eta**2 + 62000.0) == ["62000", r"- 10\, \eta^{2}"]
    assert formulas.num_terms(L, eta**2 - sp.Rational(1, 4)) == [r"\eta^{2}", "- 0.25"]


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.integers(1, 999), st.sampled_from(["x", r"\lambda", r"k_{\mathrm{rubber}}"]),
                          st.integers(0, 12)), min_size=1, max_size=60),
       st.floats(15, 60))
def test_a_broken_sum_keeps_every_row_within_its_budget_and_every_term(terms, budget):
    tex = [rf"{c}\, {v}^{{{p}}}" for c, v, p in terms]
    rows = break_sum(r"\Delta_{3}", tex, budget=budget)
    for r in rows:
        body = r.split("&", 1)[1]
        n_terms = body.count(r"\, ")
        assert width(body) <= budget + 0.5 or n_terms == 1, (r, budget)
    joined = " ".join(r.split("&", 1)[1].lstrip("=").replace(r"\quad", "") for r in rows)
    assert joined.count(r"\, ") == len(tex)


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("pdflatex") is None, reason="needs TeX")
def test_every_display_row_fits_the_page_as_tex_measures_it(rendered, tmp_path):
    """The width estimate against TeX itself: every row the builder displays, set in the report's fonts at
    the report's size, is narrower than the text (17 cm). Independent of the estimate that broke the rows."""
    rows = []
    for _, (_, rep, _) in rendered.items():
        for sec in rep.sections:
            for b in sec.blocks:
                if isinstance(b, sections.Display):
                    rows += [rep.latexer.finish(r, "tex").replace("&", "") for r in b.lines]
    body = "\n".join(rf"\setbox0\hbox{{$\displaystyle {r}$}}\typeout{{ROW{k}:\the\wd0}}" for k, r in enumerate(rows))
    doc = (r"\documentclass[10pt,a4paper]{article}\usepackage[T1]{fontenc}\usepackage{lmodern}"
           r"\usepackage[margin=2cm]{geometry}\usepackage{amsmath,amssymb}\begin{document}"
           rf"\typeout{{TEXT:\the\textwidth}}{body}\end{{document}}")
    (tmp_path / "w.tex").write_text(doc, encoding="utf-8")
    subprocess.run(["pdflatex", "-interaction=nonstopmode", "w.tex"], cwd=tmp_path, capture_output=True, timeout=300)
    log = (tmp_path / "w.log").read_text(errors="replace")
    text = float(re.search(r"TEXT:([\d.]+)pt", log).group(1))
    got = {int(k): float(w) for k, w in re.findall(r"ROW(\d+):([\d.]+)pt", log)}
    assert len(got) == len(rows) > 100
    wide = [(w, rows[k][:80]) for k, w in got.items() if w > text]
    assert not wide, wide


def _one_mass(zeta: float) -> str:
    """m = 1 kg on k = 1e4 N/m (omega_n = 100 rad/s) and a damper of damping ratio ``zeta``, forced at 50 rad/s."""
    return (f'title = "one mass"\n[masses]\nm1 = 1.0\n'
            f'[[elements]]\nname = "k"\nkind = "spring"\nbetween = ["base", "m1"]\nvalue = 1.0e4\n'
            f'[[elements]]\nname = "b"\nkind = "damper"\nbetween = ["base", "m1"]\nvalue = {2 * zeta * 100.0}\n'
            '[[variants]]\nname = "I"\nloads = [{ kind = "force", on = "m1", amplitude = 1.0, omega = 50.0 }]\n'
            '[impedance]\noutput = "m1"\nomega = 50.0\n[analysis]\nomega_min = 1.0\nomega_max = 1000.0\n')


def test_a_largest_amplitude_on_a_band_edge_is_named_as_such():
    """The textbook single mass: |X/F| = 1/|k - m w^2 + i b w| peaks at w_n sqrt(1 - 2 zeta^2) when
    zeta < 1/sqrt(2), and falls from w = 0 on otherwise, so its largest value on [1, 1000] rad/s is there
    (zeta = 0.05: 99.75 rad/s) or at the band's lower edge (zeta = 1)."""
    from derive.core.verdicts import peaks

    light = [p for p in peaks(derive.analyze(derive.loads(_one_mass(0.05)))) if p["channel"].startswith("unit force")]
    assert light[0]["where"] == "interior" and abs(light[0]["at"] - 100 * (1 - 2 * 0.05**2) ** 0.5) < 1.5
    heavy = derive.analyze(derive.loads(_one_mass(1.0)))
    p = [p for p in peaks(heavy) if p["channel"].startswith("unit force")][0]
    assert p["where"] == "low" and p["at"] == 1.0 and not p["peaks"]
    assert "(band's lower edge)" in render(heavy, "md") and "(band's lower edge)" not in render(
        derive.analyze(derive.loads(_one_mass(0.05))), "md").split("| unit force")[1].split("\n")[0]
