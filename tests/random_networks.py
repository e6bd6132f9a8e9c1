"""Parameter files for the accuracy tests: a network written from an element list, and a hypothesis strategy of
random networks with massless nodes, inerters and levers (tests/accuracy_test.py against exact rationals,
tests/response_kernel_test.py against 40-digit mpmath). Not a test module: the tests import it
(``pythonpath`` in pyproject.toml).

>>> print(network_toml({"m1": 1.0}, [("spring", "base", "m1", 4.0)]).splitlines()[1:3])
['[masses]', 'm1 = 1.0']
"""
from __future__ import annotations

from hypothesis import strategies as st

import derive

__all__ = ["network_toml", "networks"]


def network_toml(masses: dict, elements: list, nodes=()) -> str:
    """A parameter file of ``masses`` (name: kg) and ``elements`` ``(kind, a, b, value[, ratio])``, each named
    ``e<k>``; the impedance output is the last mass, at 7 rad/s."""
    lines = [f"nodes = {list(nodes)!r}".replace("'", '"'), "[masses]"] + [f"{k} = {v!r}" for k, v in masses.items()]
    for k, (kind, a, b, v, *r) in enumerate(elements):
        lines += ["[[elements]]", f'name = "e{k}"', f'kind = "{kind}"', f'between = ["{a}", "{b}"]', f"value = {v!r}"]
        if r:
            lines.append(f"ratio = {r[0]!r}")
    lines += ["[impedance]", f'output = "{list(masses)[-1]}"', "omega = 7.0"]
    return "\n".join(lines)


@st.composite
def networks(draw, max_masses: int = 4, damping_scales=(1.0,)):
    """Masses (1 to ``max_masses``), springs, dampers, inerters, up to 2 massless nodes and ratios, nothing
    floating: a spanning tree to the base (a node held by a spring), then up to 4 more elements, whose dampers
    are scaled by one of ``damping_scales`` (small scales: lightly damped modes)."""
    n = draw(st.integers(1, max_masses))
    p = draw(st.integers(0, 2))
    masses = [f"m{i + 1}" for i in range(n)]
    nodes = [f"q{i + 1}" for i in range(p)]
    every = ["base", *masses, *nodes]
    val = st.floats(0.5, 20.0).map(lambda x: float(f"{x:.4g}"))
    ratio = st.sampled_from([1.0, 1.0, 0.5, 2.5])
    light = draw(st.sampled_from(list(damping_scales)))
    elems = []
    for k, name in enumerate(masses + nodes):
        kind = "spring" if name in nodes else draw(st.sampled_from(["spring", "damper"]))
        elems.append((kind, draw(st.sampled_from(every[: 1 + k])), name, draw(val) * 100, draw(ratio)))
    for _ in range(draw(st.integers(0, 4))):
        a, b = draw(st.sampled_from(every)), draw(st.sampled_from(every))
        if a != b:
            kind = draw(st.sampled_from(["spring", "damper", "inerter"]))
            elems.append((kind, a, b, draw(val) * (light if kind == "damper" else 1.0),
                          draw(st.sampled_from([1.0, 0.3, 2.0]))))
    return derive.loads(network_toml({m: draw(val) for m in masses}, elems, nodes), source="random.toml")
