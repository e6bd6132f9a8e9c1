"""derive fit: measured K* -> network values with honest uncertainties (issue 22).

The synthetic measurements are made here by an independent K*: numpy from the element list (each element's
z(w) g g^T, the Schur complement onto the output with the base fixed, the output's own mass left out), or a
closed form (Kelvin-Voigt k + i w b, two springs in series); none of derive's code makes them.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.stats

import derive
from derive.core.model import loads, preset, with_values
from derive.errors import DeriveError, ParameterError
from derive.fit import Measurement, fit, parse_csv, read_csv
from derive.fit import data as fit_data
from derive.fit import solve as fit_solve
from derive.fit.result import KELVIN_VOIGT, curves, fitted_toml, to_json
from derive.fit.solve import CondensedStiffness, compiled, data_scatter
from derive.outputs.fit_report import FIT_MARKER, check_fit_folder, write_fit

DATA = Path(__file__).parent / "data" / "fit"
FREE5 = ("k_r", "b_r", "k_1", "b_f", "m_f")


def kstar(model, values, w, extra=(), extra_nodes=()):
    """K*(w) at the model's [impedance] output, base fixed, without the output's own mass: numpy from the
    element list (plus ``extra`` elements (name, kind, (a, b), ratio) on ``extra_nodes``)."""
    out = model.impedance.output
    dofs = list(model.mass_names) + list(model.nodes) + list(extra_nodes)
    idx = {d: i for i, d in enumerate(dofs)}
    n = len(dofs)
    K = np.zeros((w.size, n, n), complex)
    for name in model.mass_names:
        if name != out:
            K[:, idx[name], idx[name]] -= w**2 * values[name]
    elements = [(e.name, e.kind, e.nodes, float(e.ratio)) for e in model.elements] + list(extra)
    for name, kind, (a, b), r in elements:
        g = np.zeros(n)
        if b != "base":
            g[idx[b]] += 1.0
        if a != "base":
            g[idx[a]] -= r
        z = {"spring": np.ones_like(w) + 0j, "damper": 1j * w, "inerter": -(w**2) + 0j}[kind] * values[name]
        K += z[:, None, None] * np.outer(g, g)[None]
    o = idx[out]
    rest = [i for i in range(n) if i != o]
    if not rest:
        return K[:, o, o]
    sol = np.linalg.solve(K[:, rest][:, :, rest], K[:, rest, o][:, :, None])
    return K[:, o, o] - (K[:, o, rest][:, None, :] @ sol)[:, 0, 0]


def measured(w, k, amplitude=None) -> Measurement:
    return Measurement("synthetic.csv", w, k, np.ones(w.size), amplitude, np.arange(w.size) + 2, ())


def noisy(k, rel, rng):
    return k * (1 + rel * (rng.standard_normal(k.size) + 1j * rng.standard_normal(k.size)))


@pytest.fixture(scope="module")
def hydro():
    return preset("hydromount")


@pytest.fixture(scope="module")
def truth(hydro):
    return {k: float(v) for k, v in hydro.values().items()}


W45 = 2 * np.pi * np.geomspace(1.0, 50.0, 45)


# --------------------------------------------------------------------------- recovery

def test_five_values_recovered_within_three_standard_errors_from_a_start_three_times_off(hydro, truth):
    data = measured(W45, noisy(kstar(hydro, truth, W45), 0.01, np.random.default_rng(7)))
    start = with_values(hydro, {n: 3 * truth[n] for n in FREE5})
    r = fit(start, data, ",".join(FREE5))
    assert r.warnings == ()
    for p in r.parameters:
        assert p.start == pytest.approx(3 * truth[p.name])
        assert abs(p.value - truth[p.name]) < 3 * p.stderr, p
        t = scipy.stats.t.ppf(0.975, 2 * 45 - 5)  # the 95 % interval: exp(ln p +- t sigma_ln), sigma_ln = stderr / p
        assert p.ci95 == pytest.approx((p.value * np.exp(-t * p.stderr / p.value), p.value * np.exp(t * p.stderr / p.value)))
    # the fitted K* at the data's points is the independent K* of the fitted values
    fitted = {**truth, **{p.name: p.value for p in r.parameters}}
    np.testing.assert_allclose(r.k_fit, kstar(hydro, fitted, W45), rtol=1e-9)
    # the residual is the data's noise: per component about the 1 % put in, and the scatter estimate agrees
    assert 0.007 < r.rms_residual / np.sqrt(2) < 0.013
    assert 0.6 < r.misfit_ratio < 1.6


def test_standard_errors_agree_with_the_scatter_of_fifty_noise_draws(hydro, truth):
    k0 = kstar(hydro, truth, W45)
    rng = np.random.default_rng(11)
    values, errors = [], []
    for _ in range(50):
        r = fit(hydro, measured(W45, noisy(k0, 0.01, rng)), FREE5, n_starts=0)  # the true start: one run each
        values.append([p.value for p in r.parameters])
        errors.append([p.stderr for p in r.parameters])
    spread = np.std(values, axis=0, ddof=1)
    ratio = np.mean(errors, axis=0) / spread
    assert np.all((ratio > 0.5) & (ratio < 2.0)), dict(zip(FREE5, ratio))
    assert np.all(np.abs(np.mean(values, axis=0) - [truth[n] for n in FREE5]) < 3 * spread / np.sqrt(50) + 1e-12)


def test_kelvin_voigt_closed_form_recovered_exactly():
    kv = loads(KELVIN_VOIGT, source="kv")
    w = np.geomspace(1.0, 300.0, 30)
    r = fit(kv, measured(w, 2.5e5 + 1j * w * 480.0), "k,b")
    got = {p.name: p.value for p in r.parameters}
    assert got["k"] == pytest.approx(2.5e5, rel=1e-9) and got["b"] == pytest.approx(480.0, rel=1e-9)
    assert r.rms_residual < 1e-9 and r.warnings == ()


def test_a_mass_under_the_output_is_fitted_too():
    """m2 hangs from the output by a spring: K* = k1 + k2 - k2^2 / (k2 - w^2 m2) (closed form)."""
    two = loads(KELVIN_VOIGT.replace('[impedance]', '[[elements]]\nname = "k2"\nkind = "spring"\n'
                                     'between = ["top", "m2"]\nvalue = 2.0e4\n[impedance]')
                .replace("top = 1.0", "top = 1.0\nm2 = 3.0"), source="two")
    w = np.geomspace(5.0, 400.0, 40)
    k1, b, k2, m2 = 1.2e5, 60.0, 3.0e4, 4.5
    k = k1 + 1j * w * b + k2 - k2**2 / (k2 - w**2 * m2)
    r = fit(two, measured(w, noisy(k, 0.005, np.random.default_rng(3))), "k,b,k2,m2")
    for p, true in zip(r.parameters, (k1, b, k2, m2)):
        assert abs(p.value - true) < 3 * p.stderr, p


def _chain(n: int) -> str:
    """base -(c1 || b1)- m1 -(c2 || b2)- m2 ... mN, the impedance output at the top mass."""
    lines = ['title = "chain"', "[masses]"] + [f"m{i + 1} = {1.0 + 0.5 * i}" for i in range(n)]
    for i in range(n):
        a = "base" if i == 0 else f"m{i}"
        for kind, name, v in (("spring", "c", 2.0e4 * (i + 1)), ("damper", "b", 15.0 + 5 * i)):
            lines += ["[[elements]]", f'name = "{name}{i + 1}"', f'kind = "{kind}"', f'between = ["{a}", "m{i + 1}"]',
                      f"value = {v}"]
    return "\n".join(lines + ["[impedance]", f'output = "m{n}"']) + "\n"


def test_a_five_mass_chain_is_fitted_by_batched_condensation():
    """Above 3 coordinates K* is condensed numerically (u^T K u, derivatives u^T dK/dp u), not expanded."""
    model = loads(_chain(5), source="chain")
    true = {k: float(v) for k, v in model.values().items()}
    w = np.geomspace(2.0, 600.0, 60)
    data = measured(w, noisy(kstar(model, true, w), 0.005, np.random.default_rng(6)))
    free = ("c1", "c3", "b2", "m3")
    start = with_values(model, {n: 2 * true[n] for n in free})
    # the route, not a stopwatch: the symbolic one took 12 s to compile at 5 coordinates (never derived here)
    assert isinstance(compiled(start, free), CondensedStiffness)
    r = fit(start, data, free)
    for p in r.parameters:
        assert abs(p.value - true[p.name]) < 3 * p.stderr, p
    np.testing.assert_allclose(r.k_fit, kstar(model, {**true, **{p.name: p.value for p in r.parameters}}, w),
                               rtol=1e-9)


def test_the_symbolic_and_the_condensed_jacobians_agree(hydro, truth, monkeypatch):
    data = measured(W45, noisy(kstar(hydro, truth, W45), 0.01, np.random.default_rng(12)))
    a = fit(hydro, data, FREE5, n_starts=0)
    monkeypatch.setattr(fit_solve, "SYMBOLIC_COORDINATES", 0)
    assert isinstance(fit_solve.compiled(hydro, FREE5), fit_solve.CondensedStiffness)
    b = fit(hydro, data, FREE5, n_starts=0)
    for p, q in zip(a.parameters, b.parameters):
        assert q.value == pytest.approx(p.value, rel=1e-7) and q.stderr == pytest.approx(p.stderr, rel=1e-5)


# --------------------------------------------------------------------------- honesty

SERIES = """title = "two springs in series and a damper"
nodes = ["n"]
[masses]
top = 2.0
[[elements]]
name = "k_a"
kind = "spring"
between = ["base", "n"]
value = 3.0e5
[[elements]]
name = "k_b"
kind = "spring"
between = ["n", "top"]
value = 1.0e5
[[elements]]
name = "b"
kind = "damper"
between = ["base", "top"]
value = 100.0
[impedance]
output = "top"
"""


def test_springs_in_series_are_flagged_unidentifiable():
    model = loads(SERIES, source="series")
    w = np.geomspace(2.0, 300.0, 40)
    ka, kb, b = 4.0e5, 1.5e5, 120.0
    k = noisy(ka * kb / (ka + kb) + 1j * w * b, 0.01, np.random.default_rng(5))
    r = fit(model, measured(w, k), "k_a,k_b,b")
    text = " | ".join(r.warnings)
    assert "k_a and k_b are correlated" in text and "poorly identified" in text
    assert not any(x.startswith(("b is", "b and")) or " and b are" in x for x in r.warnings)  # b is determined
    rel = {p.name: p.relative_stderr for p in r.parameters}
    assert rel["b"] < 0.05 and rel["k_a"] > 0.5
    # their series combination is what the data fix: it is right
    got = {p.name: p.value for p in r.parameters}
    assert got["k_a"] * got["k_b"] / (got["k_a"] + got["k_b"]) == pytest.approx(ka * kb / (ka + kb), rel=0.01)
    json.loads(to_json(r, params="series", data="x.csv"))  # huge errors stay valid JSON


#: a decoupler-like second fluid path (its own lever, inertia, damping): a second notch near 40 Hz
DECOUPLER = [("k_d", "spring", ("engine", "dec"), 30.0), ("m_d", "inerter", ("base", "dec"), 30.0),
             ("b_d", "damper", ("base", "dec"), 30.0)]


def test_a_fixed_decoupler_model_against_data_with_a_decoupler_notch_is_inadequate(hydro, truth):
    vals = {**truth, "k_d": 50.0, "m_d": 1e-3, "b_d": 0.05}
    k = noisy(kstar(hydro, vals, W45, DECOUPLER, ["dec"]), 0.01, np.random.default_rng(1))
    r = fit(hydro, measured(W45, k), FREE5)
    assert any(w.startswith("the model does not reproduce the data") for w in r.warnings), r.warnings
    assert r.misfit_ratio > 3
    assert 0.007 < r.scatter < 0.014  # the notch does not pass for noise: the scatter is the 1 % put in


def test_data_scatter_is_the_noise_and_ignores_a_notch(hydro, truth):
    k0 = kstar(hydro, truth, W45)
    assert data_scatter(W45, k0) < 2e-4  # a smooth curve with a notch and a peak: no noise
    for rel in (0.003, 0.03):
        est = [data_scatter(W45, noisy(k0, rel, np.random.default_rng(s))) for s in range(20)]
        assert np.mean(est) == pytest.approx(rel, rel=0.2)


def test_a_value_pushed_to_the_bound_is_warned_about():
    kv = loads(KELVIN_VOIGT, source="kv")
    w = np.geomspace(1.0, 300.0, 30)
    # a loss angle below zero, which no positive damper gives: b is driven to the lower bound
    r = fit(kv, measured(w, noisy(2.5e5 - 50j * w, 0.01, np.random.default_rng(2))), "k,b")
    assert any(x.startswith("b ended at the fit's bound") for x in r.warnings), r.warnings


def test_each_amplitude_fitted_on_its_own(hydro, truth):
    rng = np.random.default_rng(9)
    w = np.concatenate([W45, W45])
    amp = np.repeat([1e-4, 1e-3], 45)
    k = np.concatenate([noisy(kstar(hydro, {**truth, "b_f": bf}, W45), 0.01, rng) for bf in (0.25, 0.5)])
    r = fit(hydro, measured(w, k, amp), FREE5)
    assert [a for a, _ in r.by_amplitude] == [1e-4, 1e-3]
    for (a, g), bf in zip(r.by_amplitude, (0.25, 0.5)):
        p = g.parameters[FREE5.index("b_f")]
        assert abs(p.value - bf) < 3 * p.stderr and g.data.n_points == 45 and not g.warnings
    assert any("does not reproduce" in x for x in r.warnings)  # one linear model for both: inadequate
    doc = json.loads(to_json(r, params="hydromount", data="amps.csv"))
    assert [d["amplitude"] for d in doc["amplitudes"]] == [1e-4, 1e-3]


def test_a_fit_run_twice_gives_the_same_values(hydro, truth):
    """The multi-start is seeded: the same data give the same fitted file (the speed is benchmarks/bench_fit.py)."""
    data = measured(W45, noisy(kstar(hydro, truth, W45), 0.01, np.random.default_rng(4)))
    start = with_values(hydro, {n: 3 * truth[n] for n in FREE5})
    a, b = fit(start, data, FREE5), fit(start, data, FREE5)
    assert [(p.name, p.value, p.stderr) for p in a.parameters] == [(p.name, p.value, p.stderr) for p in b.parameters]
    for p in a.parameters:  # and from a start 3x off every value, within 3 standard errors of the truth
        assert abs(p.value - truth[p.name]) <= 3 * p.stderr, p.name


# --------------------------------------------------------------------------- files

def test_fitted_toml_read_back_by_analyze_reproduces_the_fitted_curve(hydro, truth, tmp_path):
    data = measured(W45, noisy(kstar(hydro, truth, W45), 0.01, np.random.default_rng(8)))
    r = fit(hydro, data, FREE5)
    text = fitted_toml(r, params="hydromount", data="rig.csv", command="derive fit hydromount rig.csv --free ...")
    assert text.startswith("# Fitted by `derive fit hydromount rig.csv")
    (tmp_path / "fitted.toml").write_text(text)
    back = derive.load(tmp_path / "fitted.toml")
    for p in r.parameters:
        assert float(back.values()[p.name]) == p.value
    cur = derive.analyze(back).reduction_curve(W45)
    np.testing.assert_allclose(cur.c + 1j * W45 * cur.b, r.k_fit, rtol=1e-9)
    doc = json.loads(to_json(r, params="hydromount", data="rig.csv"))
    assert {"parameters", "rms_residual", "n_points", "correlation", "warnings"} <= doc.keys()
    assert set(doc["parameters"]["k_r"]) >= {"value", "stderr", "ci95"} and doc["n_points"] == 45
    assert doc["correlation"]["k_r"]["k_r"] == 1.0
    assert doc["correlation"]["k_1"]["b_f"] == doc["correlation"]["b_f"]["k_1"]


def test_the_example_rig_file_is_fitted(hydro):
    """tests/data/fit/hydromount_rig.csv: made by make_examples.py from known values (its TRUE)."""
    true = {"k_r": 2.4e5, "b_r": 150.0, "k_1": 55.0, "b_f": 0.3, "m_f": 8.5e-3}
    r = fit(hydro, read_csv(DATA / "hydromount_rig.csv"), FREE5)
    assert r.data.n_points == 45 and r.warnings == ()
    for p in r.parameters:
        assert abs(p.value - true[p.name]) < 3 * p.stderr, p
    c = curves(r)
    assert c.f_hz[0] == pytest.approx(1.0) and c.f_hz[-1] == pytest.approx(50.0)


def test_fit_folder_rules(tmp_path):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep")
    with pytest.raises(DeriveError, match="notes.txt, which derive fit did not write"):
        check_fit_folder(tmp_path / "mine", force=True)
    (tmp_path / "lost").mkdir()
    (tmp_path / "lost" / "fit.json").write_text("{}")
    with pytest.raises(DeriveError, match="no .derive-fit marker"):
        check_fit_folder(tmp_path / "lost")
    check_fit_folder(tmp_path / "lost", force=True)
    (tmp_path / "lost" / FIT_MARKER).write_text("{}")
    check_fit_folder(tmp_path / "lost")


@pytest.mark.slow
def test_the_command_writes_every_file_and_derive_reads_the_fitted_model(tmp_path, monkeypatch, capsys):
    out = tmp_path / "fits" / "rig"
    cmd = [sys.executable, "-m", "derive.cli", "fit", "hydromount", str(DATA / "hydromount_rig.csv"),
           "--free", ",".join(FREE5), "--out", str(out)]
    res = subprocess.run(cmd + ["--format", "md,tex,pdf"], capture_output=True, text=True, timeout=600,
                         cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    names = sorted(p.name for p in out.iterdir())
    assert names == [FIT_MARKER, "figures", "fit.json", "fit.md", "fit.pdf", "fit.tex", "fitted.toml"]
    assert sorted(p.name for p in (out / "figures").iterdir()) == [
        "residuals.pdf", "residuals.svg", "stiffness.pdf", "stiffness.svg"]
    md = (out / "fit.md").read_text()
    for words in ("## Parameters", "## Correlation", "95 % interval", "No warning", "figures/stiffness.svg"):
        assert words in md
    doc = json.loads((out / "fit.json").read_text())
    assert list(doc["parameters"]) == list(FREE5)
    # the rest in this process (the command as a user meets it is the run above): derive analyze reads the
    # fitted model, and its values are the fit's
    from derive.cli import main

    monkeypatch.chdir(tmp_path)
    capsys.readouterr()
    assert main(["analyze", str(out / "fitted.toml"), "--json"]) == 0
    model = json.loads(capsys.readouterr().out)["model"]
    vals = {e["name"]: e["value"] for e in model["elements"]}
    assert all(vals[n] == doc["parameters"][n]["value"] for n in FREE5 if n in vals)
    # the same command replaces its own fit; a foreign file there is never replaced
    assert main(cmd[3:] + ["--format", "md"]) == 0, capsys.readouterr().err
    (out / "mine.txt").write_text("x")
    capsys.readouterr()
    assert main(cmd[3:] + ["--format", "md"]) == 5
    assert "mine.txt" in capsys.readouterr().err and (out / "mine.txt").exists()


# --------------------------------------------------------------------------- bad input (one line, exit 2)

HEADER = "hz,stiffness,loss_angle_deg\n"


@pytest.mark.parametrize("text, message", [
    ("hz,stiffness\n1,2e5\n", "row 1: K* needs stiffness and loss_angle_deg, or real and imag (not a mixture); "
                              "columns found: hz, stiffness"),
    ("freq,stiffness,loss_angle_deg\n1,2e5,3\n", "row 1: unknown column 'freq'"),
    ("hz,stifness,loss_angle_deg\n1,2e5,3\n", "unknown column 'stifness' (did you mean 'stiffness'?); columns "
                                              "found: hz, stifness, loss_angle_deg"),
    ("stiffness,loss_angle_deg\n2e5,3\n", "no frequency column (hz or omega); columns found: stiffness, "
                                          "loss_angle_deg"),
    ("hz,omega,real,imag\n1,6.28,2e5,1e4\n", "both hz and omega"),
    (HEADER + "1,2e5,3\n2,abc,4\n", "row 3: stiffness: must be a number, not 'abc'"),
    (HEADER + "1,2e5,3\n2,2e5,nan\n", "row 3: loss_angle_deg: must be a finite number, not 'nan'"),
    (HEADER + "1,2e5,3\n2,,4\n", "row 3: stiffness: must be a number, not an empty cell"),
    (HEADER + "# a comment\n1,2e5,3\n0,2e5,3\n", "row 4: hz: must be positive, got 0"),
    (HEADER + "-2,2e5,3\n", "row 2: hz: must be positive, got -2"),
    ("omega,real,imag\n3,0,0\n", "row 2: real and imag: K* = 0"),
    (HEADER + "1,2e5\n", "row 2: has 2 cells, the header 3"),
    ("hz;stiffness;loss_angle_deg\n1;2e5;3\n", "columns must be separated by commas"),
    (HEADER, "has a header but no data rows"),
    ("", "no header row"),
])
def test_bad_data_is_one_line_naming_file_row_and_rule(text, message):
    with pytest.raises(ParameterError) as e:
        parse_csv(text, source="rig.csv")
    assert str(e.value).startswith("rig.csv: ") and message in str(e.value) and "\n" not in str(e.value)
    assert e.value.exit_code == 2


def test_more_than_the_row_limit_is_refused(monkeypatch):
    monkeypatch.setattr(fit_data, "MAX_ROWS", 3)
    parse_csv(HEADER + "1,2e5,3\n" * 3, source="rig.csv")
    with pytest.raises(ParameterError, match="rig.csv: more than 3 data rows"):
        parse_csv(HEADER + "1,2e5,3\n" * 4, source="rig.csv")


@pytest.mark.parametrize("free, message", [
    ("k_r,b_rr", "--free: b_rr: unknown parameter (did you mean 'b_r'?)"),
    ("k_r,k_r", "--free: k_r: given twice"),
    ("engine", "--free: engine: is the [impedance] output mass"),
    ("", "--free: give one or more parameter names"),
])
def test_bad_free_names(hydro, free, message):
    with pytest.raises(ParameterError) as e:
        fit(hydro, measured(W45, np.ones(45) + 0j), free)
    assert str(e.value).startswith(message) and e.value.exit_code == 2


def test_a_zero_start_and_too_few_points_are_refused(hydro):
    with pytest.raises(ParameterError, match="--free: k_2: its value in .* is 0"):
        fit(with_values(hydro, {"k_2": 0}), measured(W45, np.ones(45) + 0j), "k_2")
    with pytest.raises(ParameterError, match="synthetic.csv: 2 points, fewer than the 3 free parameters"):
        fit(hydro, measured(W45[:2], np.ones(2) + 0j), "k_r,b_r,k_1")


def test_a_parameter_file_without_an_output_mass_is_refused(tmp_path):
    p = tmp_path / "mount.toml"
    p.write_text(KELVIN_VOIGT.replace('[impedance]\noutput = "top"\n', ""))
    with pytest.raises(ParameterError, match=r"mount.toml: impedance.output: missing: derive fit needs the mass"):
        fit(derive.load(p), measured(W45, np.ones(45) + 0j), "k")


@pytest.mark.parametrize("args, message", [
    (["--free", "k_r,b_rr"], "derive: error: --free: b_rr: unknown parameter (did you mean 'b_r'?)"),
    (["--free", "k_r", "DATA:hz,stiffness,loss_angle_deg\n1,2e5,3\n2,2e5,NaN\n"],
     "bad.csv: row 3: loss_angle_deg: must be a finite number, not 'NaN'"),
    (["--free", "k_r", "DATA:hz,stifness,loss_angle_deg\n1,2e5,3\n"],
     "bad.csv: row 1: unknown column 'stifness' (did you mean 'stiffness'?)"),
])
def test_the_command_says_bad_input_in_one_line_with_exit_2(tmp_path, monkeypatch, capsys, args, message):
    """In this process (before: a derive process each, SymPy's import, 1.5-4.5 s): what the command prints and
    returns is all that is checked; an exception would leave main() as a test error."""
    from derive.cli import main

    csv = tmp_path / "bad.csv"
    csv.write_text(next((a[5:] for a in args if a.startswith("DATA:")), HEADER + "1,2e5,3\n2,2e5,4\n"))
    args = [a for a in args if not a.startswith("DATA:")]
    monkeypatch.chdir(tmp_path)
    capsys.readouterr()
    assert main(["fit", "hydromount", str(csv), *args, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert not (tmp_path / "out").exists()


@pytest.mark.slow  # a PDF by LuaLaTeX
def test_user_text_is_escaped_in_every_format(tmp_path):
    """A title and names with markup characters, and Cyrillic: escaped text in Markdown and LaTeX, a PDF."""
    text = (KELVIN_VOIGT.replace('"Kelvin-Voigt mount"', '"Опора $\\\\input{x}$ <b>[a](javascript:x)</b> 50%"')
            .replace('name = "k"', 'name = "k&1"').replace('name = "b"', 'name = "b[x](y)"'))
    model = loads(text, source="odd.toml")
    w = np.geomspace(1.0, 300.0, 20)
    r = fit(model, measured(w, noisy(2e5 + 1j * w * 90.0, 0.01, np.random.default_rng(0))), "k&1,b[x](y)")
    files = write_fit(r, tmp_path / "out", ("md", "tex", "pdf"), params="odd.toml", data="rig `x`.csv",
                      command="derive fit odd.toml 'rig `x`.csv' --free 'k&1,b[x](y)'")
    assert (tmp_path / "out" / "fit.pdf") in files
    md = (tmp_path / "out" / "fit.md").read_text()
    assert "<b>" not in md and "[a](javascript" not in md and "\\[a\\](javascript" in md and "b\\[x\\](y)" in md and "k&amp;1" in md
    tex = (tmp_path / "out" / "fit.tex").read_text()
    assert "\\input{x}" not in tex and "50\\%" in tex and "k\\&1" in tex
    assert float(derive.load(tmp_path / "out" / "fitted.toml").values()["k&1"]) == r.parameters[0].value
