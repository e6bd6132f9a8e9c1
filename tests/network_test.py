"""Networks with inerters, massless nodes and area-ratio transformers (issue 11), against independent oracles.

The oracle builds the complex dynamic stiffness of the base and every coordinate straight from the element
list (a few lines of numpy: each element's incidence vector over [x0, x...], with its ratio), and solves it;
it shares nothing with derive's assembly, determinant, adjugate or response code.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import derive
from derive.core.derivation import LAMBDA, numeric
from derive.core.derivation import derive as derive_topology
from derive.errors import ModelError, ParameterError
from derive.core.model import loads

# --------------------------------------------------------------------------- the oracle


def oracle_K(model, w: float) -> tuple[np.ndarray, list[str]]:
    """K_aug(i w) over [base, dofs...]: masses on the diagonal, each element z_e g g^T, g = e_b - r e_a."""
    names = ["base", *model.dofs]
    at = {n: i for i, n in enumerate(names)}
    K = np.zeros((len(names), len(names)), dtype=complex)
    for n, m in model.masses:
        K[at[n], at[n]] += -w * w * float(m)
    for e in model.elements:
        z = {"spring": 1.0, "damper": 1j * w, "inerter": -w * w}[e.kind] * float(e.value)
        g = np.zeros(len(names))
        g[at[e.nodes[1]]] += 1.0
        g[at[e.nodes[0]]] -= float(e.ratio)
        K += z * np.outer(g, g)
    return K, names


def oracle(model, w: float) -> dict[str, np.ndarray]:
    """Receptances (force on dof j -> X_i), motion X_i/X_0, force on the base per unit X_0, and K* at output."""
    K, _ = oracle_K(model, w)
    Kxx, Kx0, K0x, K00 = K[1:, 1:], K[1:, :1], K[:1, 1:], K[0, 0]
    H = np.linalg.inv(Kxx)  # H[i, j]: X_i for a unit force on j
    X = -H @ Kx0[:, 0]  # unit base displacement, base motion prescribed
    FT = -(K0x[0] @ X + K00)  # the force the network puts on the base
    # its terms: at low frequency they nearly cancel, and the float sum is good to u times their size only
    FT_terms = np.abs(K0x[0]) @ np.abs(X) + abs(K00)
    o = model.dofs.index(model.impedance.output)
    m = float(dict(model.masses)[model.impedance.output])
    Kstar = 1.0 / H[o, o] + w * w * m
    return {"H": H, "motion": X, "ft": FT, "ft_terms": FT_terms, "Kstar": Kstar, "ft_force": -(K0x[0] @ H)}


def _close(a, b, rtol=1e-9, scale=None):
    """``a`` within ``rtol`` of ``b``'s largest entry (or of ``scale``, the size of the terms the oracle summed)."""
    a, b = np.asarray(a), np.asarray(b)
    scale = max(np.max(np.abs(b)) if scale is None else scale, 1e-300)
    assert np.all(np.abs(a - b) <= rtol * scale + 1e-300), (a, b)


# --------------------------------------------------------------------------- random networks


@st.composite
def networks(draw):
    n = draw(st.integers(1, 4))
    p = draw(st.integers(0, 2))
    masses = [f"m{i + 1}" for i in range(n)]
    nodes = [f"q{i + 1}" for i in range(p)]
    everything = ["base", *masses, *nodes]
    val = st.floats(0.5, 20.0)
    elems = []
    # a spanning chain to the base, so that nothing floats; each node gets a spring or a damper
    for k, name in enumerate(masses + nodes):
        other = draw(st.sampled_from(everything[: 1 + k]))
        kind = "spring" if name in nodes else draw(st.sampled_from(["spring", "damper"]))
        elems.append((kind, (other, name), draw(val) * 100, draw(st.sampled_from([1.0, 1.0, 0.5, 2.5]))))
    for _ in range(draw(st.integers(0, 4))):
        a, b = draw(st.sampled_from(everything)), draw(st.sampled_from(everything))
        if a != b:
            elems.append((draw(st.sampled_from(["spring", "damper", "inerter"])), (a, b), draw(val),
                          draw(st.sampled_from([1.0, 0.3, 2.0]))))
    lines = [f"nodes = {nodes!r}".replace("'", '"'), "[masses]"]
    lines += [f"{m} = {draw(val):.6g}" for m in masses]
    for k, (kind, (a, b), v, r) in enumerate(elems):
        lines += ["[[elements]]", f'name = "e{k}"', f'kind = "{kind}"', f'between = ["{a}", "{b}"]',
                  f"value = {v:.6g}", f"ratio = {r}"]
    lines += ["[impedance]", f'output = "{masses[-1]}"', "omega = 7.0"]
    return loads("\n".join(lines), source="random.toml")


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(networks())
def test_responses_and_reduction_agree_with_the_oracle(model):
    try:
        a = derive.analyze(model)
    except ModelError:  # e.g. a node whose only stiff connection cancels; not this test's concern
        return
    w = np.array([0.7, 3.1, 11.0, 42.0])
    fr = a.frequency_response(w)
    cur = a.reduction_curve(w)
    n = len(model.dofs)
    for k, wk in enumerate(w):
        o = oracle(model, wk)
        if not np.all(np.isfinite(o["H"])) or np.linalg.cond(oracle_K(model, wk)[0][1:, 1:]) > 1e8:
            continue
        _close(fr.H[:n, :, k].T, o["H"])  # H[channel j, coordinate i]
        _close(fr.base_motion[:, k], o["motion"])
        _close(fr.transmitted[n, k] * -(wk * wk), o["ft"], scale=o["ft_terms"])  # per unit base acceleration
        _close(fr.transmitted[:n, k], o["ft_force"])
        _close(cur.c[k] + 1j * wk * cur.b[k], o["Kstar"])


@pytest.mark.slow
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(networks())
def test_the_steady_state_solves_the_coupled_equations_exactly(model):
    """K(i w) X = F over QQ(i), with F from the loads (a force on a node, a base acceleration)."""
    from derive.core.solution import per_mass_amplitudes, steady_state

    a_load = f'{{ kind = "force", on = "{model.dofs[-1]}", amplitude = 2.0, omega = 5.0 }}'
    text = open_text(model) + f'\n[[variants]]\nname = "v"\nloads = [ {a_load}, ' \
                              '{ kind = "base_acceleration", amplitude = 1.5, omega = 9.0 } ]\n'
    m = loads(text, source="random.toml")
    try:
        num = numeric(m)
        ss = steady_state(m, num.network, num.char, m.variants[0])
    except (ModelError, derive.ResonanceError):
        return
    net = num.network
    for w, lds in ((sp.Integer(5), [m.variants[0].loads[0]]), (sp.Integer(9), [m.variants[0].loads[1]])):
        X = sp.Matrix([t.cos - sp.I * t.sin for name in m.coordinates for t in ss.for_coordinate(name)
                       if t.omega == w])
        K = net.C - w**2 * net.M + sp.I * w * net.B
        Gr, Gi = per_mass_amplitudes(m, net, lds, w)
        F = sp.Matrix([(Gr[i] + sp.I * Gi[i]) * net.load_scale(i) for i in range(net.n)])
        assert sp.expand(K * X - F) == sp.zeros(net.n, 1)
        # and each decoupled equation: Q(i w) X_i = sum_j adj_ij(i w) G_j, G the right-hand sides of the form
        # (forces F_j with adj K / lc for a network; per-mass g_j with adj Z for a plain one)
        lam = sp.I * w
        G = sp.Matrix([Gr[i] + sp.I * Gi[i] for i in range(net.n)])
        assert sp.expand(num.char.Q(lam) * X - num.char.adj_matrix(lam) * G) == sp.zeros(net.n, 1)
        # and F is what the loads are: the force itself on the node, -z0(i w) A / w^2 for the base
        if lds[0].kind == "force":
            j = m.dofs.index(lds[0].on)
            assert F[j] == -sp.I * 2 and all(F[i] == 0 for i in range(net.n) if i != j)
        else:
            x0 = -sp.Rational(3, 2) * (-sp.I) / w**2
            z0 = net.c0 + sp.I * w * net.b0 - w**2 * net.base_inertance
            assert sp.expand(F - z0 * x0) == sp.zeros(net.n, 1)


def open_text(model) -> str:
    """The TOML of a model generated by :func:`networks` (rebuilt from its data)."""
    lines = [f"nodes = {list(model.nodes)!r}".replace("'", '"'), "[masses]"]
    lines += [f"{n} = {float(v)!r}" for n, v in model.masses]
    for e in model.elements:
        lines += ["[[elements]]", f'name = "{e.name}"', f'kind = "{e.kind}"',
                  f'between = ["{e.nodes[0]}", "{e.nodes[1]}"]', f"value = {float(e.value)!r}",
                  f"ratio = {float(e.ratio)!r}"]
    return "\n".join(lines)


# --------------------------------------------------------------------------- identities

MAXWELL = """
nodes = ["p"]
[masses]
m = 2.0
[[elements]]
name = "k"
kind = "spring"
between = ["base", "m"]
value = 1000.0
[[elements]]
name = "k1"
kind = "spring"
between = ["m", "p"]
value = 500.0
[[elements]]
name = "b1"
kind = "damper"
between = ["p", "base"]
value = 20.0
[impedance]
output = "m"
omega = 20.0
"""


def test_a_massless_node_is_the_hand_condensed_maxwell_element():
    """Spring k1 in series with damper b1 through node p: K* = k + k1 b1 s / (k1 + b1 s), order 3, not 4."""
    model = loads(MAXWELL, source="maxwell.toml")
    a = derive.analyze(model)
    assert a.numeric.char.degree == 3  # two coordinates, one massless: 2 + 1 states
    s = sp.Symbol("s")
    k, k1, b1, m = 1000, 500, 20, 2
    # Q is det K / lc with K built by hand
    K = sp.Matrix([[m * s**2 + k + k1, -k1], [-k1, k1 + b1 * s]])
    assert sp.Poly(sp.expand(K.det() / (m * b1)), s).all_coeffs()[::-1] == list(a.numeric.char.delta)
    w = sp.Integer(20)
    Kstar = k + k1 * b1 * sp.I * w / (k1 + b1 * sp.I * w)
    assert a.reduction.c == sp.re(Kstar) and a.reduction.b == sp.im(Kstar) / w
    # and symbolically: c(w) + i w b(w) is the Maxwell form in the symbols
    from derive.core.derivation import OMEGA
    from derive.core.impedance import reduction_symbolic

    c_sym, b_sym = reduction_symbolic(model)
    ks, k1s, b1s = (sp.Symbol(x, positive=True) for x in ("k", "k1", "b1"))
    want = ks + k1s * b1s * sp.I * OMEGA / (k1s + b1s * sp.I * OMEGA)
    assert sp.simplify(c_sym + sp.I * OMEGA * b_sym - want) == 0


def test_an_inerter_to_the_base_is_a_mass_when_the_base_is_fixed_but_not_when_it_moves():
    base = MAXWELL.replace('nodes = ["p"]', "").replace("[masses]\nm = 2.0", "[masses]\nm = 2.0\np = 0.7")
    inert = MAXWELL + '[[elements]]\nname = "bi"\nkind = "inerter"\nbetween = ["base", "p"]\nvalue = 0.7\n'
    a_mass, a_inert = (derive.analyze(loads(t, source="x.toml")) for t in (base, inert))
    assert a_mass.numeric.char.delta == a_inert.numeric.char.delta  # same K(lambda): same Q exactly
    w = np.array([5.0, 30.0])
    f1, f2 = a_mass.frequency_response(w), a_inert.frequency_response(w)
    _close(f1.H[:2], f2.H[:2])  # receptances (base fixed) agree
    assert np.max(np.abs(f1.base_motion - f2.base_motion)) > 1e-3  # base-excited motion does not
    _close(f2.base_motion[:, 1], oracle(loads(inert, source="x.toml"), 30.0)["motion"])


def test_adjugate_times_K_is_det_K_over_the_polynomial_ring():
    """Symbolic topology with a node, an inerter and a ratio: adj(K) K = det(K) I exactly (force form: / lc)."""
    text = MAXWELL + ('[[elements]]\nname = "bi"\nkind = "inerter"\nbetween = ["m", "p"]\nvalue = 0.3\n'
                      'ratio = 2.0\n')
    d = derive_topology(loads(text, source="x.toml"))
    lam = LAMBDA
    net = d.network
    K = net.M * lam**2 + net.B * lam + net.C
    Q = d.char.Q(lam)
    adj = d.char.adj_matrix(lam)
    assert sp.simplify(adj * K - Q * sp.eye(net.n)) == sp.zeros(net.n, net.n)
    assert sp.simplify(K.det() / sp.Poly(K.det(), lam).LC() - Q) == 0
    # the inerter gives node p inertia: M = [[m + 4 bi, -2 bi], [-2 bi, bi]], det M = m bi > 0, order 4
    assert sp.Poly(Q, lam).degree() == 4


@pytest.mark.parametrize("text,rule", [
    ('nodes = ["p"]\n[masses]\nm = 1.0\n[[elements]]\nname = "k"\nkind = "spring"\nbetween = ["base", "m"]\n'
     'value = 1.0\n', "node 'p' is connected to nothing"),
    ('nodes = ["p"]\n[masses]\nm = 1.0\n[[elements]]\nname = "k"\nkind = "spring"\nbetween = ["base", "m"]\n'
     'value = 1.0\n[[elements]]\nname = "i"\nkind = "inerter"\nbetween = ["m", "p"]\nvalue = 1.0\n',
     "has nothing but inerters"),
    ('[masses]\nm = 1.0\n[[elements]]\nname = "k"\nkind = "spring"\nbetween = ["base", "m"]\nvalue = 1.0\n'
     'ratio = 0.0\n', "elements[0].ratio: must be > 0"),
    ('[masses]\nm = 1.0\n[[elements]]\nname = "k"\nkind = "spring"\nbetween = ["base", "m"]\nvalue = 1.0\n'
     'ratio = -2.0\n', "elements[0].ratio: must be > 0"),
    ('[masses]\nm = 1.0\n[[elements]]\nname = "k"\nkind = "spring"\nbetween = ["base", "m"]\nvalue = 1.0\n'
     'ratio = nan\n', "elements[0].ratio: must be a finite number"),
    ('nodes = ["p"]\n[masses]\nm = 1.0\n[[elements]]\nname = "k"\nkind = "inerter"\nbetween = ["p", "p"]\n'
     'value = 1.0\n', "connects 'p' to itself"),
    ('nodes = ["m"]\n[masses]\nm = 1.0\n', "duplicate name 'm'"),
    ('nodes = ["p"]\n[masses]\nm = 1.0\n[[elements]]\nname = "k"\nkind = "spring"\nbetween = ["base", "m"]\n'
     'value = 1.0\n[[elements]]\nname = "k2"\nkind = "spring"\nbetween = ["m", "p"]\nvalue = 1.0\n'
     '[[variants]]\nloads = [ { kind = "specific_force", on = "p", amplitude = 1.0, omega = 1.0 } ]\n',
     "'p' is a massless node: a specific force"),
])
def test_invalid_networks_are_refused_in_one_line(text, rule):
    with pytest.raises(ParameterError, match=None) as exc:
        loads(text, source="bad.toml")
    assert rule in str(exc.value) and str(exc.value).startswith("bad.toml: ") and "\n" not in str(exc.value)


def test_a_floating_subnetwork_through_a_node_is_refused():
    text = ('nodes = ["p"]\n[masses]\nm = 1.0\nn = 1.0\n[[elements]]\nname = "k"\nkind = "spring"\n'
            'between = ["base", "m"]\nvalue = 1.0\n[[elements]]\nname = "k2"\nkind = "spring"\n'
            'between = ["n", "p"]\nvalue = 1.0\n')
    with pytest.raises(ModelError, match="no path from n, p to the base"):
        loads(text, source="bad.toml")


def test_plain_networks_keep_their_per_mass_forms(paper):
    """Nothing changes for the paper's kind of network: no nodes, the per-mass coefficients, Q of degree 2N."""
    a = derive.analyze(paper)
    assert paper.is_plain and a.numeric.network.plain and a.numeric.char.degree == 4
    assert "b12" in a.numeric.coefficients


@pytest.mark.slow
def test_general_solution_with_inerters_agrees_with_an_ode_solver():
    """An inerter between two masses (M not diagonal): the general solution against scipy's Radau."""
    from scipy.integrate import solve_ivp

    text = ('[masses]\nm1 = 1.0\nm2 = 2.0\n[[elements]]\nname = "k1"\nkind = "spring"\nbetween = ["base", "m1"]\n'
            'value = 400.0\n[[elements]]\nname = "b1"\nkind = "damper"\nbetween = ["m1", "m2"]\nvalue = 3.0\n'
            '[[elements]]\nname = "k2"\nkind = "spring"\nbetween = ["m1", "m2"]\nvalue = 900.0\n'
            '[[elements]]\nname = "i"\nkind = "inerter"\nbetween = ["m1", "m2"]\nvalue = 0.5\nratio = 1.5\n'
            '[[variants]]\nname = "v"\nloads = [ { kind = "force", on = "m2", amplitude = 4.0, omega = 6.0 } ]\n'
            'initial = { x = [0.01, -0.02], v = [0.0, 0.1] }\n')
    model = loads(text, source="i.toml")
    a = derive.analyze(model)
    t = np.linspace(0, 2.0, 201)
    gs = a.general_solution("v", t)
    net = a.numeric.network
    M, B, C = (np.array(x.tolist(), dtype=float) for x in (net.M, net.B, net.C))

    def f(tt, y):
        F = np.array([0.0, 4.0 * math.sin(6.0 * tt)])
        return np.concatenate([y[2:], np.linalg.solve(M, F - B @ y[2:] - C @ y[:2])])

    # the oracle at rtol 1e-9: its own error ~1e-10 of the peak, four orders below the 1e-6 asked
    ref = solve_ivp(f, (0, 2.0), [0.01, -0.02, 0.0, 0.1], method="Radau", t_eval=t, rtol=1e-9, atol=1e-13)
    _close(gs.x, ref.y[:2], rtol=1e-6)


def test_the_hydromount_preset_reproduces_the_closed_form_dynamic_stiffness():
    """K*(s) = k_r + b_r s + A_p^2 (I C2 s^2 + R C2 s + 1)/(I C1 C2 s^2 + R C1 C2 s + C1 + C2) (docs/hydromount.md),
    from the reduction of the preset (entered with a lever of ratio A_p/A_i), symbolically and in numbers."""
    from derive.core.derivation import OMEGA
    from derive.core.impedance import reduction_symbolic

    model = derive.preset("hydromount")
    c_sym, b_sym = reduction_symbolic(model)
    kr, br, k1, k2, bf, mf = (sp.Symbol(x, positive=True) for x in ("k_r", "b_r", "k_1", "k_2", "b_f", "m_f"))
    s = sp.I * OMEGA
    r = 60  # A_p / A_i, the preset's ratio
    # the closed form with A_i^2/C1 = k1, A_i^2/C2 = k2, R A_i^2 = bf, I A_i^2 = rho l A_i = mf
    Ai2 = sp.Symbol("A_i2", positive=True)
    C1, C2, R, I = Ai2 / k1, Ai2 / k2, bf / Ai2, mf / Ai2
    Ap2 = r**2 * Ai2
    want = kr + br * s + Ap2 * (I * C2 * s**2 + R * C2 * s + 1) / (I * C1 * C2 * s**2 + R * C1 * C2 * s + C1 + C2)
    assert sp.simplify(c_sym + s * b_sym - want) == 0
    # the numbers: the physical parameters of the preset's comment
    vals = {"k_r": 2.0e5, "b_r": 100.0, "A_p": 3.0e-3, "A_i": 5.0e-5, "rho": 1000.0, "l": 0.15, "C1": 4.0e-11,
            "C2": 1.0e-9, "R": 1.6e8}
    a = derive.analyze(model)
    Ip = vals["rho"] * vals["l"] / vals["A_i"]
    for f_hz in (1.0, 8.0, 12.0, 20.0, 50.0):
        w = 2 * math.pi * f_hz
        sl = 1j * w
        K = vals["k_r"] + vals["b_r"] * sl + vals["A_p"] ** 2 * (Ip * vals["C2"] * sl**2 + vals["R"] * vals["C2"] * sl + 1) / (
            Ip * vals["C1"] * vals["C2"] * sl**2 + vals["R"] * vals["C1"] * vals["C2"] * sl + vals["C1"] + vals["C2"])
        cur = a.reduction_curve(np.array([w]))
        _close(cur.c[0] + 1j * w * cur.b[0], K, rtol=1e-9)


def test_the_hydromount_base_motion_differs_from_the_paper_style_mass_only_scheme():
    """docs/hydromount.md: the fluid's inertia as a mass (the paper's scheme) gives the same K* with the base
    fixed, but a different base-excited motion; derive's inerter agrees with the oracle."""
    model = derive.preset("hydromount")
    a = derive.analyze(model)
    # the mass-only scheme, referred to the top plate: m_f' = I A_p^2 on y, k1' = A_p^2/C1, k2', b_f'
    r2 = 3600.0
    mass_only = loads(f"""
[masses]
engine = 40.0
y = {7.5e-3 * r2!r}
[[elements]]
name = "k_r"
kind = "spring"
between = ["base", "engine"]
value = 2.0e5
[[elements]]
name = "b_r"
kind = "damper"
between = ["base", "engine"]
value = 100.0
[[elements]]
name = "k_1"
kind = "spring"
between = ["engine", "y"]
value = {62.5 * r2!r}
[[elements]]
name = "k_2"
kind = "spring"
between = ["base", "y"]
value = {2.5 * r2!r}
[[elements]]
name = "b_f"
kind = "damper"
between = ["base", "y"]
value = {0.4 * r2!r}
[impedance]
output = "engine"
omega = 62.832
""", source="mass_only.toml")
    b = derive.analyze(mass_only)
    w = np.array([20.0, 62.832, 120.0])
    ka, kb = a.reduction_curve(w), b.reduction_curve(w)
    _close(ka.c + 1j * w * ka.b, kb.c + 1j * w * kb.b, rtol=1e-9)  # same K* with the base fixed
    ta, tb = a.frequency_response(w).base_motion[0], b.frequency_response(w).base_motion[0]
    assert np.max(np.abs(ta - tb) / np.abs(tb)) > 0.05  # the engine's X/X0 differs
    for k, wk in enumerate(w):
        _close(ta[k], oracle(model, wk)["motion"][0])


MASSLESS_IVP = """
nodes = ["p", "q"]
[masses]
m1 = 1.5
m2 = 0.8
[[elements]]
name = "k1"
kind = "spring"
between = ["base", "m1"]
value = 900.0
[[elements]]
name = "ka"
kind = "spring"
between = ["m1", "p"]
value = 400.0
[[elements]]
name = "ba"
kind = "damper"
between = ["p", "base"]
value = 12.0
[[elements]]
name = "kb"
kind = "spring"
between = ["m1", "q"]
value = 300.0
ratio = 2.0
[[elements]]
name = "kc"
kind = "spring"
between = ["q", "m2"]
value = 500.0
[[elements]]
name = "b2"
kind = "damper"
between = ["m2", "base"]
value = 3.0
[[elements]]
name = "in"
kind = "inerter"
between = ["m1", "m2"]
value = 0.4
[[variants]]
name = "v"
loads = [ { kind = "force", on = "m2", amplitude = 4.0, omega = 6.0 },
          { kind = "base_acceleration", amplitude = 2.0, omega = 15.0, shape = "cos" } ]
initial = { x = [0.01, -0.02, 0.004], v = [0.0, 0.1] }
"""


@pytest.mark.slow
def test_general_solution_with_massless_nodes_agrees_with_radau():
    """A massless node with a damper (one state) and one with springs only (none): the minimal realisation
    against scipy's Radau on the descriptor form, integrated from the same consistent initial state."""
    from scipy.integrate import solve_ivp

    model = loads(MASSLESS_IVP, source="ivp.toml")
    a = derive.analyze(model)
    assert a.numeric.char.degree == 5  # 2 masses (4 states) + p (1) + q (0)
    t = np.linspace(0, 1.5, 151)
    gs = a.general_solution("v", t)
    net = a.numeric.network
    M, B, C = (np.array(x.tolist(), dtype=float) for x in (net.M, net.B, net.C))
    m0, b0, c0 = (np.array([float(v) for v in x]) for x in (net.base_inertance, net.b0, net.c0))
    # base: x0'' = 2 cos(15 t), x0' = 2/15 sin(15 t), x0 = -2/225 cos(15 t) (zero mean, as derive's loads)

    def forcing(tt):
        x0dd, x0d, x0 = 2 * math.cos(15 * tt), 2 / 15 * math.sin(15 * tt), -2 / 225 * math.cos(15 * tt)
        return np.array([0.0, 4.0 * math.sin(6 * tt), 0.0, 0.0]) + m0 * x0dd + b0 * x0d + c0 * x0

    # descriptor form in the oracle's own way: masses' (x, v), p's x; q from its static equation
    iq, ip = 3, 2

    def q_of(x, f):  # row q: C[q,:] x = f_q (no mass, no damper)
        rest = [0, 1, 2]
        return (f[iq] - C[iq, rest] @ x[rest]) / C[iq, iq]

    def rhs(tt, y):
        f = forcing(tt)
        x = np.zeros(4)
        x[:3] = y[:3]
        x[iq] = q_of(x, f)
        v = np.zeros(4)
        v[:2] = y[3:5]
        # row p: B[p,p] v_p + B[p,:2] v_m + C[p,:] x = f_p
        v[ip] = (f[ip] - C[ip] @ x - B[ip, :2] @ v[:2]) / B[ip, ip]
        acc = np.linalg.solve(M[:2, :2], f[:2] - B[:2] @ v - C[:2] @ x)
        return np.concatenate([v[:3], acc])

    y0 = [0.01, -0.02, 0.004, 0.0, 0.1]
    # the oracle at rtol 1e-9: its own error ~1e-10 of the peak, four orders below the 1e-6 asked (1e-11: over
    # twice the time for nothing the check can see)
    ref = solve_ivp(rhs, (0, 1.5), y0, method="Radau", t_eval=t, rtol=1e-9, atol=1e-14)
    _close(gs.x[:3], ref.y[:3], rtol=1e-6)
    # q follows statically
    f_all = np.array([forcing(tt) for tt in t]).T
    q = np.array([q_of(np.concatenate([gs.x[:3, k], [0.0]]), f_all[:, k]) for k in range(t.size)])
    _close(gs.x[3], q, rtol=1e-6)


def test_an_initial_value_for_a_node_that_is_no_state_is_refused():
    bad = MASSLESS_IVP.replace("x = [0.01, -0.02, 0.004]", "x = [0.01, -0.02, 0.004, 0.5]")
    a = derive.analyze(loads(bad, source="ivp.toml"))
    with pytest.raises(ModelError, match=r"initial.x\[3\] \(q\): the position of a massless node is not a state"):
        a.general_solution("v", np.linspace(0, 1, 11))


def test_the_json_of_a_network_keeps_its_keys_and_adds_the_nodes():
    import json

    model = loads(MASSLESS_IVP, source="ivp.toml")
    doc = json.loads(derive.to_json(derive.analyze(model)))
    assert doc["schema"] == "derive.results/1" and doc["model"]["nodes"] == ["p", "q"]
    assert [e.get("ratio") for e in doc["model"]["elements"]][3] == 2.0 and "ratio" not in doc["model"]["elements"][0]
    mats = doc["matrices"]
    assert len(mats["M"]) == len(mats["M"][0]) == 4 and len(mats["m0"]) == 4
    delta = doc["characteristic"]["Delta"]
    assert len(delta) == 6 and delta[-1] == 1.0 and len(doc["characteristic"]["roots"]) == 5
    assert doc["coefficients"] == {}  # no per-mass form
    coords = {t["coordinate"] for t in doc["variants"]["v"]["terms"]}
    assert coords == {"x1", "x2", "p", "q"}


def test_the_fraction_free_route_agrees_with_sympys_domain_matrix_determinant():
    """The symbolic Q of a network (FLINT Bareiss + exact gcds) against SymPy's DomainMatrix det / lc."""
    from derive.core.derivation import characteristic

    text = MAXWELL + ('[[elements]]\nname = "bi"\nkind = "inerter"\nbetween = ["base", "p"]\nvalue = 0.3\n'
                      'ratio = 2.5\n')
    d = derive_topology(loads(text, source="x.toml"))
    oracle_char = characteristic(d.network)  # the DomainMatrix route
    assert len(d.char.delta) == len(oracle_char.delta)
    for a_, b_ in zip(d.char.delta, oracle_char.delta):
        assert sp.cancel(a_ - b_) == 0
    for i in range(2):
        for j in range(2):
            for a_, b_ in zip(d.char.adj[i][j], oracle_char.adj[i][j]):
                assert sp.cancel(a_ - b_) == 0
