"""The report's sections for the load cases without a steady state (issue 21): shocks (pulses, steps),
measured records and random vibration, as the blocks of :mod:`derive.outputs.blocks`.

Per transient variant: the time histories of the relative displacements, accelerations and the transmitted
force, the peaks table (the numbers of ``Analysis.load_cases``, the JSON's), the rattle space of every element
(the largest ``|x_b - r x_a|``, refined on the exact solution as the peaks are) and the shock response spectrum
of the isolated mass's acceleration; a ``signal`` variant also shows its record. Per random variant: the
response PSDs and a table of RMS and 3-sigma values. The data twins (:mod:`derive.core.curves`) are computed
once per analysis and shared by the figures and the text.

The transient stage imports scipy (~0.9 s), so it is loaded here only for a file with such a variant.
"""
from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..core.analysis import Analysis, frequency_grid
from ..core.curves import ResponsePSD, ShockHistory, ShockSpectrum
from ..core.formatting import num_tex
from ..core.model import BASE_KINDS, STANDARD_GRAVITY
from ..core.notation import quote
from .blocks import Heading, Para, Section, Table

__all__ = ["plan", "twin", "sections", "pointer", "shock", "SRS_ZETA", "G"]

#: the damping ratio of the shock response spectrum (the usual 5 %: Q = 10)
SRS_ZETA = 0.05
#: standard gravity (m/s^2), for accelerations also given in g
G = STANDARD_GRAVITY  # accelerations also in g
#: coordinates a time-history or PSD figure shows at most (as the harmonic figures: derive.outputs.figures.MANY)
SHOWN = 6
#: natural frequencies of the shock response spectrum
SRS_POINTS = 100
#: most samples of the uniform grid the spectrum filters (each sample costs one step of every oscillator)
SRS_SAMPLES = 200_000
#: most samples of a record as drawn (min-max pairs keep its peaks)
RECORD_DRAWN = 4000

_TITLE = {"transient": "Shock response", "signal": "Measured input", "random": "Random vibration"}
_UNIT = {"force": "N", "specific_force": "N/kg", "base_acceleration": "m/s^2", "base_displacement": "m",
         "base_velocity": "m/s"}
_UNIT_TEX = {"force": r"\mathrm{N}", "specific_force": r"\mathrm{N/kg}", "base_acceleration": r"\mathrm{m/s^2}",
             "base_displacement": r"\mathrm{m}", "base_velocity": r"\mathrm{m/s}"}


def _kind(v) -> str | None:
    """``transient``, ``signal`` or ``random`` for a variant this module reports, else None."""
    if v.case == "transient":
        return "signal" if any(ld.shape == "signal" for ld in v.loads) else "transient"
    return "random" if v.case == "random" else None


def _cases(a: Analysis) -> list[tuple[int, Any, str]]:
    return [(k, v, kind) for k, v in enumerate(a.model.variants, 1) if (kind := _kind(v)) is not None]


# --------------------------------------------------------------------------- the computation, once per analysis

@dataclass(frozen=True)
class Shock:
    """What the report shows of a transient variant besides ``Analysis.load_cases``: the histories, the
    largest deformation of each group of parallel elements (names, junctions a and b, ratio, peak in m, time
    in s) and the shock response spectrum."""

    history: ShockHistory
    deformations: tuple[tuple[tuple[str, ...], str, str, float, float, float], ...]
    spectrum: ShockSpectrum
    t_end: float


_CACHE: dict[int, tuple[Any, dict]] = {}


def _store(a: Analysis) -> dict:
    """This analysis's computed twins (an Analysis is frozen and unhashable: kept by id, dropped with it)."""
    key = id(a)
    hit = _CACHE.get(key)
    if hit is None or hit[0]() is not a:
        _CACHE[key] = (weakref.ref(a, lambda _r, k=key: _CACHE.pop(k, None)), {})
    return _CACHE[key][1]


def _shown(a: Analysis, v, size: list[float]) -> tuple[int, ...]:
    """The mass coordinates a figure shows: all up to :data:`SHOWN`; beyond, the loaded masses, the impedance
    output and then the largest ``size``."""
    m = a.model
    n = m.n
    if n <= SHOWN:
        return tuple(range(n))
    first = [m.dofs.index(ld.on) for ld in v.loads if ld.on in m.mass_names]
    first.append(m.dofs.index(m.impedance.output))
    order = list(dict.fromkeys(first + sorted(range(n), key=lambda i: -size[i])))
    return tuple(sorted(order[:SHOWN]))


def _decimate(t: np.ndarray, y: np.ndarray, most: int = RECORD_DRAWN) -> tuple[np.ndarray, np.ndarray]:
    """A record for drawing: itself up to ``most`` samples, else the min and max sample of each of ``most/2``
    bins, in time order (what a plot of every sample shows at this size)."""
    if t.size <= most:
        return t.copy(), y.copy()
    bins = np.array_split(np.arange(t.size), most // 2)
    keep = []
    for b in bins:
        i, j = b[np.argmin(y[b])], b[np.argmax(y[b])]
        keep += sorted((int(i), int(j)))
    keep = np.array(keep)
    return t[keep], y[keep]


def shock(a: Analysis, name: str) -> Shock:
    """The histories, element deformations and SRS of transient variant ``name`` (computed once)."""
    store = _store(a)
    if name not in store:
        store[name] = _shock(a, next(v for v in a.model.variants if v.name == name))
    return store[name]


def _shock(a: Analysis, v) -> Shock:
    # only here: the transient stage imports scipy.signal and scipy.linalg (~0.9 s), which no harmonic file needs
    from ..core.transient import shocks

    m, net = a.model, a.numeric.network
    st = m.settings
    solver, runs, T = shocks.simulate(m, net, a.numeric.char.degree, shocks.excitations(v), x_init=v.x_init,
                                      v_init=v.v_init, t_end=None if st.t_end is None else float(st.t_end))
    aug = solver.aug
    n = m.n
    at = {d: aug.X[i] for i, d in enumerate(m.dofs)} | {"base": aug.base[0]}
    groups: dict[tuple[str, str, float], list[str]] = {}
    for e in m.elements:  # parallel elements share their deformation: one row
        groups.setdefault((e.nodes[0], e.nodes[1], float(e.ratio)), []).append(e.name)
    rows = np.vstack([at[b] - r * at[a_] for (a_, b, r) in groups])
    vals = [shocks._outputs(aug, rows, run) for run in runs]
    found = [shocks._peak(solver, runs, rows[i], [vv[i] for vv in vals]) for i in range(rows.shape[0])]
    deformations = tuple((tuple(names), a_, b, r, *found[i]) for i, ((a_, b, r), names) in enumerate(groups.items()))
    # the histories on the output grid, exact at each time
    tg = np.linspace(0.0, T, st.samples)
    Z = shocks._at_times(solver, runs, tg)
    rel = (Z @ aug.X[:n].T - (Z @ aug.base[0])[:, None]).T
    acc = (Z @ aug.Acc[:n].T).T
    base = any(ld.kind in BASE_KINDS for ld in v.loads)
    peaks = a.load_cases[v.name].peaks
    items = _shown(a, v, [p.relative_displacement for p in peaks])
    rec_t = rec_y = None
    label = ""
    sig = [ld for ld in v.loads if ld.shape == "signal"]
    if sig:
        r = sig[0].record
        rec_t, rec_y = _decimate(r.t, r.y)
        label = f"{sig[0].kind.replace('_', ' ')} ({_UNIT[sig[0].kind]})"
    hist = ShockHistory(v.name, tg, items, rel[list(items)], acc[list(items)], (Z @ aug.base[2]) if base else None,
                        Z @ aug.force, rec_t, rec_y, label)
    # the spectrum: the dense grid resolves every mode (64 samples a period); resampled uniformly, linear
    # between its points as the filter assumes, the highest natural frequency at 16 samples a period at least
    out = m.dofs.index(m.impedance.output)
    t_d, y_d = shocks.histories(solver, runs, np.vstack([aug.Acc[out], aug.base[2]]))
    band = frequency_grid(a) / (2 * math.pi)
    step = float(np.median(np.diff(t_d)))  # the dense grid's step (its fans after breakpoints are finer)
    h = max(T / SRS_SAMPLES, min(step, 1.0 / (32 * float(band[-1]))))
    f_hi = min(float(band[-1]), 1.0 / (16 * h))
    # from one cycle per window up: a slower oscillator's residual era (one period more) would cost more samples
    # than the window itself, for a spectrum that is only the velocity change's rising line
    f_lo = min(max(float(band[0]), 1.0 / T), f_hi / 10)
    fn = np.geomspace(f_lo, f_hi, SRS_POINTS)
    tu = np.linspace(0.0, T, int(round(T / h)) + 1)
    keep = np.r_[np.diff(t_d) > 0, True]  # a breakpoint's left limit dropped: interp needs increasing times
    acc_u = np.interp(tu, t_d[keep], y_d[0][keep])
    srs_out = shocks.srs(tu, acc_u, fn, SRS_ZETA)
    srs_base = shocks.srs(tu, np.interp(tu, t_d[keep], y_d[1][keep]), fn, SRS_ZETA) if base else None
    return Shock(hist, deformations, ShockSpectrum(v.name, fn, srs_out, srs_base, SRS_ZETA, out), T)


def response_psd(a: Analysis, name: str) -> ResponsePSD:
    """The response PSDs of random variant ``name`` (computed once): on a log grid over the loads' bands with
    every resonance inside them added."""
    store = _store(a)
    key = ("psd", name)
    if key not in store:
        from ..core.transient import random_vibration as rnd  # scipy: only for a file with such a variant

        m = a.model
        v = next(v for v in m.variants if v.name == name)
        loads = [(ld.kind, ld.on, ld.psd) for ld in v.loads]
        lo, hi = min(p.hz[0] for _, _, p in loads), max(p.hz[-1] for _, _, p in loads)
        hz = np.geomspace(lo, hi, 1201)
        for md in a.spectrum.modes:
            if md.root.imag > 0 and md.natural_frequency is not None:
                fn, z = md.natural_frequency / (2 * math.pi), max(md.damping_ratio or 0.0, 1e-6)
                hz = np.r_[hz, fn * (1 + z * np.linspace(-3, 3, 13))]
        hz = np.unique(hz[(hz >= lo) & (hz <= hi)])
        S = rnd.response_psd(m, a.numeric.network, a.numeric.char, loads, hz)
        n = m.n
        w2 = (2 * math.pi * hz) ** 2
        per = {"base_acceleration": 1.0, "base_velocity": w2, "base_displacement": w2 * w2}
        base = [per[k] * p(hz) for k, _, p in loads if k in BASE_KINDS]
        rms = a.load_cases[name].rms
        items = _shown(a, v, [r.acceleration for r in rms])
        store[key] = ResponsePSD(name, hz, items, S[2 * n:3 * n][list(items)], S[n:2 * n][list(items)], S[-1],
                                 np.sum(base, axis=0) if base else None)
    return store[key]


# --------------------------------------------------------------------------- figures

def plan(a: Analysis) -> list[tuple[str, str, str]]:
    """``(figure name, description, twin key)`` of every figure of this module, in report order."""
    out = []
    for k, v, kind in _cases(a):
        if kind == "random":
            out.append((f"psd_v{k}", f"Response PSDs, variant {v.name}", f"lc:psd:{v.name}"))
            continue
        head = (f"record_v{k}", f"Record and response, variant {v.name}") if kind == "signal" else \
            (f"shock_v{k}", f"Shock response, variant {v.name}")
        out += [(*head, f"lc:history:{v.name}"),
                (f"srs_v{k}", f"Shock response spectrum, variant {v.name}", f"lc:srs:{v.name}")]
    return out


def twin(a: Analysis, key: str):
    """The data twin of a :func:`plan` key."""
    _, what, name = key.split(":", 2)
    if what == "psd":
        return response_psd(a, name)
    s = shock(a, name)
    return s.history if what == "history" else s.spectrum


# --------------------------------------------------------------------------- text

def _m(tex: str) -> str:
    return f"${tex}$"


def _n(x: float, digits: int = 5) -> str:
    return _m(num_tex(float(x), digits))


def _length_unit(top: float) -> tuple[float, str, str]:
    """(scale, unit as maths, plain unit) for lengths up to ``top`` m: m, mm or um (as the steady-state tables)."""
    if top >= 0.1:
        return 1.0, r"\mathrm{m}", "m"
    if top >= 1e-4:
        return 1e3, r"\mathrm{mm}", "mm"
    return 1e6, r"\mu\mathrm{m}", "um"


def _time_unit(t_end: float) -> tuple[float, str]:
    return (1e3, "ms") if t_end <= 2.0 else (1.0, "s")


def pointer(b, v) -> str | None:
    """The solutions section's sentence for a variant reported in a section of its own (None: not one)."""
    kind = _kind(v)
    if kind is None:
        return None
    what = {"transient": "A transient load case", "signal": "A measured record",
            "random": "A random load case"}[kind]
    return (f"{what}, without a steady state: its response is in the section \u201c{_TITLE[kind]}, variant "
            f"{quote(v.name)}\u201d below.")


def sections(b) -> list[Section]:
    """One section per transient, record or random variant, in the file's order (``b``: the report's builder,
    which numbers the figures and names the coordinates)."""
    a = b.a
    out = []
    for k, v, kind in _cases(a):
        blocks = _random(b, k, v) if kind == "random" else _transient(b, k, v, kind)
        out.append(Section(f"{_TITLE[kind]}, variant {quote(v.name)}", tuple(blocks)))
    return out


_SYMBOL = {"base_acceleration": r"\ddot{x}_{0}", "base_displacement": r"x_{0}", "base_velocity": r"\dot{x}_{0}"}


def _load(b, ld) -> str:
    """A transient or random load as an engineer reads it: its quantity, shape, amplitude with unit (and in g
    for an acceleration), duration."""
    m = b.m
    if ld.kind in _SYMBOL:
        who = f"base {ld.kind.split('_')[1]} ${_SYMBOL[ld.kind]}$"
    else:
        where = _m(b.cx(m.coordinates[m.dofs.index(ld.on)])) if ld.on in m.mass_names else quote(ld.on)
        who = f"{'force' if ld.kind == 'force' else 'specific force'} on {where}"
    unit = _UNIT_TEX[ld.kind]
    if ld.shape == "signal":
        return f"{who}: the record `{quote(ld.file)}` (${unit}$)"
    if ld.shape == "random":
        src = f"`{quote(ld.file)}`" if ld.file else "the file's points"
        return (f"{who}: random, one-sided PSD from {_n(ld.psd.hz[0], 4)} to {_n(ld.psd.hz[-1], 4)} Hz ({src}, "
                f"$({unit})^2/\\mathrm{{Hz}}$)")
    amp = float(ld.amplitude)
    g = f" ({_n(amp / G, 4)} $g$)" if ld.kind == "base_acceleration" else ""
    if ld.shape == "step":
        return f"{who}: a step of {_n(amp, 6)} ${unit}${g} at $t = 0$"
    T = float(ld.duration)
    ts, tu = _time_unit(T)
    return (f"{who}: a {ld.shape.replace('_', '-')} pulse of {_n(amp, 6)} ${unit}${g} lasting {_n(T * ts, 6)} "
            f"{tu}")


def _start(b, v) -> str:
    if not (any(v.x_init) or any(v.v_init)):
        return "from rest"
    return "from the variant's initial state (see the model section)"


def _transient(b, k: int, v, kind: str) -> list[Any]:
    a, m = b.a, b.m
    res = a.load_cases[v.name]
    s = shock(a, v.name)
    peaks = res.peaks
    ls, lu, _ = _length_unit(max([p.relative_displacement for p in peaks] + [d[4] for d in s.deformations]))
    ts, tu = _time_unit(s.t_end)
    out_i = s.spectrum.output
    out_c = m.coordinates[out_i]
    po = peaks[out_i]
    window = rf"0 \le t \le {num_tex(s.t_end * ts, 4)}"
    given = ("`[analysis] t_end`" if m.settings.t_end is not None else
             "the loads' end and five of the slowest decay times; `[analysis] t_end` sets it")
    blocks: list[Any] = [Para("Loads: " + "; ".join(_load(b, ld) for ld in v.loads) + ".")]
    if kind == "signal":
        for ld in v.loads:
            if ld.shape == "signal":
                r = ld.record
                blocks.append(Para(f"The record `{quote(ld.file)}` has {r.t.size} samples from "
                                   f"{_n(r.t[0] * ts, 4)} to {_n(r.t[-1] * ts, 4)} {tu}, values from "
                                   f"{_n(r.y.min(), 4)} to {_n(r.y.max(), 4)} ${_UNIT_TEX[ld.kind]}$; it is "
                                   "linear between its samples and zero outside them (a first-order hold, "
                                   "solved exactly)."))
    blocks.append(Para(
        f"The network starts {_start(b, v)}, "
        + ("the base at rest before the load (a velocity change is kept, not removed). "
           if any(ld.kind in BASE_KINDS for ld in v.loads) else "the base fixed. ")
        + f"The response is exact: the loads piece by piece through the matrix exponential, over "
        f"${window}$ {tu} ({given}), every peak refined on the exact solution "
        f"between samples. The isolated mass's coordinate ${b.cx(out_c)}$ moves at most "
        f"{_n(po.relative_displacement * ls, 4)} ${lu}$ relative to the base (at {_n(po.time_relative_displacement * ts, 4)} "
        f"{tu}) and is accelerated at most {_n(po.acceleration, 4)} $\\mathrm{{m/s^2}}$ "
        f"({_n(po.acceleration / G, 3)} $g$, at {_n(po.time_acceleration * ts, 4)} {tu}); the base receives at most "
        f"{_n(res.force_peak, 4)} N (at {_n(res.force_time * ts, 4)} {tu}). {b.refs()} shows the histories."))
    shown = s.history.items
    sel = "" if len(shown) == m.n else (
        "; shown for " + ", ".join(f"${b.cx(m.coordinates[i])}$" for i in shown)
        + " (the loaded masses, the impedance output and the largest motions; every coordinate in the table)")
    first = ("the record as given, then " if kind == "signal" else "")
    name = f"record_v{k}" if kind == "signal" else f"shock_v{k}"
    blocks.append(b.fig(name, f"Variant {quote(v.name)}: {first}the displacement of each mass relative to the "
                        "base $x_i - x_0$, the absolute accelerations $\\ddot{x}_i$"
                        + (" (the base's $\\ddot{x}_0$ dotted)" if s.history.base_acceleration is not None else "")
                        + f" and the force transmitted to the base $F_{{\\mathrm{{T}}}}$ against time{sel}."))
    rows = tuple((_m(b.cx(p.coordinate)), _n(p.relative_displacement * ls), _n(p.time_relative_displacement * ts),
                  _n(p.acceleration), _n(p.acceleration / G, 4), _n(p.time_acceleration * ts)) for p in peaks)
    blocks.append(Para(f"Peaks over ${window}$ {tu}, each with its time:"))
    blocks.append(Table(("coord.", f"$\\max|x_i - x_0|$ (${lu}$)", f"$t$ ({tu})", "$\\max|\\ddot{x}_i|$ "
                         "($\\mathrm{m/s^2}$)", "($g$)", f"$t$ ({tu})"), rows, "lrrrrr"))
    blocks.append(Para(f"Force transmitted to the base: $\\max|F_{{\\mathrm{{T}}}}| =$ {_n(res.force_peak)} N at "
                       f"$t =$ {_n(res.force_time * ts)} {tu}."))
    blocks.append(Heading("Rattle space"))
    blocks.append(Para("The largest deformation $|x_b - r\\,x_a|$ of each element between $a$ and $b$ (ratio $r$; "
                       "$x_{\\mathrm{base}} = x_0$): the stroke a mount needs before it hits its stops. Parallel "
                       "elements share one row."))
    drows = []
    for names, a_, bb, r, val, t in s.deformations:
        drows.append((", ".join(_m(b.L.name(nm)) for nm in names), f"{quote(a_)} -- {quote(bb)}"
                      + ("" if r == 1 else f" (ratio {_n(r, 4)})"), _n(val * ls), _n(t * ts)))
    blocks.append(Table(("elements", "between", f"$\\max|x_b - r\\,x_a|$ (${lu}$)", f"$t$ ({tu})"), tuple(drows),
                        "llrr"))
    sp = s.spectrum
    i = int(np.argmax(sp.response))
    fu = b.funit
    fpk = sp.f_hz[i] if b.hz else sp.f_hz[i] * 2 * math.pi
    more = ""
    if sp.base is not None:
        over = np.flatnonzero(sp.response >= sp.base)
        j = over[-1] + 1 if over.size else 0  # from here on the isolated mass's spectrum stays below the base's
        if j < sp.f_hz.size:
            f0 = sp.f_hz[j] if b.hz else sp.f_hz[j] * 2 * math.pi
            more = (f"; from {_n(f0, 3)} {fu} up it lies below the base input's spectrum (dashed): there the mounts "
                    "reduce the shock that equipment on the isolated mass feels")
        else:
            more = "; it lies above the base input's spectrum (dashed) over the whole range"
    blocks.append(Heading("Shock response spectrum"))
    blocks.append(Para(f"The maximax absolute-acceleration shock response spectrum of ${b.cx(out_c, 2)}$ (the impedance "
                       f"output, the isolated mass), {int(round(100 * sp.zeta))} % damping ($Q = "
                       f"{num_tex(1 / (2 * sp.zeta), 3)}$): the largest acceleration of a single-mass oscillator of "
                       "natural frequency $f_n$ mounted on it, residual era included, by the exact ramp-invariant "
                       f"filter (Smallwood, ISO 18431-4) ({b.refs()}). It peaks at {_n(sp.response[i], 4)} "
                       f"$\\mathrm{{m/s^2}}$ at {_n(fpk, 3)} {fu}{more}."))
    blocks.append(b.fig(f"srs_v{k}", f"Variant {quote(v.name)}: shock response spectrum of ${b.cx(out_c, 2)}$ "
                        f"(maximax, {int(round(100 * sp.zeta))} % damping)"
                        + (", and of the base acceleration (dashed)" if sp.base is not None else "") + "."))
    return blocks


def _random(b, k: int, v) -> list[Any]:
    a, m = b.a, b.m
    res = a.load_cases[v.name]
    # absolute and relative motion each in its own unit: a wide band's absolute motion can be metres
    xs, xu, _ = _length_unit(3 * max(r.displacement for r in res.rms))
    ls, lu, _ = _length_unit(3 * max(r.relative_displacement for r in res.rms))
    blocks: list[Any] = [Para("Loads: " + "; ".join(_load(b, ld) for ld in v.loads) + ".")]
    blocks.append(Para(
        "Each load is a stationary Gaussian process of the given one-sided PSD (log-log between its points, zero "
        "outside), the loads uncorrelated. The RMS values are $\\sigma^2 = \\int |H(f)|^2 G(f)\\, df$, integrated "
        "to $10^{-11}$ segment by segment with every resonance a breakpoint; $3\\sigma$ is the level a Gaussian "
        f"response exceeds 0.27 % of the time. {b.refs()} shows the response PSDs."))
    rows = tuple((_m(b.cx(r.coordinate)), _n(r.displacement * xs), _n(3 * r.displacement * xs),
                  _n(r.relative_displacement * ls), _n(3 * r.relative_displacement * ls), _n(r.acceleration),
                  _n(3 * r.acceleration)) for r in res.rms)
    blocks.append(Table(("coord.", f"RMS $x_i$ (${xu}$)", f"$3\\sigma$ (${xu}$)", f"RMS $x_i - x_0$ (${lu}$)",
                         f"$3\\sigma$ (${lu}$)", "RMS $\\ddot{x}_i$ ($\\mathrm{m/s^2}$)",
                         "$3\\sigma$ ($\\mathrm{m/s^2}$)"), rows, "lrrrrrr"))
    out = m.coordinates.index(m.coordinates[m.dofs.index(m.impedance.output)])
    ro = res.rms[out]
    blocks.append(Para(f"Force transmitted to the base: RMS {_n(res.force_rms)} N, $3\\sigma =$ "
                       f"{_n(3 * res.force_rms)} N. The isolated mass ${b.cx(m.coordinates[out])}$: RMS acceleration "
                       f"{_n(ro.acceleration, 4)} $\\mathrm{{m/s^2}}$ ({_n(ro.acceleration / G, 3)} $g$), RMS "
                       f"motion relative to the base {_n(ro.relative_displacement * ls, 4)} ${lu}$."))
    p = response_psd(a, v.name)
    shown = p.items
    sel = "" if len(shown) == m.n else (
        "; shown for " + ", ".join(f"${b.cx(m.coordinates[i])}$" for i in shown) + " (every coordinate in the table)")
    blocks.append(b.fig(f"psd_v{k}", f"Variant {quote(v.name)}: one-sided PSDs of the absolute accelerations "
                        "$\\ddot{x}_i$" + (" (the base's dotted)" if p.base_acceleration is not None else "")
                        + ", of the displacements relative to the base $x_i - x_0$ and of the force transmitted to "
                        f"the base{sel}."))
    return blocks
