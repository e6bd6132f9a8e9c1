"""Drawing: the figure process, its failure modes, and the cheaper ways of drawing the same marks and labels."""
from __future__ import annotations

import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from derive import RenderError, figures, painter, plots

ROOT = Path(__file__).resolve().parents[1]


def test_the_drawing_side_does_not_load_sympy():
    """What the figure process is forked with (derive, its CLI, plots, curves) must not pull SymPy in."""
    code = "import sys, derive, derive.cli, derive.outputs.painter, derive.outputs.plots, derive.core.curves; print('sympy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_unicode_log_labels():
    assert plots._sci(r"$\mathdefault{10^{-3}}$") == "10⁻³"
    assert plots._sci(r"$\mathdefault{10^{12}}$") == "10¹²"
    assert plots._sci(r"$\mathdefault{2\times10^{3}}$") == "2×10³"
    assert plots._sci(r"$\mathdefault{-10^{2}}$") == "−10²"
    assert plots._sci(r"$\mathdefault{1}$") == "1"
    assert plots._sci("") == ""
    assert plots._sub("x12") == "x₁₂"


def _loglog(ymin: float, ymax: float):
    plt = plots._mpl()
    fig, ax = plt.subplots()
    w = np.logspace(-0.3, 2.8, 50)
    ax.loglog(w, np.linspace(ymin, ymax, 50))
    return plt, fig, ax


def test_minor_marks_are_the_minor_ticks_matplotlib_would_draw():
    plt, fig, ax = _loglog(1e-9, 1e-3)
    lo, hi = ax.get_xlim()
    want_x = [v for v in ax.xaxis.get_minorticklocs() if lo <= v <= hi]
    lo, hi = ax.get_ylim()
    want_y = [v for v in ax.yaxis.get_minorticklocs() if lo <= v <= hi]
    limits = (ax.get_xlim(), ax.get_ylim())
    plots._minor_marks(fig)
    from matplotlib import lines

    got = {m.get_marker(): m for m in ax.lines}

    assert np.allclose(got[lines.TICKDOWN].get_xdata(), want_x) and len(want_x) > 10
    assert np.allclose(got[lines.TICKLEFT].get_ydata(), want_y) and len(want_y) > 10
    assert ax.xaxis.get_minorticklocs().size == 0 and ax.yaxis.get_minorticklocs().size == 0
    assert (ax.get_xlim(), ax.get_ylim()) == limits  # the marks did not move the limits
    plt.close(fig)


def test_labelled_minor_ticks_are_kept():
    """Under a decade of range matplotlib labels the minor ticks (4.1e3, 4.2e3, ...): those stay real ticks."""
    plt, fig, ax = _loglog(4000.0, 4300.0)
    fig.canvas.draw()
    plots._plain_text(fig)
    before = ax.yaxis.get_minorticklocs()
    plots._minor_marks(fig)
    assert np.array_equal(ax.yaxis.get_minorticklocs(), before) and before.size > 0
    fig.canvas.draw()
    labels = [t.get_text() for t in ax.yaxis.get_ticklabels(minor=True) if t.get_text()]
    assert labels and all("$" not in t for t in labels) and any("×10³" in t for t in labels), labels
    plt.close(fig)


def test_no_mathtext_reaches_the_files():
    for svg in (ROOT / "reports" / "paper" / "figures").glob("*.svg"):
        text = svg.read_text(encoding="utf-8")
        assert "mathdefault" not in text and "$" not in text, svg.name


@pytest.fixture(scope="module")
def data(paper_analysis):
    return figures.figure_data(paper_analysis), figures.frame(paper_analysis)


def test_forked_and_in_process_drawing_give_the_same_bytes(data, tmp_path):
    d, fr = data
    with painter.Painter(workers=1) as p:  # not started: draws here
        p.paint(d, fr, tmp_path / "here", ("svg", "pdf"))
        assert sorted(p.wait()) == sorted(d)
    with painter.Painter(workers=2).start() as p:
        p.paint(d, fr, tmp_path / "forked", ("svg", "pdf"))
        assert sorted(p.wait()) == sorted(d)
    here = sorted((tmp_path / "here").iterdir())
    assert len(here) == 2 * len(d)
    for f in here:
        assert f.read_bytes() == (tmp_path / "forked" / f.name).read_bytes(), f.name


def test_a_failing_figure_is_a_render_error(data, tmp_path):
    d, fr = data
    bad = {"afc": d["afc"], "nonsense": d["afc"]}
    with painter.Painter(workers=2).start() as p:
        p.paint(bad, fr, tmp_path, ("svg",))
        with pytest.raises(RenderError, match="nonsense"):
            p.wait()


def test_after_a_kill_nothing_draws(data, tmp_path):
    d, fr = data
    many = {f"time_v{k}": d["time_v1"] for k in range(1, 121)}  # ~6 s for two drawers: stopped midway
    p = painter.Painter(workers=2).start()
    p.paint(many, fr, tmp_path, ("svg", "pdf"))
    time.sleep(1.0)
    p.close(kill=True)
    seen = sorted(x.name for x in tmp_path.iterdir())
    time.sleep(0.8)
    assert sorted(x.name for x in tmp_path.iterdir()) == seen
    assert len(seen) < 2 * len(many)  # it was indeed stopped before the end


def test_closing_an_idle_painter_is_prompt():
    t = time.perf_counter()
    painter.Painter().start().close()
    assert time.perf_counter() - t < 30  # it waits for matplotlib's import at most, never for a job


def test_schematic_draws_side_by_side_masses_horizontally(paper):
    """The paper's m1 and m2 both sit on the base: c1 and b1 between them run level, box edge to box edge."""
    sch = figures.schematic_data(paper)
    assert sch.nodes["m1"][1] == sch.nodes["m2"][1]
    ends = {name: plots._ends(sch, a, b, off) for name, kind, a, b, off in sch.elements}
    for name in ("c1", "b1"):
        p0, p1 = ends[name]
        assert p0[1] == p1[1] and abs(p1[0] - p0[0]) > 1.0, (name, p0, p1)
    assert ends["c1"][0][1] != ends["b1"][0][1]  # the parallel pair does not overlap
    for name in ("b", "c0"):  # to the ground: vertical, from the ground line up to the box
        p0, p1 = ends[name]
        assert p0[0] == p1[0] and p0[1] == 0.0 and p1[1] > 0.0, (name, p0, p1)


def test_no_posix_semaphores_are_needed(data, tmp_path, monkeypatch):
    """A container without /dev/shm has no POSIX semaphores: the figure process and its drawers use none."""
    import multiprocessing.synchronize as mps

    def no_semaphores(*a, **k):
        raise OSError("[Errno 38] Function not implemented")

    monkeypatch.setattr(mps.SemLock, "__init__", no_semaphores)  # inherited by the forks
    d, fr = data
    small = {k: d[k] for k in ("schematic", "criterion", "time_v1")}
    with painter.Painter(workers=2).start() as p:
        p.paint(small, fr, tmp_path, ("svg",))
        assert sorted(p.wait()) == sorted(small)
    assert len(list(tmp_path.glob("*.svg"))) == 3


def test_a_drawer_that_dies_is_a_render_error(data, tmp_path, monkeypatch):
    import os

    d, fr = data
    monkeypatch.setattr(painter, "draw", lambda *a: os._exit(3))  # in the forked drawers only
    with pytest.raises(RenderError, match=r"drawer ended without a result \(exit code 3\)"):
        painter._draw_all(({k: d[k] for k in ("schematic", "criterion", "time_v1")}, fr, str(tmp_path), ("svg",)), 2)
    assert not painter._DRAWERS


def test_sigterm_ends_the_figure_process_even_inside_a_finaliser():
    """The CI failure: SIGTERM handled in a weakref callback had its SystemExit dropped, and drawing went on."""
    code = """if True:
        import os, signal, time
        from derive.outputs import painter
        signal.signal(signal.SIGTERM, painter._end_now)
        class Finaliser:
            def __del__(self):
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.05)  # the handler runs here, inside the finaliser
        Finaliser()
        print("went on")
    """
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.returncode == 1 and "went on" not in res.stdout, (res.returncode, res.stdout, res.stderr)


@pytest.mark.parametrize("n", [2, 3, 4])
def test_the_drawers_shares(n):
    """Every figure once; the busiest drawer within LPT's bound, 4/3 of the best possible (Graham 1969)."""
    names = ["afc", "phase_response", "transmissibility", "reduction", "criterion", "schematic"]
    names += [f"{k}_v{i}" for i in range(1, 4) for k in ("time", "phase")]
    shares = painter._shares(names, n)
    assert len(shares) == n and sorted(k for s in shares for k in s) == sorted(names)
    cost = [painter._COST[plots._kind(k)] for k in names]
    best_possible = max(sum(cost) / n, max(cost))
    assert max(sum(painter._COST[plots._kind(k)] for k in s) for s in shares) <= 4 / 3 * best_possible
    assert painter._shares(["afc", "criterion"], 4) == [["afc"], ["criterion"]]  # no idle drawers


def _pixels(pdf: Path, tmp: Path) -> np.ndarray:
    import matplotlib.image as mi

    stem = tmp / pdf.stem
    subprocess.run(["pdftoppm", "-png", "-r", "100", "-singlefile", str(pdf), str(stem)], check=True)
    return mi.imread(str(stem) + ".png")


@pytest.mark.skipif(not shutil.which("pdftoppm"), reason="poppler-utils not installed")
@pytest.mark.parametrize("name", ["afc", "schematic", "criterion", "phase_v2"])
def test_one_drawing_for_svg_and_pdf_matches_two_savefigs(data, tmp_path, name):
    """The merged SVG+PDF save: the SVG is byte for byte savefig's, the PDF has the same text and picture."""
    d, fr = data
    plt = plots._mpl()
    out = {}
    for how in ("merged", "savefig"):
        folder = tmp_path / how
        folder.mkdir()
        fig = plots.figure(name, d[name], fr, plt)
        if how == "merged":
            plots._save_svg_and_pdf(fig, folder / f"{name}.svg", folder / f"{name}.pdf")
        else:
            for fmt in ("svg", "pdf"):
                fig.savefig(folder / f"{name}.{fmt}", format=fmt, metadata=plots._META[fmt])
        plt.close(fig)
        out[how] = folder
    assert (out["merged"] / f"{name}.svg").read_bytes() == (out["savefig"] / f"{name}.svg").read_bytes()
    text = [subprocess.run(["pdftotext", str(out[h] / f"{name}.pdf"), "-"], capture_output=True, text=True).stdout
            for h in ("merged", "savefig")]
    assert text[0] == text[1] and text[0].strip()
    a, b = (_pixels(out[h] / f"{name}.pdf", out[h]) for h in ("merged", "savefig"))
    assert a.shape == b.shape
    off = (np.abs(a - b).max(axis=-1) > 0.1).mean()
    assert off < 0.002, f"{off:.4%} of the pixels differ"  # text placed by the SVG's metrics: a few glyph edges


def test_the_merged_save_falls_back_to_savefig(data, tmp_path, monkeypatch):
    d, fr = data

    def broken(*a, **k):
        raise AttributeError("an internal that another matplotlib renamed")

    monkeypatch.setattr(plots, "_save_svg_and_pdf", broken)
    plots.draw("criterion", d["criterion"], fr, tmp_path, ("svg", "pdf"))
    assert (tmp_path / "criterion.svg").stat().st_size > 1000 and (tmp_path / "criterion.pdf").stat().st_size > 1000


def test_render_all_without_a_painter_draws_every_figure(paper_analysis, data, tmp_path):
    names = figures.render_all(paper_analysis, tmp_path, ("svg",), data=data[0], workers=2)
    assert sorted(names) == sorted(data[0]) and sorted(p.stem for p in tmp_path.glob("*.svg")) == sorted(data[0])
