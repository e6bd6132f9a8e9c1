"""Independent numeric cross-checks: numpy eigenvalues, scipy solve_ivp, python-control."""
from __future__ import annotations

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp
from scipy.linalg import matrix_balance

from derive.core.solution import evaluate_terms, state_matrix


def _sorted(z):
    z = np.asarray(z, dtype=complex)
    return z[np.lexsort((z.imag, z.real))]


@pytest.mark.parametrize("which", ["paper_analysis", "three_analysis"])
def test_roots_are_the_state_matrix_eigenvalues(which, request):
    a = request.getfixturevalue(which)
    eig = np.linalg.eigvals(state_matrix(a.numeric.network))
    assert_allclose(_sorted(a.spectrum.roots), _sorted(eig), rtol=1e-9)


def _forcing(model, net, variant):
    """y' = A y + f(t), with f built from the loads directly (independent of derive's complex amplitudes)."""
    n = model.n
    idx = {m: i for i, m in enumerate(model.mass_names)}
    mass = np.array([float(net.M[i, i]) for i in range(n)])
    b0 = np.array([float(x) for x in net.b0]) / mass
    c0 = np.array([float(x) for x in net.c0]) / mass
    loads = [(ld.kind, idx.get(ld.on), float(ld.amplitude), float(ld.omega), ld.shape, float(ld.phase))
             for ld in variant.loads]

    def f(t):
        g = np.zeros(n)
        for kind, j, A, w, shape, ph in loads:
            s, c = np.sin(w * t + ph), np.cos(w * t + ph)
            if kind == "base_acceleration":
                # x0'' = A sin -> x0' = -A/w cos, x0 = -A/w^2 sin (and the cos analogue)
                x0d, x0 = (-A / w * c, -A / w**2 * s) if shape == "sin" else (A / w * s, -A / w**2 * c)
                g += b0 * x0d + c0 * x0
            else:
                amp = A / mass[j] if kind == "force" else A
                g[j] += amp * (s if shape == "sin" else c)
        return np.concatenate([np.zeros(n), g])

    return f


@pytest.mark.slow
@pytest.mark.parametrize("which", ["paper_analysis", "three_analysis"])
@pytest.mark.parametrize("k", [0, 1])  # each variant a test of its own (Radau is slow): two workers share them
def test_general_solution_matches_solve_ivp(which, k, request):
    a = request.getfixturevalue(which)
    model, net = a.model, a.numeric.network
    A = state_matrix(net)
    assert len(model.variants) == 2, "one test per variant: extend k"
    for v in model.variants[k:k + 1]:
        t = np.linspace(0.0, 1.0, 201)
        gs = a.general_solution(v.name, t)
        f = _forcing(model, net, v)
        y0 = np.array([float(x) for x in v.x_init + v.v_init])
        # rtol 1e-9: the oracle's own error <= 1.3e-10 of the peak (measured on both models against the
        # modal solution; 1e-10 gave ~1e-11 at 1.7x the steps), two orders below the 1e-8 asked
        ref = solve_ivp(lambda tt, y: A @ y + f(tt), (0.0, 1.0), y0, method="Radau", t_eval=t,
                        rtol=1e-9, atol=1e-15, jac=A)
        assert ref.success
        scale = np.max(np.abs(ref.y[: model.n]), axis=1, keepdims=True)
        assert_allclose(gs.x / scale, ref.y[: model.n] / scale, rtol=0, atol=1e-8)
        vscale = np.max(np.abs(ref.y[model.n:]), axis=1, keepdims=True)
        assert_allclose(gs.v / vscale, ref.y[model.n:] / vscale, rtol=0, atol=1e-8)
        assert_allclose(gs.x[:, 0], [float(x) for x in v.x_init], atol=1e-15)


def test_expm_path_agrees_with_the_modal_path(paper_analysis):
    import derive.core.solution as sol

    a = paper_analysis
    v = a.model.variants[1]
    t = np.linspace(0, 2, 50)
    modal = a.general_solution(v.name, t)
    A = state_matrix(a.numeric.network)
    xp0, vp0 = evaluate_terms(a.steady[v.name].terms, a.model.coordinates, np.zeros(1))
    yh0 = -np.concatenate([xp0[:, 0], vp0[:, 0]])
    yh = np.array([sol._expm(A * tk) @ yh0 for tk in t]).T
    x = modal.x_steady + yh[:2]
    assert_allclose(x, modal.x, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("which", ["paper_analysis", "three_analysis"])
def test_frequency_response_matches_python_control(which, request):
    a = request.getfixturevalue(which)
    net, n = a.numeric.network, a.model.n
    A = state_matrix(net)
    mass = np.array([float(net.M[i, i]) for i in range(n)])
    b0 = np.array([float(x) for x in net.b0]) / mass
    c0 = np.array([float(x) for x in net.c0]) / mass
    # inputs: unit force on each mass, then base displacement x0 and velocity x0' (both driven)
    Bf = np.vstack([np.zeros((n, n)), np.diag(1.0 / mass)])
    # Balanced realisation: the raw [x, v] one is badly scaled (roots up to 3e5) and python-control's
    # answer from it is only good to ~2e-9 at 8e3 rad/s, against exact rational arithmetic (derive: 1e-16).
    Ab, Tb = matrix_balance(A)
    Ti = np.linalg.inv(Tb)
    Cx = np.hstack([np.eye(n), np.zeros((n, n))]) @ Tb
    sys = control.ss(Ab, Ti @ Bf, Cx, np.zeros((n, n)))
    w = np.logspace(-1, 4, 400)
    fr = a.frequency_response(w)
    resp = sys.frequency_response(w)
    H = np.asarray(resp.complex).reshape(n, n, w.size)  # (output, input, freq)
    for j in range(n):
        assert_allclose(fr.H[j], H[:, j, :], rtol=1e-10, atol=0)
    # base: g = b0 x0' + c0 x0 with x0 = X e^{iwt}: input vector (c0 + i w b0)
    sysb = control.ss(Ab, Ti @ np.vstack([np.zeros((n, 1)), c0[:, None]]), Cx, np.zeros((n, 1)))
    sysd = control.ss(Ab, Ti @ np.vstack([np.zeros((n, 1)), b0[:, None]]), Cx, np.zeros((n, 1)))
    Hc = np.asarray(sysb.frequency_response(w).complex).reshape(n, w.size)
    Hd = np.asarray(sysd.frequency_response(w).complex).reshape(n, w.size)
    assert_allclose(fr.base_motion, Hc + 1j * w * Hd, rtol=1e-10)
    assert_allclose(fr.H[n], -(Hc + 1j * w * Hd) / w**2, rtol=1e-10)


def test_transmitted_force_at_low_frequency_is_the_static_load(paper_analysis):
    # a static unit force on any mass is carried entirely by the base elements
    fr = paper_analysis.frequency_response(np.array([1e-6]))
    assert_allclose(np.abs(fr.transmitted[:2, 0]), 1.0, rtol=1e-6)


def test_reduction_curve_matches_the_exact_value(paper_analysis, three_analysis):
    for a in (paper_analysis, three_analysis):
        r = a.reduction
        cur = a.reduction_curve(np.array([float(r.omega)]))
        assert_allclose(cur.c[0], float(r.c), rtol=1e-10)
        assert_allclose(cur.b[0], float(r.b), rtol=1e-10)


def test_frequency_response_against_exact_rational_arithmetic(paper_analysis):
    import sympy as sp

    a = paper_analysis
    net = a.numeric.network
    w = np.array([0.37, 15.7, 62.8, 7938.7, 2.5e5])
    fr = a.frequency_response(w)
    for k, wk in enumerate(w):
        W = sp.Rational(wk)
        X = (net.C - W**2 * net.M + sp.I * W * net.B).inv()
        for i in range(2):
            for j in range(2):
                assert abs(fr.H[j, i, k] - complex(sp.N(X[i, j], 30))) <= 1e-14 * abs(fr.H[j, i, k])
