"""Loads in engineering units (base displacement and velocity, Hz, degrees) and results in engineering form
(amplitude, phase in degrees, transmissibility in dB, transmitted force): issue 19.

Every comparison is with something the code under test does not compute: the same motion written as a base
acceleration by hand, numpy's solve of K(i w) X = F built here from the element list, the trigonometric
identity behind amplitude and phase.
"""
from __future__ import annotations

import math
import re

import numpy as np
import pytest

import derive
from derive.cli import main
from derive.core.analysis import harmonics
from derive.core.model import dumps, loads, with_values
from derive.errors import ParameterError
from derive.outputs.figures import frame
from derive.outputs.report import render
from derive.outputs.sections import Table, build
from derive.sweep.compiled import compile_model

#: an engine of 120 kg on a rubber mount over a 25 kg subframe on bushes
ENGINE = """
title = "Engine on a rubber mount over a subframe"
[masses]
engine = 120.0
subframe = 25.0
[[elements]]
name = "k_rubber"
kind = "spring"
between = ["subframe", "engine"]
value = 4.0e5
[[elements]]
name = "b_rubber"
kind = "damper"
between = ["subframe", "engine"]
value = 800.0
[[elements]]
name = "k_bush"
kind = "spring"
between = ["base", "subframe"]
value = 2.0e6
[[elements]]
name = "b_bush"
kind = "damper"
between = ["base", "subframe"]
value = 1500.0
[[variants]]
name = "road"
loads = [ LOADS ]
"""

#: a network with an inerter to the base, a massless node and a lever (force form, m0 != 0)
NETWORK = """
nodes = ["fluid"]
[masses]
engine = 80.0
[[elements]]
name = "k_r"
kind = "spring"
between = ["base", "engine"]
value = 2.0e5
[[elements]]
name = "m_f"
kind = "inerter"
between = ["base", "fluid"]
value = 0.02
[[elements]]
name = "k_c"
kind = "spring"
between = ["engine", "fluid"]
value = 3.0e4
ratio = 6.0
[[elements]]
name = "b_f"
kind = "damper"
between = ["base", "fluid"]
value = 40.0
[[variants]]
name = "road"
loads = [ LOADS ]
"""


def _model(template: str, *loads_: str):
    return loads(template.replace("LOADS", ", ".join(loads_)), source="test.toml")


def _terms(model) -> dict:
    ss = derive.analyze(model).steady["road"]
    return {(t.coordinate, float(t.omega)): (float(t.sin), float(t.cos)) for t in ss.terms}


def _close(a: dict, b: dict, rel: float = 1e-12) -> None:
    assert a.keys() == b.keys()
    scale = max(abs(x) for v in a.values() for x in v)
    for k in a:
        for x, y in zip(a[k], b[k]):
            assert abs(x - y) <= rel * scale, (k, a[k], b[k])


def _acc(amplitude: float, omega: float, shape: str, phase: float) -> str:
    return (f'{{ kind = "base_acceleration", amplitude = {amplitude!r}, omega = {omega!r}, shape = "{shape}", '
            f"phase = {phase!r} }}")


# --------------------------------------------------------------------------- loads


@pytest.mark.parametrize("template", [ENGINE, NETWORK], ids=["plain", "network"])
@pytest.mark.parametrize("shape", ["sin", "cos"])
def test_base_displacement_is_the_base_acceleration_it_implies(template, shape):
    A, w, ph = 1.0e-3, 125.0, 0.4
    disp = _model(template, f'{{ kind = "base_displacement", amplitude = {A}, omega = {w}, shape = "{shape}", '
                            f"phase = {ph} }}")
    # x0 = A shape(w t + ph)  =>  x0'' = -w^2 A shape(w t + ph)
    acc = _model(template, _acc(-w**2 * A, w, shape, ph))
    _close(_terms(disp), _terms(acc))


@pytest.mark.parametrize("template", [ENGINE, NETWORK], ids=["plain", "network"])
@pytest.mark.parametrize("shape", ["sin", "cos"])
def test_base_velocity_is_the_base_acceleration_it_implies(template, shape):
    V, w, ph = 0.02, 80.0, -1.1
    vel = _model(template, f'{{ kind = "base_velocity", amplitude = {V}, omega = {w}, shape = "{shape}", '
                           f"phase = {ph} }}")
    # x0' = V sin(u) => x0'' = V w cos(u);  x0' = V cos(u) => x0'' = -V w sin(u)
    acc = _model(template, _acc(V * w, w, "cos", ph) if shape == "sin" else _acc(-V * w, w, "sin", ph))
    _close(_terms(vel), _terms(acc))


def test_hz_and_degrees_are_omega_and_radians():
    by_hz = _model(ENGINE, '{ kind = "base_displacement", amplitude = 1e-3, hz = 20.0, phase_deg = 30.0 }')
    by_w = _model(ENGINE, f'{{ kind = "base_displacement", amplitude = 1e-3, omega = {2 * math.pi * 20!r}, '
                          f"phase = {math.pi / 6!r} }}")
    _close(_terms(by_hz), _terms(by_w))
    ld = by_hz.variants[0].loads[0]
    assert float(ld.omega) == 2 * math.pi * 20 and float(ld.hz) == 20 and float(ld.phase_deg) == 30


def test_the_load_is_kept_as_written_and_dumps_reads_back():
    m = _model(ENGINE, '{ kind = "base_velocity", amplitude = 0.01, hz = 12.5, phase_deg = -45.0, shape = "cos" }')
    d = m.as_dict()["variants"][0]["loads"][0]
    assert d["kind"] == "base_velocity" and d["hz"] == 12.5 and d["phase_deg"] == -45.0
    assert d["omega"] == pytest.approx(2 * math.pi * 12.5, rel=1e-15)
    back = loads(dumps(m), source="back")
    assert back.variants == m.variants and back.settings == m.settings and back.impedance == m.impedance


def test_amplitude_and_phase_deg_are_the_same_motion_as_sin_and_cos():
    a = derive.analyze(_model(ENGINE, '{ kind = "base_displacement", amplitude = 1e-3, hz = 20.0, phase_deg = 30.0 }',
                              '{ kind = "force", on = "engine", amplitude = 50.0, hz = 7.0, shape = "cos" }'))
    terms = a.as_dict()["variants"]["road"]["terms"]
    t = np.linspace(0.0, 0.3, 97)
    assert len(terms) == 4
    for e in terms:
        assert e["hz"] == pytest.approx(e["omega"] / (2 * math.pi), rel=1e-15)
        want = e["sin"] * np.sin(e["omega"] * t) + e["cos"] * np.cos(e["omega"] * t)
        got = e["amplitude"] * np.sin(e["omega"] * t + math.radians(e["phase_deg"]))
        assert np.max(np.abs(got - want)) <= 1e-13 * e["amplitude"]
        assert e["amplitude"] >= 0 and -180 < e["phase_deg"] <= 180


# --------------------------------------------------------------------------- refusals

@pytest.mark.parametrize("load,key,words", [
    ('{ kind = "force", on = "engine", amplitude = 1.0, omega = 3.0, hz = 0.5 }', "loads[0]",
     ["'omega' (rad/s)", "'hz' (Hz)", "not both"]),
    ('{ kind = "force", on = "engine", amplitude = 1.0 }', "loads[0]", ["exactly one of 'omega' (rad/s) or 'hz'"]),
    ('{ kind = "force", on = "engine", amplitude = 1.0, hz = 2.0, phase = 0.1, phase_deg = 5.0 }', "loads[0]",
     ["'phase' (rad)", "'phase_deg' (degrees)"]),
    ('{ kind = "base_displacement", on = "engine", amplitude = 1.0, hz = 2.0 }', "loads[0].on", ["leave 'on' out"]),
    ('{ kind = "force", on = "engine", amplitude = 1.0, hz = 0.0 }', "loads[0].hz", ["> 0"]),
])
def test_conflicting_or_missing_frequency_and_phase_are_refused(tmp_path, capsys, load, key, words):
    f = tmp_path / "bad.toml"
    f.write_text(ENGINE.replace("LOADS", load), encoding="utf-8")
    code = main(["analyze", str(f)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err
    assert str(f) in err and key in err
    for w in words:
        assert w in err, (w, err)


@pytest.mark.parametrize("table,words", [
    ("[analysis]\nomega_min = 1.0\nhz_min = 1.0\n", ["analysis", "'omega_min' (rad/s)", "'hz_min' (Hz)"]),
    ("[analysis]\nhz_min = 10.0\nhz_max = 5.0\n", ["analysis.hz_max", "greater than analysis.hz_min"]),
    ('[analysis]\nfrequency_unit = "rpm"\n', ["analysis.frequency_unit", "'rad/s' or 'Hz'"]),
    ('[analysis]\namplitude_scale = "log"\n', ["analysis.amplitude_scale", "'linear' or 'dB'"]),
    ("[impedance]\nomega = 3.0\nhz = 1.0\n", ["impedance", "'omega' (rad/s) or 'hz' (Hz)"]),
])
def test_analysis_frequencies_are_refused_in_one_line(table, words):
    text = ENGINE.replace("LOADS", '{ kind = "base_displacement", amplitude = 1e-3, hz = 20.0 }') + table
    with pytest.raises(ParameterError) as exc:
        loads(text, source="f.toml")
    for w in words:
        assert w in str(exc.value), (w, str(exc.value))


def test_a_top_level_key_after_a_table_says_where_it_belongs():
    text = NETWORK.replace("LOADS", '{ kind = "force", on = "engine", amplitude = 1.0, hz = 2.0 }')
    text = text.replace('nodes = ["fluid"]\n[masses]\nengine = 80.0', '[masses]\nengine = 80.0\nnodes = ["fluid"]')
    with pytest.raises(ParameterError) as exc:
        loads(text, source="f.toml")
    msg = str(exc.value)
    assert "masses.nodes" in msg and "top of the file, before any [table]" in msg and "\n" not in msg


def test_an_analysis_key_in_another_table_says_where_it_belongs():
    text = ENGINE.replace("LOADS", '{ kind = "force", on = "engine", amplitude = 1.0, hz = 2.0 }')
    with pytest.raises(ParameterError, match=r"impedance\.hz_max.*belongs in the \[analysis\] table"):
        loads(text + '[impedance]\noutput = "engine"\nhz_max = 100.0\n', source="f.toml")


def test_overrides_accept_a_decimal_written_as_text():
    m = _model(ENGINE, '{ kind = "force", on = "engine", amplitude = 1.0, hz = 2.0 }')
    got = with_values(m, {"k_rubber": "1.5e4", "engine": " 130 "})
    assert got.values()["k_rubber"] == 15000 and got.values()["engine"] == 130
    with pytest.raises(ParameterError, match="k_rubber.*decimal such as 1.5e4"):
        with_values(m, {"k_rubber": "15 kN/m"})
    with pytest.raises(ParameterError, match="must be > 0"):
        with_values(m, {"engine": "-1"})


# --------------------------------------------------------------------------- units of the report

def test_the_frequency_unit_follows_the_file_unless_given():
    hz = '{ kind = "base_displacement", amplitude = 1e-3, hz = 20.0 }'
    w = '{ kind = "base_displacement", amplitude = 1e-3, omega = 125.0 }'
    assert _model(ENGINE, hz).settings.frequency_unit == "Hz"
    assert _model(ENGINE, w).settings.frequency_unit == "rad/s"
    assert _model(ENGINE, hz, w).settings.frequency_unit == "rad/s"
    given = loads(ENGINE.replace("LOADS", hz) + '[analysis]\nfrequency_unit = "rad/s"\namplitude_scale = "dB"\n')
    assert (given.settings.frequency_unit, given.settings.amplitude_scale) == ("rad/s", "dB")
    assert derive.preset("paper").settings.frequency_unit == "rad/s"


def _stiffness(model, w: float) -> tuple[np.ndarray, np.ndarray]:
    """K(i w) and the base coupling z0 of a plain network, from its element list (not derive's matrices)."""
    idx = {n: i for i, n in enumerate(model.mass_names)}
    n = len(idx)
    K = np.zeros((n, n), complex)
    z0 = np.zeros(n, complex)
    for i, (_, mass) in enumerate(model.masses):
        K[i, i] -= w**2 * float(mass)
    for e in model.elements:
        z = float(e.value) * (1.0 if e.kind == "spring" else 1j * w)
        a, b = e.nodes
        for p in (a, b):
            if p != "base":
                K[idx[p], idx[p]] += z
        if "base" in (a, b):
            z0[idx[b if a == "base" else a]] += z
        else:
            K[idx[a], idx[b]] -= z
            K[idx[b], idx[a]] -= z
    return K, z0


def test_the_report_gives_mm_degrees_and_db_for_base_motion():
    m = _model(ENGINE, '{ kind = "base_displacement", amplitude = 1.0e-3, hz = 20.0, phase_deg = 30.0 }')
    a = derive.analyze(m)
    rep = build(a)
    sol = next(s for s in rep.sections if s.title == "Solutions")
    table = next(b for b in sol.blocks if isinstance(b, Table))
    assert table.head == ("coord.", "amplitude ($\\mathrm{mm}$)", "phase (deg)", "$|X/X_0|$", "$|X/X_0|$ (dB)")
    w = 2 * math.pi * 20
    X0 = 1e-3 * np.exp(1j * math.radians(30)) * -1j  # sin(u) = Re(-i e^{iu})
    K, z0 = _stiffness(m, w)
    X = np.linalg.solve(K, z0 * X0)
    force = z0 @ X - z0.sum() * X0  # the elements' pull on the base
    num = lambda s: float(re.sub(r"[${}]", "", s).replace(r"\cdot 10^", "e"))  # noqa: E731
    for row, x in zip(table.rows, X):
        mm, deg, ratio, db = map(num, row[1:])
        assert mm == pytest.approx(abs(x) * 1e3, rel=5e-5)
        assert deg == pytest.approx(math.degrees(math.atan2(x.real, -x.imag)), abs=0.05)
        assert ratio == pytest.approx(abs(x) / 1e-3, rel=5e-5)
        assert db == pytest.approx(20 * math.log10(abs(x) / 1e-3), abs=0.005)
    text = " ".join(b.text for b in sol.blocks if hasattr(b, "text"))
    got = re.search(r"\|F_\{\\mathrm\{T\}\}\| = ([0-9.]+)\\ \\mathrm\{N\}", text)
    assert float(got.group(1)) == pytest.approx(abs(force), rel=5e-5)
    assert r"x_{0} = 0.001\,\sin(\omega_{1} t + 30^{\circ})\ \mathrm{m},\ \omega_{1} = 2\pi \cdot 20\ \mathrm{Hz}" in text
    doc = a.as_dict()["variants"]["road"]
    assert doc["transmitted_force"][0]["amplitude"] == pytest.approx(abs(force), rel=1e-12)
    for e, x in zip(doc["terms"], X):
        assert e["amplitude"] == pytest.approx(abs(x), rel=1e-12)
        assert e["transmissibility_db"] == pytest.approx(20 * math.log10(abs(x) / 1e-3), rel=1e-12)


def test_the_sweep_amplitudes_of_base_displacement_and_velocity():
    w = 2 * math.pi * 20
    disp = _model(ENGINE, '{ kind = "base_displacement", amplitude = 1e-3, hz = 20.0, phase_deg = 30.0 }',
                  '{ kind = "base_velocity", amplitude = 0.05, omega = 40.0, shape = "cos" }')
    # by hand: x0'' = -w^2 A sin(w t + 30 deg);  x0' = V cos(40 t) => x0'' = -40 V sin(40 t)
    acc = _model(ENGINE, _acc(-w**2 * 1e-3, w, "sin", math.pi / 6), _acc(-40.0 * 0.05, 40.0, "sin", 0.0))
    grid = np.geomspace(1.0, 1e3, 64)
    params = {"k_rubber": np.array([4.0e5, 2.5e5, 7.0e5]), "b_bush": np.array([1500.0, 300.0, 4000.0])}
    got = compile_model(disp, grid).evaluate(params, roots=False)
    want = compile_model(acc, grid).evaluate(params, roots=False)
    cols = sorted(k for k in got if k.startswith("amp_"))
    assert len(cols) == 4 and cols == sorted(k for k in want if k.startswith("amp_"))
    for k in cols:
        np.testing.assert_allclose(got[k], want[k], rtol=1e-12)
    # the design point against the single-design analysis
    X = {(e["coordinate"], round(e["omega"], 6)): e["amplitude"]
         for e in derive.analyze(disp).as_dict()["variants"]["road"]["terms"]}
    assert sorted(got[k][0] for k in cols) == pytest.approx(sorted(X.values()), rel=1e-10)


@pytest.mark.slow
def test_the_command_line_says_where_a_misplaced_key_belongs(tmp_path, capsys):
    text = NETWORK.replace("LOADS", '{ kind = "force", on = "engine", amplitude = 1.0, hz = 2.0 }')
    f = tmp_path / "late.toml"
    f.write_text(text.replace('nodes = ["fluid"]\n[masses]\nengine = 80.0', '[masses]\nengine = 80.0\nnodes = ["fluid"]'),
                 encoding="utf-8")
    assert main(["analyze", str(f)]) == 2  # the command in this process: its exit code and what it prints
    res = capsys.readouterr()
    assert res.out == ""
    lines = res.err.strip().splitlines()
    assert len(lines) == 1 and str(f) in lines[0] and "masses.nodes" in lines[0]
    assert "move it to the top of the file, before any [table]" in lines[0]


@pytest.mark.parametrize("template", [ENGINE, NETWORK], ids=["plain", "network"])
@pytest.mark.parametrize("unit,other", [("Hz", "rad/s"), ("rad/s", "Hz")])
def test_a_report_gives_every_frequency_in_one_unit(template, unit, other):
    """The same file (loads in Hz; a plain network with its decoupled equations, a network with a mount
    section) reported in Hz and in rad/s: the other unit appears nowhere in the text, and the figures'
    frequency axis follows."""
    text = template.replace("LOADS", '{ kind = "base_displacement", amplitude = 1e-3, hz = 20.0, phase_deg = 30.0 }')
    a = derive.analyze(loads(text + f'[analysis]\nfrequency_unit = "{unit}"\n', source="f.toml"))
    md_text = render(a, "md")
    assert f"({unit})" in md_text and other not in md_text
    f = frame(a)
    assert f.frequency_unit == unit
    assert f.fx(2 * math.pi * 20) == pytest.approx(20 if unit == "Hz" else 2 * math.pi * 20, rel=1e-15)


def test_the_transmitted_force_is_the_elements_pull_on_the_base():
    """Through an inerter and a lever: each element of energy z/2 (x_b - r x_a)^2 pulls on a base at its end a
    with r z d, at its end b with -z d (d = X_b - r X_a), summed here element by element."""
    m = _model(NETWORK, '{ kind = "base_velocity", amplitude = 0.01, hz = 9.0, phase_deg = 20.0 }')
    a = derive.analyze(m)
    (h,) = harmonics(a, "road")
    X = dict(zip(m.dofs, h.x)) | {"base": h.x0}
    w, pull = h.omega, 0j
    for e in m.elements:
        z = {"spring": 1.0, "damper": 1j * w, "inerter": -w**2}[e.kind] * float(e.value)
        lo, hi = e.nodes
        d = X[hi] - float(e.ratio) * X[lo]
        pull += float(e.ratio) * z * d if lo == "base" else 0
        pull += -z * d if hi == "base" else 0
    assert h.x0 == pytest.approx(0.01 * np.exp(1j * math.radians(20)) * -1j / (1j * w), rel=1e-15)
    assert h.force == pytest.approx(pull, rel=1e-12)
    assert a.as_dict()["variants"]["road"]["transmitted_force"][0]["amplitude"] == pytest.approx(abs(pull), rel=1e-12)


@pytest.mark.parametrize("hz", [1e-4, 1e-2, 1.0, 1e4])
def test_the_transmitted_force_keeps_its_digits_at_low_frequency(hz):
    """Newton for the whole network under base motion alone: the force it puts on the base is
    w^2 sum m_j X_j, a sum of like terms. derive's z0 . X - z00 X0 subtracts two near-equal numbers (each
    about k X0 while their difference is about w^2 M X0): in floats it kept 6 digits at 1e-4 Hz."""
    m = _model(ENGINE, f'{{ kind = "base_displacement", amplitude = 0.001, hz = {hz}, phase_deg = 30.0 }}')
    (h,) = harmonics(derive.analyze(m), "road")
    masses = [float(v) for _, v in m.masses]
    newton = h.omega**2 * sum(mj * xj for mj, xj in zip(masses, h.x))
    assert h.force == pytest.approx(newton, rel=1e-12)
