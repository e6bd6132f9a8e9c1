"""Plain-text summary of an analysis for the terminal (``derive analyze``)."""
from __future__ import annotations

import math

from ..core.analysis import Analysis
from ..core.model import STANDARD_GRAVITY, UNITS
from ..core.notation import plain

__all__ = ["summary"]


def _g(x, digits: int = 10) -> str:
    return "undefined" if x is None else f"{float(x):.{digits}g}"


def _freq(w, hz: bool, digits: int = 6) -> str:
    """A frequency given in rad/s, as the file's unit writes it (Hz files: Hz, with rad/s beside)."""
    if w is None:
        return "undefined"
    if not hz:
        return f"{_g(w, digits)} rad/s"
    return f"{_g(float(w) / (2 * math.pi), digits)} Hz ({_g(w, digits)} rad/s)"


def _mm(x: float) -> str:
    return f"{1e3 * x:.4g} mm"


def _acc(x: float) -> str:
    return f"{x:.4g} m/s^2 ({x / STANDARD_GRAVITY:.3g} g)"


def _load_case(a: Analysis, name: str) -> list[str]:
    """The peaks (transient) or RMS values (random) of a variant without a steady state, per mass."""
    m = a.model
    doc = a.load_cases[name].as_dict()
    label = dict(zip(m.coordinates, m.mass_names))
    if "peaks" in doc:
        t_end = m.settings.t_end
        window = f"0 .. {_g(t_end, 4)} s" if t_end is not None else "the default window (the report gives it)"
        out = [f"  peaks over {window} (displacement relative to the base; acceleration absolute):"]
        for p in doc["peaks"]:
            out.append(f"    {p['coordinate']} ({label.get(p['coordinate'], p['coordinate'])}): "
                       f"max |x - x0| = {_mm(p['relative_displacement'])} at {1e3 * p['time_relative_displacement']:.4g} ms, "
                       f"max |x''| = {_acc(p['acceleration'])} at {1e3 * p['time_acceleration']:.4g} ms")
        f = doc["transmitted_force"]
        out.append(f"    transmitted force: peak {f['peak']:.4g} N at {1e3 * f['time']:.4g} ms")
        return out
    out = ["  RMS values (3-sigma in brackets):"]
    for r in doc["rms"]:
        out.append(f"    {r['coordinate']} ({label.get(r['coordinate'], r['coordinate'])}): "
                   f"displacement {_mm(r['displacement'])} [{_mm(3 * r['displacement'])}], "
                   f"relative {_mm(r['relative_displacement'])} [{_mm(3 * r['relative_displacement'])}], "
                   f"acceleration {_acc(r['acceleration'])} [{_acc(3 * r['acceleration'])}]")
    f = doc["transmitted_force"]["rms"]
    out.append(f"    transmitted force: {f:.4g} N RMS [{3 * f:.4g} N]")
    return out


def summary(a: Analysis) -> str:
    """A readable overview: coefficients, Q, roots, stability verdicts, steady states or load-case peaks and
    RMS values, reduction. Frequencies in the file's unit (``[analysis] frequency_unit``)."""
    m = a.model
    hz = m.settings.frequency_unit == "Hz"
    out = [m.title, "=" * len(m.title), f"source: {m.source}", ""]
    out.append("Masses: " + ", ".join(f"{n} = {_g(v)} kg" for n, v in m.masses))
    if m.nodes:
        out.append("Massless nodes: " + ", ".join(m.nodes))
    for e in m.elements:
        lever = f" (acts on {e.nodes[1]} - {_g(e.ratio, 6)} {e.nodes[0]})" if e.ratio != 1 else ""
        out.append(f"  {e.kind:6s} {e.name:>8s}: {e.nodes[0]} -- {e.nodes[1]}, {_g(e.value)} {UNITS[e.kind]}{lever}")
    items = list(a.numeric.coefficients.items())
    if items:
        out += ["", "Per-mass coefficients (paper's form (1)-(2)):"]
    else:
        out += ["", f"Force form (inerters, massless nodes or ratios): Q(lambda) = det K(lambda) / its leading "
                    f"coefficient, order {a.numeric.char.degree} for {len(m.dofs)} coordinates"]
    for k in range(0, len(items), 4):
        out.append("  " + "   ".join(f"{n} = {_g(v)}" for n, v in items[k:k + 4]))
    out += ["", "Characteristic polynomial Q(lambda):"]
    out += [f"  Delta_{k} = {_g(v, 16)}" for k, v in enumerate(a.numeric.char.delta)]
    out += ["", f"Roots ({a.spectrum.classification}):"]
    for md in a.spectrum.modes:
        r = md.root
        extra = (f"tau = {_g(md.time_constant, 6)} s" if md.kind == "real"
                 else f"{'f_n' if hz else 'omega_n'} = {_freq(md.natural_frequency, hz)}, zeta = {_g(md.damping_ratio, 4)}"
                 if md.kind in ("complex", "imaginary") else "")
        mult = f" (x{md.multiplicity})" if md.multiplicity > 1 else ""
        out.append(f"  {r.real:+.10g} {r.imag:+.10g}i{mult}   {extra}")
    out += ["", "Stability and aperiodicity tests:"]
    for c in a.stability.criteria:
        vals = ", ".join(_g(v, 6) for v in c.values)
        out.append(f"  [{'holds' if c.holds else 'FAILS'}] {plain(c.name)} ({c.logic} for {c.property}): {vals}")
    for v in m.variants:
        out += ["", f"Variant {v.name}: " + "; ".join(ld.describe() for ld in v.loads)]
        if v.name in a.load_cases:
            out += _load_case(a, v.name)
            continue
        ss = a.steady[v.name]
        if ss is None:
            out.append("  " + a.resonance[v.name])
            continue
        for name in m.coordinates:
            terms = " ".join(f"{float(t.sin):+.10e} sin({_g(t.omega, 6)} t) {float(t.cos):+.10e} cos({_g(t.omega, 6)} t)"
                             for t in ss.for_coordinate(name))
            out.append(f"  {name}(t) = {terms}")
            # the same motion as an engineer reads it: A sin(omega t + phase), A in mm, phase in degrees
            out.append("  " + " " * len(name) + "      = " + " + ".join(
                f"{1e3 * t.amplitude:.6g} mm sin({_g(t.omega, 6)} t {'+' if t.phase_deg >= 0 else '-'} "
                f"{abs(t.phase_deg):.4g} deg)" for t in ss.for_coordinate(name)))
    r = a.reduction
    out += ["", f"Single-mass reduction onto {r.output} at {'f' if hz else 'omega'} = {_freq(r.omega, hz, 10)}:",
            f"  c = {_g(r.c)} N/m, b = {_g(r.b)} N s/m, |K*| = {_g(r.modulus)} N/m, "
            f"loss angle = {_g(r.loss_angle_deg, 6)} deg",
            f"  criterion b > 2 sqrt(c m): {_g(r.b)} > {_g(r.bound)}: {'holds' if r.holds else 'does not hold'}"]
    return "\n".join(out) + "\n"
