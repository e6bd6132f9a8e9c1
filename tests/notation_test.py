"""derive's own formulas (criteria, verdicts, errata): typeset in the PDF, GitHub maths in Markdown, Unicode in JSON.

Issue 13 item 9: before, the PDF printed ``1/W_1 + 1/W_2 < 1``, ``alpha_i < 0.4655``, ``sqrt(c m)``,
``0.183 +- 0.983i`` and the machine keys ``x:I:x1:mu:sin``.
"""
from __future__ import annotations

import json
import re
import shutil
import subprocess

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import derive
from derive.core.formatting import md_escape, tex_escape
from derive.core.notation import md, parts, plain, quote, tex
from derive.audit.paper import check_paper, label, load_items
from derive.outputs.report import write_report
from derive.core.verdicts import conclusions

# what the maths looked like as ASCII, and LaTeX that leaked into text
ASCII_MATH = re.compile(r"W_i|W_\d|Omega_|alpha_|sqrt\(|\+-|\bl\^\d|\bs_\d|a_k|\bx:II?:|Q\(lambda\)")
LATEX_LEFT = re.compile(r"[\\{}$^_]")


def _texts(a) -> list[str]:
    """Every notation string an analysis puts into a report."""
    out = []
    for c in a.stability.criteria:
        out += [c.name, c.quantity, c.threshold, c.note, c.source]
    return out + conclusions(a)


def test_every_text_of_the_paper_and_a_3_mass_network_has_a_unicode_form(paper_analysis, three_analysis):
    checks = check_paper()
    texts = _texts(paper_analysis) + _texts(three_analysis)
    texts += [label(c.item.quantity) for c in checks] + [c.explanation for c in checks if c.explanation]
    for s in texts:
        p = plain(s)
        assert not LATEX_LEFT.search(p) and not ASCII_MATH.search(p), (s, p)
    assert plain("Hutchinson-Kurtz $\\Omega_i > 4$") == "Hutchinson-Kurtz Ωᵢ > 4"
    assert plain("$\\lambda^4 + 1.5\\lambda^2$, $0.183 \\pm 0.983i$, $2\\sqrt{c m}$") == "λ⁴ + 1.5λ², 0.183 ± 0.983i, 2√(c m)"


def test_json_keeps_machine_keys_and_gives_the_texts_in_unicode(paper_analysis):
    doc = json.loads(derive.to_json(paper_analysis))
    crit = {c["key"]: c for c in doc["stability"]["criteria"]}
    assert crit["quartic_exact"]["name"] == "Quartic condition 1/W₁ + 1/W₂ < 1"
    assert crit["xie_nie"]["threshold"] == "all < 0.4655 (with all aₖ > 0)"
    item = check_paper(items=[i for i in load_items() if i.quantity == "x:I:x1:mu:sin"])[0].as_dict()
    assert item["quantity"] == "x:I:x1:mu:sin" and item["label"] == "variant I, x₁: amplitude of sin μ t"


@pytest.mark.slow
@settings(max_examples=200, deadline=None)
@given(st.text(min_size=1))
def test_quoted_user_text_is_always_literal(text):
    """A name with $, backslashes or braces never opens maths: each target escapes it as plain text."""
    s = quote(text)
    assert list(parts(s)) == [(False, text)]
    assert tex(s) == tex_escape(text) and md(s) == md_escape(text) and plain(s) == text
    assert list(parts(f"a {s} $x_1$")) == [(False, f"a {text} "), (True, "x_1")]


def test_markdown_maths_has_nothing_html_or_a_table_would_take():
    out = md("Paper: $W_i > 1$ and $a<b$ and $|x|$")
    assert out == r"Paper: $W_i \gt 1$ and $a \lt b$ and $\vert x \vert$"
    for seg in re.findall(r"\$([^$]*)\$", out):
        assert not set(seg) & set("<>|")


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("pdftotext") is None or shutil.which("latexmk") is None, reason="needs TeX")
@pytest.mark.parametrize("which", ["paper", "three"])
def test_the_pdf_typesets_its_formulas(which, paper_analysis, three_analysis, tmp_path, preset_report):
    """Rendered PDF text: no ASCII maths, no machine keys; the errata show labels; metadata are set (the
    paper's report: the worker's shared build of ``derive report paper``)."""
    a = paper_analysis if which == "paper" else three_analysis
    if which == "paper":
        out = preset_report("paper")
    else:
        out = tmp_path / "r"
        write_report(a, out, ("tex", "pdf"))
    text = subprocess.run(["pdftotext", "-layout", str(out / "report.pdf"), "-"], capture_output=True, text=True,
                          check=True).stdout
    hits = sorted(set(ASCII_MATH.findall(text)))
    assert not hits, hits
    assert "Ωᵢ" not in text  # the PDF typesets maths; Unicode sub/superscripts are the JSON's
    tex_src = (out / "report.tex").read_text(encoding="utf-8")
    assert r"$\Omega_i > 4$" in tex_src and r"$W_i > 3$" in tex_src
    if which == "paper":
        assert r"$1/W_1 + 1/W_2 < 1$" in tex_src and r"$\sin \mu t$" in tex_src and "amplitude of" in text
    info = subprocess.run(["pdfinfo", str(out / "report.pdf")], capture_output=True, text=True).stdout
    assert re.search(r"^Title:\s+" + re.escape(a.model.title), info, re.M) and re.search(r"^Subject:\s+\S", info, re.M)
