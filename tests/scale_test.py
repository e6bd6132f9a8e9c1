"""The core that scales (issue 10): the matrix-tree derivation against DomainMatrix, numbers against symbols,
large networks through the pipeline, and the correctness regressions an independent check found."""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import derive
from derive.core import derivation as dv
from derive.core.response import _by_polynomials, _by_solves, polynomial_table
from derive.core.solution import state_matrix
from derive.core.spectrum import spectrum


def chain(n: int, *, dampers_only: bool = False) -> str:
    """base - m1 - ... - mn, a spring and a damper per link (values varied so no two modes coincide)."""
    lines = [f'title = "chain of {n}"', "[masses]"] + [f"m{i} = {1 + (7 * i) % 11}.5" for i in range(1, n + 1)]
    prev = "base"
    for i in range(1, n + 1):
        kinds = [("b", "damper", 40 + 13 * i)] if dampers_only else [("k", "spring", 2e4 * (1 + i % 3)),
                                                                       ("b", "damper", 30 + 7 * i)]
        for p, kind, v in kinds:
            lines += ["[[elements]]", f'name = "{p}{i}"', f'kind = "{kind}"', f'between = ["{prev}", "m{i}"]',
                      f"value = {float(v)}"]
        prev = f"m{i}"
    lines += ["[[variants]]", 'name = "I"', f'loads = [{{ kind = "force", on = "m{n}", amplitude = 1.0, omega = 3.0 }}, '
              '{ kind = "base_acceleration", amplitude = 0.5, omega = 7.0 }]']
    return "\n".join(lines) + "\n"


@st.composite
def topologies(draw):
    """Random connected networks of 1..4 masses with parallel elements and links between any nodes."""
    n = draw(st.integers(1, 4))
    masses = [f"m{i + 1}" for i in range(n)]
    nodes = ["base", *masses]
    elements = []
    for i, m in enumerate(masses):  # a spanning tree to the base
        elements.append((draw(st.sampled_from(["spring", "damper"])), draw(st.sampled_from(nodes[: i + 1])), m))
    for _ in range(draw(st.integers(0, 4))):
        a, b = draw(st.lists(st.sampled_from(nodes), min_size=2, max_size=2, unique=True))
        elements.append((draw(st.sampled_from(["spring", "damper"])), a, b))
    return tuple(masses), tuple((f"e{k}", kind, (a, b)) for k, (kind, a, b) in enumerate(elements))


@pytest.mark.slow
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(topologies())
def test_matrix_tree_derivation_equals_the_domainmatrix_determinant_and_adjugate(topology):
    masses, elements = topology
    d = dv._derive_topology(topology)
    ref = dv.characteristic(d.network)  # fraction-free determinant and adjugate over the polynomial ring
    assert all(sp.expand(a - b) == 0 for a, b in zip(d.char.delta, ref.delta))
    for i in range(len(masses)):
        for j in range(len(masses)):
            assert all(sp.expand(a - b) == 0 for a, b in zip(d.char.adj[i][j], ref.adj[i][j]))


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(topologies(), st.randoms(use_true_random=False))
def test_numbers_equal_the_symbols_evaluated(topology, rnd):
    masses, elements = topology
    lines = ["[masses]"] + [f"{m} = {rnd.choice(['0.5', '2', '13.5', '70'])}" for m in masses]
    for name, kind, (a, b) in elements:
        lines += ["[[elements]]", f'name = "{name}"', f'kind = "{kind}"', f'between = ["{a}", "{b}"]',
                  f"value = {rnd.choice(['10.0', '250.0', '4e3', '1.5e5'])}"]
    model = derive.loads("\n".join(lines))
    a = derive.analyze(model)
    sub = {s: model.values()[k] for k, s in a.derivation.symbols.items()}
    assert tuple(x.xreplace(sub) for x in a.derivation.char.delta) == tuple(a.numeric.char.delta)
    n = model.n
    for i in range(n):
        for j in range(n):
            assert tuple(x.xreplace(sub) for x in a.derivation.char.adj[i][j]) == tuple(a.numeric.char.adj[i][j])


def test_numbers_never_build_the_symbolic_derivation(monkeypatch):
    def refuse(*_a, **_k):
        raise AssertionError("the symbolic derivation was built")

    monkeypatch.setattr(dv, "_derive_topology", refuse)
    a = derive.analyze(derive.loads(chain(12)))
    assert derive.to_json(a) and a.spectrum.stable
    a.frequency_response()


def test_a_twelve_mass_chain_against_independent_numerics():
    a = derive.analyze(derive.loads(chain(12)))
    A = state_matrix(a.numeric.network)
    eig = np.sort_complex(np.linalg.eigvals(A))
    ours = np.sort_complex(np.array(a.spectrum.roots))
    assert np.allclose(ours, eig, rtol=1e-9, atol=1e-9)
    coeffs = np.poly(A)[::-1]  # characteristic polynomial of the state matrix in doubles
    assert np.allclose([float(x) for x in a.numeric.char.delta], coeffs, rtol=1e-7)
    assert a.stability.hurwitz == a.spectrum.stable is True
    # steady state: K(i w) X = F solved in doubles
    w = 3.0
    net = a.numeric.network
    M, B, C = (np.array(x.tolist(), dtype=float) for x in (net.M, net.B, net.C))
    F = np.zeros(12, dtype=complex)
    F[11] = -1j  # sin(3 t) = Re(-i e^{3 i t})
    X = np.linalg.solve(C - w**2 * M + 1j * w * B, F)
    ours = {t.coordinate: complex(float(t.cos), -float(t.sin)) for t in a.steady["I"].terms if float(t.omega) == w}
    assert np.allclose([ours[f"x{i + 1}"] for i in range(12)], X, rtol=1e-10)


def test_zero_roots_of_any_multiplicity_are_exactly_zero():
    """Before: spectrum([0, 0, 0, 1]) gave -1.15e-61 i, kind 'imaginary'."""
    for k in range(1, 6):
        sp_ = spectrum([0] * k + [1])
        assert [(m.root, m.multiplicity, m.kind) for m in sp_.modes] == [(0j, k, "zero")]
    sp_ = spectrum([0, 0, 2, 3, 1])  # l^2 (l + 1)(l + 2)
    assert sorted((m.root, m.multiplicity) for m in sp_.modes if m.root == 0) == [(0j, 2)]


def _bounded_free_motion(a) -> bool:
    """Independent oracle: every imaginary-axis eigenvalue of the state matrix is semisimple (numpy ranks)."""
    A = state_matrix(a.numeric.network)
    lam = np.linalg.eigvals(A)
    if np.any(lam.real > 1e-9):
        return False
    for z in {complex(round(x.real, 6), round(x.imag, 6)) for x in lam if abs(x.real) < 1e-9}:
        alg = int(np.sum(np.abs(lam - z) < 1e-6))
        geo = A.shape[0] - np.linalg.matrix_rank(A - z * np.eye(A.shape[0]), tol=1e-8)
        if geo != alg:
            return False
    return True


@pytest.mark.parametrize("text,bounded", [
    (chain(3, dampers_only=True), True),  # three masses joined only by dampers: x drifts to a constant
    ("[masses]\nm1 = 1.0\nm2 = 1.0\n" + "".join(
        f'[[elements]]\nname = "k{i}"\nkind = "spring"\nbetween = ["base", "m{i}"]\nvalue = 4.0\n' for i in (1, 2)),
     True),  # two equal undamped oscillators: (l^2 + 4)^2, semisimple
    ('[masses]\nm1 = 1.0\n[[elements]]\nname = "k"\nkind = "spring"\nbetween = ["base", "m1"]\nvalue = 0.0\n',
     False),  # a zero spring: a free mass, x = a + b t
])
def test_marginal_stability_is_decided_from_the_network(text, bounded):
    """Before: repeated zero roots (masses joined only by dampers) were classified 'unstable'."""
    a = derive.analyze(derive.loads(text))
    assert _bounded_free_motion(a) is bounded
    assert a.spectrum.marginal is bounded and not a.spectrum.stable
    assert a.spectrum.classification == ("marginally stable" if bounded else "unstable")
    if bounded:
        w = derive.core.analysis.frequency_grid(a)
        assert w[0] > 1e-6  # before: a grid from 1e-62 rad/s (a zero root taken for an oscillation)


def test_responses_near_an_undamped_resonance_of_another_part():
    """Before: within 1e-8 of an undamped resonance, channels the resonant mode does not involve had O(1)
    errors, and at it every channel was inf/nan. m2 (undamped, 2 rad/s) is not coupled to m1."""
    text = ('[masses]\nm1 = 1.0\nm2 = 1.0\n'
            '[[elements]]\nname = "k1"\nkind = "spring"\nbetween = ["base", "m1"]\nvalue = 9.0\n'
            '[[elements]]\nname = "b1"\nkind = "damper"\nbetween = ["base", "m1"]\nvalue = 0.5\n'
            '[[elements]]\nname = "k2"\nkind = "spring"\nbetween = ["base", "m2"]\nvalue = 4.0\n')
    a = derive.analyze(derive.loads(text))
    w = np.array([2.0 * (1 - 1e-9), 2.0, 2.0 * (1 + 1e-8), 1.0])
    fr = a.frequency_response(w)
    exact = 1 / (9.0 - w**2 + 0.5j * w)  # m1 alone
    assert np.allclose(fr.H[0, 0], exact, rtol=1e-12, atol=0)
    assert np.all(fr.H[0, 1] == 0) and np.all(fr.H[1, 0] == 0)
    assert np.isinf(fr.H[1, 1][1]) and not np.isnan(fr.H).any()
    assert np.allclose(fr.H[1, 1][[0, 2, 3]], 1 / (4.0 - w[[0, 2, 3]] ** 2), rtol=1e-6)


@pytest.mark.parametrize("n", [3, 5])
def test_the_two_frequency_response_routes_agree(n):
    a = derive.analyze(derive.loads(chain(n)))
    net, char = a.numeric.network, a.numeric.char
    w = np.logspace(-1, 3.5, 400)
    P, mp = _by_polynomials(polynomial_table(char, net, a.model.mass_names), w, n)
    S, ms = _by_solves(net, w, None)
    assert np.allclose(P, S, rtol=1e-11, atol=0) and np.allclose(mp, ms, rtol=1e-11, atol=0)


@pytest.mark.slow
def test_a_twelve_mass_chain_report_is_readable(tmp_path):
    """The whole pipeline at N = 12: Q (over 10^6 terms in the symbols) is summarised, never derived."""
    import re
    import shutil

    from derive.core.derivation import term_counts
    from derive.outputs.report import write_report

    model = derive.loads(chain(12), source=str(tmp_path / "chain12.toml"))
    a = derive.analyze(model)
    formats = ("md", "tex", "pdf") if shutil.which("latexmk") else ("md", "tex")
    write_report(a, tmp_path / "r", formats)
    md = (tmp_path / "r" / "report.md").read_text()
    counts = term_counts(model)
    assert f"$Q$ has {sum(counts)} terms in all" in md and "derivation.char.delta[k]" in md
    for k in (0, 12, 24):  # each Delta_k with its term count and its exact value
        assert re.search(rf"^\| {k} \| {counts[k]} \| \$", md, flags=re.M), k
    assert "derivation" not in a.__dict__  # the report did not derive the symbols
    assert "inf" not in md.replace("infinite", "")  # minors beyond the double range keep their exponent
