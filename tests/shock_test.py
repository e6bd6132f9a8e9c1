"""Shocks and measured signals (issue 21) against independent oracles: textbook closed forms of the SDOF,
``scipy.integrate.solve_ivp`` (Radau at rtol 1e-11; DOP853 at 1e-12 for the random chains, which are not
stiff) on equations written here by hand,
``scipy.signal.lsim``."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar
from scipy.signal import lsim

from derive import loads
from derive.core import derivation as dv
from derive.core.transient.shocks import Excitation, _augment, _Solver, respond, system
from derive.core.transient.signals import Record, read_record

DATA = Path(__file__).parent / "data" / "signals"


def _sdof(m: float, k: float, c: float):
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
    model = loads(text)
    num = dv.numeric(model)
    return model, num.network, num.char.degree


def test_undamped_sdof_half_sine_residual_shock_matches_the_textbook():
    """Half-sine base acceleration of duration T on an undamped SDOF, T/Tn = 0.1: the maximax response is in
    the residual era, with amplitude (4 rho / (1 - 4 rho^2)) |cos(pi rho)| A / wn^2 (Harris, Shock and Vibration
    Handbook, half-sine residual spectrum); the time history is the closed form z'' + wn^2 z = -a(t)."""
    fn, A, rho = 5.0, 98.1, 0.1
    wn = 2 * math.pi * fn
    T = rho / fn
    model, net, deg = _sdof(1.0, wn**2, 0.0)
    r = respond(model, net, deg, [Excitation("base_acceleration", None, "half_sine", A, T)], samples=4001)
    W = math.pi / T
    z_in = lambda t: -A / (wn**2 - W**2) * (np.sin(W * t) - W / wn * np.sin(wn * t))  # noqa: E731
    zd_in = lambda t: -A / (wn**2 - W**2) * (W * np.cos(W * t) - W * np.cos(wn * t))  # noqa: E731
    zT, zdT = z_in(T), zd_in(T)
    R = math.hypot(zT, zdT / wn)
    assert R * wn**2 == pytest.approx(A * 4 * rho / (1 - 4 * rho**2) * abs(math.cos(math.pi * rho)), rel=1e-12)
    phi = math.atan2(zT, zdT / wn)  # z = R sin(wn (t - T) + phi) after the pulse
    z = np.where(r.t <= T, z_in(np.minimum(r.t, T)), R * np.sin(wn * (r.t - T) + phi))
    assert np.max(np.abs(r.relative[0] - z)) <= 1e-9 * R
    assert np.max(np.abs(r.a[0] + wn**2 * z)) <= 1e-8 * R * wn**2  # undamped: x'' = -wn^2 z
    p = r.peaks[0]
    assert p.relative_displacement == pytest.approx(R, rel=1e-10)
    assert p.acceleration == pytest.approx(R * wn**2, rel=1e-10)
    first = T + ((math.pi / 2 - phi) % math.pi) / wn  # the first extremum of the residual
    assert abs(p.time_relative_displacement - first) % (math.pi / wn) < 1e-7 or \
        abs(abs(p.time_relative_displacement - first) % (math.pi / wn) - math.pi / wn) < 1e-7
    # the velocity change is kept: the base ends moving at 2 A T / pi
    assert r.v0[-1] == pytest.approx(2 * A * T / math.pi, rel=1e-12)


def test_damped_sdof_step_force_matches_its_closed_form():
    """A step force F on m (k, c, zeta = 0.1): x = F/k (1 - e^{-z wn t} (cos wd t + z/sqrt(1-z^2) sin wd t)),
    overshoot peak F/k (1 + e^{-z pi / sqrt(1-z^2)}) at pi/wd, the largest acceleration F/m at t = 0+."""
    m, k, zeta, F = 2.0, 5000.0, 0.1, 30.0
    wn = math.sqrt(k / m)
    c = 2 * zeta * math.sqrt(k * m)
    wd = wn * math.sqrt(1 - zeta**2)
    model, net, deg = _sdof(m, k, c)
    r = respond(model, net, deg, [Excitation("force", "m", "step", F)], t_end=3.0, samples=3001)
    q = zeta / math.sqrt(1 - zeta**2)
    x = lambda t: F / k * (1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + q * np.sin(wd * t)))  # noqa: E731
    v = lambda t: F / k * np.exp(-zeta * wn * t) * (wn**2 / wd) * np.sin(wd * t)  # noqa: E731
    assert np.max(np.abs(r.x[0] - x(r.t))) <= 1e-11 * F / k
    p = r.peaks[0]
    assert p.relative_displacement == pytest.approx(F / k * (1 + math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))),
                                                    rel=1e-11)
    assert p.time_relative_displacement == pytest.approx(math.pi / wd, abs=1e-7)
    assert p.acceleration == pytest.approx(F / m, rel=1e-11) and p.time_acceleration == pytest.approx(0, abs=1e-12)
    # transmitted force k x + c x': its first maximum from the closed form's derivative
    ft = lambda t: k * x(t) + c * v(t)  # noqa: E731
    dft = lambda t: (ft(t + 1e-7) - ft(t - 1e-7)) / 2e-7  # noqa: E731
    t_star = brentq(dft, 0.5 * math.pi / wd, 1.2 * math.pi / wd, xtol=1e-13)
    assert r.force_peak == pytest.approx(ft(t_star), rel=1e-10)
    assert r.force_time == pytest.approx(t_star, abs=1e-5)


# a mount with every kind of junction: an inerter to the base (the fluid), a lever ratio, a Maxwell node
# (massless, spring + damper: a first-order state) and a node held by springs only (condensed)
NETWORK = """
nodes = ["fluid", "maxwell", "series"]
[masses]
engine = 40.0
[[elements]]
name = "k_r"
kind = "spring"
between = ["base", "engine"]
value = 2.0e5
[[elements]]
name = "c_r"
kind = "damper"
between = ["base", "engine"]
value = 150.0
[[elements]]
name = "m_f"
kind = "inerter"
between = ["base", "fluid"]
value = 3.0
[[elements]]
name = "k_f"
kind = "spring"
between = ["engine", "fluid"]
ratio = 2.5
value = 4.0e4
[[elements]]
name = "c_f"
kind = "damper"
between = ["base", "fluid"]
value = 90.0
[[elements]]
name = "k_n"
kind = "spring"
between = ["engine", "maxwell"]
value = 6.0e4
[[elements]]
name = "c_n"
kind = "damper"
between = ["base", "maxwell"]
value = 800.0
[[elements]]
name = "k_s1"
kind = "spring"
between = ["base", "series"]
value = 3.0e4
[[elements]]
name = "k_s2"
kind = "spring"
between = ["series", "engine"]
value = 5.0e4
"""
P = dict(m=40.0, k_r=2.0e5, c_r=150.0, b_f=3.0, r=2.5, k_f=4.0e4, c_f=90.0, k_n=6.0e4, c_n=800.0, k_s1=3.0e4,
         k_s2=5.0e4)


def _network_oracle(force, base_acc, y0, pieces, t_eval):
    """The mount's equations written by hand (virtual work of each element on d = x_b - r x_a), solved by
    Radau piece by piece between the loads' breakpoints. State: x, v, xf, vf, xn, x0, v0."""
    p = P

    def rhs(t, y):
        x, v, xf, vf, xn, x0, v0 = y
        a0 = base_acc(t)
        xs = (p["k_s1"] * x0 + p["k_s2"] * x) / (p["k_s1"] + p["k_s2"])
        xnd = v0 - p["k_n"] * (xn - x) / p["c_n"]
        fm = (-p["k_r"] * (x - x0) - p["c_r"] * (v - v0) + p["r"] * p["k_f"] * (xf - p["r"] * x)
              + p["k_n"] * (xn - x) - p["k_s2"] * (x - xs) + force(t))
        af = a0 + (-p["k_f"] * (xf - p["r"] * x) - p["c_f"] * (vf - v0)) / p["b_f"]
        return [v, fm / p["m"], vf, af, xnd, v0, a0]

    sols = []
    y = np.array(y0, dtype=float)
    for a, b in zip(pieces[:-1], pieces[1:]):
        # rtol 1e-11: the oracle's own error ~5e-12 of the peak, far below the 1e-8 the tests ask (1e-12:
        # twice the time for nothing the checks can see)
        s = solve_ivp(rhs, (a, b), y, method="Radau", rtol=1e-11, atol=1e-16, dense_output=True)
        assert s.success
        sols.append(s)
        y = s.y[:, -1]

    def at(t):
        t = np.atleast_1d(t)
        out = np.empty((7, t.size))
        piece = np.minimum(np.searchsorted(pieces, t, side="right") - 1, len(sols) - 1)
        for k in np.unique(piece):  # each piece's dense output on all its times at once
            out[:, piece == k] = sols[k].sol(t[piece == k])
        return out

    def derived(Y, t):
        x, v, xf, vf, xn, x0, v0 = Y
        dY = np.array([rhs(ti, Y[:, i]) for i, ti in enumerate(np.atleast_1d(t))]).T
        a, af, xnd = dY[1], dY[3], dY[4]
        xs = (p["k_s1"] * x0 + p["k_s2"] * x) / (p["k_s1"] + p["k_s2"])
        a0 = np.array([base_acc(ti) for ti in np.atleast_1d(t)])
        ft = (p["k_r"] * (x - x0) + p["c_r"] * (v - v0) + p["b_f"] * (af - a0) + p["c_f"] * (vf - v0)
              + p["c_n"] * (xnd - v0) + p["k_s1"] * (xs - x0))
        return dict(x=x, xf=xf, xn=xn, xs=xs, rel=x - x0, a=a, ft=ft)

    return at, derived


def _peak_of(fn, t_grid):
    vals = np.abs(fn(t_grid))
    k = int(np.argmax(vals))
    lo, hi = t_grid[max(k - 1, 0)], t_grid[min(k + 1, t_grid.size - 1)]
    res = minimize_scalar(lambda t: -abs(float(fn(np.array([t]))[0])), bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-12})
    return max(-res.fun, vals[k])


@pytest.mark.slow
def test_mount_with_nodes_inerter_and_lever_matches_radau():
    model = loads(NETWORK)
    num = dv.numeric(model)
    T1, T2, F, A = 0.012, 0.02, 400.0, 30.0
    exs = [Excitation("force", "engine", "haversine", F, T1), Excitation("base_acceleration", None, "triangular",
                                                                           A, T2)]
    t_end = 0.4
    r = respond(model, num.network, num.char.degree, exs, x_init=[1e-3], v_init=[-0.05], t_end=t_end, samples=801)
    force = lambda t: F * 0.5 * (1 - math.cos(2 * math.pi * t / T1)) if t < T1 else 0.0  # noqa: E731
    base = lambda t: (2 * A * t / T2 if t < T2 / 2 else 2 * A * (1 - t / T2)) if t < T2 else 0.0  # noqa: E731
    # the initial state: the Maxwell node starts where the network puts a node at rest (0), the fluid at 0
    at, derived = _network_oracle(force, base, [1e-3, -0.05, 0, 0, 0, 0, 0], [0, T2 / 2, T1, T2, t_end], r.t)
    d = derived(at(r.t), r.t)
    names = model.dofs
    for key, i in (("x", 0), ("xf", names.index("fluid")), ("xn", names.index("maxwell")),
                   ("xs", names.index("series"))):
        assert np.max(np.abs(r.x[i] - d[key])) <= 1e-8 * np.max(np.abs(d["x"])), key
    assert np.max(np.abs(r.relative[0] - d["rel"])) <= 1e-8 * np.max(np.abs(d["rel"]))
    assert np.max(np.abs(r.a[0] - d["a"])) <= 1e-7 * np.max(np.abs(d["a"]))
    assert np.max(np.abs(r.force - d["ft"])) <= 1e-7 * np.max(np.abs(d["ft"]))
    dense = np.unique(np.concatenate([np.linspace(0, t_end, 40001), [T1, T2 / 2, T2]]))
    p = r.peaks[0]
    assert p.relative_displacement == pytest.approx(_peak_of(lambda t: derived(at(t), t)["rel"], dense), rel=1e-7)
    assert p.acceleration == pytest.approx(_peak_of(lambda t: derived(at(t), t)["a"], dense), rel=1e-6)
    assert r.force_peak == pytest.approx(_peak_of(lambda t: derived(at(t), t)["ft"], dense), rel=1e-6)


def test_realisation_with_inputs_is_consistent():
    """x' = v and v' = a hold as linear maps of the augmented state; the states' poles are Q's roots."""
    model = loads(NETWORK)
    num = dv.numeric(model)
    S = system(num.network, num.char.degree)
    lam = np.sort_complex(np.linalg.eigvals(S.A))
    roots = np.sort_complex(np.roots([float(c) for c in reversed(num.char.delta)]))
    assert np.allclose(lam, roots, rtol=1e-8)
    exs = [Excitation("force", "engine", "half_sine", 1.0, 0.01), Excitation("base_acceleration", None, "step", 1.0)]
    aug = _augment(model, num.network, S, exs)
    scale = np.max(np.abs(aug.V))
    assert np.max(np.abs(aug.X @ aug.A - aug.V)) <= 1e-9 * scale
    assert np.max(np.abs(aug.base[0] @ aug.A - aug.base[1])) == 0


def _chain(n: int):
    masses = "\n".join(f"m{i + 1} = {2.0 + i!r}" for i in range(n))
    els = []
    for i in range(n):
        a = "base" if i == 0 else f"m{i}"
        els.append(f'[[elements]]\nname = "k{i + 1}"\nkind = "spring"\nbetween = ["{a}", "m{i + 1}"]\n'
                   f"value = {1.0e4 * (1 + i)!r}\n")
        els.append(f'[[elements]]\nname = "c{i + 1}"\nkind = "damper"\nbetween = ["{a}", "m{i + 1}"]\n'
                   f"value = {20.0 + 5 * i!r}\n")
    model = loads(f"[masses]\n{masses}\n" + "\n".join(els))
    m = np.array([2.0 + i for i in range(n)])
    k = np.array([1.0e4 * (1 + i) for i in range(n)])
    c = np.array([20.0 + 5 * i for i in range(n)])
    K, Cm = np.zeros((n, n)), np.zeros((n, n))
    for i in range(n):  # element i between i-1 (or the base) and i
        K[i, i] += k[i]
        Cm[i, i] += c[i]
        if i:
            K[i - 1, i - 1] += k[i]
            Cm[i - 1, i - 1] += c[i]
            K[i, i - 1] -= k[i]
            K[i - 1, i] -= k[i]
            Cm[i, i - 1] -= c[i]
            Cm[i - 1, i] -= c[i]
    return model, m, K, Cm, k[0], c[0]


def test_signal_matches_lsim_on_a_chain(tmp_path):
    """A measured base acceleration (first-order hold) through a 3-mass chain: lsim on states [x, v, x0, v0]."""
    n = 3
    model, m, K, Cm, k1, c1 = _chain(n)
    rng = np.random.default_rng(7)
    dt, N = 1e-3, 3001
    t = dt * np.arange(N)
    y = np.convolve(rng.standard_normal(N), np.ones(5) / 5, mode="same") * 4.0
    y[0] = 0.0
    path = tmp_path / "road.csv"
    path.write_text("t,a\n" + "\n".join(f"{float(a)!r},{float(b)!r}" for a, b in zip(t, y)) + "\n")
    rec = read_record(path)
    num = dv.numeric(model)
    r = respond(model, num.network, num.char.degree, [Excitation("base_acceleration", None, "signal", 1.0,
                                                                  record=rec)], t_end=t[-1], samples=N)
    Minv = np.diag(1 / m)
    b0 = np.zeros(n)
    b0[0], k0 = c1, np.zeros(n)
    k0[0] = k1
    A = np.zeros((2 * n + 2, 2 * n + 2))
    A[:n, n:2 * n] = np.eye(n)
    A[n:2 * n, :n] = -Minv @ K
    A[n:2 * n, n:2 * n] = -Minv @ Cm
    A[n:2 * n, 2 * n] = Minv @ k0
    A[n:2 * n, 2 * n + 1] = Minv @ b0
    A[2 * n, 2 * n + 1] = 1.0
    B = np.zeros((2 * n + 2, 1))
    B[2 * n + 1, 0] = 1.0
    Cout = np.eye(2 * n + 2)
    _, out, _ = lsim((A, B, Cout, np.zeros((2 * n + 2, 1))), y, t, interp=True)
    scale = np.max(np.abs(out[:, :n]))
    assert np.allclose(r.t, t, rtol=0, atol=1e-15)
    assert np.max(np.abs(r.x[:n].T - out[:, :n])) <= 1e-9 * scale
    assert np.max(np.abs(r.x0 - out[:, 2 * n])) <= 1e-9 * np.max(np.abs(out[:, 2 * n]))
    # the peak of |x3 - x0| lies between samples of the exact solution: at least the sampled maximum
    rel = np.abs(out[:, n - 1] - out[:, 2 * n])
    assert rel.max() <= r.peaks[-1].relative_displacement <= rel.max() * (1 + 1e-3)


def test_csv_rules_each_name_the_file_the_row_and_the_rule(tmp_path, monkeypatch):
    from derive.core.transient import signals
    from derive.errors import ParameterError

    cases = {"non_numeric.csv": ("row 4", "'abc' is not a number"), "nan.csv": ("row 3", "NaN"),
             "non_increasing.csv": ("row 4", "increase strictly"), "missing.csv": ("", "file not found")}
    for name, (row, rule) in cases.items():
        with pytest.raises(ParameterError) as e:
            read_record(DATA / name)
        msg = str(e.value)
        assert "\n" not in msg and name in msg and rule in msg and row in msg, msg
    monkeypatch.setattr(signals, "MAX_ROWS", 3)
    with pytest.raises(ParameterError, match=r"short\.csv: row 5: more than 3 data rows"):
        read_record(DATA / "short.csv")
    p = tmp_path / "neg.csv"
    p.write_text("t,a\n-0.1,0\n0,1\n")
    with pytest.raises(ParameterError, match=r"neg\.csv: row 2: time -0\.1 s is negative"):
        read_record(p)
    p.write_text("t,a\n")
    with pytest.raises(ParameterError, match="at least two data rows"):
        read_record(p)


def test_record_is_linear_between_samples_and_zero_outside():
    rec = read_record(DATA / "short.csv")
    assert isinstance(rec, Record)
    ex = Excitation("force", "m", "signal", 2.0, record=rec)
    tt = np.array([0.0005, 0.0015, 0.0035, 0.01])
    assert np.allclose(ex.value(tt), 2.0 * np.array([1.0, 0.5, 0.25, 0.0]), rtol=0, atol=1e-12)


def test_exact_output_between_grid_points_equals_the_grid():
    """The solution evaluated inside an interval from its start equals the next grid value (one exact map)."""
    model, net, deg = _sdof(1.5, 3.0e4, 40.0)
    S = system(net, deg)
    exs = [Excitation("force", "m", "half_sine", 5.0, 0.03)]
    aug = _augment(model, net, S, exs)
    sol = _Solver(aug, exs)
    t = np.linspace(0.0, 0.03, 31)
    run = sol.run(t, np.zeros(aug.ny), True)
    run2 = sol.run(t, np.zeros(aug.ny), False)  # interval by interval
    assert np.max(np.abs(run.Y - run2.Y)) <= 1e-12 * np.max(np.abs(run.Y))
    z = sol.at(run, 10, float(t[11] - t[10]))
    assert np.allclose(z[:aug.ny], run.Y[11], rtol=1e-12, atol=1e-18)


def _pulse(shape: str, A: float, T: float, t: float) -> float:
    """The pulses as a shock handbook defines them (from t = 0, zero after T)."""
    if shape == "step":
        return A
    if t >= T:
        return 0.0
    return {"half_sine": A * math.sin(math.pi * t / T), "haversine": A * math.sin(math.pi * t / T) ** 2,
            "rectangular": A, "triangular": A * (1 - abs(2 * t / T - 1))}[shape]


@pytest.mark.slow
@pytest.mark.parametrize("on_base", [False, True], ids=["on_a_mass", "on_the_base"])
def test_random_chains_and_pulses_match_runge_kutta(on_base):
    """Hypothesis: random chains of 1 to 3 masses (every mass to the base or to the previous one), any pulse
    shape on a mass or on the base; the histories of x against scipy's DOP853 (an explicit Runge-Kutta method
    of order 8) on the equations built here. These chains are not stiff over 0.5 s: DOP853 at rtol 1e-12 is
    both more accurate than the Radau at 1e-10 used before (whose own error, ~1e-11 of the peak, was measured
    against it) and 25 times cheaper, so each of the two tests now has 6 examples (8 in all before)."""
    from hypothesis import given, settings, strategies as st

    shapes = ("half_sine", "haversine", "rectangular", "triangular", "step")

    @settings(max_examples=6, deadline=None, derandomize=True)
    @given(n=st.integers(1, 3), seed=st.integers(0, 10_000), shape=st.sampled_from(shapes),
           on_base=st.just(on_base), duration=st.floats(0.005, 0.2))
    def check(n, seed, shape, on_base, duration):
        rng = np.random.default_rng(seed)
        m = rng.uniform(0.5, 20.0, n)
        k = rng.uniform(1e3, 1e5, n)
        c = rng.uniform(5.0, 200.0, n)
        parent = [-1] + [int(rng.integers(-1, i)) for i in range(1, n)]  # -1: the base
        lines = ["[masses]"] + [f"m{i + 1} = {float(m[i])!r}" for i in range(n)]
        for i in range(n):
            a = "base" if parent[i] < 0 else f"m{parent[i] + 1}"
            for kind, val, nm in (("spring", k[i], "k"), ("damper", c[i], "c")):
                lines += ["[[elements]]", f'name = "{nm}{i + 1}"', f'kind = "{kind}"',
                          f'between = ["{a}", "m{i + 1}"]', f"value = {float(val)!r}"]
        model = loads("\n".join(lines))
        num = dv.numeric(model)
        amp = float(rng.uniform(-50, 50))
        j = int(rng.integers(0, n))
        ex = Excitation("base_acceleration" if on_base else "force", None if on_base else f"m{j + 1}", shape, amp,
                        None if shape == "step" else duration)
        t_end = 0.5
        r = respond(model, num.network, num.char.degree, [ex], t_end=t_end, samples=201)
        K, C = np.zeros((n, n)), np.zeros((n, n))
        k0, c0 = np.zeros(n), np.zeros(n)
        for i in range(n):
            for mat, base, val in ((K, k0, k[i]), (C, c0, c[i])):
                mat[i, i] += val
                if parent[i] < 0:
                    base[i] += val
                else:
                    p_ = parent[i]
                    mat[p_, p_] += val
                    mat[i, p_] -= val
                    mat[p_, i] -= val

        def rhs(t, y):
            x, v, x0, v0 = y[:n], y[n:2 * n], y[2 * n], y[2 * n + 1]
            u = _pulse(shape, amp, duration, t)
            f = k0 * x0 + c0 * v0
            a0 = u if on_base else 0.0
            if not on_base:
                f = f.copy()
                f[j] += u
            return np.concatenate([v, (f - K @ x - C @ v) / m, [v0, a0]])

        marks = [0.0, t_end] if shape == "step" else sorted({0.0, t_end, duration / 2, duration} - {
            x for x in (duration / 2, duration) if x >= t_end})
        y = np.zeros(2 * n + 2)
        out = np.empty((2 * n + 2, r.t.size))
        for a, b in zip(marks[:-1], marks[1:]):
            sel = (r.t >= a) & (r.t <= b)
            s = solve_ivp(rhs, (a, b), y, method="DOP853", rtol=1e-12, atol=1e-15, dense_output=True,
                          first_step=min(1e-5, (b - a) / 10))
            out[:, sel] = s.sol(r.t[sel])
            y = s.y[:, -1]
        scale = np.max(np.abs(out[:n])) + 1e-300
        assert np.max(np.abs(r.x[:n] - out[:n])) <= 1e-7 * scale
        assert np.max(np.abs(r.x0 - out[2 * n])) <= 1e-7 * (np.max(np.abs(out[2 * n])) + 1e-300)

    check()


SHOCK_FILE = """
title = "Shock mount"
[masses]
m = 2.0
[[elements]]
name = "k"
kind = "spring"
between = ["base", "m"]
value = 8000.0
[[elements]]
name = "c"
kind = "damper"
between = ["base", "m"]
value = 12.0
[[variants]]
name = "pothole"
loads = [ { kind = "base_acceleration", shape = "half_sine", amplitude = 50.0, duration = 0.01 } ]
[[variants]]
name = "kerb"
loads = [ { kind = "force", on = "m", shape = "step", amplitude = 30.0 },
          { kind = "force", on = "m", shape = "triangular", amplitude = -10.0, duration = 0.02 } ]
[[variants]]
name = "road"
loads = [ { kind = "base_acceleration", shape = "signal", file = "short.csv" } ]
[[variants]]
name = "class_c"
loads = [ { kind = "base_acceleration", shape = "random", psd = [[1.0, 0.01], [100.0, 0.01]] },
          { kind = "force", on = "m", shape = "random", psd_file = "psd.csv" } ]
[[variants]]
name = "hum"
loads = [ { kind = "force", on = "m", amplitude = 1.0, omega = 30.0 } ]
[analysis]
t_end = 1.0
"""


def _shock_file(tmp_path, text=SHOCK_FILE):
    for f in ("short.csv", "psd.csv"):
        (tmp_path / f).write_text((DATA / f).read_text())
    p = tmp_path / "mount.toml"
    p.write_text(text)
    return p


def test_parameter_file_pulses_records_and_psds_give_the_fixed_json_keys(tmp_path):
    import json

    import derive
    from derive.core.transient.random_vibration import PSD, respond as random_respond

    model = derive.load(_shock_file(tmp_path))
    cases = {v.name: v.case for v in model.variants}
    assert cases == {"pothole": "transient", "kerb": "transient", "road": "transient", "class_c": "random",
                     "hum": "harmonic"}
    a = derive.analyze(model)
    doc = json.loads(derive.to_json(a))
    v = doc["variants"]
    assert list(v["pothole"]["peaks"][0]) == ["coordinate", "relative_displacement", "acceleration",
                                             "time_relative_displacement", "time_acceleration"]
    assert v["pothole"]["peaks"][0]["coordinate"] == "x1" and set(v["kerb"]["transmitted_force"]) == {"peak", "time"}
    assert set(v["class_c"]["rms"][0]) == {"coordinate", "displacement", "relative_displacement", "acceleration"}
    assert set(v["class_c"]["transmitted_force"]) == {"rms"} and v["hum"]["terms"]
    # the file's loads are the core's: the same numbers through the lower-level API
    num = a.numeric
    r = respond(model, num.network, num.char.degree, [Excitation("base_acceleration", None, "half_sine", 50.0, 0.01)],
                t_end=1.0)
    assert v["pothole"]["peaks"][0]["acceleration"] == r.peaks[0].acceleration
    rr = random_respond(model, num.network, num.char, [
        ("base_acceleration", None, PSD.of([[1.0, 0.01], [100.0, 0.01]])),
        ("force", "m", PSD.of([[1, 0.01], [10, 0.04], [100, 0.0004]]))])
    assert v["class_c"]["rms"][0]["acceleration"] == pytest.approx(rr.rms[0].acceleration, rel=1e-12)
    # the step and the triangle superpose: the kerb's response is the sum of the two alone
    both = respond(model, num.network, num.char.degree, [Excitation("force", "m", "step", 30.0),
                                                         Excitation("force", "m", "triangular", -10.0, 0.02)],
                   t_end=1.0)
    one = respond(model, num.network, num.char.degree, [Excitation("force", "m", "step", 30.0)], t_end=1.0)
    two = respond(model, num.network, num.char.degree, [Excitation("force", "m", "triangular", -10.0, 0.02)], t_end=1.0)
    assert np.max(np.abs(both.x - one.x - two.x)) <= 1e-12 * np.max(np.abs(both.x))
    assert derive.loads(derive.core.model.dumps(model), source=str(tmp_path / "again.toml")).variants[3].case == "random"


@pytest.mark.parametrize("load, key, rule", [
    ('{ kind = "force", on = "m", shape = "half_sine", amplitude = 1.0, duration = 0.1, omega = 3.0 }',
     "variants[0].loads[0].omega", "is for harmonic loads"),
    ('{ kind = "force", on = "m", shape = "half_sine", amplitude = 1.0 }', "variants[0].loads[0]",
     "missing key 'duration'"),
    ('{ kind = "force", on = "m", shape = "rectangular", amplitude = 1.0, duration = -0.1 }',
     "variants[0].loads[0].duration", "must be > 0"),
    ('{ kind = "force", on = "m", shape = "boom", amplitude = 1.0 }', "variants[0].loads[0].shape", "unknown shape"),
    ('{ kind = "force", on = "m", shape = "signal", file = "nope.csv" }', "", "file not found"),
    ('{ kind = "force", on = "m", shape = "random" }', "variants[0].loads[0]", "exactly one of 'psd'"),
    ('{ kind = "force", on = "m", shape = "half_sine", amplitude = 1.0, duration = 0.1 }, '
     '{ kind = "force", on = "m", amplitude = 1.0, omega = 3.0 }', "variants[0].loads", "mixes harmonic and transient"),
])
def test_bad_transient_loads_are_one_line_each(tmp_path, load, key, rule):
    import derive
    from derive.errors import ParameterError

    head = SHOCK_FILE.split("[[variants]]")[0]
    p = _shock_file(tmp_path, head + f'[[variants]]\nname = "x"\nloads = [ {load} ]\n')
    with pytest.raises(ParameterError) as e:
        derive.load(p)
    msg = str(e.value)
    assert "\n" not in msg and rule in msg and (f": {key}: " in msg if key else True), msg


@pytest.mark.slow
def test_analyze_and_report_end_cleanly_on_a_file_with_transient_and_random_variants(tmp_path):
    import json
    import subprocess
    import sys

    p = _shock_file(tmp_path)
    run = subprocess.run([sys.executable, "-c", "from derive.cli import run; run()", "analyze", str(p), "--json"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)["variants"]["pothole"]["peaks"]
    run = subprocess.run([sys.executable, "-c", "from derive.cli import run; run()", "analyze", str(p)],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0 and "Traceback" not in run.stderr, run.stderr
    assert "max |x - x0|" in run.stdout  # the peaks themselves, not a pointer to a file analyze never writes
    out = tmp_path / "rep"
    run = subprocess.run([sys.executable, "-c", "from derive.cli import run; run()", "report", str(p), "--out",
                          str(out), "--format", "md"], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0 and "Traceback" not in run.stderr, run.stderr
    text = (out / "report.md").read_text()
    assert "A transient load case" in text  # the variant's pointer to its section
    assert "Variant pothole:" in text and "moves at most" in text  # the conclusion answers with the peaks


def test_record_cut_by_t_end_and_a_pulse_breakpoint_keeps_its_uniform_run():
    """A record cut by a pulse's end and by t_end between samples: the samples stay one uniform run (fast path)
    and the cut solution equals the uncut one at the same times; superposition holds."""
    n = 2
    model, *_ = _chain(n)
    num = dv.numeric(model)
    t = 1e-3 * np.arange(2001)
    y = np.sin(40 * t) * np.exp(-t)
    rec = Record("r", t, y)
    sig = Excitation("base_acceleration", None, "signal", 1.0, record=rec)
    pulse = Excitation("force", "m1", "rectangular", 5.0, 0.01234)
    from derive.core.transient.shocks import simulate

    solver, runs, _ = simulate(model, num.network, num.char.degree, [sig, pulse], t_end=1.2345)
    assert max(run.t.size for run in runs) > 1000  # the record's samples in one run
    full = respond(model, num.network, num.char.degree, [sig], t_end=2.0, samples=4001)
    cut = respond(model, num.network, num.char.degree, [sig], t_end=1.2345, samples=11)
    from derive.core.transient.shocks import _at_times

    solver2, runs2, _ = simulate(model, num.network, num.char.degree, [sig], t_end=2.0)
    Z = _at_times(solver2, runs2, cut.t)
    assert np.allclose(cut.x.T, Z @ solver2.aug.X.T, rtol=0, atol=1e-12 * np.max(np.abs(full.x)))
    both = respond(model, num.network, num.char.degree, [sig, pulse], t_end=1.2345, samples=11)
    alone = respond(model, num.network, num.char.degree, [pulse], t_end=1.2345, samples=11)
    assert np.allclose(both.x, cut.x + alone.x, rtol=0, atol=1e-12 * np.max(np.abs(both.x)))


def test_srs_of_a_half_sine_matches_the_residual_spectrum_and_the_exact_peaks():
    """Undamped: the residual-era maximax (4 rho / (1 - 4 rho^2)) |cos(pi rho)| A for rho = fn T < 1/2 (the
    sampled filter is within (w h)^2 / 8 of the continuous peak); 5 % damping: the exact peak of the SDOF's
    absolute acceleration from respond (refined between samples) bounds it from above, as closely."""
    from derive.core.transient.shocks import srs

    A, T, h = 9.81, 0.01, 1e-5
    t = np.arange(0.0, T + h / 2, h)
    a = A * np.sin(np.pi * t / T)
    rho = np.array([0.05, 0.1, 0.2, 0.3, 0.4])
    fn = rho / T
    got = srs(t, a, fn, zeta=0.0)
    want = A * 4 * rho / (1 - 4 * rho**2) * np.abs(np.cos(np.pi * rho))
    # tolerances: the record is the half-sine linear between samples ((pi h / T)^2 / 8), peaks at samples
    lin = (math.pi * h / T) ** 2 / 8
    assert np.allclose(got, want, rtol=lin + (2 * np.pi * fn.max() * h) ** 2 / 8, atol=0)
    for f in (15.0, 60.0, 250.0):
        wn, zeta = 2 * math.pi * f, 0.05
        model, net, deg = _sdof(1.0, wn**2, 2 * zeta * wn)
        r = respond(model, net, deg, [Excitation("base_acceleration", None, "half_sine", A, T)], t_end=T + 1 / f)
        s5 = srs(t, a, [f], zeta=zeta)[0]
        assert s5 <= r.peaks[0].acceleration * (1 + lin)
        assert s5 == pytest.approx(r.peaks[0].acceleration, rel=lin + (wn * h) ** 2 / 8)


@pytest.mark.slow
def test_base_displacement_and_velocity_pulses_match_radau():
    """x0 a haversine (displacement) or x0' a triangle (velocity) on a damped SDOF: m x'' = -k (x - x0) - c (x' - x0'),
    solved by Radau with the base motion written here; a displacement that jumps is refused."""
    from derive.errors import ModelError

    m, k, c = 3.0, 2.0e4, 60.0
    model, net, deg = _sdof(m, k, c)
    T, A = 0.05, 0.004
    W = 2 * math.pi / T
    cases = {
        "base_displacement": (Excitation("base_displacement", None, "haversine", A, T),
                              lambda t: A / 2 * (1 - math.cos(W * t)) if t < T else 0.0,
                              lambda t: A / 2 * W * math.sin(W * t) if t < T else 0.0),
        "base_velocity": (Excitation("base_velocity", None, "triangular", 0.3, T),
                          lambda t: 0.3 * t**2 / T if t < T / 2 else (  # the triangle integrated from rest
                              0.3 * T / 4 + 0.6 * ((t - T / 2) - (t**2 - T**2 / 4) / (2 * T)) if t < T else 0.3 * T / 2),
                          lambda t: _pulse("triangular", 0.3, T, t)),
    }
    for kind, (ex, x0, v0) in cases.items():
        r = respond(model, net, deg, [ex], t_end=0.4, samples=401)
        rhs = lambda t, y: [y[1], (-k * (y[0] - x0(t)) - c * (y[1] - v0(t))) / m]  # noqa: E731
        y = [0.0, 0.0]
        out = np.empty((2, r.t.size))
        marks = [0.0, T / 2, T, 0.4]
        for a, b in zip(marks[:-1], marks[1:]):
            sel = (r.t >= a) & (r.t <= b)
            # rtol 1e-11: the oracle's own error ~3e-12 of the peak, against the 1e-8 asked
            s = solve_ivp(rhs, (a, b), y, method="Radau", rtol=1e-11, atol=1e-16, dense_output=True)
            out[:, sel] = s.sol(r.t[sel])
            y = s.y[:, -1]
        assert np.max(np.abs(r.x[0] - out[0])) <= 1e-8 * np.max(np.abs(out[0])), kind
        assert np.allclose(r.x0, [x0(t) for t in r.t], rtol=0, atol=1e-12 * max(abs(x0(t)) for t in r.t)), kind
    with pytest.raises(ModelError, match="jumps"):
        respond(model, net, deg, [Excitation("base_displacement", None, "rectangular", A, T)])
