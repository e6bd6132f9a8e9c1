"""The report's sections for shocks, measured records and random loads (issue 21 item 4), against numbers
computed independently: the textbook half-sine residual maximum of an undamped SDOF, ``solve_ivp`` (Radau,
rtol 1e-12) on a two-mass chain written here by hand, the white-noise closed forms of an SDOF (Miles)."""
from __future__ import annotations

import importlib.util
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import derive
from derive.core.curves import ResponsePSD, ShockHistory, ShockSpectrum
from derive.outputs import figures, load_cases, report, sections

HERE = Path(__file__).resolve().parent
SIGNALS = HERE / "data" / "signals"


def _checker():
    name = "corpus_check"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, HERE / "corpus_check.py")
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        spec.loader.exec_module(mod)
    return sys.modules[name]


def _value(cell: str) -> float:
    """A table cell's number as the report prints it: ``$1.2345 \\cdot 10^{-3}$`` -> 0.0012345."""
    s = cell.strip().strip("$").replace(r" \cdot 10^{", "e").replace("}", "")
    return float(s)


def _section(rep, start: str):
    return next(s for s in rep.sections if s.title.startswith(start))


def _tables(sec):
    return [b for b in sec.blocks if b.kind == "table"]


def _sdof(tmp_path: Path, loads: str, *, c: float = 0.0, m: float = 1.0, k: float = 4 * math.pi**2 * 25,
          extra: str = "") -> derive.Analysis:
    text = f"""
[masses]
m = {m!r}
[[elements]]
name = "k"
kind = "spring"
between = ["base", "m"]
value = {k!r}
"""
    if c:
        text += f"""[[elements]]
name = "c"
kind = "damper"
between = ["base", "m"]
value = {c!r}
"""
    text += f"""[[variants]]
name = "case"
loads = [ {loads} ]
{extra}"""
    p = tmp_path / "sdof.toml"
    p.write_text(text)
    return derive.analyze(derive.load(p))


@pytest.mark.slow
def test_peaks_table_is_the_textbook_half_sine_maximum_and_the_load_cases(tmp_path):
    """An undamped SDOF (fn = 5 Hz) under a half-sine base acceleration of T = 0.1 Tn: the maximax response is
    residual, R = (4 rho / (1 - 4 rho^2)) |cos(pi rho)| A / wn^2 (Harris), and |x''| = wn^2 R; the spring's
    deformation is x - x0, the same R."""
    fn, A, rho = 5.0, 98.1, 0.1
    wn = 2 * math.pi * fn
    a = _sdof(tmp_path, f'{{ kind = "base_acceleration", shape = "half_sine", amplitude = {A}, duration = {rho / fn} }}',
              k=wn**2, extra="[analysis]\nt_end = 1.0\n")
    R = A / wn**2 * 4 * rho / (1 - 4 * rho**2) * abs(math.cos(math.pi * rho))
    rep = sections.build(a)
    sec = _section(rep, "Shock response, variant case")
    peaks, rattle = _tables(sec)
    assert "mm" in peaks.head[1] and "ms" in peaks.head[2] and "m/s^2" in peaks.head[3]
    (row,) = peaks.rows
    res = a.load_cases["case"]
    p = res.peaks[0]
    # the report's numbers (mm, ms, m/s^2, g) are those of Analysis.load_cases, to the printed digits ...
    assert _value(row[1]) == pytest.approx(p.relative_displacement * 1e3, rel=5e-5)
    assert _value(row[2]) == pytest.approx(p.time_relative_displacement * 1e3, rel=5e-5)
    assert _value(row[3]) == pytest.approx(p.acceleration, rel=5e-5)
    assert _value(row[4]) == pytest.approx(p.acceleration / 9.80665, rel=5e-4)
    assert _value(row[5]) == pytest.approx(p.time_acceleration * 1e3, rel=5e-5)
    # ... and the textbook's
    assert _value(row[1]) == pytest.approx(R * 1e3, rel=5e-5)
    assert _value(row[3]) == pytest.approx(R * wn**2, rel=5e-5)
    (drow,) = rattle.rows
    assert "base -- m" in drow[1] and _value(drow[2]) == pytest.approx(R * 1e3, rel=5e-5)
    force = next(b.text for b in sec.blocks if b.kind == "para" and b.text.startswith("Force transmitted"))
    assert f"$\\max|F_{{\\mathrm{{T}}}}| =$ ${derive.core.formatting.num_tex(res.force_peak, 5)}$ N" in force
    assert res.force_peak == pytest.approx(wn**2 * R, rel=1e-9)  # k (x - x0) with m = 1


@pytest.mark.slow
def test_rattle_space_of_a_chain_matches_radau(tmp_path):
    """Two masses, base -k1,c1- m1 -k2,c2- m2, a haversine base acceleration: max |x2 - x1| and max |x1 - x0|
    with their times against solve_ivp (Radau, rtol 1e-12) on the equations written by hand."""
    m1, m2, k1, c1, k2, c2 = 30.0, 120.0, 1.2e6, 1500.0, 4.0e5, 800.0
    A, T = 50.0, 0.02
    text = f"""
[masses]
m1 = {m1}
m2 = {m2}
[[elements]]
name = "k1"
kind = "spring"
between = ["base", "m1"]
value = {k1}
[[elements]]
name = "c1"
kind = "damper"
between = ["base", "m1"]
value = {c1}
[[elements]]
name = "k2"
kind = "spring"
between = ["m1", "m2"]
value = {k2}
[[elements]]
name = "c2"
kind = "damper"
between = ["m1", "m2"]
value = {c2}
[[variants]]
name = "bump"
loads = [ {{ kind = "base_acceleration", shape = "haversine", amplitude = {A}, duration = {T} }} ]
[analysis]
t_end = 0.4
"""
    p = tmp_path / "chain.toml"
    p.write_text(text)
    a = derive.analyze(derive.load(p))

    def base(t):  # x0'' = A/2 (1 - cos(2 pi t / T)) on [0, T]; x0' and x0 integrated from rest
        w = 2 * math.pi / T
        if t <= T:
            return A / 2 * (t - math.sin(w * t) / w), A / 2 * (t * t / 2 + (math.cos(w * t) - 1) / w**2)
        v_T, x_T = A * T / 2, A / 2 * T * T / 2
        return v_T, x_T + v_T * (t - T)

    def rhs(t, y):
        x1, x2, v1, v2 = y
        v0, x0 = base(t)
        f1 = -k1 * (x1 - x0) - c1 * (v1 - v0) + k2 * (x2 - x1) + c2 * (v2 - v1)
        return [v1, v2, f1 / m1, (-k2 * (x2 - x1) - c2 * (v2 - v1)) / m2]

    sol = solve_ivp(rhs, (0, 0.4), [0, 0, 0, 0], method="Radau", rtol=1e-12, atol=1e-15, dense_output=True,
                    max_step=T / 10)
    t = np.linspace(0, 0.4, 100_001)
    y = sol.sol(t)
    w = 2 * math.pi / T
    x0 = np.where(t <= T, A / 2 * (t * t / 2 + (np.cos(w * t) - 1) / w**2), A * T * T / 4 + A * T / 2 * (t - T))
    d12, d01 = np.abs(y[1] - y[0]), np.abs(y[0] - x0)
    rep = sections.build(a)
    _, rattle = _tables(_section(rep, "Shock response, variant bump"))
    rows = {r[1]: r for r in rattle.rows}
    scale = 1e3  # mm (the largest deformation is a few mm)
    for between, d in (("m1 -- m2", d12), ("base -- m1", d01)):
        r = rows[between]
        assert _value(r[2]) == pytest.approx(d.max() * scale, rel=1e-4)
        assert _value(r[3]) == pytest.approx(t[np.argmax(d)] * 1e3, abs=0.02)


def test_rms_table_is_miles_for_an_sdof_on_a_flat_psd(tmp_path):
    """An SDOF (fn = 10 Hz, zeta = 0.05) under a flat base-acceleration PSD G over 1e-3 fn .. 1e3 fn (white
    noise to a few ppm): sigma(x'')^2 = (pi/2) fn Q G (1 + 4 zeta^2) (Miles' equation, exact for white noise
    with the damper's term) and sigma(x - x0)^2 = G / (8 zeta wn^3)."""
    fn, zeta, G = 10.0, 0.05, 0.04
    wn = 2 * math.pi * fn
    a = _sdof(tmp_path, f'{{ kind = "base_acceleration", shape = "random", psd = [[{fn * 1e-3}, {G}], [{fn * 1e3}, {G}]] }}',
              k=wn**2, c=2 * zeta * wn)
    rep = sections.build(a)
    sec = _section(rep, "Random vibration, variant case")
    (tab,) = _tables(sec)
    (row,) = tab.rows
    res = a.load_cases["case"].rms[0]
    unit = lambda head: 1e6 if r"\mu" in head else 1e3 if r"\mathrm{mm}" in head else 1.0  # noqa: E731
    xs, scale = unit(tab.head[1]), unit(tab.head[3])
    assert "RMS" in tab.head[3] and "3\\sigma" in tab.head[4] and "m/s^2" in tab.head[5]
    acc = math.sqrt(math.pi / 2 * fn * (1 / (2 * zeta)) * G * (1 + 4 * zeta**2))
    rel = math.sqrt(G / (8 * zeta * wn**3))
    assert _value(row[5]) == pytest.approx(acc, rel=1e-4)
    assert _value(row[6]) == pytest.approx(3 * acc, rel=1e-4)
    assert _value(row[3]) == pytest.approx(rel * scale, rel=1e-4)
    assert _value(row[4]) == pytest.approx(3 * rel * scale, rel=1e-4)
    for j, x in ((1, res.displacement * xs), (3, res.relative_displacement * scale)):  # the load cases' numbers
        assert _value(row[j]) == pytest.approx(x, rel=5e-5)
    assert _value(row[5]) == pytest.approx(res.acceleration, rel=5e-5)


MIXED = """
title = "A mount under a pulse, a record and a road"
[masses]
engine = 150.0
body = 50.0
[[elements]]
name = "k_mount"
kind = "spring"
between = ["body", "engine"]
value = 3.0e5
[[elements]]
name = "b_mount"
kind = "damper"
between = ["body", "engine"]
value = 900.0
[[elements]]
name = "k_susp"
kind = "spring"
between = ["base", "body"]
value = 1.2e6
[[elements]]
name = "b_susp"
kind = "damper"
between = ["base", "body"]
value = 3000.0
[[variants]]
name = "pothole"
loads = [ { kind = "base_acceleration", shape = "half_sine", amplitude = 98.0665, duration = 0.011 } ]
[[variants]]
name = "kerb"
loads = [ { kind = "base_acceleration", shape = "signal", file = "short.csv" } ]
[[variants]]
name = "road"
loads = [ { kind = "base_acceleration", shape = "random", psd_file = "psd.csv" } ]
[impedance]
output = "engine"
hz = 10.0
[analysis]
hz_min = 0.5
hz_max = 200.0
t_end = 0.5
samples = 1001
"""


@pytest.fixture
def mixed(tmp_path) -> Path:
    for f in ("short.csv", "psd.csv"):
        shutil.copy(SIGNALS / f, tmp_path / f)
    p = tmp_path / "mixed.toml"
    p.write_text(MIXED)
    return p


@pytest.mark.slow
def test_every_load_case_figure_has_its_twin_and_caption(mixed):
    a = derive.analyze(derive.load(mixed))
    data = figures.figure_data(a)
    want = {"shock_v1": ShockHistory, "srs_v1": ShockSpectrum, "record_v2": ShockHistory, "srs_v2": ShockSpectrum,
            "psd_v3": ResponsePSD}
    for name, kind in want.items():
        assert isinstance(data[name], kind), name
    assert data["record_v2"].record_t is not None and data["shock_v1"].record_t is None
    rec = derive.core.transient.signals.read_record(SIGNALS / "short.csv")
    assert np.array_equal(data["record_v2"].record_y, rec.y)
    # the twins hold the load cases' numbers: the histories never exceed the refined peaks, and reach them
    res = a.load_cases["pothole"]
    h = data["shock_v1"]
    for j, i in enumerate(h.items):
        top = res.peaks[i].relative_displacement
        assert np.max(np.abs(h.relative[j])) <= top * (1 + 1e-9)
        assert np.max(np.abs(h.relative[j])) >= top * 0.99
    assert np.max(np.abs(h.force)) <= res.force_peak * (1 + 1e-9)
    rep = sections.build(a)
    figs = [b for s in rep.sections for b in s.blocks if b.kind == "figure"]
    names = [f.name for f in figs]
    for name in want:
        assert names.count(name) == 1, name
    assert set(names) <= set(data)
    assert [f.number for f in figs] == list(range(1, len(figs) + 1))
    for f in figs:
        if f.name in want:
            assert len(f.caption) > 40 and f.caption.startswith("Variant ")
    titles = [s.title for s in rep.sections]
    assert titles.index("Shock response, variant pothole") == titles.index("Solutions") + 1
    assert "Measured input, variant kerb" in titles and "Random vibration, variant road" in titles
    # the solutions section points to them, and no longer says "not yet in the report"
    text = " ".join(b.text for s in rep.sections for b in s.blocks if b.kind == "para")
    assert "not yet in the report" not in text
    assert "its response is in the section \u201cRandom vibration, variant road\u201d" in text


@pytest.mark.slow
def test_markdown_and_latex_have_the_same_sections(mixed):
    a = derive.analyze(derive.load(mixed))
    ctx = report.context(a)
    md, tex = report.render(a, "md", ctx=ctx), report.render(a, "tex", ctx=ctx)
    cc = _checker()
    assert cc.section_problems(md, tex) == []
    assert "rattle space" in cc.md_sections(md, 3) and "shock response spectrum" in cc.tex_sections(tex, "subsection")
    for name in ("shock_v1", "srs_v1", "record_v2", "srs_v2", "psd_v3"):
        assert f"figures/{name}.svg" in md and re.search(r"\\includegraphics[^{]*\{figures/" + name, tex)


@pytest.mark.slow
@pytest.mark.skipif(not all(shutil.which(x) for x in ("latexmk", "pdffonts", "pdfinfo")), reason="TeX Live")
def test_the_pdf_of_a_pulse_a_record_and_a_psd_compiles_cleanly(mixed, tmp_path):
    out = tmp_path / "rep"
    report.write_report(derive.analyze(derive.load(mixed)), out, ("md", "tex", "pdf"))
    problems = _checker().check_report(out)
    assert problems == []


@pytest.mark.slow
def test_a_harmonic_report_does_not_load_the_transient_stage():
    code = ("import sys, derive\nfrom derive.outputs import figures, sections\n"
            "a = derive.analyze(derive.preset('paper'))\nsections.build(a); figures.figure_names(a)\n"
            "print([m for m in ('derive.core.transient.shocks', 'scipy.signal', 'scipy.linalg') if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "[]"


def test_no_load_case_figure_or_section_for_harmonic_files(paper_analysis):
    assert load_cases.plan(paper_analysis) == []
    assert load_cases.pointer(None, paper_analysis.model.variants[0]) is None


def test_a_long_record_is_drawn_by_its_extremes():
    """A record of 100,000 samples is drawn as at most 4000 points that keep every bin's extremes: its
    largest and smallest sample, in time order."""
    t = np.linspace(0, 10, 100_000)
    y = np.sin(37 * t) * np.exp(-t) + 0.01 * np.cos(911 * t)
    td, yd = load_cases._decimate(t, y)
    assert td.size <= load_cases.RECORD_DRAWN and np.all(np.diff(td) >= 0)
    assert yd.max() == y.max() and yd.min() == y.min()
    bins = np.array_split(np.arange(t.size), load_cases.RECORD_DRAWN // 2)
    assert all(y[b].max() in yd and y[b].min() in yd for b in bins[::97])
