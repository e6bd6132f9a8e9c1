"""The report corpus (issue 18): realistic networks whose reports must typeset cleanly; the checker itself.

The slow tests build each report (``derive report --format md,tex,pdf``) into its own ``tmp_path`` and assert
that :func:`corpus_check.check_report` finds nothing. The fast tests hold the checker to good and bad
snippets, so that each check can fail.
"""
from __future__ import annotations

import importlib.util
import json
import shutil
import sys
from pathlib import Path

import pytest

import derive

HERE = Path(__file__).resolve().parent


def _load_checker():
    name = "corpus_check"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, HERE / "corpus_check.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


cc = _load_checker()
CORPUS = cc.corpus()
HAVE_TEX = all(shutil.which(x) for x in ("latexmk", "pdffonts", "pdfinfo"))
needs_tex = pytest.mark.skipif(not HAVE_TEX, reason="TeX Live / poppler-utils not installed")


# ------------------------------------------------------------------------------------------- the corpus


def test_corpus_has_the_networks_the_issue_asks_for():
    want = {"paper", "hydromount", "two_stage_mount", "vehicle_3mass", "network_inerter_ratio", "chain3",
            "chain6", "chain12", "full5", "names"}
    assert want <= set(CORPUS)
    assert len(CORPUS) >= 9


@pytest.mark.parametrize("name", sorted(set(CORPUS) - {"paper", "hydromount"}))
def test_corpus_file_is_valid(name):
    m = derive.load(CORPUS[name])
    assert m.impedance is not None and m.impedance.output in m.mass_names
    assert m.variants
    lines = CORPUS[name].read_text(encoding="utf-8").splitlines()
    tables = [i for i, ln in enumerate(lines) if ln.startswith("[")]
    nodes = [i for i, ln in enumerate(lines) if ln.startswith("nodes")]
    assert bool(nodes) == bool(m.nodes)
    assert all(i < tables[0] for i in nodes), "nodes = [...] must come before any table"


def test_corpus_shapes():
    load = lambda n: derive.load(CORPUS[n])  # noqa: E731
    for n, size in (("chain3", 3), ("chain6", 6), ("chain12", 12)):
        m = load(n)
        assert len(m.mass_names) == size and len(m.elements) == 2 * size
        assert {e.kind for e in m.elements} == {"spring", "damper"}
        assert all(1 <= float(v) <= 100 for v in (dict(m.masses).values()))
    full = load("full5")
    pairs = {frozenset(e.nodes) for e in full.elements}
    assert len(full.mass_names) == 5 and len(pairs) == 15 and len(full.elements) == 30
    two = load("two_stage_mount")
    assert {"engine", "subframe"} <= set(two.mass_names) and "fluid" in two.nodes
    assert any(e.kind == "inerter" and float(e.ratio) != 1 for e in two.elements)
    veh = load("vehicle_3mass")
    assert {"engine", "body", "wheel"} <= set(veh.mass_names) and veh.nodes
    net = load("network_inerter_ratio")
    assert any(e.kind == "inerter" and "base" not in e.nodes for e in net.elements)
    assert sum(float(e.ratio) != 1 for e in net.elements) >= 2
    names = load("names")
    assert {"m_engine", "M2", "mu"} <= set(names.mass_names)
    assert {"k_front_left", "b_12", "eta", "kappa_1", "c_0"} <= {e.name for e in names.elements}
    assert {"omega_road", "nu"} <= {ld.symbol for v in names.variants for ld in v.loads}


@pytest.mark.slow
@needs_tex
@pytest.mark.parametrize("name", list(CORPUS))
def test_corpus_report_is_clean(name, tmp_path, preset_report):
    """Each report built by its own test (one derive run, one LaTeX run): the workers share the corpus. The
    presets' reports are the worker's shared build (the committed reports' tests compare the same one)."""
    if name in ("paper", "hydromount"):
        folder = preset_report(name)
    else:
        folder = tmp_path / name
        cc.build(CORPUS[name], folder, in_process=True)  # derive in this worker: no second start of Python
    problems = cc.check_report(folder, max_pages=cc.PAGE_LIMITS.get(name))
    if problems:
        head = f"{len(problems)} problem(s) in the {name} report:\n"
        pytest.fail(head + "\n".join(problems), pytrace=False)


# ------------------------------------------------------------------------------------------ the checker


GOOD_TEX = r"""\documentclass{article}
\begin{document}
\section{Model}
The engine sits on the fluid of the mount % a comment: $x_{engine}$ is not checked
(mass $m_{\mathrm{engine}}$, coordinate $x_{\mathrm{fluid}}$, $\text{engine share}$,
$k_{\mathrm{front,left}}$).
\begin{align*}
Q(\lambda) &= \lambda^{2} + 62000 \lambda + 1.05 \\ &\quad \left(\mathrm{engine}\right) 2.5 \cdot 10^{5}
\end{align*}
\begin{figure}[ht]\centering
\includegraphics[width=0.5\linewidth]{figures/schematic.pdf}
\caption{The network.}
\end{figure}
Version 1.0 in text is fine, and so is 50\% $x$.
\section{Roots \& stability}
\subsection*{Variant idle}
\end{document}
"""

BAD_TEX = r"""\documentclass{article}
\begin{document}
\section{Model}
$f_{luid}$ and $e_ngine$ and $x_{engine}$ and $m_{rubber}$ and \(2 engine\)
\begin{equation}
Q(\lambda) = 1.0 \lambda^{2} + 62000.0 \lambda
\end{equation}
\[ \mathrm{fluid} + x = 3.0 \]
\begin{center}\includegraphics{figures/a.pdf}\end{center}
\begin{figure}\includegraphics{figures/b.pdf}\end{figure}
\section{Roots}
\end{document}
"""

NAMES = ["engine", "fluid", "k_rubber", "m1", "k_front_left", "eta", "mu"]


def test_name_check_passes_good_latex():
    assert cc.name_problems(GOOD_TEX, NAMES) == []


def test_name_check_finds_split_and_bare_names():
    got = cc.name_problems(BAD_TEX, NAMES)
    text = "\n".join(got)
    assert "'fluid' split into a subscript: f_{luid}" in text
    assert "'engine' split into a subscript: e_ngine" in text
    # x_{engine} (a subscript of italic letters), m_{rubber}, 2 engine in \( \): products of letters
    assert sum("'engine' set as a product" in p for p in got) == 2
    assert sum("'rubber' set as a product" in p for p in got) == 1
    assert all(p.startswith("split-name: report.tex:4:") for p in got)
    assert len(got) == 5  # \mathrm{fluid} on line 8 is fine


def test_name_check_words():
    assert cc.checked_words(NAMES) == ["engine", "fluid", "rubber", "front", "left", "eta", "mu"]
    # \left, \eta, \mu, \zeta, \theta are commands, not the names
    assert cc.name_problems(r"$\left( \eta + \mu + \zeta + \theta \right)$", NAMES) == []
    got = cc.name_problems(r"$e t a + m_{u}$", ["eta", "mu"])
    assert len(got) == 1 and got[0].startswith("split-name: report.tex:1: 'mu' split")


def test_name_check_markdown():
    md = "The engine: $\\mathrm{engine}$, `$x_{engine}$` is code.\n```math\nx_{engine} + f_{luid}\n```\n"
    got = cc.name_problems(md, ["engine", "fluid"], file="report.md", markdown=True)
    assert [p.split(":")[:3] for p in got] == [["split-name", " report.md", "3"]] * 2


def test_dot_zero_check():
    assert cc.dot_zero_problems(GOOD_TEX) == []
    got = cc.dot_zero_problems(BAD_TEX)
    assert [p.split("   [")[0] for p in got] == [
        "dot-zero: report.tex:6: 1.0", "dot-zero: report.tex:6: 62000.0", "dot-zero: report.tex:8: 3.0"]
    md = "Version 2.0 $a = 1.0$ and\n```math\nb = 62000.0\n```\n`c = 3.0` $d = 1.05$"
    assert [p.split("   [")[0] for p in cc.dot_zero_problems(md, file="report.md", markdown=True)] == [
        "dot-zero: report.md:1: 1.0", "dot-zero: report.md:3: 62000.0"]


def test_math_spans():
    t = (r"a $x$ \$ b $$y$$ \(z\) \[w\] \begin{gather*}v\end{gather*} "
         r"\begin{tabular}{l}u\\[2pt]\end{tabular} % $c$")
    assert [t[i:j] for i, j in cc.tex_math_spans(t)] == ["x", "y", "z", "w", "v"]


def test_figure_check():
    assert cc.figure_problems(GOOD_TEX) == []
    assert cc.figure_problems(BAD_TEX) == [
        "figure: report.tex:9: figures/a.pdf is not in a figure environment",
        "figure: report.tex:10: figures/b.pdf is in a figure without \\caption"]


LOG = r"""This is pdfTeX, Version 3.141592653
Overfull \hbox (1.5pt too wide) in paragraph at lines 3--4
[]\T1/lmr/m/n/10 ok
Overfull \hbox (12.3pt too wide) in paragraph at lines 5--6
[]\T1/lmr/m/n/10 The long line
Overfull \hbox (130.537pt too wide) detected at line 9
[]
Overfull \hbox (4.2pt too wide) in alignment at lines 10--12
[1] [2 <figures/a.pdf>]
Overfull \vbox (3.0pt too high) has occurred while \output is active
! Undefined control sequence.
<recently read> \foo
l.14 \foo
"""
LOG_TEX = ("1\n2\n3\n4\nThe long line\nof text\n\\begin{gather*}\na = b + c\n\\end{gather*}\ncell & cell\n"
           "11\n12\n13\n\\foo\n")


def test_log_check():
    got = cc.log_problems(LOG, LOG_TEX)
    assert [p.split(":")[0] for p in got] == [
        "latex-error", "overfull-hbox", "overfull-hbox", "overfull-hbox", "overfull-vbox"]
    assert got[0] == "latex-error: report.log: ! Undefined control sequence. (l.14 \\foo)"
    assert "12.3pt too wide in paragraph at lines 5--6 (page 1)   [report.tex: l.5: The long line of text]" \
        in got[1]
    assert "130.537pt too wide detected at line 9 (page 1)   [report.tex: l.8: a = b + c]" in got[2]
    assert not any("1.5pt" in p for p in got)
    assert got[4].startswith(
        "overfull-vbox: report.log: 3pt too high has occurred while \\output is active (page 3)")
    assert max(b["pt"] for b in cc.overfull_boxes(LOG)) == 130.537


def test_section_check():
    md = "# Title\n\n## 1. Model\n\n```\n## not a heading\n```\n## 2. Roots & stability\n### Variant idle\n"
    assert cc.section_problems(md, GOOD_TEX) == []
    got = cc.section_problems(md, BAD_TEX)
    assert got[0].startswith("sections: report.md/report.tex: section 2: Markdown has 'roots & stability', "
                             "LaTeX has 'roots'")
    assert "subsection 1: Markdown has 'variant idle', LaTeX has none" in got[1]
    got = cc.md_sections("## 8. Design map (the file's \\[sweep\\])\n")  # Markdown's escapes
    assert got == ["design map (the file's [sweep])"]
    assert cc.tex_sections(r"\section{A\_b \texorpdfstring{$x$}{x}}\section*{Don\textquoteright{}t}") == [
        "a_b $x$", "don't"]


@needs_tex
def test_type3_check(tmp_path):
    mpl = pytest.importorskip("matplotlib")
    mpl.use("Agg")
    import matplotlib.pyplot as plt

    for fonttype in (3, 42):
        with mpl.rc_context({"pdf.fonttype": fonttype}):
            fig, ax = plt.subplots(figsize=(2, 1))
            ax.set_title("x")
            fig.savefig(tmp_path / f"f{fonttype}.pdf")
            plt.close(fig)
    assert cc.type3_fonts(tmp_path / "f3.pdf")
    assert cc.type3_fonts(tmp_path / "f42.pdf") == []
    assert cc.page_count(tmp_path / "f3.pdf") == 1


def test_check_report_on_a_folder(tmp_path):
    """The checks on a report folder written by hand: no PDF, a log, a bad LaTeX and a Markdown text."""
    (tmp_path / "_latex").mkdir()
    (tmp_path / "_latex" / "report.log").write_text(LOG)
    (tmp_path / "report.tex").write_text(BAD_TEX)
    (tmp_path / "report.md").write_text("## 1. Model\n$x_{fluid} = 1.0$\n## 2. Roots\n")
    model = {"masses": {"engine": 1.0}, "nodes": ["fluid"], "elements": [{"name": "k_rubber"}],
             "variants": [{"loads": [{"symbol": "eta"}]}]}
    (tmp_path / "results.json").write_text(json.dumps({"model": model}))
    build = {"params": "x.toml", "rc": 4, "stderr": "derive: LaTeX failed"}
    (tmp_path / "_build.json").write_text(json.dumps(build))
    got = cc.check_report(tmp_path, max_pages=3)
    cats = [p.split(":")[0] for p in got]
    assert cats[:2] == ["build", "pdf"] and got[0].endswith("exited 4: derive: LaTeX failed")
    for c in ("latex-error", "overfull-hbox", "overfull-vbox", "figure", "split-name", "dot-zero"):
        assert c in cats, c
    assert any(p.startswith("split-name: report.md:2: 'fluid'") for p in got)
    assert any(p.startswith("dot-zero: report.md:2: 1.0") for p in got)
    assert "sections" not in cats
