"""Hypothesis: random positive networks of 1..3 masses go through the whole core without surprises."""
from __future__ import annotations

import numpy as np
import sympy as sp
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import derive
from derive.core.solution import state_matrix


@st.composite
def networks(draw):
    n = draw(st.integers(1, 3))
    masses = [f"m{i + 1}" for i in range(n)]
    val = st.sampled_from(["0.05", "0.5", "1", "3.7", "20", "150", "2e3", "4.5e4", "1e5"])
    lines = ["[masses]"] + [f"{m} = {draw(val)}" for m in masses]
    elements = []
    # a spanning chain to the base so that every mass is connected, then random extras
    nodes = ["base", *masses]
    for i, m in enumerate(masses):
        other = draw(st.sampled_from(nodes[: i + 1]))
        elements.append((draw(st.sampled_from(["spring", "damper"])), other, m))
    for _ in range(draw(st.integers(0, 3))):
        a, b = draw(st.lists(st.sampled_from(nodes), min_size=2, max_size=2, unique=True))
        elements.append((draw(st.sampled_from(["spring", "damper"])), a, b))
    # at least one spring to the base so there is no rigid-body drift... and a damper so it is stable
    elements.append(("spring", "base", masses[-1]))
    elements.append(("damper", "base", masses[0]))
    for k, (kind, a, b) in enumerate(elements):
        lines += ["[[elements]]", f'name = "e{k}"', f'kind = "{kind}"', f'between = ["{a}", "{b}"]', f"value = {draw(val)}"]
    j = draw(st.sampled_from(masses))
    w = draw(st.sampled_from(["0.7", "6.3", "31.4", "200"]))
    lines += ["[[variants]]", 'name = "v"',
              f'loads = [{{ kind = "force", on = "{j}", amplitude = 1.0, omega = {w} }},'
              f' {{ kind = "base_acceleration", amplitude = 0.5, omega = 3.0, shape = "cos" }}]']
    return "\n".join(lines)


# found by hypothesis: m3's mode (948.7 rad/s) is damped only through two 0.05 N/m springs, Re = -8.5e-32:
# at 30 digits its real part came out 0 ("marginal") while the exact Hurwitz test said stable
WEAKLY_COUPLED = "\n".join([
    "[masses]", "m1 = 0.05", "m2 = 150", "m3 = 0.05",
    *(f'[[elements]]\nname = "{nm}"\nkind = "{k}"\nbetween = ["{a}", "{b}"]\nvalue = {v}' for nm, k, a, b, v in (
        ("e0", "spring", "base", "m1", "0.05"), ("e1", "spring", "m1", "m2", "0.05"),
        ("e2", "spring", "m2", "m3", "0.05"), ("e3", "spring", "base", "m3", "4.5e4"),
        ("e4", "damper", "base", "m1", "0.05"))),
    '[[variants]]', 'name = "v"',
    'loads = [{ kind = "force", on = "m1", amplitude = 1.0, omega = 0.7 }, '
    '{ kind = "base_acceleration", amplitude = 0.5, omega = 3.0, shape = "cos" }]'])


def test_a_root_whose_real_part_is_below_30_digits():
    a = derive.analyze(derive.loads(WEAKLY_COUPLED))
    assert a.stability.hurwitz and a.spectrum.stable
    fast = max(a.spectrum.roots, key=lambda r: abs(r.imag))
    assert -1e-31 < fast.real < -1e-32 and abs(abs(fast.imag) - 948.6838250966443) < 1e-9


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(networks())
@example(WEAKLY_COUPLED)
def test_random_networks(text):
    model = derive.loads(text)
    a = derive.analyze(model)
    n = model.n
    assert len(a.spectrum.roots) == 2 * n
    eig = np.linalg.eigvals(state_matrix(a.numeric.network))
    scale = max(1.0, np.max(np.abs(eig)))
    left = list(eig)
    for r in a.spectrum.roots:  # match as multisets; repeated roots perturb eigenvalues by ~sqrt(eps)
        k = int(np.argmin([abs(r - e) for e in left]))
        assert abs(r - left.pop(k)) <= 1e-6 * scale
    # the Hurwitz verdict (necessary and sufficient) agrees with the roots
    assert a.stability.hurwitz == a.spectrum.stable
    # a sufficient test that holds implies its property
    if a.stability.verdict("hutchinson_kurtz"):
        assert a.spectrum.all_real and not a.spectrum.repeated
    if n >= 2 and a.stability.verdict("xie_nie"):
        assert a.spectrum.stable
    # the steady state satisfies K(i w) X = F at each frequency (numeric, independent of the adjugate path)
    net = a.numeric.network
    M, B, C = (np.array(x.tolist(), dtype=float) for x in (net.M, net.B, net.C))
    ss = a.steady["v"]
    if ss is not None:
        for w in {float(t.omega) for t in ss.terms}:
            X = np.array([t.cos - sp.I * t.sin for t in ss.terms if float(t.omega) == w], dtype=complex)
            Kw = C - w**2 * M + 1j * w * B
            F = np.zeros(n, dtype=complex)
            for ld in model.variants[0].loads:
                if float(ld.omega) != w:
                    continue
                if ld.kind == "force":
                    F[model.mass_names.index(ld.on)] += -1j * float(ld.amplitude)
                else:  # cos base acceleration A: x0 = -A/w^2
                    x0 = -float(ld.amplitude) / w**2
                    F += (np.array([float(x) for x in net.c0]) + 1j * w * np.array([float(x) for x in net.b0])) * x0
            # backward error, per row: float rounding of K X is ~eps |K||X|, which near a resonance (|X| >> |F|)
            # exceeds any tolerance taken relative to F alone (a zero entry of F had 1e-12 absolute)
            bound = 1e-10 * (np.abs(Kw) @ np.abs(X) + np.abs(F))
            assert np.all(np.abs(Kw @ X - F) <= bound), (np.abs(Kw @ X - F), bound)
    doc = a.as_dict()
    assert doc["schema"] == "derive.results/1"
