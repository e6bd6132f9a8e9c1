"""What an engine-mount engineer reads off a network: |K*| and the loss angle with the notch and the peak,
and the same mount entered as the paper's mass-only scheme, to show where that scheme is wrong.

The mass-only scheme (docs/hydromount.md, section 4) takes the fluid's inertia as a mass on its node. In derive's terms:
every inerter with one end at the base becomes a mass of the same value on its other end. With the base fixed
that is the same K(lambda) (so the same K*, exactly); with the base moving it is not.

>>> from derive import analyze, preset
>>> sc = stiffness_curve(analyze(preset("hydromount")))
>>> [round(f, 1) for f in sc.notches_hz], [round(f, 1) for f in sc.peaks_hz]
([6.3], [16.9])
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import sympy as sp

from .analysis import Analysis, analyze, frequency_grid
from .curves import SchemeComparison, StiffnessCurve
from .model import Model
from .verdicts import extremum_indices

__all__ = ["stiffness_curve", "mass_only_model", "scheme_comparison", "has_base_inerters"]


def _refine(f: np.ndarray, y: np.ndarray, i: int) -> float:
    """The extremum near grid point ``i`` by a parabola through its neighbours in log f."""
    x = np.log(f[i - 1: i + 2])
    a, b, _ = np.polyfit(x, y[i - 1: i + 2], 2)
    return float(np.exp(-b / (2 * a))) if a != 0 else float(f[i])


def stiffness_curve(a: Analysis, omega: np.ndarray | None = None) -> StiffnessCurve:
    """|K*(w)| and the loss angle at the impedance output over the analysis grid, notches and peaks located."""
    w = frequency_grid(a) if omega is None else np.asarray(omega, dtype=float)
    cur = a.reduction_curve(w)
    f = w / (2 * np.pi)
    mod, loss = cur.modulus, cur.loss_angle_deg
    with np.errstate(divide="ignore"):
        lm = np.log(mod)
    # |K*| = 0 somewhere (an output held by nothing but an inerter of value 0): no notch or peak to locate
    highs, lows = extremum_indices(lm) if np.all(np.isfinite(lm)) else ((), ())
    li = int(np.argmax(loss))
    peak = (_refine(f, loss, li), float(loss[li])) if 0 < li < f.size - 1 else None
    return StiffnessCurve(cur.output, f, mod, loss, tuple(_refine(f, lm, i) for i in lows),
                          tuple(_refine(f, lm, i) for i in highs), peak)


def has_base_inerters(model: Model) -> bool:
    return any(e.kind == "inerter" and "base" in e.nodes for e in model.elements)


def mass_only_model(model: Model) -> Model:
    """The same network with each inerter to the base taken as a mass on its other end (the paper's scheme)."""
    extra: dict[str, sp.Rational] = {}
    elements = []
    for e in model.elements:
        if e.kind == "inerter" and "base" in e.nodes:
            node = e.nodes[1] if e.nodes[0] == "base" else e.nodes[0]
            extra[node] = extra.get(node, sp.S.Zero) + e.value * (e.ratio**2 if e.nodes[1] == "base" else 1)
        else:
            elements.append(e)
    masses = tuple((n, v + extra.pop(n, sp.S.Zero)) for n, v in model.masses)
    became = tuple((n, extra[n]) for n in model.nodes if n in extra)
    nodes = tuple(n for n in model.nodes if n not in extra)
    return replace(model, masses=masses + became, nodes=nodes, elements=tuple(elements),
                   title=model.title + " (mass-only scheme)")


def scheme_comparison(a: Analysis, omega: np.ndarray | None = None) -> SchemeComparison:
    """|K*| and the output's |X/X0| of the network and of its mass-only scheme on one grid."""
    w = frequency_grid(a) if omega is None else np.asarray(omega, dtype=float)
    b = analyze(mass_only_model(a.model))
    o = a.model.dofs.index(a.model.impedance.output)
    ob = b.model.dofs.index(a.model.impedance.output)
    ka, kb = a.reduction_curve(w), b.reduction_curve(w)
    ta, tb = a.frequency_response(w).base_motion[o], b.frequency_response(w).base_motion[ob]
    return SchemeComparison(a.model.impedance.output, w / (2 * np.pi), ka.modulus, kb.modulus, np.abs(ta),
                            np.abs(tb))
