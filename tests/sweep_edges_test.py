"""derive sweep at the edges (issue 20): degenerate designs (zero elements) get derive.analyze's verdicts, an
undamped peak is as accurate as its conditioning allows, sampled values obey the parameter rules."""
from __future__ import annotations

import itertools
import math
import re
from pathlib import Path

import mpmath as mp
import numpy as np
import pytest

import derive
from derive.core.model import with_values
from derive.sweep.compiled import compile_model
from derive.sweep.run import grid_omega
from derive.sweep.spec import spec_from

DATA = Path(__file__).parent / "data"


def _model(name: str):
    return derive.load(DATA / "three_mass.toml") if name == "three_mass" else derive.preset(name)


def _verdicts(model, vals: dict) -> dict:
    """derive.analyze's verdicts and indices of one design (the reference)."""
    a = derive.analyze(with_values(model, vals, source="test"))
    W = [float(x) for x in a.stability.W if x is not None]
    Om = [float(x) for x in a.stability.Omega if x is not None]
    ref = {"stable": a.spectrum.stable, "aperiodic": a.spectrum.stable and a.spectrum.all_real,
           "W_min": min(W) if W else math.nan, "Omega_min": min(Om) if Om else math.nan,
           "criterion_ratio": math.nan if a.reduction.damping_ratio is None else a.reduction.damping_ratio,
           "criterion_11": a.reduction.holds}
    for c in a.stability.criteria:
        if c.key in ("paper_W_necessary", "paper_W_margin", "hutchinson_kurtz"):
            ref[c.key] = c.holds
    return ref


@pytest.mark.slow
def test_hydromount_with_k1_and_bf_zero_is_not_stable():
    """k_1 = b_f = 0 leaves the fluid an undamped oscillator: a Hurwitz minor is exactly 0, rounding made it
    positive and the sweep wrote stable = True (reproduced first); derive.analyze says False."""
    m = derive.preset("hydromount")
    cp = compile_model(m, grid_omega(m, 64))
    for loops in (False, True):
        k1, bf = float(m.values()["k_1"]), float(m.values()["b_f"])
        got = cp.evaluate({"k_1": np.array([0.0, k1]), "b_f": np.array([0.0, bf])}, loops=loops)
        assert list(got["stable"]) == [_verdicts(m, {"k_1": 0.0, "b_f": 0.0})["stable"],
                                       _verdicts(m, {})["stable"]] == [False, True]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper", "hydromount", "three_mass"])
def test_every_element_and_pair_of_elements_at_zero_gives_derive_analyzes_verdicts(name):
    """Zero elements: degree drops (an inerter 0), undefined indices (a coefficient 0), undamped subsystems."""
    m = _model(name)
    cp = compile_model(m, grid_omega(m, 64))
    masses = dict(m.masses)
    elements = [k for k in m.values() if k not in masses]
    combos = [c for r in (1, 2) for c in itertools.combinations(elements, r)]
    params = {k: np.array([0.0 if k in c else float(m.values()[k]) for c in combos]) for k in elements}
    refs = []
    for c in combos:
        try:
            refs.append(_verdicts(m, {k: 0.0 for k in c}))
        except derive.DeriveError:  # cannot be analysed: no verdict holds
            refs.append(None)
    for loops in (False, True):
        got = cp.evaluate(params, loops=loops)
        for i, (c, ref) in enumerate(zip(combos, refs)):
            if ref is None:
                assert not got["stable"][i], c
                continue
            for key, want in ref.items():
                x = got[key][i]
                if isinstance(want, bool):
                    assert bool(x) == want, (c, key, loops)
                elif math.isnan(want):
                    assert math.isnan(x), (c, key, x)
                else:
                    assert abs(x - want) <= 1e-7 * abs(want), (c, key, x, want)


def _true_peak(num, den, w0: float) -> float:
    """max |num(i w) / den(i w)| near w0 by golden-section search in 50-digit arithmetic (independent)."""
    mp.mp.dps = 50

    def T(w):
        s = mp.mpc(0, w)
        return abs(sum(mp.mpf(float(c)) * s**k for k, c in enumerate(num))
                   / sum(mp.mpf(float(c)) * s**k for k, c in enumerate(den)))

    lo, hi = mp.mpf(w0) * (1 - 1e-5), mp.mpf(w0) * (1 + 1e-5)
    g = (mp.sqrt(5) - 1) / 2
    for _ in range(120):
        x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
        lo, hi = (lo, x2) if T(x1) > T(x2) else (x1, hi)
    return float(T((lo + hi) / 2))


@pytest.mark.parametrize("loops", [False, True])
def test_the_undamped_peak_is_accurate(loops):
    """b = 0 leaves a mode of damping ratio 1.7e-7: |Q(i w)|^2 expanded in w^2 cancels to its damping's share
    there and the peak came out 0.14 % low (reproduced first); from the even and odd parts it is exact."""
    m = derive.preset()
    cp = compile_model(m, grid_omega(m, 64))
    vals = {"b": np.array([0.0])}
    got = cp.evaluate(vals, loops=loops)
    args = cp._args(vals, 1)
    den = [float(np.asarray(f(*args)).reshape(-1)[0]) for f in cp.delta]
    num = [float(np.asarray(f(*args)).reshape(-1)[0]) for f in cp.tr_num]
    want = _true_peak(num, den, float(got["peak_omega"][0]))
    assert abs(got["peak_transmissibility"][0] / want - 1) < 1e-9, (got["peak_transmissibility"][0], want)


def test_an_undamped_mode_the_output_sees_is_an_unbounded_peak():
    """b = b1 = 0: every mode undamped, the transmissibility has poles in the band: inf, not a rounding
    artefact (4e15); the hydromount's fluid mode with k_1 = b_f = 0 is not seen by the engine: finite."""
    m = derive.preset()
    got = compile_model(m, grid_omega(m, 64)).evaluate({"b": np.array([0.0]), "b1": np.array([0.0])})
    assert got["peak_transmissibility"][0] == np.inf
    h = derive.preset("hydromount")
    got = compile_model(h, grid_omega(h, 64)).evaluate({"k_1": np.array([0.0]), "b_f": np.array([0.0])})
    assert np.isfinite(got["peak_transmissibility"][0])


# --------------------------------------------------------------------------- sampled values obey the rules

def test_a_wide_tolerance_is_truncated_to_the_rules_not_clamped_to_zero():
    """--tolerance m1=99 clamped 16 % of the masses to exactly 0 (reproduced first): now a normal truncated to
    m1 >= 1e-15, whose mean is the closed form mu + sigma phi(a) / (1 - Phi(a)), a = -mu / sigma."""
    from scipy.stats import norm, truncnorm

    from derive.sweep.run import _designs

    m = derive.preset()
    spec = spec_from(None, set(m.values()), source="t", tolerances=["m1=99"], samples=40_000)
    x, again = _designs(spec, m, 0, spec.size)
    x = x["m1"]
    mu = float(m.values()["m1"])
    sigma = 0.99 * mu
    assert x.min() >= 1e-15 and np.all(np.isfinite(x))
    want = truncnorm((1e-15 - mu) / sigma, np.inf, loc=mu, scale=sigma)
    assert abs(x.mean() - want.mean()) < 4 * want.std() / math.sqrt(x.size)
    assert abs(x.std() - want.std()) < 0.02 * want.std()
    p = float(norm.cdf(-1 / 0.99))  # a draw below 0
    expected = x.size * p / (1 - p)  # draws outside, each drawn again until inside: a geometric count
    assert abs(again - expected) < 5 * math.sqrt(expected)


@pytest.mark.slow
def test_the_report_says_how_many_draws_were_redrawn(tmp_path):
    from derive.cli import main
    from derive.sweep.run import part_binding

    out = tmp_path / "t"
    assert main(["sweep", "paper", "--tolerance", "m1=99", "--samples", "3000", "--out", str(out), "--format",
                 "md"]) == 0
    again = sum(part_binding(f)["redrawn"] for f in (out / "designs.parquet").glob("part-*.parquet"))
    assert again > 0 and f"{again} draws outside them were drawn again" in (out / "sweep.md").read_text()


@pytest.mark.parametrize("vary,rule", [("m1=0:10:5", "a mass must be > 0"),
                                       ("b=1:1e16:5", "at most 1e15"),
                                       ("c1=1e-16:1:5", "at least 1e-15")])
def test_a_range_outside_the_parameter_rules_is_refused_in_one_line(tmp_path, capsys, vary, rule):
    from derive.cli import main

    assert main(["sweep", "paper", "--vary", vary, "--out", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err.strip()
    assert rule in err and "\n" not in err and f"--vary: {vary.split('=')[0]}: " in err, err
    assert not (tmp_path / "s").exists()


# --------------------------------------------------------------------------- a negative reduced stiffness

TWO_STAGE = """title = "Two-stage engine mount: engine on rubber on a subframe on rubber"
[masses]
engine = 150.0
subframe = 30.0
[[elements]]
name = "k_e"
kind = "spring"
between = ["subframe", "engine"]
value = 2.0e5
[[elements]]
name = "b_e"
kind = "damper"
between = ["subframe", "engine"]
value = 300.0
[[elements]]
name = "k_s"
kind = "spring"
between = ["base", "subframe"]
value = 5.0e5
[[elements]]
name = "b_s"
kind = "damper"
between = ["base", "subframe"]
value = 500.0
[[variants]]
name = "I"
loads = [{ kind = "specific_force", on = "engine", amplitude = 1.0, omega = 30.0, shape = "sin", symbol = "eta" }]
[impedance]
output = "engine"
omega = 150.0
"""


def test_a_negative_reduced_stiffness_is_a_nan_criterion_with_a_note(tmp_path):
    """Above the subframe's resonance the reduction's c is negative: the sensitivities' float() of an imaginary
    sqrt exited 70 "Cannot convert complex to float" (reproduced first)."""
    from derive.sweep.report import sensitivities

    f = tmp_path / "two_stage.toml"
    f.write_text(TWO_STAGE, encoding="utf-8")
    m = derive.load(f)
    assert derive.analyze(m).reduction.c < 0 and derive.analyze(m).reduction.damping_ratio is None
    rows = {r["metric"]: r for r in sensitivities(m, ["k_e", "b_e"])}
    ratio = rows["criterion_ratio"]
    assert math.isnan(ratio["value"]) and all(math.isnan(v) for v in ratio["s"].values())
    assert "not positive" in ratio["note"]
    assert all(math.isfinite(r["value"]) and r["note"] is None for k, r in rows.items() if k != "criterion_ratio")


@pytest.mark.slow
def test_the_two_stage_mount_sweeps_with_a_goal(tmp_path):
    from derive.cli import main

    f = tmp_path / "two_stage.toml"
    f.write_text(TWO_STAGE, encoding="utf-8")
    out = tmp_path / "s"
    assert main(["sweep", str(f), "--vary", "k_e=1e5:4e5:4", "--vary", "b_e=100:1000:3", "--minimize",
                 "peak_transmissibility", "--subject-to", "stable", "--out", str(out), "--format", "md,tex"]) == 0
    assert "no criterion ratio" in (out / "sweep.md").read_text() and (out / "best.toml").is_file()


# --------------------------------------------------------------------------- amplitude columns

def _colliding_model(tmp_path):
    """The paper with a variant ``I_x1`` (symbol eta) next to variant ``I`` with the symbol ``x1_eta``: both
    series were named amp_I_x1_x1_eta and one was lost."""
    from derive.core.model import preset_path

    t = preset_path("paper").read_text(encoding="utf-8")
    t = t[: t.index("[sweep]")].replace('symbol = "eta" }', 'symbol = "x1_eta" }')
    i = t.index("[impedance]")
    t = (t[:i] + '[[variants]]\nname = "I_x1"\nloads = [{ kind = "specific_force", on = "m1", amplitude = 3.0, '
         'omega = 20.0, shape = "sin", symbol = "eta" }]\n\n' + t[i:])
    f = tmp_path / "amp.toml"
    f.write_text(t, encoding="utf-8")
    return derive.load(f)


def test_every_amplitude_series_has_its_own_safe_column(tmp_path):
    m = _colliding_model(tmp_path)
    a = derive.analyze(m)
    want = {(v.name, t.coordinate, t.symbol): math.hypot(float(t.sin), float(t.cos))
            for v in m.variants for t in a.steady[v.name].terms}
    got = compile_model(m, grid_omega(m, 64)).evaluate({"b": np.array([float(m.values()["b"])])})
    amps = {k: float(v[0]) for k, v in got.items() if k.startswith("amp_")}
    assert len(amps) == len(want) == 12  # one column per series: none lost
    assert all(re.fullmatch(r"amp_[\w-]+", k) for k in amps), list(amps)  # safe: no /, spaces, quotes
    for v in sorted(want.values()):  # every series' value is in its own column
        assert any(abs(x - v) <= 1e-9 * v for x in amps.values()), v
    assert sorted(amps.values()) == pytest.approx(sorted(want.values()), rel=1e-9)


# --------------------------------------------------------------------------- the best design, units (issue 19)

def test_the_goals_metric_has_its_sensitivities_from_the_exact_analysis():
    """d ln(peak) / d ln(p) of the sensitivities table, against central differences of derive.analyze's
    brute-force peak of the single designs."""
    from derive.sweep.compiled import analysis_peak
    from derive.sweep.report import metric_sensitivities

    m = derive.preset()
    spec = spec_from(None, set(m.values()), source="t", vary=["b=2e3:2e4:9:log", "c1=500:5000:7"])
    row = metric_sensitivities(m, spec, "peak_transmissibility", ["b", "c1"])
    omega = grid_omega(m, spec.n_omega)
    h = 1e-3
    for n in ("b", "c1"):
        p = float(m.values()[n])
        up, down = (analysis_peak(derive.analyze(with_values(m, {n: p * math.exp(s * h)}, source="t")), omega)
                    for s in (1, -1))
        assert abs(row["s"][n] - (math.log(up) - math.log(down)) / (2 * h)) < 1e-4, (n, row["s"][n])


def test_a_refined_design_on_a_range_bound_is_named():
    from derive.sweep.pipeline import on_bounds

    m = derive.preset()
    spec = spec_from(None, set(m.values()), source="t", vary=["b=2e3:2e4:9:log", "c1=500:5000:7"])
    assert on_bounds(spec, {"b": 2e4, "c1": 1000.0}) == [{"name": "b", "end": "upper", "bound": 2e4}]
    assert on_bounds(spec, {"b": 5e3, "c1": 500.0 * (1 + 1e-9)})[0]["end"] == "lower"
    assert on_bounds(spec, {"b": 5e3, "c1": 1000.0}) == []


@pytest.mark.slow
def test_the_report_warns_when_the_best_design_sits_on_a_bound(tmp_path, capsys):
    from derive.cli import main

    out = tmp_path / "o"
    assert main(["sweep", "paper", "--vary", "b=2e3:2e4:9:log", "--vary", "c1=500:5000:7", "--minimize",
                 "peak_transmissibility", "--subject-to", "stable", "--out", str(out), "--format", "md,tex"]) == 0
    best = derive.load(out / "best.toml").values()
    md = (out / "sweep.md").read_text(encoding="utf-8")
    err = capsys.readouterr().err
    for name, lo, hi in (("b", 2e3, 2e4), ("c1", 500.0, 5000.0)):
        on = min(abs(float(best[name]) - lo), abs(float(best[name]) - hi)) <= 1e-6 * hi
        assert (f"its range, {name} = " in md) == on, name
        assert (f"bound of its range, {name} = " in err) == on, name  # the terminal says it too
    assert "| $\\text{peak\\_transmissibility}$ |" in md  # the goal's metric among the sensitivities


def test_every_column_has_its_unit(tmp_path):
    import pyarrow.parquet as pq

    from derive.sweep.run import run

    h = derive.preset("hydromount")
    spec = spec_from(None, set(h.values()), source="t", vary=["k_r=1e5:3e5:3", "b_r=50:150:2", "m_f=1e-3:1e-2:2"])
    run(h, spec, tmp_path / "s", checks=0, threads=1)
    schema = pq.read_schema(next((tmp_path / "s" / "designs.parquet").glob("part-*.parquet")))
    units = {f.name: f.metadata[b"unit"].decode() for f in schema}
    assert set(units) == set(schema.names)
    assert (units["k_r"], units["b_r"], units["m_f"], units["design"]) == ("N/m", "N*s/m", "kg", "1")
    assert units["peak_omega"] == "rad/s" and units["decay_rate"] == "1/s" and units["stable"] == "1"
    assert all(u == "m" for k, u in units.items() if k.startswith("amp_"))


@pytest.mark.slow
def test_the_region_map_marks_the_refined_best_design(tmp_path):
    """Issue 19: the optimisation's best design was in best.toml and the text, not on the map."""
    from derive.outputs.plots import Frame, plot_region
    from derive.outputs.sweep_report import figure_twins
    from derive.sweep.optimize import Goal
    from derive.sweep.pipeline import sweep

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = derive.preset()
    spec = spec_from(None, set(m.values()), source="t", vary=["b=2e3:2e4:9:log", "c1=500:5000:7"])
    done = sweep(m, spec, tmp_path / "s", goal=Goal.parse("peak_transmissibility", None, "stable"))
    best = derive.load(tmp_path / "s" / "best.toml").values()
    (rm,) = figure_twins(m, spec, done.digest, done.best).values()
    assert rm.best == pytest.approx((float(best["b"]), float(best["c1"])), rel=1e-12)
    (plain,) = figure_twins(m, spec, done.digest).values()
    assert plain.best is None
    fig = plot_region(rm, Frame(tuple(m.coordinates), (), float(m.impedance.omega), m.impedance.output), plt)
    drawn = [(ln.get_xdata()[0], ln.get_ydata()[0]) for ln in fig.axes[0].lines if len(ln.get_xdata()) == 1]
    assert rm.best in drawn and rm.point in drawn
    plt.close(fig)
