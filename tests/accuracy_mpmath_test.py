"""Accuracy at a lightly damped resonance (issue 20), checked by a second, independent oracle: mpmath.

tests/accuracy_test.py checks these networks against our own exact oracle (FLINT over QQ(i)). Here K(i w) is
built again from the element list alone (each element's incidence vector with its ratio, its impedance
k, i w b or -w^2 m) in mpmath at 50 digits, at the exact float frequency, and solved by mpmath's LU: nothing is
shared with derive, nor with the FLINT oracle. The tolerance is what a backward-stable evaluation allows,
100 u kappa_1(K(i w)) against the scale of the quantity's own parts (the receptances' largest entry; the sum
of the base elements' force moduli for a transmitted force), and for N <= 4 (the polynomial route, which
evaluates the exact value at the float) 1e-13 relative.
"""
from __future__ import annotations

from fractions import Fraction

import mpmath
import numpy as np
import pytest

import derive

U = np.finfo(float).eps / 2
DIGITS = 50


def _chain(n: int, damper: float = 1e-6) -> str:
    """n masses in a chain of springs from the base, one light damper between m1 and m2: its top mode has a
    damping ratio of 1.7e-8 (the networks of tests/accuracy_test.py)."""
    masses = [1.0, 2.0, 1.0, 3.0, 1.0]
    lines = ["nodes = []", "[masses]"] + [f"m{i} = {masses[(i - 1) % 5]!r}" for i in range(1, n + 1)]
    els = [("spring", "base", "m1", 1000.0)] + [("spring", f"m{i}", f"m{i + 1}", 500.0) for i in range(1, n)]
    els.append(("damper", "m1", "m2", damper))
    for k, (kind, a, b, v) in enumerate(els):
        lines += ["[[elements]]", f'name = "e{k}"', f'kind = "{kind}"', f'between = ["{a}", "{b}"]', f"value = {v!r}"]
    lines += ["[impedance]", f'output = "m{n}"', "omega = 7.0"]
    return "\n".join(lines)


def _mp(x) -> mpmath.mpf:
    """A model's value (an exact rational: 45.4 is 227/5) at the working precision."""
    q = Fraction(x)
    return mpmath.mpf(q.numerator) / q.denominator


def mp_responses(model, w: float) -> dict:
    """Every response at the float ``w`` by mpmath (``DIGITS`` digits), in derive's layout.

    ``H[j, i]``: X_i for a unit force on coordinate j, the last row per unit base acceleration; ``ft`` the
    force on the base for each (the last: per unit base acceleration); ``forces`` the sum of the moduli of
    the base elements' forces in each channel; ``kappa`` = kappa_1(K(i w)); ``base`` the largest entry of
    K's base column (the load of the base channel, per unit base displacement).
    """
    with mpmath.workdps(DIGITS):
        W = mpmath.mpf(w)  # the float exactly
        names = ["base", *model.dofs]
        at = {nm: i for i, nm in enumerate(names)}
        m = len(names)
        Ka = mpmath.zeros(m, m)
        for nm, ms in model.masses:
            Ka[at[nm], at[nm]] -= W**2 * _mp(ms)
        elems = []
        for e in model.elements:
            v = _mp(e.value)
            g = [mpmath.mpf(0)] * m
            g[at[e.nodes[1]]] += 1
            g[at[e.nodes[0]]] -= _mp(e.ratio)
            z = {"spring": v, "damper": mpmath.mpc(0, W * v), "inerter": -W**2 * v}[e.kind]
            elems.append((z, g))
            for i in range(m):
                for j in range(m):
                    Ka[i, j] += z * g[i] * g[j]
        n = m - 1
        K = Ka[1:, 1:]
        s = -1 / W**2  # base displacement per unit base acceleration
        out = {"H": np.empty((n + 1, n), dtype=complex), "ft": np.empty(n + 1, dtype=complex),
               "forces": np.zeros(n + 1)}
        Kinv = mpmath.zeros(n, n)
        for c in range(n + 1):
            if c < n:  # a unit force on coordinate c, the base still
                x0, b = mpmath.mpf(0), mpmath.matrix([1 if i == c else 0 for i in range(n)])
            else:  # a unit base displacement: K x = -K_x0
                x0, b = mpmath.mpf(1), mpmath.matrix([-Ka[i + 1, 0] for i in range(n)])
            x = mpmath.lu_solve(K, b)
            y = [x0] + [x[i] for i in range(n)]
            f = mpmath.mpc(0)
            for z, g in elems:
                if g[0] == 0:
                    continue
                fe = z * mpmath.fsum(g[i] * y[i] for i in range(m))  # the element's force
                f -= g[0] * fe
                out["forces"][c] += float(abs(fe) * abs(g[0]))
            k = s if c == n else 1
            out["H"][c] = [complex(k * x[i]) for i in range(n)]
            out["ft"][c] = complex(k * f)
            if c < n:
                for i in range(n):
                    Kinv[i, c] = x[i]
            else:
                out["forces"][c] *= float(abs(s))
        out["kappa"] = float(mpmath.mnorm(K, 1) * mpmath.mnorm(Kinv, 1))
        out["base"] = float(max(abs(Ka[i + 1, 0]) for i in range(n)))
    return out


def _resonances(a) -> np.ndarray:
    """Every oscillatory mode's natural frequency as derive gives it, its float neighbours and 1e-8 off."""
    w0 = np.array([m.natural_frequency for m in a.spectrum.oscillatory()])
    return np.concatenate([w0, np.nextafter(w0, 0), np.nextafter(w0, np.inf), w0 * (1 + 1e-8), w0 * (1 - 1e-8)])


@pytest.mark.slow
@pytest.mark.parametrize("n", [2, 3, 5, 6])  # N <= 4: the polynomial route; N > 4: the solves route
def test_a_lightly_damped_resonance_agrees_with_mpmath(n):
    model = derive.loads(_chain(n))
    a = derive.analyze(model)
    top = max(a.spectrum.oscillatory(), key=lambda m: m.damping_ratio)
    assert 1.6e-8 < top.damping_ratio < 1.8e-8  # the mode
    w = _resonances(a)
    fr = a.frequency_response(w)
    assert list(fr.names) == list(model.dofs)
    worst = 0.0
    for k, wk in enumerate(w):
        o = mp_responses(model, wk)
        assert o["kappa"] > 1e7  # at a resonance: a backward-stable solve alone is good to u kappa only
        tol = 100 * U * o["kappa"]
        H, ft = fr.H[:, :, k], fr.transmitted[:, k]
        rel = np.max(np.abs(H[:n] - o["H"][:n])) / np.max(np.abs(o["H"][:n]))
        assert rel <= tol, ("receptances", wk, rel, tol)
        base_scale = max(np.max(np.abs(o["H"][n])), np.max(np.abs(o["H"][:n])) * o["base"] / wk**2)
        assert np.max(np.abs(H[n] - o["H"][n])) <= tol * base_scale, ("base channel", wk)
        assert np.all(np.abs(ft - o["ft"]) <= tol * o["forces"]), ("transmitted", wk, ft, o["ft"])
        if n <= 4:  # the polynomials: the exact value at the float, rounded
            assert np.allclose(H, o["H"], rtol=1e-13, atol=0), wk
            assert np.allclose(ft, o["ft"], rtol=1e-13, atol=0), wk
        worst = max(worst, rel / (U * o["kappa"]))
    assert worst <= 100


def test_the_mpmath_oracle_solves_a_one_mass_oscillator_in_closed_form():
    """The oracle itself against the closed form of one mass on a spring and a damper, z = k + i w b: for a unit
    force X = 1 / (z - w^2 m) and the force on the base z X; per unit base acceleration (a displacement of
    -1 / w^2) X = -z / (w^2 (z - w^2 m)) and the force on the base z (X - x0)."""
    text = "\n".join(["nodes = []", "[masses]", "m1 = 45.4", "[[elements]]", 'name = "k"', 'kind = "spring"',
                      'between = ["base", "m1"]', "value = 64800.0", "[[elements]]", 'name = "b"',
                      'kind = "damper"', 'between = ["base", "m1"]', "value = 1.2e-7", "[impedance]",
                      'output = "m1"', "omega = 7.0"])
    model = derive.loads(text)
    w = 37.7798
    o = mp_responses(model, w)
    with mpmath.workdps(DIGITS):
        W, m, c, b = mpmath.mpf(w), mpmath.mpf(227) / 5, mpmath.mpf(64800), mpmath.mpf(12) / 10**8
        z = c + mpmath.mpc(0, W * b)  # the two elements' impedance
        x = 1 / (z - W**2 * m)
        want_h = [complex(x), complex(-z * x / W**2)]  # the base channel: x = z / (z - w^2 m) per unit displacement
        want_ft = [complex(z * x), complex(-(z * z * x - z) / W**2)]  # z (x1 - x0) on the base
    assert np.allclose(o["H"][:, 0], want_h, rtol=1e-15, atol=0)
    assert np.allclose(o["ft"], want_ft, rtol=1e-15, atol=0)
