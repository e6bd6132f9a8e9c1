"""Sweep metrics of a load case (issue 21 item 5): peak_relative_displacement, peak_acceleration (a transient
variant), rms_acceleration (a random one), of the impedance output, against the single-design analysis's
``load_cases``; a shock-mount goal with a constraint; the refusals."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

import derive
from derive.cli import main
from derive.core.model import with_values
from derive.sweep import load_designs
from derive.sweep.optimize import Goal
from derive.sweep.pipeline import sweep
from derive.sweep.run import run
from derive.sweep.spec import spec_from

MOUNT = """
title = "Engine shock mount"
[masses]
m1 = 0.08
m2 = 70.0
[[elements]]
name = "b"
kind = "damper"
between = ["base", "m1"]
value = 2.0e4
[[elements]]
name = "b1"
kind = "damper"
between = ["m1", "m2"]
value = 0.5e4
[[elements]]
name = "c1"
kind = "spring"
between = ["m1", "m2"]
value = 2000.0
[[elements]]
name = "c0"
kind = "spring"
between = ["base", "m2"]
value = 23000.0
[[variants]]
name = "pothole"
loads = [ { kind = "base_acceleration", shape = "half_sine", amplitude = 50.0, duration = 0.01 } ]
[[variants]]
name = "road"
loads = [ { kind = "base_acceleration", shape = "random", psd = [[1.0, 0.01], [100.0, 0.01]] } ]
[[variants]]
name = "hum"
loads = [ { kind = "force", on = "m2", amplitude = 1.0, omega = 30.0 } ]
[impedance]
output = "m2"
omega = 62.8
"""


def _mount(tmp_path, extra: str = ""):
    p = tmp_path / "mount.toml"
    p.write_text(MOUNT + extra)
    return p


def _reference(model, variant: str, vals: dict) -> dict:
    """The single design's own analysis: its load_cases, the impedance output's entry (m2 is coordinate x2)."""
    r = derive.analyze(with_values(model, vals)).load_cases[variant]
    if hasattr(r, "peaks"):
        p = r.peaks[1]
        assert p.coordinate == "x2"
        return {"peak_relative_displacement": p.relative_displacement, "peak_acceleration": p.acceleration}
    assert r.rms[1].coordinate == "x2"
    return {"rms_acceleration": r.rms[1].acceleration}


@pytest.mark.slow
@pytest.mark.parametrize("variant,columns", [
    ("pothole", ("peak_relative_displacement", "peak_acceleration")),
    ("road", ("rms_acceleration",)),
])
def test_load_case_metrics_equal_the_single_design_analysis(tmp_path, variant, columns):
    model = derive.load(_mount(tmp_path))
    # c0 = 0 leaves m2 on the damped m1 alone: a zero root, not asymptotically stable (NaN, counted)
    spec = spec_from(None, set(model.values()), source="t", vary=["b=2e3:5e4:3:log", "c0=0:4e4:3"],
                     variant=variant, model=model)
    run(model, spec, tmp_path / "s")
    cols = load_designs(tmp_path / "s")
    assert set(columns) <= set(cols) and not {"peak_acceleration", "rms_acceleration"} - set(columns) & set(cols)
    stable = cols["stable"].astype(bool)
    assert stable.sum() == 6 and not np.any(stable[cols["c0"] == 0])
    for k in np.nonzero(~stable)[0]:
        assert all(math.isnan(cols[c][k]) for c in columns)
    for k in np.nonzero(stable)[0][[0, 3, 5]]:  # a few of the stable designs, each analysed alone
        ref = _reference(model, variant, {"b": float(cols["b"][k]), "c0": float(cols["c0"][k])})
        for c in columns:
            assert cols[c][k] == pytest.approx(ref[c], rel=1e-9), (c, k)
    # the designs differ: the metric follows the design, not the file's values
    assert np.unique(np.round(cols[columns[0]][stable], 12)).size == 6
    from derive.sweep.report import digest

    assert digest(tmp_path / "s", spec)["load_case"] == {"columns": list(columns), "nan": 3}


@pytest.mark.slow
def test_a_shock_mount_goal_meets_its_constraint_and_best_toml_reproduces_it(tmp_path):
    model = derive.load(_mount(tmp_path, '[sweep]\nvary = ["b=1e3:1e5:5:log", "c0=1e4:4e4:4"]\nvariant = "pothole"\n'))
    spec = spec_from(json.loads(model.sweep), set(model.values()), source="t", model=model)
    assert spec.variant == "pothole" and spec.size == 20  # the file's [sweep]
    goal = Goal.parse("peak_acceleration", None, "stable,peak_relative_displacement<0.006")
    done = sweep(model, spec, tmp_path / "s", goal=goal)
    cols = load_designs(tmp_path / "s")
    ok = cols["peak_relative_displacement"] < 0.006
    assert 0 < ok.sum() < ok.size  # the constraint binds: some sampled designs break it
    best = done.best["refined"]
    assert best["peak_relative_displacement"] < 0.006
    assert best["peak_acceleration"] <= np.min(cols["peak_acceleration"][ok]) * (1 + 1e-12)
    # the written parameter file, analysed alone, gives the same numbers
    again = derive.analyze(derive.load(tmp_path / "s" / "best.toml")).load_cases["pothole"].peaks[1]
    assert again.acceleration == pytest.approx(best["peak_acceleration"], rel=1e-9)
    assert again.relative_displacement == pytest.approx(best["peak_relative_displacement"], rel=1e-9)
    assert again.relative_displacement < 0.006


@pytest.mark.parametrize("args,where,rule", [
    (["--variant", "nosuch"], "--variant", "no variant named 'nosuch' (variants: pothole, road, hum)"),
    (["--variant", "hum"], "--variant", "variant 'hum' is harmonic"),
    (["--variant", "pothole", "--minimize", "rms_acceleration"], "--minimize",
     "rms_acceleration needs a random variant; 'pothole' is transient"),
    (["--variant", "road", "--minimize", "rms_acceleration", "--subject-to", "peak_relative_displacement<0.01"],
     "--subject-to", "peak_relative_displacement needs a transient variant; 'road' is random"),
    (["--minimize", "peak_acceleration"], "--minimize", "peak_acceleration needs a transient variant: give --variant"),
    (["--columns", "peak_acceleration"], "--columns", "peak_acceleration needs a transient variant"),
    (["--variant", "pothole", "--vary", "c1=1e3:3e3:150"], "--vary",
     "22500 designs with load-case metrics (peak_relative_displacement, peak_acceleration) is more than 10000"),
])
def test_load_case_refusals_are_one_line_exit_2_and_write_nothing(tmp_path, capsys, args, where, rule):
    out = tmp_path / "s"
    assert main(["sweep", str(_mount(tmp_path)), "--vary", "b=1e3:1e5:150:log", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert rule in err and where in err and "\n" not in err and "Traceback" not in err, err
    assert not out.exists()


@pytest.mark.parametrize("table,rule", [
    ('variant = 3', "sweep.variant: must be the name of a variant of the file (a string), got 3"),
    ('variant = "hmm"', "sweep.variant: no variant named 'hmm'"),
])
def test_a_bad_sweep_variant_in_the_file_is_one_line_exit_2(tmp_path, capsys, table, rule):
    p = _mount(tmp_path, f'[sweep]\nvary = ["b=1e3:1e5:4:log"]\n{table}\n')
    assert main(["sweep", str(p), "--out", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err.strip()
    assert rule in err and "mount.toml" in err and "\n" not in err, err
    assert not (tmp_path / "s").exists()


@pytest.mark.slow
def test_a_harmonic_sweep_never_loads_the_transient_stage(tmp_path):
    """Without a variant the run is as before: no load-case column, and the transient stage (scipy) not loaded."""
    import subprocess
    import sys

    code = ("import sys, derive\nfrom derive.sweep.spec import spec_from\nfrom derive.sweep.run import run\n"
            f"m = derive.preset()\ns = spec_from(None, set(m.values()), source='t', vary=['b=1e3:1e5:3'], model=m)\n"
            f"run(m, s, {str(tmp_path / 's')!r})\n"
            "from derive.sweep import load_designs\nc = load_designs(" + repr(str(tmp_path / "s")) + ")\n"
            "print('peak_acceleration' in c, 'derive.core.transient.shocks' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "False"]
