"""Findings in words, generated from the numbers (never written by hand): peaks, notches, conclusions."""
from __future__ import annotations

import math

import numpy as np

from .analysis import Analysis
from .formatting import num_tex
from .model import STANDARD_GRAVITY
from .notation import quote

__all__ = ["peaks", "conclusions"]


def extremum_indices(y: np.ndarray) -> tuple[list[int], list[int]]:
    """Grid indices of the interior local maxima and minima of a sampled curve."""
    d = np.diff(y)
    s = np.sign(d)
    idx = np.nonzero(s[:-1] * s[1:] < 0)[0] + 1
    return [int(i) for i in idx if d[i - 1] > 0], [int(i) for i in idx if d[i - 1] < 0]


def _extrema(y: np.ndarray, w: np.ndarray) -> tuple[list[float], list[float]]:
    """Interior local maxima and minima of a sampled curve (frequencies)."""
    highs, lows = extremum_indices(y)
    return [float(w[i]) for i in highs], [float(w[i]) for i in lows]


def peaks(a: Analysis) -> list[dict]:
    """Resonance peaks and notches of every receptance on the report's frequency grid."""
    fr = a.frequency_response()
    out = []
    for k, ch in enumerate(fr.channels):
        for i, c in enumerate(a.model.coordinates):
            amp = fr.amplitude[k, i]
            if not np.any(amp > 0):
                continue
            pk, nt = _extrema(amp, fr.omega)
            j = int(np.argmax(amp))
            where = "low" if j == 0 else "high" if j == len(amp) - 1 else "interior"  # a band edge is no peak
            out.append({"channel": ch.label, "on": ch.on, "coordinate": c, "peaks": pk, "notches": nt,
                        "max": float(amp[j]), "at": float(fr.omega[j]), "where": where, "unit": ch.unit})
    return out


def _num(x, digits: int = 4) -> str:
    """A number as maths in a notation string: ``$2440$``, ``$2.44 \\cdot 10^{5}$`` (never ``2.44e+05``)."""
    return f"${num_tex(x, digits)}$"


def conclusions(a: Analysis) -> list[str]:
    """Sentences that state what the numbers support, including where the paper's reasoning does not hold
    (notation strings: :mod:`derive.core.notation` renders them per format)."""
    st, spc = a.stability, a.spectrum
    out = []
    if spc.stable:
        out.append("All roots of $Q(\\lambda)$ lie in the left half-plane: the network is asymptotically stable "
                   "(Hurwitz and Liénard-Chipart, each necessary and sufficient, agree).")
    elif spc.marginal:
        out.append("$Q(\\lambda)$ has simple roots on the imaginary axis and none to the right: the network is only "
                   "marginally stable (undamped free vibration persists).")
    else:
        out.append("$Q(\\lambda)$ has roots in the right half-plane or repeated roots on the axis: the network is unstable.")
    if spc.stable and spc.all_real:
        kurtz = "the Hutchinson-Kurtz test ($\\Omega_i > 4$, sufficient) proves it" if st.aperiodic_sufficient else \
            "the Hutchinson-Kurtz test (sufficient only) does not show it, but the roots do"
        out.append(f"Every root is real and negative: the free motion is aperiodic, without oscillation; {kurtz}.")
    elif spc.oscillatory():
        z = min(md.damping_ratio for md in spc.oscillatory())
        k = len(spc.oscillatory())
        out.append(f"There {'is one oscillatory mode pair' if k == 1 else f'are {k} oscillatory mode pairs'}; the "
                   f"least damped has a damping ratio of {_num(z, 3)}.")
    try:
        wnec = st.criterion("paper_W_necessary")
        if wnec.holds and spc.stable:
            out.append("The paper's conditions $s_1 < s_2 < \\ldots$ (equivalently $W_i > 1$) hold, but they are only "
                       "necessary; stability follows from the Hurwitz test, not from them.")
        elif wnec.holds:
            out.append("$W_i > 1$ holds and yet the network is not stable: the paper's claim that $W_i > 1$ is "
                       "sufficient is false here as in general.")
        else:
            out.append("$W_i > 1$ fails: since it is necessary, this alone proves the network is not stable.")
        if st.criterion("paper_W_margin").holds:
            out.append("The paper's margin $W_i > 3$ holds; it is a heuristic without a known source.")
    except KeyError:
        pass
    pk = [p for p in peaks(a) if p["peaks"]]
    if not pk:
        out.append("No receptance has an interior peak on the analysed frequency range: no resonance there.")
    else:
        ws = sorted(float(w) for p in pk for w in p["peaks"])
        groups: list[list[float]] = []  # a mode peaks at slightly different frequencies in different curves
        for w in ws:
            if groups and w <= groups[-1][0] * 1.1:
                groups[-1].append(w)
            else:
                groups.append([w])
        hz = a.model.settings.frequency_unit == "Hz"  # the report's one unit of frequency
        k = 1 / (2 * math.pi) if hz else 1.0
        groups = [[w * k for w in g] for g in groups]
        shown = ", ".join(_num(g[0], 4) if len(g) == 1 else f"{_num(g[0], 3)}-{_num(g[-1], 3)}" for g in groups[:8])
        shown += ", ..." if len(groups) > 8 else ""
        out.append(f"The receptances peak in {len(groups)} frequency band{'' if len(groups) == 1 else 's'} on the "
                   f"analysed range ({shown} {'Hz' if hz else 'rad/s'}; per coordinate and load channel in the table of the "
                   "amplitude-frequency characteristics).")
    r = a.reduction
    hz = a.model.settings.frequency_unit == "Hz"
    at = f"{_num(float(r.omega) / (2 * math.pi))} Hz" if hz else f"{_num(r.omega)} rad/s"
    if r.bound is None:
        out.append(f"At {at} the reduced stiffness $c$ is not positive: criterion (11) has no "
                   "meaning there (no single-mass equivalent with a real critical damping).")
    else:
        verb = "holds" if r.holds else "does not hold"
        out.append(f"Criterion (11) $b > 2\\sqrt{{c m}}$ {verb} at {at}: $b =$ {_num(r.b, 5)} N s/m "
                   f"against $2\\sqrt{{c m}} =$ {_num(r.bound, 5)} N s/m (ratio {_num(r.damping_ratio, 3)}); it is "
                   "exact only for a true single-mass system, here $c$ and $b$ depend on frequency.")
        cur = a.reduction_curve()
        frac = float(np.mean(cur.holds))
        lo, hi = (cur.omega[0], cur.omega[-1]) if not hz else (cur.omega[0] / (2 * math.pi), cur.omega[-1] / (2 * math.pi))
        out.append(f"Over {_num(lo, 3)} to {_num(hi, 3)} {'Hz' if hz else 'rad/s'} the criterion holds on "
                   f"{100 * frac:.0f}% of the (logarithmic) frequency grid"
                   + (f"; $c \\le 0$ on {100 * float(np.mean(np.asarray(cur.c) <= 0)):.0f}% of it, where it has no "
                      "meaning." if np.any(np.asarray(cur.c) <= 0) else "."))
    for v in a.model.variants:
        if v.name in a.load_cases:
            out.append(_load_case(a, v.name))
        elif a.resonance.get(v.name):
            out.append(f"Variant {quote(v.name)}: {quote(a.resonance[v.name])}.")
    return out


def _load_case(a: Analysis, name: str) -> str:
    """The answer a shock or random load case is run for, for the impedance output (the isolated mass) and
    the mass that moves most against the base: how far, how hard, what the base receives."""
    m = a.model
    doc = a.load_cases[name].as_dict()
    label = dict(zip(m.coordinates, m.mass_names))
    out_mass = a.reduction.output
    if "peaks" in doc:
        rows = {label.get(p["coordinate"], p["coordinate"]): p for p in doc["peaks"]}
        iso = rows.get(out_mass, next(iter(rows.values())))
        far_name, far = max(rows.items(), key=lambda kv: kv[1]["relative_displacement"])
        text = (f"Variant {quote(name)}: {quote(out_mass)} (the impedance output) moves at most "
                f"{_num(1e3 * iso['relative_displacement'])} mm against the base and is accelerated at most "
                f"{_num(iso['acceleration'])} m/s$^2$ ({_num(iso['acceleration'] / STANDARD_GRAVITY, 3)} g)")
        if far is not iso:
            text += (f"; {quote(far_name)} moves most against the base, {_num(1e3 * far['relative_displacement'])} mm")
        return text + f"; the base receives a peak force of {_num(doc['transmitted_force']['peak'])} N."
    rows = {label.get(r["coordinate"], r["coordinate"]): r for r in doc["rms"]}
    iso = rows.get(out_mass, next(iter(rows.values())))
    acc, rel = iso["acceleration"], iso["relative_displacement"]
    return (f"Variant {quote(name)}: {quote(out_mass)} (the impedance output) has an RMS acceleration of {_num(acc)} "
            f"m/s$^2$ (3-sigma {_num(3 * acc)} m/s$^2$, {_num(3 * acc / STANDARD_GRAVITY, 3)} g) and an RMS displacement against the "
            f"base of {_num(1e3 * rel)} mm (3-sigma {_num(3e3 * rel)} mm); the base receives "
            f"{_num(doc['transmitted_force']['rms'])} N RMS.")
