"""Drawing: the figure process, its failure modes, and the cheaper ways of drawing the same marks and labels."""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from derive import RenderError
from derive.outputs import figures, painter, plots

ROOT = Path(__file__).resolve().parents[1]


def test_the_drawing_side_does_not_load_sympy():
    """What the figure process is forked with (derive, its CLI, plots, curves) must not pull SymPy in."""
    code = "import sys, derive, derive.cli, derive.outputs.painter, derive.outputs.plots, derive.core.curves; print('sympy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_labels_follow_the_names_module():
    assert plots.coordinate_labels(("m1", "engine", "m_f"), ("fluid",)) == (
        (plots.Label("$x_{1}$", True), plots.Label(r"$x_{\mathrm{engine}}$", True), plots.Label(r"$x_{\mathrm{f}}$", True),
         plots.Label(r"$x_{\mathrm{fluid}}$", True)),
        (plots.Label("$v_{1}$", True), plots.Label(r"$v_{\mathrm{engine}}$", True), plots.Label(r"$v_{\mathrm{f}}$", True),
         plots.Label(r"$v_{\mathrm{fluid}}$", True)))
    xs, vs = plots.coordinate_labels(("my mass",), ())
    assert xs == (plots.Label("x[my mass]"),) and vs == (plots.Label("v[my mass]"),)  # not maths: literal
    assert plots.name_label("engine") == plots.Label("engine")  # a word: upright, no mathtext needed
    assert plots.name_label("k_r") == plots.Label(r"$k_{\mathrm{r}}$", True)
    assert plots.name_label("k$^{x}$") == plots.Label("k$^{x}$")  # never typeset
    assert plots._wrap(plots.Label("$x_{1}$", True), ("|", "|"), ("|", "|")) == plots.Label("$|x_{1}|$", True)
    assert plots._wrap(plots.Label("x[a$b]"), ("|", "|"), ("|", "|")) == plots.Label("|x[a$b]|")
    assert plots._cat("on ", plots.Label("$m_{1}$", True)) == plots.Label("on $m_{1}$", True)
    assert plots._cat("on ", plots.Label("a$b")) == plots.Label("on a$b")
    # a Frame without labels (derive's sweep report makes one) labels x1, x2 and a node by themselves
    fr = plots.Frame(("x1", "x2", "fluid"), (), 1.0, "m1")
    assert [lab.text for lab in fr.x_labels] == ["$x_{1}$", "$x_{2}$", r"$x_{\mathrm{fluid}}$"]
    assert fr.v_labels[2].text == r"$v_{\mathrm{fluid}}$"  # before: "vluid"


def test_figure_kinds_of_parts():
    assert [plots._kind(n) for n in ("afc", "afc_2", "phase_response_3", "time_v1", "time_v1_2", "phase_v12",
                                     "phase_v2_3", "region_b_c1", "study_b")] == [
        "afc", "afc", "phase_response", "time", "time", "phase", "phase", "sweep_map", "study"]
    assert plots.split_items(13, 4) == [(0, 1, 2, 3), (4, 5, 6), (7, 8, 9), (10, 11, 12)]
    assert plots.split_items(12, 12) == [tuple(range(12))] and plots.split_items(1, 4) == [(0,)]
    assert plots.part_name("afc", 1) == "afc" and plots.part_name("time_v1", 2) == "time_v1_2"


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


def test_short_log_ranges_get_plain_ticks():
    """Under a decade of range matplotlib labels the minor ticks (4.1e3, 4.2e3, ...), and they crowd: a few plain
    major ticks instead ("4000 4100 ...", or mantissa times a power of ten in mathtext), no minor ticks, no overlap."""
    for lo, hi, plain in ((4000.0, 4300.0, True), (2.1e5, 6.3e5, False), (2.5e3, 4.4e3, True)):
        plt, fig, ax = _loglog(lo, hi)
        fig.canvas.draw()
        plots._minor_marks(fig)
        assert ax.yaxis.get_minorticklocs().size == 0
        fig.canvas.draw()
        ticks = [t for t in ax.yaxis.get_ticklabels() if t.get_text()]
        assert 2 <= len(ticks) <= 6, [t.get_text() for t in ticks]
        if plain:
            assert all(t.get_text().replace(".", "").isdigit() for t in ticks), [t.get_text() for t in ticks]
        else:
            assert all(r"\times10^{5}" in t.get_text() and t.get_parse_math() for t in ticks)
        boxes = sorted((t.get_window_extent().y0, t.get_window_extent().y1) for t in ticks)
        assert all(a[1] <= b[0] for a, b in zip(boxes, boxes[1:]))  # no two labels overlap
        plt.close(fig)


def test_no_mathtext_reaches_the_files():
    for svg in (ROOT / "reports" / "paper" / "figures").glob("*.svg"):
        text = re.sub(r"<!--.*?-->", "", svg.read_text(encoding="utf-8"), flags=re.S)  # a drawn text's source
        assert "mathdefault" not in text and "$" not in text, svg.name


@pytest.fixture(scope="module")
def data(paper_analysis):
    return figures.figure_data(paper_analysis), figures.frame(paper_analysis)


@pytest.mark.slow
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


@pytest.mark.slow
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
    (_, y1), (_, y2) = sch.nodes["m1"], sch.nodes["m2"]
    assert y1 == y2
    path = {el.name: el.path for el in sch.elements}
    for name in ("c1", "b1"):
        (x0, ya), (x1, yb) = path[name]
        assert ya == yb and abs(x1 - x0) > 1.0, (name, path[name])
        assert {x0, x1} == {sch.boxes["m1"][2], sch.boxes["m2"][0]}  # from the side of one box to the other's
    assert path["c1"][0][1] != path["b1"][0][1]  # the parallel pair does not overlap
    for name, mass in (("b", "m1"), ("c0", "m2")):  # to the ground: vertical, from the ground line up to the box
        (x0, ya), (x1, yb) = path[name]
        assert x0 == x1 and {ya, yb} == {0.0, sch.boxes[mass][1]}, (name, path[name])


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


@pytest.mark.slow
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
    # text placed by the SVG's metrics: glyphs a fraction of a point apart (mathtext measured by either renderer)
    # change their antialiased edges, nothing more; compared in blocks of 4 x 4 pixels (1 pt at 100 dpi)
    h, w = (a.shape[0] // 4) * 4, (a.shape[1] // 4) * 4
    blocks = [x[:h, :w, :3].reshape(h // 4, 4, w // 4, 4, 3).mean(axis=(1, 3)) for x in (a, b)]
    off = (np.abs(blocks[0] - blocks[1]).max(axis=-1) > 0.15).mean()
    assert off < 0.002, f"{off:.4%} of the blocks differ"


def test_the_merged_save_falls_back_to_savefig(data, tmp_path, monkeypatch):
    d, fr = data

    def broken(*a, **k):
        raise AttributeError("an internal that another matplotlib renamed")

    monkeypatch.setattr(plots, "_save_svg_and_pdf", broken)
    plots.draw("criterion", d["criterion"], fr, tmp_path, ("svg", "pdf"))
    assert (tmp_path / "criterion.svg").stat().st_size > 1000 and (tmp_path / "criterion.pdf").stat().st_size > 1000


@pytest.mark.slow
def test_render_all_without_a_painter_draws_every_figure(paper_analysis, data, tmp_path):
    names = figures.render_all(paper_analysis, tmp_path, ("svg",), data=data[0], workers=2)
    assert sorted(names) == sorted(data[0]) and sorted(p.stem for p in tmp_path.glob("*.svg")) == sorted(data[0])


def _legends(fig):
    return [*fig.legends, *(ax.get_legend() for ax in fig.axes if ax.get_legend() is not None)]


@pytest.mark.slow
def test_legends_are_outside_the_panels(paper_analysis):
    """No legend lies over a plotting area (it hid curves, the start marker of a phase portrait)."""
    fr, data = figures.frame(paper_analysis), figures.figure_data(paper_analysis)
    plt = plots._mpl()
    seen = set()
    for name, d in data.items():
        if d is None or name == "schematic":
            continue
        fig = plots.figure(name, d, fr, plt)
        fig.canvas.draw()
        r = fig.canvas.get_renderer()
        legs = _legends(fig)
        assert legs, name
        for leg in legs:
            box = leg.get_window_extent(r)
            for ax in fig.axes:
                a = ax.get_window_extent(r)
                assert not box.overlaps(a), (name, [t.get_text() for t in leg.get_texts()])
            assert box.y1 <= fig.bbox.y1 + 1 and box.x0 >= -1 and box.x1 <= fig.bbox.x1 + 1, name  # on the page
        seen.add(plots._kind(name))
        plt.close(fig)
    assert {"afc", "time", "phase", "criterion", "reduction", "transmissibility", "sweep_map"} <= seen


def _criterion_texts(c, b):
    from derive.core.curves import ReductionCurve

    w = np.logspace(0, 3, 200)
    cur = ReductionCurve("m1", w, c(w), b(w), 1.0)
    f = plots.Frame(("x1",), (), 30.0, "m1")
    plt = plots._mpl()
    fig = plots.figure("criterion", cur, f, plt)
    texts = [t.get_text() for leg in _legends(fig) for t in leg.get_texts()]
    plt.close(fig)
    return texts


def test_criterion_legend_names_only_what_is_drawn():
    """An empty "(11) holds" band gets no entry; where c <= 0 the band is shaded and named."""
    nowhere = _criterion_texts(lambda w: 1e4 + 0 * w, lambda w: 1.0 + 0 * w)  # b far below 2 sqrt(c m)
    assert "criterion (11) holds" not in nowhere and not any("undefined" in t for t in nowhere)
    some = _criterion_texts(lambda w: 1e4 - 20 * w, lambda w: 1e3 + 0 * w)  # c < 0 above 500 rad/s
    assert "criterion (11) holds" in some and any(r"$c \leq 0$: (11) undefined" == t for t in some)


def test_stiffness_notch_and_peak_differ_and_annotations_sit_in_the_legend():
    import derive

    a = derive.analyze(derive.preset("hydromount"))
    fr, data = figures.frame(a), figures.figure_data(a)
    plt = plots._mpl()
    fig = plots.figure("stiffness", data["stiffness"], fr, plt)
    assert all(not ax.texts for ax in fig.axes)  # no text in a panel, where lines and curves are
    styles = {ln.get_linestyle() for ax in fig.axes for ln in ax.lines if len(ln.get_xdata()) == 2}
    assert {"--", ":"} <= styles
    texts = [t.get_text() for leg in _legends(fig) for t in leg.get_texts()]
    assert any(t.startswith("notch") for t in texts) and any(t.startswith("peak") for t in texts)
    assert any("largest loss angle" in t for t in texts)
    plt.close(fig)


def test_region_axes_have_units(paper_analysis):
    fr, data = figures.frame(paper_analysis), figures.figure_data(paper_analysis)
    assert dict(fr.units)["m1"] == "kg" and dict(fr.units)["c1"] == "N/m" and dict(fr.units)["b"] == "N s/m"
    plt = plots._mpl()
    fig = plots.figure("sweep_map", data["sweep_map"], fr, plt)
    ax = fig.axes[0]
    assert ax.get_xlabel().endswith(")") and ax.get_ylabel().endswith(")")
    plt.close(fig)


@pytest.mark.parametrize("case", ["paper", "random"])
def test_a_design_map_drawn_as_runs_is_the_pixels_of_pcolormesh(case, paper_analysis):
    """The design map's regions are one filled path per colour (a QuadMesh was one path per cell in SVG and
    PDF: a quarter of the paper report's drawing time). The oracle is matplotlib's own pcolormesh(shading=
    "nearest"): the same pixels at 100 dpi and the same axis limits, on a log axis, with NaN cells (blank) and
    codes outside the colours (clipped, as a colormap's under and over colours)."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import PathPatch

    if case == "paper":
        rm = figures.figure_data(paper_analysis, "slow")["sweep_map"]
        x, y, code, log = rm.x, rm.y, rm.code, rm.x_log
    else:
        rng = np.random.default_rng(3)
        x, y, log = np.linspace(1.0, 9.0, 9), np.geomspace(1.0, 50.0, 7), False
        code = rng.integers(-1, 5, (7, 9)).astype(float)
        code[2, 3] = code[5, 0] = np.nan
    cmap = ListedColormap(["#f4cccc", "#fff2cc", "#d9ead3", "#b6d7a8"])
    plt = plots._mpl()
    drawn = []
    for runs in (False, True):
        fig, ax = plt.subplots(figsize=(4, 3), dpi=100)
        if runs:
            plots._regions(ax, x, y, code, cmap.colors)
            patches = [p for p in ax.patches if isinstance(p, PathPatch)]
            assert len(patches) == len({int(np.clip(c, 0, 3)) for c in code[np.isfinite(code)]})  # one per colour
        else:
            X, Y = np.meshgrid(x, y)
            ax.pcolormesh(X, Y, code, cmap=cmap, vmin=-0.5, vmax=3.5, shading="nearest")
        if log:
            ax.set_xscale("log")
        ax.plot([x[3]], [y[2]], "k*")  # autoscaling after the map, as plot_region does
        fig.canvas.draw()
        drawn.append((np.asarray(fig.canvas.buffer_rgba()).copy(), ax.get_xlim(), ax.get_ylim()))
        plt.close(fig)
    (mesh, xl0, yl0), (mine, xl1, yl1) = drawn
    assert np.array_equal(mesh, mine)
    assert np.allclose(xl0, xl1, rtol=1e-13) and np.allclose(yl0, yl1, rtol=1e-13)
