"""The terminal summary of ``derive analyze``: what a user reads without opening the report.

Load cases without a steady state print their peaks or RMS values (they were only pointed at a results.json that
``derive analyze`` never writes); a file in Hz gives natural frequencies in Hz. The numbers are checked against
the analysis's own JSON document (rendering), and the Hz figures against omega_n / 2 pi computed here.
"""
from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

import derive
from derive import cli
from derive.core.analysis import to_json
from derive.core.verdicts import conclusions
from derive.outputs.summary import summary

pytestmark = pytest.mark.slow  # one analysis with a shock and a random variant: ~3 s

ENGINE = (Path(__file__).parent / "data" / "engine_on_body.toml").read_text() + """
[[variants]]
name = "idle"
loads = [{ kind = "force", on = "engine", amplitude = 120.0, hz = 25.0 }]
[[variants]]
name = "pothole"
loads = [{ kind = "base_acceleration", shape = "half_sine", amplitude = 98.1, duration = 0.011 }]
[[variants]]
name = "rough"
loads = [{ kind = "base_acceleration", shape = "random", psd = [[2.0, 0.02], [20.0, 0.02], [100.0, 0.002]] }]
[analysis]
t_end = 0.3
"""


@pytest.fixture(scope="module")
def printed(tmp_path_factory) -> tuple[str, dict, Path, list]:
    """What ``derive analyze`` prints, and its ``--json`` document, of one analysis."""
    f = tmp_path_factory.mktemp("summary") / "engine.toml"
    f.write_text(ENGINE)
    a = derive.analyze(derive.load(f))
    return summary(a), json.loads(to_json(a)), f, conclusions(a)


def test_derive_analyze_prints_the_summary(printed, capsys):
    assert cli.main(["analyze", str(printed[2])]) == 0
    assert capsys.readouterr().out == printed[0]


def _close(text: str, value: float, digits: int = 4) -> bool:
    """``value`` appears in ``text`` rounded to ``digits`` significant figures."""
    return f"{value:.{digits}g}" in text


def test_shock_peaks_are_printed_per_mass_with_units(printed):
    text, doc, *_ = printed
    block = text.split("Variant pothole")[1].split("Variant rough")[0]
    assert "results.json" not in block
    peaks = doc["variants"]["pothole"]["peaks"]
    assert [p["coordinate"] for p in peaks] == ["x1", "x2"]
    for p, mass in zip(peaks, ("engine", "body")):
        line = next(l for l in block.splitlines() if l.strip().startswith(f"{p['coordinate']} ({mass})"))
        assert _close(line, 1e3 * p["relative_displacement"]) and "mm" in line
        assert _close(line, p["acceleration"]) and _close(line, p["acceleration"] / 9.80665, 3)
        assert _close(line, 1e3 * p["time_relative_displacement"])
    force = doc["variants"]["pothole"]["transmitted_force"]
    assert _close(block, force["peak"]) and "0 .. 0.3 s" in block


def test_random_rms_and_three_sigma_are_printed(printed):
    text, doc, *_ = printed
    block = text.split("Variant rough")[1].split("Single-mass")[0]
    for r in doc["variants"]["rough"]["rms"]:
        line = next(l for l in block.splitlines() if l.strip().startswith(r["coordinate"]))
        for key in ("displacement", "relative_displacement"):
            assert _close(line, 1e3 * r[key]) and _close(line, 3e3 * r[key])
        assert _close(line, r["acceleration"]) and _close(line, 3 * r["acceleration"])
    f = doc["variants"]["rough"]["transmitted_force"]["rms"]
    assert _close(block, f) and _close(block, 3 * f)


def test_a_file_in_hz_prints_natural_frequencies_in_hz(printed):
    text, *_ = printed
    found = [float(x) for x in re.findall(r"f_n = ([0-9.]+) Hz", text)]
    assert len(found) == 4
    # omega_n = |lambda| of each complex root, from the printed roots themselves (independent of the summary's
    # natural-frequency field)
    lam = [complex(float(a), float(b)) for a, b in re.findall(r"^\s+([+-][0-9.e+-]+) ([+-][0-9.e+-]+)i", text, re.M)]
    assert len(lam) == 4
    for f, z in zip(found, lam):
        assert math.isclose(f, abs(z) / (2 * math.pi), rel_tol=1e-5)
    assert "f = 25 Hz" in text  # the reduction's frequency as the file wrote it


def test_the_conclusions_answer_what_a_load_case_is_run_for(printed):
    """How far the isolated mass moves, how hard it is hit, what the base receives; the mass that moves most."""
    _, doc, _, said = printed
    shock = next(c for c in said if c.startswith("Variant pothole"))
    p = {q["coordinate"]: q for q in doc["variants"]["pothole"]["peaks"]}
    body, engine = p["x2"], p["x1"]  # the impedance output defaults to the last mass
    assert "body (the impedance output)" in shock
    assert f"${1e3 * body['relative_displacement']:.4g}$ mm" in shock
    assert f"${body['acceleration']:.4g}$ m/s" in shock and f"${body['acceleration'] / 9.80665:.3g}$ g" in shock
    assert engine["relative_displacement"] > body["relative_displacement"]
    assert f"engine moves most against the base, ${1e3 * engine['relative_displacement']:.4g}$ mm" in shock
    assert f"${doc['variants']['pothole']['transmitted_force']['peak']:.4g}$ N" in shock
    rough = next(c for c in said if c.startswith("Variant rough"))
    r = next(q for q in doc["variants"]["rough"]["rms"] if q["coordinate"] == "x2")
    assert f"${r['acceleration']:.4g}$ m/s" in rough and f"3-sigma ${3 * r['acceleration']:.4g}$" in rough
    assert f"${doc['variants']['rough']['transmitted_force']['rms']:.4g}$ N RMS" in rough
    assert not any("results.json" in c for c in said)
