"""derive sweep (issue 12): the metrics of many designs, each as the single-design analysis defines it."""
from __future__ import annotations

import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import derive
from derive.cli import main
from derive.core.model import with_values
from derive.sweep import load_designs
from derive.sweep.compiled import SweepMismatch, check, compile_model
from derive.sweep.run import grid_omega, run
from derive.sweep.spec import axis, spec_from

DATA = Path(__file__).parent / "data"


def test_a_log_axis_is_inclusive_and_geometric():
    ax = axis("b=1e3:1e5:40:log", {"b"})
    p = ax.points()
    assert p.size == 40 and p[0] == 1e3 and math.isclose(p[-1], 1e5) and np.allclose(p[1:] / p[:-1], p[1] / p[0])
    lin = axis("b=1:3:3", {"b"}).points()
    assert list(lin) == [1.0, 2.0, 3.0]


def _reference(model, vals: dict, omega: np.ndarray) -> dict:
    """The single-design analysis of one design, in the sweep's terms (computed here, independently)."""
    a = derive.analyze(with_values(model, vals, source="test"))
    st_, spc = a.stability, a.spectrum
    o = model.dofs.index(model.impedance.output)
    # the peak by brute force: 40001 log points over the band, then zoom twice around the best one
    grid, peak = np.geomspace(omega[0], omega[-1], 40001), 0.0
    for _ in range(3):
        H = np.abs(a.frequency_response(grid).base_motion[o])
        j = int(np.argmax(H))
        peak = max(peak, float(H[j]))
        grid = np.geomspace(grid[max(j - 1, 0)], grid[min(j + 1, grid.size - 1)], 1001)
    W = [float(x) for x in st_.W if x is not None]
    Om = [float(x) for x in st_.Omega if x is not None]
    osc = [m.damping_ratio for m in spc.modes if m.kind in ("complex", "imaginary")]
    ref = {"stable": spc.stable, "aperiodic": spc.stable and spc.all_real,
           "W_min": min(W) if W else math.nan, "Omega_min": min(Om) if Om else math.nan,
           "criterion_ratio": a.reduction.damping_ratio if a.reduction.damping_ratio is not None else math.nan,
           "criterion_11": a.reduction.holds, "decay_rate": -max(r.real for r in spc.roots),
           "damping_ratio_min": min(osc) if osc else math.nan,
           "peak_transmissibility": peak}
    for c in st_.criteria:
        if c.key in ("paper_W_necessary", "paper_W_margin", "hutchinson_kurtz"):
            ref[c.key] = c.holds
    for v in model.variants:
        ss = a.steady[v.name]
        for t in ss.terms:
            ref[f"amp_{v.name}_{t.coordinate}_{t.symbol}"] = math.hypot(float(t.sin), float(t.cos))
    return ref


def _agree(got, ref, key):
    if isinstance(ref, (bool, np.bool_)):
        assert bool(got) == bool(ref), key
    elif math.isnan(ref):
        assert math.isnan(got), (key, got)
    else:
        assert abs(got - ref) <= 1e-6 * max(abs(ref), 1e-12), (key, got, ref)


@pytest.fixture(scope="module")
def compiled_paper():
    m = derive.preset()
    return m, compile_model(m, grid_omega(m, 64))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@pytest.mark.slow
@given(b=st.floats(200.0, 2e5), c1=st.floats(50.0, 2e4), m2=st.floats(5.0, 300.0))
def test_every_metric_agrees_with_the_single_design_analysis(compiled_paper, b, c1, m2):
    model, cp = compiled_paper
    vals = {"b": b, "c1": c1, "m2": m2}
    for loops in (False, True):  # numpy (small runs) and the compiled loops (large ones)
        out = cp.evaluate({k: np.array([v, v]) for k, v in vals.items()}, loops=loops)
        ref = _reference(model, vals, cp.omega)
        for key, r in ref.items():
            _agree(out[key][0], r, key)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(lb=st.floats(-1.0, 5.0), lb1=st.floats(-1.0, 4.0), lm1=st.floats(-3.0, 0.0), c1=st.floats(500.0, 5000.0))
def test_sharp_resonances_are_found_between_the_coarse_grid_points(compiled_paper, lb, lb1, lm1, c1):
    """Dampers down to 0.1 N s/m: resonances with damping ratios to 1e-5, far narrower than the 64-point
    grid's spacing (the roots seed the search); the brute-force reference zooms in on its own."""
    model, cp = compiled_paper
    vals = {"b": 10.0**lb, "b1": 10.0**lb1, "m1": 10.0**lm1, "c1": c1}
    ref = _reference(model, vals, cp.omega)
    for loops in (False, True):
        out = cp.evaluate({k: np.array([v]) for k, v in vals.items()}, loops=loops)
        for key in ("peak_transmissibility", "decay_rate", "damping_ratio_min", "aperiodic", "stable"):
            _agree(out[key][0], ref[key], key)


@pytest.mark.slow
@pytest.mark.parametrize("loops", [False, True])
def test_a_sharp_peak_hidden_between_grid_points_behind_a_broad_one_is_found(loops):
    """Three masses, a 100x range of every value: one design in a hundred has a resonance so sharp that on the
    64-point grid it looks lower than a broad maximum elsewhere (this one: 7848 against 20.8 at the grid); the
    roots' frequencies find it. Checked against the brute-force single-design peak."""
    model = derive.load(DATA / "three_mass.toml")
    cp = compile_model(model, grid_omega(model, 64))
    hidden = {"m1": 1.7325156297041617, "m2": 6.22637918603681, "m3": 501.73227492394165, "d": 309639.53984966065,
              "d1": 55.111883916822485, "k1": 814.6788633744557, "k0": 5333084.656980676,
              "k3": 73996959.75648968, "d3": 26.129171168930014}
    rng = np.random.default_rng(8)
    base = model.values()
    designs = [hidden] + [{k: float(base[k]) * 10 ** rng.uniform(-2, 2) for k in hidden} for _ in range(8)]
    out = cp.evaluate({k: np.array([d[k] for d in designs]) for k in hidden}, loops=loops)
    for i, d in enumerate(designs):
        ref = _reference(model, d, cp.omega)
        for key in ("peak_transmissibility", "decay_rate", "damping_ratio_min", "aperiodic"):
            _agree(out[key][i], ref[key], key)
    assert out["peak_transmissibility"][0] > 7000


@pytest.mark.parametrize("plane", [(("b", 1e3, 1e5, True), ("c1", 500.0, 5000.0, False)),
                                   (("b", 1.0, 1e5, True), ("b1", 1.0, 1e5, True))])
def test_closed_form_boundaries_are_where_the_single_design_verdicts_change(plane):
    """Points of each solved boundary, checked by derive.analyze: criterion ratio 1 on (11)'s, some W_i = 3
    on a margin curve, two real roots meeting on the aperiodic one; and a verdict flips across each."""
    from derive.sweep.boundary import boundaries

    model = derive.preset()
    found = boundaries(model, *plane, n=60)
    keys = {b.key for b in found}
    assert {"criterion_11", "aperiodic"} <= keys and ("margin" in keys) == (plane[1][0] == "b1")
    rng = np.random.default_rng(11)
    for bd in found:
        ok = np.flatnonzero(np.isfinite(bd.x))
        for i in rng.choice(ok, size=min(3, ok.size), replace=False):
            vals = {plane[0][0]: float(bd.x[i]), plane[1][0]: float(bd.y[i])}
            a = derive.analyze(with_values(model, vals, source="test"))
            if bd.key == "criterion_11":
                assert a.reduction.damping_ratio == pytest.approx(1.0, rel=1e-7)
            elif bd.key == "margin":
                assert min(abs(float(w) - 3) for w in a.stability.W if w is not None) < 1e-7
            elif bd.key == "aperiodic":
                r = np.sort(np.array(a.spectrum.roots, complex).real)
                assert np.min(np.diff(r) / np.abs(r[1:])) < 1e-3  # a (numerically split) double root
                side = [derive.analyze(with_values(model, {**vals, plane[0][0]: vals[plane[0][0]] * f},
                                                   source="test")).spectrum.all_real for f in (0.97, 1.03)]
                assert side[0] != side[1]


@pytest.mark.slow
def test_roots_agree_with_lapack_also_where_roots_are_multiple():
    from derive.sweep.compiled import all_roots

    rng = np.random.default_rng(5)
    r = -(10.0 ** rng.uniform(-2, 6, (2000, 4))).astype(complex)  # real roots over eight decades
    wd = 10.0 ** rng.uniform(-1, 4, 1000)
    r[:1000, 0] = -1e-3 * wd + 1j * wd  # and lightly damped pairs
    r[:1000, 1] = np.conj(r[:1000, 0])
    r[-5:] = -3.0  # a quadruple root
    a = np.stack([np.real(np.poly(x))[::-1] for x in r], axis=1)
    lam = all_roots(a, loops=True)
    for k in range(a.shape[1]):
        want = np.sort_complex(np.roots(a[::-1, k]))
        got = np.sort_complex(lam[k])
        tol = 1e-3 if k >= 1995 else 1e-8  # a quadruple root is defined to eps^(1/4) only
        # pair roots by nearest: conjugates may come in either order
        for g in got:
            assert np.min(np.abs(want - g)) <= tol * max(abs(g), 1e-300), (k, got, want)


@pytest.mark.parametrize("deg", range(1, 13))
def test_roots_of_any_degree_are_as_accurate_as_lapacks(deg):
    """Polynomials built from known roots over nine decades, half of them with lightly damped pairs
    (damping ratios to 1e-4): the worst relative error of every root, against the known roots, is no worse
    than that of numpy.roots (LAPACK's eigenvalues of the companion matrix)."""
    from derive.sweep.compiled import all_roots

    rng = np.random.default_rng(100 + deg)
    N = 400
    r = -(10.0 ** rng.uniform(-3, 6, (N, deg))).astype(complex)
    for k in range(deg // 2):
        sel = rng.random(N) < 0.5
        wd, z = 10.0 ** rng.uniform(-2, 5, N), 10.0 ** rng.uniform(-4, 0, N)
        r[sel, 2 * k] = -z[sel] * wd[sel] + 1j * wd[sel]
        r[sel, 2 * k + 1] = np.conj(r[sel, 2 * k])
    a = np.stack([np.real(np.poly(x))[::-1] for x in r], axis=1)
    lam = all_roots(a, loops=True)

    def worst(got, true):
        return max(np.min(np.abs(got - t)) / abs(t) for t in true)

    ours = max(worst(lam[k], r[k]) for k in range(N))
    lapack = max(worst(np.roots(a[::-1, k]), r[k]) for k in range(N))
    assert ours <= max(2 * lapack, 1e-12), (ours, lapack)


def test_the_compiled_loops_and_numpy_give_the_same_metrics():
    """Small runs use numpy (LAPACK roots, the peak search vectorised), large ones the compiled loops: the
    same algorithms, so the same numbers over a 100x range of every value of the three-mass chain."""
    model = derive.load(DATA / "three_mass.toml")
    cp = compile_model(model, grid_omega(model, 64))
    rng = np.random.default_rng(12)
    base = model.values()
    params = {k: float(base[k]) * 10 ** rng.uniform(-2, 2, 3000) for k in base}
    a, b = cp.evaluate(params, loops=False), cp.evaluate(params, loops=True)
    assert list(a) == list(b)
    for key in a:
        if a[key].dtype == bool:
            assert np.mean(a[key] != b[key]) < 1e-3, key  # a verdict may flip only at its boundary
        else:
            assert np.allclose(a[key], b[key], rtol=1e-8, atol=0, equal_nan=True), key


def test_designs_the_iteration_does_not_settle_go_to_lapack(monkeypatch):
    from derive.sweep import kernels
    from derive.sweep.compiled import all_roots

    a = np.stack([np.real(np.poly([-1.0, -2.0 + 3j, -2.0 - 3j, -50.0]))[::-1]] * 3, axis=1)
    a[0, 2] = np.nan  # a design with a non-finite coefficient: NaN roots, not a LAPACK error
    real = kernels.roots

    def unsettled(A, out, ok):
        real(A, out, ok)
        out[:] = 0.0  # as if the iteration had stopped anywhere
        ok[:] = False

    monkeypatch.setattr(kernels, "roots", unsettled)
    lam = all_roots(a, loops=True)
    assert np.all(np.isnan(lam[2]))
    for k in range(2):
        assert np.allclose(np.sort_complex(lam[k]), np.sort_complex(np.array([-50.0, -2 - 3j, -2 + 3j, -1.0])))


@pytest.mark.slow
@pytest.mark.parametrize("loops", [False, True])
@pytest.mark.parametrize("which", ["three", "hydromount"])
def test_metrics_agree_on_a_three_mass_network_and_the_hydromount(which, loops):
    model = derive.load(DATA / "three_mass.toml") if which == "three" else derive.preset("hydromount")
    cp = compile_model(model, grid_omega(model, 48))
    names = [e.name for e in model.elements][:2]
    rng = np.random.default_rng(3)
    base = model.values()
    params = {n: float(base[n]) * rng.uniform(0.5, 2.0, 4) for n in names}
    out = cp.evaluate(params, loops=loops)
    for k in range(4):
        ref = _reference(model, {n: params[n][k] for n in names}, cp.omega)
        for key, r in ref.items():
            _agree(out[key][k], r, key)


def test_a_wrong_compiled_metric_is_caught_by_the_run_check(compiled_paper):
    model, cp = compiled_paper
    params = {"b": np.array([4000.0, 20000.0])}
    out = cp.evaluate(params)
    out["W_min"] = out["W_min"] * 1.01  # a bug in a compiled formula
    with pytest.raises(SweepMismatch, match="W_min"):
        check(cp, params, out, [1])


def test_the_dataset_has_one_row_per_design_and_resumes(tmp_path):
    model = derive.preset()
    spec = spec_from({"vary": ["b=1e3:1e5:30:log", "c1=500:5000:20"], "chunk": 100}, set(model.values()),
                     source="t")
    res = run(model, spec, tmp_path / "s")
    cols = load_designs(tmp_path / "s")
    assert res.designs == 600 and res.chunks == 6 and res.checked == 3 and len(cols["design"]) == 600
    for key in ("b", "c1", "stable", "aperiodic", "W_min", "criterion_ratio", "peak_transmissibility"):
        assert key in cols
    assert set(np.round(cols["b"], 6)) == set(np.round(np.geomspace(1e3, 1e5, 30), 6))
    parts = sorted((tmp_path / "s" / "designs.parquet").iterdir())
    parts[2].unlink()  # as if stopped before this chunk
    again = run(model, spec, tmp_path / "s")
    assert again.resumed == 5
    cols2 = load_designs(tmp_path / "s")
    for k in cols:
        assert np.array_equal(cols[k], cols2[k], equal_nan=True), k
    other = spec_from({"vary": ["b=1e3:1e5:31:log"]}, set(model.values()), source="t")
    with pytest.raises(derive.DeriveError, match="holds another sweep"):
        run(model, other, tmp_path / "s")


@pytest.mark.slow
def test_a_local_dask_cluster_gives_the_in_process_result(tmp_path):
    model = derive.preset()
    spec = spec_from({"vary": ["b=1e3:1e5:40:log", "c1=500:5000:25"], "chunk": 200}, set(model.values()),
                     source="t")
    run(model, spec, tmp_path / "one")
    res = run(model, spec, tmp_path / "two", workers=2)
    assert res.chunks == 5
    a, b = load_designs(tmp_path / "one"), load_designs(tmp_path / "two")
    assert list(a) == list(b)
    for k in a:
        assert np.array_equal(a[k], b[k], equal_nan=True), k


@pytest.mark.parametrize("args,rule", [
    (["--vary", "bb=1:2"], "unknown parameter 'bb' (did you mean 'b'?)"),
    (["--vary", "b=5:1"], "LO must be less than HI"),
    (["--vary", "b=0:10:5:log"], "bounds must be > 0 on a log scale"),
    (["--vary", "b=1:10:1"], "N must be between 2 and"),
    (["--vary", "b=1:10:x"], "N must be an integer"),
    (["--vary", "b=1:10", "--method", "sobol"], "unknown method 'sobol'"),
    (["--vary", "b=1e3:1e5:100000", "--vary", "c1=1:2:10000"], "without a scheduler"),
    (["--tolerance", "c0=150"], "PCT must be between 0 and 100"),
    ([str(DATA / "three_mass.toml")], "nothing to sweep"),  # a file without a [sweep] table
])
def test_bad_sweeps_are_one_line_exit_2_and_write_nothing(tmp_path, capsys, args, rule):
    out = tmp_path / "s"
    assert main(["sweep", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert rule in err and "\n" not in err, err
    assert not out.exists()


@pytest.mark.slow
def test_a_scheduler_that_does_not_answer_is_a_clear_error_within_seconds(tmp_path, capsys, short_connect):
    t = time.perf_counter()
    code = main(["sweep", "--vary", "b=1e3:1e5:5", "--scheduler", "tcp://127.0.0.1:9", "--out", str(tmp_path / "s"),
                 "--format", "md"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "no dask scheduler answers there" in err and "\n" not in err
    assert time.perf_counter() - t < 30


@pytest.mark.slow
def test_the_sweep_table_of_a_file_and_flags_that_override_it(tmp_path):
    text = (DATA.parent.parent / "derive" / "presets" / "paper.toml").read_text()
    text = text[: text.index("[sweep]")]  # the preset's own table, replaced below
    f = tmp_path / "p.toml"
    f.write_text(text + '\n[sweep]\nvary = ["b=1e3:1e5:8:log", "c1=500:5000:6"]\n')
    assert main(["sweep", str(f), "--out", str(tmp_path / "a"), "--format", "md"]) == 0
    assert len(load_designs(tmp_path / "a")["design"]) == 48
    md = (tmp_path / "a" / "sweep.md").read_text()
    assert "Region map" in md and "(figures/region_b_c1.svg)" in md and (tmp_path / "a/figures/region_b_c1.svg").exists()
    assert main(["sweep", str(f), "--vary", "c0=1e4:5e4:5", "--out", str(tmp_path / "b"), "--format", "md"]) == 0
    cols = load_designs(tmp_path / "b")
    assert len(cols["design"]) == 5 and "c0" in cols and "b" not in cols
    f.write_text(text + '\n[sweep]\nvary = ["bx=1:2"]\n')
    assert main(["analyze", str(f)]) == 2  # checked when the file is read


@pytest.mark.slow
def test_the_committed_paper_sweep_is_current(tmp_path):
    """reports/paper/sweep holds `derive sweep paper --out reports/paper/sweep`: the same designs and metrics."""
    root = Path(__file__).resolve().parents[1]
    assert main(["sweep", "paper", "--out", str(tmp_path / "s"), "--format", "md"]) == 0
    fresh, committed = load_designs(tmp_path / "s"), load_designs(root / "reports" / "paper" / "sweep")
    assert list(fresh) == list(committed)
    for k in fresh:
        assert np.array_equal(fresh[k], committed[k], equal_nan=True), f"regenerate: derive sweep paper --out reports/paper/sweep ({k})"
    # and its description: a stale sweep.json would make the committed folder refuse to resume
    assert (tmp_path / "s" / "sweep.json").read_text() == (root / "reports/paper/sweep/sweep.json").read_text()
    md = (root / "reports" / "paper" / "sweep" / "sweep.md").read_text()
    assert "Region map" in md and "Sensitivities" in md


@pytest.mark.slow
def test_a_report_keeps_the_sweep_folder_and_refuses_a_foreign_file_in_it(tmp_path):
    from derive.outputs.report import write_report

    a = derive.analyze(derive.preset())
    out = tmp_path / "r"
    write_report(a, out, ("md",))
    assert main(["sweep", "paper", "--vary", "b=1e3:1e5:4", "--out", str(out / "sweep"), "--format", "md"]) == 0
    write_report(a, out, ("md",))  # replaced: the sweep stays
    assert (out / "sweep" / "designs.parquet").is_dir()
    (out / "sweep" / "notes.txt").write_text("mine")
    with pytest.raises(derive.DeriveError, match="sweep/notes.txt"):
        write_report(a, out, ("md",))


@pytest.mark.slow
@pytest.mark.parametrize("sig,code", [("SIGINT", 130), ("SIGTERM", 143)])
def test_a_stopped_sweep_keeps_whole_parts_and_resumes(tmp_path, sig, code):
    import signal

    import pyarrow.parquet as pq

    out = tmp_path / "s"
    # 600,000 designs, six parts of 100,000: stopped after two, so the resume has whole parts to keep and at
    # least one to add (before: 1,500,000, the resume spent most of the test's time on parts 3 to 15)
    cmd = [sys.executable, "-m", "derive.cli", "sweep", "--vary", "b=1e3:1e5:1500:log", "--vary",
           "c1=500:5000:400", "--out", str(out), "--format", "md"]
    p = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    parts = out / "designs.parquet"
    deadline = time.time() + 120
    while time.time() < deadline and len(list(parts.glob("part-*.parquet"))) < 2:
        time.sleep(0.1)
    p.send_signal(getattr(signal, sig))
    _, err = p.communicate(timeout=60)
    assert p.returncode == code and "run the same command to resume" in err, err
    kept = sorted(parts.glob("part-*.parquet"))
    assert 2 <= len(kept) < 6
    for f in kept:
        assert pq.read_table(f).num_rows == 100_000  # every part whole
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0 and f"{len(kept)} of 6 chunks kept from before" in res.stderr, res.stderr
    assert len(load_designs(out)["design"]) == 600_000


def test_a_tolerance_study_scatters_around_the_design_point(tmp_path):
    assert main(["sweep", "paper", "--tolerance", "c0=15", "--tolerance", "c1=10:uniform", "--samples", "4000",
                 "--out", str(tmp_path / "t"), "--format", "md"]) == 0
    cols = load_designs(tmp_path / "t")
    base = derive.preset().values()
    r0, r1 = cols["c0"] / float(base["c0"]), cols["c1"] / float(base["c1"])
    assert len(r0) == 4000 and "b" not in cols  # the preset's [sweep] axes are not used by a tolerance study
    assert abs(np.mean(r0) - 1) < 0.01 and abs(np.std(r0) - 0.15) < 0.01  # normal: 15 % is one sigma
    assert r1.min() >= 0.9 - 1e-12 and r1.max() <= 1.1 + 1e-12 and r1.max() - r1.min() > 0.19  # uniform +-10 %
    md = (tmp_path / "t" / "sweep.md").read_text()
    assert "## Tolerances" in md and (tmp_path / "t" / "figures" / "tolerance.svg").exists()


@pytest.mark.slow
def test_the_best_design_is_refined_checked_and_written_as_a_file(tmp_path):
    out = tmp_path / "o"
    assert main(["sweep", "paper", "--vary", "b=2e3:2e4:9:log", "--vary", "c1=500:5000:7", "--minimize",
                 "peak_transmissibility", "--subject-to", "stable, criterion_11, W_min>3", "--out", str(out),
                 "--format", "md"]) == 0
    cols = load_designs(out)
    ok = cols["stable"] & cols["criterion_11"] & (cols["W_min"] > 3)
    best_sampled = float(np.min(cols["peak_transmissibility"][ok]))
    m = derive.load(out / "best.toml")
    a = derive.analyze(m)
    assert a.spectrum.stable and a.reduction.holds and min(float(w) for w in a.stability.W) > 3
    cp = compile_model(m, grid_omega(derive.preset(), 200))
    mine = cp.evaluate({"b": np.array([float(m.values()["b"])])})["peak_transmissibility"][0]
    assert mine <= best_sampled * (1 + 1e-9)  # refined: no worse than any feasible sampled design
    assert 2e3 <= float(m.values()["b"]) <= 2e4 and "## Best designs" in (out / "sweep.md").read_text()
    assert main(["report", str(out / "best.toml"), "--out", str(tmp_path / "r"), "--format", "md"]) == 0


@pytest.mark.parametrize("args,rule", [
    (["--minimize", "peak_transmissibility", "--subject-to", "__import__('os').system('true')"], "is not a constraint"),
    (["--minimize", "peak_transmissibility", "--subject-to", "W_min=3"], "is not a constraint"),
    (["--minimize", "bogus"], "unknown metric 'bogus'"),
    (["--subject-to", "stable"], "needs --minimize METRIC or --maximize METRIC"),
    (["--minimize", "W_min", "--maximize", "W_min"], "not both"),
])
def test_bad_goals_are_refused_before_any_work(tmp_path, capsys, args, rule):
    out = tmp_path / "s"
    assert main(["sweep", "paper", *args, "--out", str(out), "--format", "md"]) == 2
    err = capsys.readouterr().err.strip()
    assert rule in err and "\n" not in err, err
    assert not out.exists()


@pytest.mark.slow
def test_columns_choose_what_is_written_and_the_report_keeps_its_own(tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["sweep", "paper", "--vary", "b=1e3:1e5:12:log", "--vary", "c1=500:5000:5", "--columns",
                 "decay_rate,amplitudes", "--out", str(out), "--format", "md"]) == 0
    cols = load_designs(out)
    full = cols.keys()
    assert {"design", "b", "c1", "decay_rate", "stable", "aperiodic", "W_min", "criterion_ratio",
            "peak_transmissibility", "criterion_11", "paper_W_margin"} <= set(full)
    assert "damping_ratio_min" not in full and "Omega_min" not in full and any(k.startswith("amp_") for k in full)
    assert main(["sweep", "paper", "--vary", "b=1e3:1e5:12:log", "--vary", "c1=500:5000:5", "--out",
                 str(tmp_path / "all"), "--format", "md"]) == 0
    everything = load_designs(tmp_path / "all")
    for k in full:  # the same values as the full dataset's
        assert np.array_equal(cols[k], everything[k], equal_nan=True), k
    assert (out / "sweep.md").read_text().count("## Region map") == 1
    # a goal's metric and constraints are kept; a resumed run must ask for the same columns
    assert main(["sweep", "paper", "--vary", "b=1e3:1e5:12:log", "--vary", "c1=500:5000:5", "--columns", "W_min",
                 "--minimize", "damping_ratio_min", "--subject-to", "decay_rate>0.01", "--out",
                 str(tmp_path / "g"), "--format", "md"]) == 0
    assert {"damping_ratio_min", "decay_rate"} <= set(load_designs(tmp_path / "g"))
    assert main(["sweep", "paper", "--vary", "b=1e3:1e5:12:log", "--vary", "c1=500:5000:5", "--out", str(out),
                 "--format", "md"]) == 5
    assert "holds another sweep" in capsys.readouterr().err


@pytest.mark.parametrize("where", ["cli", "table"])
def test_an_unknown_column_is_one_line_exit_2_nothing_written(tmp_path, capsys, where):
    out = tmp_path / "s"
    if where == "cli":
        args = ["sweep", "paper", "--columns", "decay_rat", "--out", str(out)]
    else:
        from derive.core.model import preset_path

        text = preset_path("paper").read_text(encoding="utf-8")
        f = tmp_path / "p.toml"
        f.write_text(text.replace('[sweep]\n', '[sweep]\ncolumns = ["decay_rate", "bogus"]\n'))
        args = ["sweep", str(f), "--out", str(out)]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert "unknown column" in err and "\n" not in err and ("did you mean 'decay_rate'" in err or "bogus" in err), err
    assert not out.exists()
