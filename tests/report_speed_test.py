"""Issue 23 item 1 (the report and the notebook sooner): what the speed-ups must not change.

The figures are the same bytes whether the figure process gets their data twins at once or in parts (the quick
ones first, a design map later); a PDF compiled with the cross-reference files an earlier run kept is the PDF
of a compilation from scratch; a notebook's figures are the same pixels with the shared mathtext parse; the
paper check the notebook command computes beside the kernel is the one the kernel would compute.
"""
from __future__ import annotations

import functools
import io
import shutil
import subprocess

import pytest

from derive.outputs import figures, painter, plots

needs_tex = pytest.mark.skipif(shutil.which("pdflatex") is None or shutil.which("latexmk") is None,
                               reason="TeX Live is not installed")


@pytest.fixture(scope="module")
def data(paper_analysis):
    return figures.figure_data(paper_analysis), figures.frame(paper_analysis)


def test_quick_and_slow_twins_are_the_whole_set(paper_analysis, data):
    d, _ = data
    quick, slow = figures.figure_data(paper_analysis, "quick"), figures.figure_data(paper_analysis, "slow")
    assert "sweep_map" in slow and "sweep_map" not in quick  # the paper's file has a [sweep]: its design map
    assert set(quick) | set(slow) == set(d) and not set(quick) & set(slow)


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_figures_sent_in_parts_are_the_same_bytes(data, tmp_path, workers):
    """Before: a second paint() was a second job the figure process never read (paint(..., more=True) did not
    exist); now the parts are drawn as they come, by drawers of their own."""
    d, fr = data
    # six of the figures (the design map, the dearest, left out): the parts' logic, not each figure, is tested
    d = {k: d[k] for k in [k for k in d if k != "sweep_map"][:6]}
    names = list(d)
    first, second, third = names[:3], names[3:4], names[4:]
    with painter.Painter(workers=2).start() as p:
        p.paint(d, fr, tmp_path / "once", ("svg", "pdf"))
        assert p.wait() == names
    with painter.Painter(workers=workers).start() as p:
        p.paint({k: d[k] for k in first}, fr, tmp_path / "parts", ("svg", "pdf"), more=True)
        p.paint({k: d[k] for k in second}, fr, tmp_path / "parts", ("svg", "pdf"), more=True)
        p.paint({k: d[k] for k in third}, fr, tmp_path / "parts", ("svg", "pdf"))
        assert sorted(p.wait()) == sorted(names)
    once = sorted((tmp_path / "once").iterdir())
    assert len(once) == 2 * len(d)
    for f in once:
        assert f.read_bytes() == (tmp_path / "parts" / f.name).read_bytes(), f.name
    assert not painter._DRAWERS


def test_parts_in_process_draw_every_figure(data, tmp_path):
    d, fr = data
    with painter.Painter(workers=1) as p:  # not started: each part drawn here, at once
        p.paint({"schematic": d["schematic"]}, fr, tmp_path, ("svg",), more=True)
        p.paint({"criterion": d["criterion"]}, fr, tmp_path, ("svg",))
        assert p.wait() == ["schematic", "criterion"]
    assert sorted(f.name for f in tmp_path.iterdir()) == ["criterion.svg", "schematic.svg"]


def test_an_unfinished_job_ends_with_the_painter(data, tmp_path):
    """The caller fails between two parts: closing the painter still ends the figure process and its drawers."""
    d, fr = data
    p = painter.Painter(workers=2).start()
    p.paint({"schematic": d["schematic"]}, fr, tmp_path, ("svg",), more=True)
    p.close(kill=True)
    assert p._proc is None and p._sender is None


def _png(draw) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = draw(plt)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight")  # as the notebook's inline backend prints a figure
    plt.close(fig)
    return buf.getvalue()


def test_a_notebook_figure_is_the_same_pixels_with_the_shared_parse(data, monkeypatch):
    """matplotlib's own parse (one cache per renderer) and derive's shared one give the same PNG, the first time
    a label is parsed and when it comes from the shared cache."""
    from matplotlib.mathtext import MathTextParser

    d, fr = data
    plots._share_mathtext()
    shared = MathTextParser.__dict__["_parse_cached"]
    if not hasattr(shared, "__wrapped__"):
        pytest.skip("another matplotlib: its own cache only")
    monkeypatch.setattr(plots, "_SCALED_PARSE", False)  # as in a notebook's kernel (no _mpl())

    def draw(plt):
        return plots.plot_criterion.__wrapped__(d["criterion"], fr, plt)

    monkeypatch.setattr(MathTextParser, "_parse_cached", functools.lru_cache(50)(shared.__wrapped__))
    theirs = _png(draw)
    monkeypatch.setattr(MathTextParser, "_parse_cached", shared)
    first, again = _png(draw), _png(draw)
    assert theirs == first == again


def test_the_mathtext_parse_is_keyed_by_the_mathtext_settings(monkeypatch):
    """A notebook that changes mathtext's fonts gets a parse in the new fonts, not the one kept before."""
    import matplotlib
    from matplotlib.font_manager import FontProperties
    from matplotlib.mathtext import MathTextParser

    plots._share_mathtext()
    monkeypatch.setattr(plots, "_SCALED_PARSE", False)
    prop = FontProperties(size=10, math_fontfamily="custom")
    with matplotlib.rc_context({"mathtext.fontset": "custom", "mathtext.rm": "DejaVu Sans"}):
        sans = MathTextParser("path").parse(r"$\mathrm{Wm}$", 72, prop)
    with matplotlib.rc_context({"mathtext.fontset": "custom", "mathtext.rm": "DejaVu Serif"}):
        serif = MathTextParser("path").parse(r"$\mathrm{Wm}$", 72, prop)
    fonts = {g[0].fname.rsplit("/", 1)[-1] for g in sans.glyphs}, {g[0].fname.rsplit("/", 1)[-1] for g in serif.glyphs}
    assert fonts == ({"DejaVuSans.ttf"}, {"DejaVuSerif.ttf"})


_DOC = r"""\documentclass{article}
\usepackage[hidelinks]{hyperref}
\begin{document}
\section{One}\label{one}
See section~\ref{two} on page~\pageref{two}.
\newpage
\section{Two}\label{two}
Back to section~\ref{one}.
\end{document}
"""


@needs_tex
@pytest.mark.slow
def test_a_pdf_compiled_with_kept_cross_references_is_the_same(tmp_path, monkeypatch):
    """The second compilation of the same document starts from the cross-references the first kept: one engine
    run instead of two, and the same bytes as a compilation from scratch (the cache off)."""
    from derive.outputs import render

    runs: list[bool] = []
    engine = render._engine_run

    def counted(cmd, *args):
        runs.append("-draftmode" in cmd)
        return engine(cmd, *args)

    monkeypatch.setattr(render, "_engine_run", counted)
    made = {}
    for case, cache in (("scratch", "off"), ("first", str(tmp_path / "cache")), ("second", str(tmp_path / "cache"))):
        monkeypatch.setenv("DERIVE_CACHE", cache)
        d = tmp_path / case
        d.mkdir()
        (d / "doc.tex").write_text(_DOC, encoding="utf-8")
        runs.clear()
        render.compile_pdf(d, "doc")
        made[case] = ((d / "doc.pdf").read_bytes(), list(runs))
        assert sorted(p.name for p in d.iterdir()) == ["doc.pdf", "doc.tex"]  # no aux left behind
    assert made["scratch"][1] == made["first"][1] == [True, False]  # a draft run, then the one that settles
    assert made["second"][1] == [False]
    assert made["scratch"][0] == made["first"][0] == made["second"][0]
    text = subprocess.run(["pdftotext", str(tmp_path / "second" / "doc.pdf"), "-"], capture_output=True,
                          text=True).stdout
    assert "See section 2 on page 2" in text  # the references resolved, not ??

    # another document is not given the first one's cross-references
    monkeypatch.setenv("DERIVE_CACHE", str(tmp_path / "cache"))
    d = tmp_path / "other"
    d.mkdir()
    (d / "doc.tex").write_text(_DOC.replace(r"\newpage", r"\newpage\newpage x\newpage"), encoding="utf-8")
    runs.clear()
    render.compile_pdf(d, "doc")
    assert runs[0] is True
    text = subprocess.run(["pdftotext", str(d / "doc.pdf"), "-"], capture_output=True, text=True).stdout
    assert "See section 2 on page 3" in text


@pytest.mark.slow
def test_the_notebook_prefetch_is_what_the_kernel_looks_up(tmp_path, monkeypatch):
    """The paper check computed beside the kernel lands under the key of the kernel's own call (its model read
    by load_params), with the value an uncached computation gives."""
    from derive.audit import paper as audit
    from derive.core.analysis import analyze
    from derive.core.cache import MISSING, lookup
    from derive.core.model import preset
    from derive.outputs import notebook

    monkeypatch.setenv("DERIVE_CACHE", str(tmp_path / "cache"))
    nb = notebook.build(preset("paper"), tmp_path)
    pid = notebook._prefetch(nb, tmp_path)
    assert pid is not None
    notebook._reap(pid)
    model = notebook.load_params("paper", {}, here=tmp_path)
    kept = lookup("check-paper", f"False|{model!r}")
    assert kept is not MISSING
    assert kept == audit._report_data(analyze(model), False)
    other = notebook.build(preset("hydromount"), tmp_path)
    assert notebook._prefetch(other, tmp_path) is None  # nothing of its kernel's is kept on disk
