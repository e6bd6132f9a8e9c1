"""Random vibration (issue 21) against independent oracles: the SDOF's exact spectral integrals (Miles'
equation with its damping term), and quad integration of |H|^2 G with H from equations written here by hand."""
from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

from derive import loads
from derive.core import derivation as dv
from derive.core.transient.random_vibration import PSD, psd_from, respond
from derive.errors import ParameterError

# the shared networks of shock_test (pytest imports test modules by path, not as a package)
_spec = importlib.util.spec_from_file_location("shock_test", Path(__file__).with_name("shock_test.py"))
_shock = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_shock)
NETWORK, P, _chain, _sdof = _shock.NETWORK, _shock.P, _shock._chain, _shock._sdof


def test_sdof_flat_psd_matches_miles_and_the_exact_relative_integral():
    """Flat base-acceleration PSD G on [fa, fb]: relative displacement variance G (1/(8 zeta wn^3) minus the two
    tails), absolute acceleration G pi fn (1 + 4 zeta^2) / (4 zeta) (Miles' equation, exact with its damping
    term) minus the tails; the tails are the asymptotes of |H|^2 beyond the band (1/wn^4 below, 1/w^4 and
    (2 zeta fn / f)^2 above), good to 1e-10 of the total here."""
    m, k, zeta, G = 2.0, 8000.0, 0.02, 0.5
    wn = math.sqrt(k / m)
    fn = wn / (2 * math.pi)
    model, net, _ = _sdof(m, k, 2 * zeta * math.sqrt(k * m))
    fa, fb = fn * 1e-4, fn * 1e4
    num = dv.numeric(model)
    r = respond(model, net, num.char, [("base_acceleration", None, PSD.of([[fa, G], [fb, G]]))])
    rel = G * (1 / (8 * zeta * wn**3) - fa / wn**4 - 1 / (3 * (2 * math.pi) ** 4 * fb**3))
    acc = G * (math.pi * fn * (1 + 4 * zeta**2) / (4 * zeta) - fa - 4 * zeta**2 * fn**2 / fb)
    assert r.rms[0].relative_displacement == pytest.approx(math.sqrt(rel), rel=1e-9)
    assert r.rms[0].acceleration == pytest.approx(math.sqrt(acc), rel=1e-9)
    miles = math.sqrt(math.pi / 2 * fn * (1 / (2 * zeta)) * G)  # the textbook approximation
    assert r.rms[0].acceleration == pytest.approx(miles, rel=2 * zeta**2 + 1e-6)
    # the transmitted force of a base-excited SDOF is m times the absolute acceleration
    assert r.force_rms == pytest.approx(m * r.rms[0].acceleration, rel=1e-9)


def _quad_rms(H, psd: PSD, marks: list[float]) -> float:
    """sqrt of sum over segments of integral |H(2 pi f)|^2 G(f) df, in log f, resonances as breakpoints."""
    total = 0.0
    for a, b in zip(psd.hz[:-1], psd.hz[1:]):
        pts = [math.log(f) for f in marks if a < f < b]
        val, err = quad(lambda u: abs(H(2 * math.pi * math.exp(u))) ** 2 * psd(np.array([math.exp(u)]))[0]
                        * math.exp(u), math.log(a), math.log(b), points=pts or None, limit=800, epsabs=0,
                        epsrel=1e-12)
        total += val
    return math.sqrt(total)


@pytest.mark.slow
def test_chain_under_two_uncorrelated_psds_matches_quad():
    n = 3
    model, m, K, Cm, k1, c1 = _chain(n)
    num = dv.numeric(model)
    force_psd = PSD.of([[2.0, 4.0], [30.0, 9.0], [200.0, 0.5]])
    base_psd = PSD.of([[1.0, 0.02], [15.0, 0.02], [400.0, 1e-4]])
    r = respond(model, num.network, num.char, [("force", "m2", force_psd), ("base_acceleration", None, base_psd)])
    z0 = lambda w: np.array([k1 + 1j * w * c1, 0, 0])  # noqa: E731
    Kw = lambda w: K + 1j * w * Cm - w**2 * np.diag(m)  # noqa: E731
    Xf = lambda w: np.linalg.solve(Kw(w), np.array([0, 1.0, 0]))  # noqa: E731
    Xb = lambda w: np.linalg.solve(Kw(w), z0(w) * (-1 / w**2))  # per unit base acceleration: x0 = -1/w^2
    lam = np.roots([float(c) for c in reversed(num.char.delta)])
    marks = sorted({abs(z) / (2 * math.pi) for z in lam if z.imag > 0})
    for i in range(n):
        for what, fX, fB in (("displacement", lambda X, w: X, lambda w: 0.0),
                             ("relative_displacement", lambda X, w: X, lambda w: -1 / w**2),
                             ("acceleration", lambda X, w: -w**2 * X, lambda w: 0.0)):
            hf = lambda w: fX(Xf(w)[i], w)  # noqa: E731
            hb = lambda w: fX(Xb(w)[i], w) - (fB(w) if what == "relative_displacement" else 0.0)  # noqa: E731
            want = math.hypot(_quad_rms(hf, force_psd, marks), _quad_rms(hb, base_psd, marks))
            assert getattr(r.rms[i], what) == pytest.approx(want, rel=1e-8), (i, what)
    ft_f = lambda w: z0(w) @ Xf(w)  # noqa: E731
    ft_b = lambda w: z0(w) @ Xb(w) - (k1 + 1j * w * c1) * (-1 / w**2)  # noqa: E731
    want = math.hypot(_quad_rms(ft_f, force_psd, marks), _quad_rms(ft_b, base_psd, marks))
    assert r.force_rms == pytest.approx(want, rel=1e-8)


def test_mount_with_nodes_and_inerter_matches_quad():
    """The mount of shock_test (inerter, lever, Maxwell node, springs-only node), its equations in the frequency
    domain written by hand, under a base-acceleration PSD."""
    model = loads(NETWORK)
    num = dv.numeric(model)
    psd = PSD.of([[3.0, 0.1], [40.0, 0.3], [300.0, 0.01]])
    r = respond(model, num.network, num.char, [("base_acceleration", None, psd)])
    p = P
    ks = p["k_s1"] * p["k_s2"] / (p["k_s1"] + p["k_s2"])

    def solve(w):
        s = 1j * w
        A = np.array([[-w**2 * p["m"] + s * p["c_r"] + p["k_r"] + p["r"] ** 2 * p["k_f"] + p["k_n"] + ks,
                       -p["r"] * p["k_f"], -p["k_n"]],
                      [-p["r"] * p["k_f"], -w**2 * p["b_f"] + s * p["c_f"] + p["k_f"], 0],
                      [-p["k_n"], 0, p["k_n"] + s * p["c_n"]]])
        X0 = -1 / w**2
        rhs = np.array([p["k_r"] + s * p["c_r"] + ks, -w**2 * p["b_f"] + s * p["c_f"], s * p["c_n"]]) * X0
        X = np.linalg.solve(A, rhs)
        xs = (p["k_s1"] * X0 + p["k_s2"] * X[0]) / (p["k_s1"] + p["k_s2"])
        ft = ((p["k_r"] + s * p["c_r"]) * (X[0] - X0) + (-w**2 * p["b_f"] + s * p["c_f"]) * (X[1] - X0)
              + s * p["c_n"] * (X[2] - X0) + p["k_s1"] * (xs - X0))
        return X, X0, ft

    lam = np.roots([float(c) for c in reversed(num.char.delta)])
    marks = sorted({abs(z) / (2 * math.pi) for z in lam if z.imag > 0})
    assert r.rms[0].displacement == pytest.approx(_quad_rms(lambda w: solve(w)[0][0], psd, marks), rel=1e-8)
    assert r.rms[0].relative_displacement == pytest.approx(
        _quad_rms(lambda w: solve(w)[0][0] - solve(w)[1], psd, marks), rel=1e-8)
    assert r.rms[0].acceleration == pytest.approx(_quad_rms(lambda w: -w**2 * solve(w)[0][0], psd, marks), rel=1e-8)
    assert r.force_rms == pytest.approx(_quad_rms(lambda w: solve(w)[2], psd, marks), rel=1e-8)


def test_psd_is_log_log_between_points_and_zero_outside():
    psd = PSD.of([[1.0, 1e-2], [10.0, 1e-4]])
    f = np.array([0.5, 1.0, math.sqrt(10.0), 10.0, 20.0])
    assert np.allclose(psd(f), [0.0, 1e-2, 1e-3, 1e-4, 0.0], rtol=1e-13, atol=0)


def test_psd_rules(tmp_path):
    for value, key, rule in (([[1.0, 1.0]], "psd", "at least two"), ([[1.0, 1.0], [1.0, 2.0]], "psd[1]", "increase"),
                             ([[0.0, 1.0], [1.0, 2.0]], "psd[0]", "> 0"), ([[1.0, -1.0], [2.0, 2.0]], "psd[0]", "> 0"),
                             ([[1.0, 1.0], ["a", 2.0]], "psd[1]", "pair of numbers")):
        with pytest.raises(ParameterError) as e:
            psd_from(value, "f.toml", "psd")
        assert str(e.value).startswith(f"f.toml: {key}: ") and rule in str(e.value), str(e.value)
    (tmp_path / "p.csv").write_text("hz,G\n1,0.01\n2,0\n")
    with pytest.raises(ParameterError, match=r"p\.csv: row 3: PSD value 0 must be > 0"):
        psd_from("p.csv", "f.toml", "psd_file", base=str(tmp_path))


def test_response_psds_integrate_to_the_rms_values():
    """The response PSDs on a fine log grid, integrated by the trapezoid rule, give the RMS values (to the rule's
    accuracy on 200,000 points)."""
    from derive.core.transient.random_vibration import response_psd

    model, *_ = _chain(2)
    num = dv.numeric(model)
    loads_ = [("base_acceleration", None, PSD.of([[2.0, 0.05], [50.0, 0.05], [300.0, 0.002]]))]
    r = respond(model, num.network, num.char, loads_)
    f = np.geomspace(2.0, 300.0, 200_001)
    S = response_psd(model, num.network, num.char, loads_, f)
    var = np.trapezoid(S, f, axis=1) if hasattr(np, "trapezoid") else np.trapz(S, f, axis=1)
    want = [r.rms[0].displacement, r.rms[1].displacement, r.rms[0].relative_displacement,
            r.rms[1].relative_displacement, r.rms[0].acceleration, r.rms[1].acceleration, r.force_rms]
    assert np.allclose(np.sqrt(var), want, rtol=1e-5)
