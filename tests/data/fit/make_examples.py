"""How the example rig measurements here were made (run it to remake them): the hydromount preset's network
with other values than the file's ("the part on the rig"), K* by numpy from the element list (not derive's
code), 1 % relative noise (seeded), rounded as a rig's export is. ``hydromount_rig.csv``: 45 points, 1-50 Hz;
``hydromount_amplitudes.csv``: the same part at three amplitudes, its track damping and rubber stiffness
growing with the amplitude (a real mount's do)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
#: the part on the rig: what a fit of the hydromount preset should find
TRUE = {"k_r": 2.4e5, "b_r": 150.0, "k_1": 55.0, "k_2": 2.5, "b_f": 0.3, "m_f": 8.5e-3}
#: the hydromount's elements (name, kind, between, ratio) and its mass, as in derive/presets/hydromount.toml
ELEMENTS = [("k_r", "spring", ("base", "engine"), 1.0), ("b_r", "damper", ("base", "engine"), 1.0),
            ("k_1", "spring", ("engine", "fluid"), 60.0), ("k_2", "spring", ("base", "fluid"), 60.0),
            ("b_f", "damper", ("base", "fluid"), 60.0), ("m_f", "inerter", ("base", "fluid"), 60.0)]


def kstar(elements, dofs, output, values, w):
    """K*(w) at ``output`` with the base fixed, without the output's own mass: the Schur complement of
    sum over elements of z(w) g g^T, g the element's incidence on (x_b - r x_a), z = k, i w b or -w^2 b_in."""
    n = len(dofs)
    idx = {d: i for i, d in enumerate(dofs)}
    K = np.zeros((w.size, n, n), complex)
    for name, kind, (a, b), r in elements:
        g = np.zeros(n)
        if b != "base":
            g[idx[b]] += 1.0
        if a != "base":
            g[idx[a]] -= r
        z = {"spring": np.ones_like(w), "damper": 1j * w, "inerter": -w**2 + 0j}[kind] * values[name]
        K += z[:, None, None] * np.outer(g, g)[None]
    o = idx[output]
    rest = [i for i in range(n) if i != o]
    if not rest:
        return K[:, o, o]
    sol = np.linalg.solve(K[:, rest][:, :, rest], K[:, rest, o][:, :, None])
    return K[:, o, o] - (K[:, o, rest][:, None, :] @ sol)[:, 0, 0]


def _rows(k, hz):
    return [f"{f:.4g},{abs(x):.5g},{np.degrees(np.angle(x)):.4g}" for f, x in zip(hz, k)]


def main() -> None:
    rng = np.random.default_rng(2026)
    hz = np.geomspace(1.0, 50.0, 45)
    w = 2 * np.pi * hz
    noise = lambda: 1 + 0.01 * (rng.standard_normal(hz.size) + 1j * rng.standard_normal(hz.size))  # noqa: E731
    k = kstar(ELEMENTS, ["engine", "fluid"], "engine", TRUE, w) * noise()
    (HERE / "hydromount_rig.csv").write_text("# rig measurement, 1 mm amplitude (illustrative, see make_examples.py)\n"
                                             "hz,stiffness,loss_angle_deg\n" + "\n".join(_rows(k, hz)) + "\n")
    lines = ["hz,stiffness,loss_angle_deg,amplitude"]
    for amp, grow in ((1e-4, 0.8), (5e-4, 1.0), (1e-3, 1.3)):
        vals = dict(TRUE, b_f=TRUE["b_f"] * grow, k_r=TRUE["k_r"] * (1.1 - 0.1 * grow))
        k = kstar(ELEMENTS, ["engine", "fluid"], "engine", vals, w) * noise()
        lines += [f"{row},{amp:g}" for row in _rows(k, hz)]
    (HERE / "hydromount_amplitudes.csv").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
