"""The figures' layout: the network picture (no element crosses or overlaps another, a box or a label), the
figures of many coordinates (split, every panel readable), the fonts (TrueType Computer Modern, no Type 3)
and the style (derive's, whatever matplotlibrc the user has)."""
from __future__ import annotations

import itertools
import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import derive
from derive.core.model import loads
from derive.outputs import figures, painter, plots

ROOT = Path(__file__).resolve().parents[1]


# -- networks, as parameter files ---------------------------------------------------------------------------

def _element(name: str, kind: str, a: str, b: str, value: float, ratio: float = 1.0) -> str:
    r = f"ratio = {ratio}\n" if ratio != 1 else ""
    return f'[[elements]]\nname = "{name}"\nkind = "{kind}"\nbetween = ["{a}", "{b}"]\nvalue = {value}\n{r}'


def _file(title: str, masses: dict[str, float], elements: list[str], output: str, on: str,
          nodes: tuple[str, ...] = ()) -> str:
    head = f'title = "{title}"\n' + (f"nodes = {list(nodes)!r}\n".replace("'", '"') if nodes else "")
    body = "[masses]\n" + "".join(f'"{m}" = {v}\n' for m, v in masses.items()) + "".join(elements)
    tail = (f'[[variants]]\nname = "I"\nloads = [ {{ kind = "force", on = "{on}", amplitude = 10.0, omega = 30.0 }} ]\n'
            f'[impedance]\noutput = "{output}"\nomega = 30.0\n')
    return head + body + tail


def chain(n: int) -> str:
    els, prev = [], "base"
    for i in range(1, n + 1):
        els += [_element(f"c{i}", "spring", prev, f"m{i}", 1e4 * (1 + i % 3)), _element(f"b{i}", "damper", prev, f"m{i}", 50.0 * i)]
        prev = f"m{i}"
    return _file(f"Chain of {n} masses", {f"m{i}": 1.0 + i for i in range(1, n + 1)}, els, f"m{n}", f"m{n}")


def fully_connected(n: int) -> str:
    js = ["base"] + [f"m{i}" for i in range(1, n + 1)]
    els = []
    for i, j in itertools.combinations(range(len(js)), 2):
        els += [_element(f"c{i}{j}", "spring", js[i], js[j], 1e4), _element(f"b{i}{j}", "damper", js[i], js[j], 100.0)]
    return _file(f"{n} masses, every pair joined", {f"m{i}": 1.0 + i for i in range(1, n + 1)}, els, f"m{n}", "m1")


TWO_STAGE = _file("Two-stage mount: engine on a hydromount on a subframe", {"subframe": 20.0, "engine": 40.0}, [
    _element("k_s", "spring", "base", "subframe", 8e5), _element("b_s", "damper", "base", "subframe", 1e3),
    _element("k_r", "spring", "subframe", "engine", 2e5), _element("b_r", "damper", "subframe", "engine", 100.0),
    _element("k_1", "spring", "engine", "fluid", 62.5, 60.0), _element("k_2", "spring", "subframe", "fluid", 2.5, 60.0),
    _element("b_f", "damper", "subframe", "fluid", 0.4, 60.0), _element("m_f", "inerter", "base", "fluid", 7.5e-3, 60.0),
], "engine", "engine", nodes=("fluid",))

VEHICLE = _file("Quarter car with a hydromounted engine", {"engine": 40.0, "body": 250.0, "wheel": 30.0}, [
    _element("k_t", "spring", "base", "wheel", 2e5), _element("k_s", "spring", "wheel", "body", 2e4),
    _element("b_s", "damper", "wheel", "body", 1.5e3), _element("k_r", "spring", "body", "engine", 2e5),
    _element("b_r", "damper", "body", "engine", 100.0), _element("k_1", "spring", "engine", "fluid", 62.5, 60.0),
    _element("b_f", "damper", "body", "fluid", 0.4, 60.0), _element("m_f", "inerter", "body", "fluid", 7.5e-3, 60.0),
    _element("k_2", "spring", "body", "fluid", 2.5, 60.0),
], "engine", "engine", nodes=("fluid",))

# a mount on a subframe whose fluid node hangs from the engine too (the inerter from the engine: a lever)
TWO_STAGE_ENGINE_INERTER = TWO_STAGE.replace('between = ["base", "fluid"]\nvalue = 0.0075', 'between = ["engine", "fluid"]\nvalue = 0.0075')

PLANAR = {"paper": None, "hydromount": None, "two-stage": TWO_STAGE, "two-stage, inerter from the engine":
          TWO_STAGE_ENGINE_INERTER, "vehicle": VEHICLE, "chain 3": chain(3), "chain 6": chain(6), "chain 12": chain(12),
          "three-mass": (ROOT / "tests" / "data" / "three_mass.toml").read_text(encoding="utf-8")}


def _model(key: str, text: str | None):
    return derive.preset(key) if text is None else loads(text)


# -- geometry -------------------------------------------------------------------------------------------------

def _seg_dist(p, q, r, s) -> float:
    """The distance between segments pq and rs (0 when they touch or cross)."""
    p, q, r, s = (np.asarray(v, float) for v in (p, q, r, s))

    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    o1, o2, o3, o4 = orient(p, q, r), orient(p, q, s), orient(r, s, p), orient(r, s, q)
    if o1 * o2 < 0 and o3 * o4 < 0:
        return 0.0

    def point_seg(a, b, c):
        d = c - b
        t = np.clip(np.dot(a - b, d) / max(np.dot(d, d), 1e-18), 0.0, 1.0)
        return float(np.hypot(*(b + t * d - a)))

    return min(point_seg(p, r, s), point_seg(q, r, s), point_seg(r, p, q), point_seg(s, p, q))


def _segments(sch):
    return [(el.name, p, q) for el in sch.elements for p, q in zip(el.path, el.path[1:])]


def _symbol_box(el) -> tuple[float, float, float, float]:
    x0, y0, x1, y1 = el.symbol
    h = plots.SYMBOL_HALF
    if x0 == x1:
        return x0 - h, min(y0, y1), x0 + h, max(y0, y1)
    if y0 == y1:
        return min(x0, x1), y0 - h, max(x0, x1), y0 + h
    return min(x0, x1) - h, min(y0, y1) - h, max(x0, x1) + h, max(y0, y1) + h


def _seg_in_box(p, q, box, eps: float = 1e-6) -> bool:
    """Does segment pq pass through the inside of ``box`` (x0, y0, x1, y1)? (Clipping, Liang-Barsky.)"""
    x0, y0, x1, y1 = box[0] + eps, box[1] + eps, box[2] - eps, box[3] - eps
    if x0 >= x1 or y0 >= y1:
        return False
    t0, t1 = 0.0, 1.0
    dx, dy = q[0] - p[0], q[1] - p[1]
    for d, lo, hi, at in ((dx, x0, x1, p[0]), (dy, y0, y1, p[1])):
        if d == 0:
            if not lo < at < hi:
                return False
            continue
        a, b = (lo - at) / d, (hi - at) / d
        a, b = min(a, b), max(a, b)
        t0, t1 = max(t0, a), min(t1, b)
        if t0 >= t1:
            return False
    return True


def _overlap(a, b, eps: float = 1e-6) -> bool:
    return a[0] < b[2] - eps and b[0] < a[2] - eps and a[1] < b[3] - eps and b[1] < a[3] - eps


def _crossings(sch, clearance: float = 0.1) -> list[tuple[str, str]]:
    """Pairs of elements whose rods come closer than ``clearance`` (none of derive's rods touch another)."""
    segs = _segments(sch)
    return [(a, b) for (a, p, q), (b, r, s) in itertools.combinations(segs, 2) if a != b and _seg_dist(p, q, r, s) < clearance]


def _check_apart(sch, allow_crossings: bool = False) -> int:
    """Rods neither touch nor overlap (``allow_crossings``: except as a clean crossing of two plain rods); no rod
    enters a box or another element's symbol; symbols are apart."""
    segs = _segments(sch)
    crossings = 0
    for (a, p, q), (b, r, s) in itertools.combinations(segs, 2):
        if a == b or _seg_dist(p, q, r, s) >= 0.1:
            continue
        assert allow_crossings, f"{a} and {b} touch or cross: {p}-{q} and {r}-{s}"
        # a crossing: one rod vertical, the other level, crossing at one point inside both
        vertical = [(p, q) for p, q in ((p, q), (r, s)) if p[0] == q[0]]
        level = [(p, q) for p, q in ((p, q), (r, s)) if p[1] == q[1]]
        assert len(vertical) == 1 and len(level) == 1, (a, b, p, q, r, s)
        (vp, vq), (lp, lq) = vertical[0], level[0]
        assert min(lp[0], lq[0]) + 0.1 < vp[0] < max(lp[0], lq[0]) - 0.1, (a, b)
        assert min(vp[1], vq[1]) + 0.1 < lp[1] < max(vp[1], vq[1]) - 0.1, (a, b)
        crossings += 1
    for name, p, q in segs:
        for n, box in sch.boxes.items():
            assert not _seg_in_box(p, q, box), f"{name} runs through the box of {n}"
    for el in sch.elements:
        box = _symbol_box(el)
        for name, p, q in segs:
            if name != el.name:
                assert not _seg_in_box(p, q, box), f"{name} runs through the symbol of {el.name}"
    for e1, e2 in itertools.combinations(sch.elements, 2):
        assert not _overlap(_symbol_box(e1), _symbol_box(e2)), (e1.name, e2.name)
    return crossings


def _drawn_texts(sch):
    """Every text of the drawn picture, as (text, box in drawing units)."""
    plt = plots._mpl()
    fig = plots.plot_schematic(sch, plt)
    ax = fig.axes[0]
    r = fig.canvas.get_renderer()
    inv = ax.transData.inverted()
    out = []
    for t in ax.texts:
        bb = t.get_window_extent(r)
        (x0, y0), (x1, y1) = inv.transform([(bb.x0, bb.y0), (bb.x1, bb.y1)])
        out.append((t.get_text(), (x0, y0, x1, y1)))
    plt.close(fig)
    return out


def _check_labels(sch) -> None:
    """No label overlaps another, a rod, a symbol or a box (a box's own label stays inside it); all inside the
    picture."""
    texts = _drawn_texts(sch)
    shrink = 0.02
    boxes = [(t, (b[0] + shrink, b[1] + shrink, b[2] - shrink, b[3] - shrink)) for t, b in texts]
    own = {lab.text: n for n, lab in sch.labels}
    ex0, ey0, ex1, ey1 = sch.extent
    for t, b in boxes:
        assert ex0 <= b[0] and b[2] <= ex1 and ey0 <= b[1] and b[3] <= ey1, f"{t!r} outside the picture"
    for (t1, b1), (t2, b2) in itertools.combinations(boxes, 2):
        assert not _overlap(b1, b2), f"labels {t1!r} and {t2!r} overlap"
    for t, b in boxes:
        for name, p, q in _segments(sch):
            assert not _seg_in_box(p, q, b), f"label {t!r} lies on {name}"
        for el in sch.elements:
            assert not _overlap(_symbol_box(el), b), f"label {t!r} lies on the symbol of {el.name}"
        for n, box in sch.boxes.items():
            if own.get(t) == n:
                assert box[0] <= b[0] and b[2] <= box[2] and box[1] <= b[1] and b[3] <= box[3], f"{t!r} outside its box"
            else:
                assert not _overlap(box, b), f"label {t!r} lies on the box of {n}"


@pytest.mark.parametrize("key", list(PLANAR))
def test_no_element_crosses_or_overlaps_another(key):
    sch = figures.schematic_data(_model(key, PLANAR[key]))
    assert _check_apart(sch) == 0
    _check_labels(sch)
    w, h = sch.size
    assert w <= 6.31 and h <= 9.31, (w, h)  # fits an A4 page at its design size
    assert sch.scale == plots.SCHEMATIC_SCALE or key == "chain 12"  # texts at their design size (8 and 9 pt)


def test_a_fully_connected_network_crosses_only_where_it_must():
    """Five masses with every pair (and the base) joined contain K5, which no drawing in the plane has without a
    crossing: the arcs over the row cross only as plain rods, at right angles, away from every symbol."""
    sch = figures.schematic_data(loads(fully_connected(5)))
    n = _check_apart(sch, allow_crossings=True)
    assert 0 < n <= 24, n
    _check_labels(sch)
    assert sch.size[0] <= 6.31 and sch.size[1] <= 9.31


def test_layout_shapes(paper):
    """Rows by the distance from the base; parallel elements side by side; elements between rows vertical."""
    sch = figures.schematic_data(loads(VEHICLE))
    ys = {n: (b[1] + b[3]) / 2 for n, b in sch.boxes.items()}
    assert ys["wheel"] < ys["body"] < ys["engine"] == ys["fluid"]
    for el in sch.elements:
        if el.name in ("k_s", "b_s", "k_r", "b_r", "b_f", "m_f", "k_2", "k_t"):
            (x0, _), (x1, _) = el.path[0], el.path[-1]
            assert x0 == x1 and len(el.path) == 2, el  # a vertical rod
    k1 = next(el for el in sch.elements if el.name == "k_1")
    assert k1.path[0][1] == k1.path[-1][1]  # engine and fluid side by side: level
    big = figures.schematic_data(loads(chain(12)))
    assert big.size[1] <= 9.31 and len(big.elements) == 24
    assert [el.path for el in figures.schematic_data(paper).elements] == [
        el.path for el in figures.schematic_data(paper).elements]  # deterministic


# -- names in labels -----------------------------------------------------------------------------------------

def test_frame_labels_come_from_the_model(paper_analysis):
    a = derive.analyze(derive.preset("hydromount"))
    fr = figures.frame(a)
    assert fr.dofs == ("engine", "fluid")
    assert [x.text for x in fr.x_labels] == [r"$x_{\mathrm{engine}}$", r"$x_{\mathrm{fluid}}$"]
    assert [v.text for v in fr.v_labels] == [r"$v_{\mathrm{engine}}$", r"$v_{\mathrm{fluid}}$"]  # not "vluid"
    assert all(x.math for x in fr.x_labels)
    assert [d.text for d in fr.dof_labels] == ["engine", "fluid"]
    p = figures.frame(paper_analysis)
    assert [x.text for x in p.x_labels] == ["$x_{1}$", "$x_{2}$"] and [d.text for d in p.dof_labels] == ["$m_{1}$", "$m_{2}$"]


@pytest.mark.slow
def test_names_reach_the_drawn_labels():
    """Axis labels and legends say x_engine, v_fluid; a name that is not maths is literal, in a font that has it."""
    from matplotlib.text import Text

    a = derive.analyze(derive.preset("hydromount"))
    fr, data = figures.frame(a), figures.figure_data(a)
    plt = plots._mpl()
    fig = plots.figure("phase_v1", data["phase_v1"], fr, plt)
    labels = {ax.get_ylabel() for ax in fig.axes} | {ax.get_xlabel() for ax in fig.axes}
    assert r"$v_{\mathrm{fluid}}$ (m/s)" in " ".join(labels) or any(r"$v_{\mathrm{fluid}}$" in s for s in labels)
    assert any(r"$x_{\mathrm{engine}}$" in s for s in labels)
    plt.close(fig)
    fig = plots.figure("afc", data["afc"], fr, plt)
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert legend == [r"$|x_{\mathrm{engine}}|$", r"$|x_{\mathrm{fluid}}|$"]
    assert all(t.get_parse_math() for t in fig.axes[0].get_legend().get_texts())
    plt.close(fig)
    text = (ROOT / "derive" / "presets" / "paper.toml").read_text(encoding="utf-8")
    text = text.replace("m1 = ", '"my $mass" = ', 1).replace('"m1"', '"my $mass"').replace('name = "b1"', 'name = "b_1|x"')
    b = derive.analyze(loads(text))
    fr, data = figures.frame(b), figures.figure_data(b)
    assert fr.x_labels[0] == plots.Label("x[my $mass]")
    for name in ("afc", "schematic", "phase_v1"):
        fig = plots.figure(name, data[name], fr, plt)
        fig.canvas.draw()
        raw = [t for t in fig.findobj(Text) if "my $mass" in t.get_text() or "b_1|x" in t.get_text()]
        assert all(not t.get_parse_math() for t in raw), name  # shown as written
        inside = [t for t in fig.findobj(Text) if r"my \$mass" in t.get_text()]  # within a label with maths
        assert (raw or inside) and all(t.get_parse_math() for t in inside), name
        # cmr10 would set "|" and "_" as other glyphs: such literal texts are in STIX
        odd = [t for t in raw if "|" in t.get_text() or "_" in t.get_text()]
        assert all(t.get_fontfamily()[0] == "STIXGeneral" for t in odd), name
        plt.close(fig)


# -- many coordinates ------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def chain12():
    return derive.analyze(loads(chain(12)))


def _loaded_everywhere(text: str, n: int) -> str:
    """The same file with a force on every mass in its variant: every load channel is in use."""
    forces = ", ".join(f'{{ kind = "force", on = "m{i}", amplitude = 1.0, omega = {10.0 + i} }}' for i in range(1, n + 1))
    return re.sub(r"loads = \[.*\]", f"loads = [ {forces} ]", text)


@pytest.fixture(scope="module")
def chain12_all():
    return derive.analyze(loads(_loaded_everywhere(chain(12), 12)))


def test_many_coordinates_show_the_channels_in_use_and_split_into_figures(chain12, chain12_all):
    # one force on m12: the report shows that channel and the base, and six coordinates over time
    assert figures.figure_names(chain12, "afc") == [
        ("afc", "Amplitude-frequency characteristics: unit force on m12, unit base acceleration")]
    data = figures.figure_data(chain12)
    assert list(data) == [n for n, _ in figures.figure_names(chain12)]
    assert data["afc"].items == (11, 12) and list(data["time_v1"].items) == figures.shown_coordinates(chain12, chain12.model.variants[0])
    shown = data["time_v1"].items
    assert len(shown) == figures.MANY and 11 in shown  # the loaded mass (and impedance output) m12 among them
    amp = {}
    for t in chain12.steady["I"].terms:
        amp[t.coordinate] = amp.get(t.coordinate, 0.0) + float(t.sin) ** 2 + float(t.cos) ** 2
    rest = sorted((i for i in range(12) if i != 11), key=lambda i: -amp[f"x{i + 1}"])
    assert set(shown) == {11, *rest[:5]}  # then the largest steady-state amplitudes
    # a force on every mass: all 13 channels, in parts of at most MAX_CHANNELS
    names = [n for n, _ in figures.figure_names(chain12_all, "afc")]
    assert names == ["afc", "afc_2", "afc_3", "afc_4"]
    data = figures.figure_data(chain12_all)
    parts = [data[n] for n in names]
    assert all(isinstance(p, plots.Part) and p.data is parts[0].data for p in parts)
    assert [i for p in parts for i in p.items] == list(range(13)) and max(len(p.items) for p in parts) <= plots.MAX_CHANNELS
    descriptions = dict(figures.figure_names(chain12_all))
    assert descriptions["afc_2"] == "Amplitude-frequency characteristics, part 2 of 4: unit forces on m5 to m7"
    assert descriptions["phase_response_4"] == "Phase, part 4 of 4: unit forces on m11 and m12, unit base acceleration"
    small = derive.analyze(loads(chain(3)))  # 4 channels: every one, in one figure
    assert [n for n, _ in figures.figure_names(small, "afc")] == ["afc"] and figures.figure_data(small)["afc"].__class__ is not plots.Part


@pytest.mark.slow
def test_every_panel_is_readable(chain12_all, tmp_path):
    """At the report's 0.85 \\linewidth on A4 with 2 cm margins (a 6.2 in figure at 0.9175): every panel at least
    4 cm wide with its labels, every figure shorter than the page."""
    scale = 0.85 * 17.0 / (6.2 * 2.54)
    fr, data = figures.frame(chain12_all), figures.figure_data(chain12_all)
    plt = plots._mpl()
    for name in ("afc", "afc_4", "phase_response", "transmissibility", "time_v1", "phase_v1"):
        fig = plots.figure(name, data[name], fr, plt)
        w, h = fig.get_size_inches()
        assert w <= 6.21 and h * scale <= 25.7 / 2.54 - 0.5, (name, w, h)  # a page's text height, less a caption
        cols = len({round(ax.get_position().x0, 3) for ax in fig.axes if not ax.get_label() == "<colorbar>"})
        for ax in fig.axes:
            box = ax.get_position()
            assert box.width * w * 2.54 * scale >= 2.8, (name, box.width * w)  # the plotting area itself
            assert box.height * h * 2.54 * scale >= 2.2, (name, box.height * h)
        assert w / cols * 2.54 * scale >= 4.0, (name, cols)  # a panel with its labels
        plt.close(fig)


def test_the_painter_weighs_figures_by_their_panels(chain12_all):
    data = figures.figure_data(chain12_all)
    assert painter._cost("time_v1", data["time_v1"]) == 3 * painter._COST["time"]  # 6 panels against 2
    assert painter._cost("afc_2", data["afc_2"]) == painter._COST["afc"]  # 3 channels, as the paper's
    shares = painter._shares(list(data), 2, data)
    assert sorted(k for s in shares for k in s) == sorted(data)


# -- fonts and style -----------------------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.skipif(not shutil.which("pdffonts"), reason="poppler-utils not installed")
@pytest.mark.parametrize("key", ["paper", "hydromount", "two-stage"])
def test_pdf_figures_embed_truetype_computer_modern(key, tmp_path, preset_report):
    if key in ("paper", "hydromount"):  # the figures of the worker's shared build of the preset's report
        tmp_path = preset_report(key) / "figures"
    else:
        a = derive.analyze(_model(key, {"two-stage": TWO_STAGE}.get(key)))
        data, fr = figures.figure_data(a), figures.frame(a)
        with painter.Painter(workers=1) as p:
            p.paint(data, fr, tmp_path, ("svg", "pdf"))
            p.wait()
    assert any(tmp_path.glob("*.pdf")) and any(tmp_path.glob("*.svg"))
    for pdf in sorted(tmp_path.glob("*.pdf")):
        out = subprocess.run(["pdffonts", str(pdf)], capture_output=True, text=True, check=True).stdout
        rows = out.splitlines()[2:]
        assert rows and all("CID TrueType" in r or "Type 1" in r for r in rows), (pdf.name, out)
        assert "Type 3" not in out, pdf.name
        assert any("Cmr10" in r for r in rows), (pdf.name, out)  # Computer Modern, as the report's text
    for svg in tmp_path.glob("*.svg"):  # glyphs as outlines: the same letters in any viewer, no font needed
        text = re.sub(r"<!--.*?-->", "", svg.read_text(encoding="utf-8"), flags=re.S)  # each text's source
        assert "<text" not in text and "$" not in text and "mathdefault" not in text, svg.name


_DRAW = textwrap.dedent("""\
    import sys, hashlib
    from pathlib import Path
    import matplotlib
    print("usetex at import:", matplotlib.rcParams["text.usetex"], matplotlib.rcParams["lines.linewidth"])
    import derive
    from derive.outputs import figures, plots
    a = derive.analyze(derive.preset("paper"))
    data, fr = figures.figure_data(a, "quick"), figures.frame(a)  # not the design map: not drawn here
    out = Path(sys.argv[1])
    for name in ("afc", "schematic", "phase_v2"):
        plots.draw(name, data[name], fr, out, ("svg", "pdf"))
    print("style:", matplotlib.rcParams["text.usetex"], matplotlib.rcParams["lines.linewidth"])
    for f in sorted(out.iterdir()):
        print(f.name, hashlib.sha256(f.read_bytes()).hexdigest())
""")


@pytest.mark.slow
def test_a_users_matplotlibrc_changes_no_figure(tmp_path):
    """A matplotlibrc in the working folder (text.usetex, a 9 pt line) and one in MPLCONFIGDIR: the figures draw,
    byte for byte the same as without them."""
    script = tmp_path / "draw.py"
    script.write_text(_DRAW, encoding="utf-8")
    runs = {}
    for how in ("clean", "user"):
        cwd = tmp_path / how
        cwd.mkdir()
        (cwd / "out").mkdir()
        env = {k: v for k, v in __import__("os").environ.items() if k not in ("MATPLOTLIBRC",)}
        if how == "user":
            (cwd / "matplotlibrc").write_text("text.usetex: True\nlines.linewidth: 9\nfont.family: fantasy\n")
            conf = tmp_path / "mplconfig"
            conf.mkdir()
            (conf / "matplotlibrc").write_text("axes.prop_cycle: cycler('color', ['k'])\nsvg.fonttype: none\n")
            env["MPLCONFIGDIR"] = str(conf)
        res = subprocess.run([sys.executable, str(script), str(cwd / "out")], cwd=cwd, env=env, capture_output=True,
                             text=True, timeout=300)
        assert res.returncode == 0, res.stderr
        runs[how] = res.stdout.splitlines()
    assert runs["user"][0] == "usetex at import: True 9.0"  # matplotlib did read the user's file
    assert runs["user"][1] == runs["clean"][1] == "style: False 1.2"
    assert runs["user"][2:] == runs["clean"][2:] and len(runs["user"]) == 2 + 6


@pytest.mark.slow
def test_a_report_in_a_folder_with_a_usetex_matplotlibrc(tmp_path):
    (tmp_path / "matplotlibrc").write_text("text.usetex: True\nlines.linewidth: 9\n")
    res = subprocess.run([sys.executable, "-m", "derive.cli", "report", "paper", "--out", str(tmp_path / "r"),
                          "--format", "md"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    svg = (tmp_path / "r" / "figures" / "afc.svg").read_text(encoding="utf-8")
    assert "stroke-width: 1.2" in svg and "stroke-width: 9" not in svg
