"""Figures (matplotlib, Agg). Each plot has a pure-data twin: ``*_data`` computes, ``plot_*`` only draws.

Output is deterministic: a fixed SVG hash salt, no dates in SVG/PDF metadata, fixed fonts and sizes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .analysis import Analysis
from .impedance import ReductionCurve
from .model import Model
from .response import FrequencyResponse
from .solution import GeneralSolution

__all__ = ["Schematic", "schematic_data", "figure_data", "render_all"]


def _mpl():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    matplotlib.rcParams.update({
        "svg.hashsalt": "derive", "svg.fonttype": "none", "pdf.fonttype": 3, "font.size": 9,
        "axes.grid": True, "grid.alpha": 0.3, "figure.dpi": 100, "savefig.bbox": "standard",
        "path.simplify": True, "axes.titlesize": 9, "legend.fontsize": 8, "lines.linewidth": 1.2,
    })
    return plt


@dataclass(frozen=True)
class Schematic:
    """Node positions and element drawing order for the network picture."""

    nodes: dict[str, tuple[float, float]]
    elements: tuple[tuple[str, str, str, str, float], ...]  # name, kind, a, b, horizontal offset


def schematic_data(model: Model) -> Schematic:
    """Masses stacked by their distance (in elements) from the base; parallel elements side by side."""
    level = {"base": 0}
    frontier = ["base"]
    while frontier:
        nxt = []
        for a in frontier:
            for e in model.elements:
                if a in e.nodes:
                    b = e.nodes[1] if e.nodes[0] == a else e.nodes[0]
                    if b not in level:
                        level[b] = level[a] + 1
                        nxt.append(b)
        frontier = nxt
    rows: dict[int, list[str]] = {}
    for m in model.mass_names:
        rows.setdefault(level.get(m, 1), []).append(m)
    nodes = {"base": (0.0, 0.0)}
    for lv, ms in rows.items():
        for k, m in enumerate(ms):
            nodes[m] = ((k - (len(ms) - 1) / 2) * 3.0, 2.0 * lv)
    pairs: dict[frozenset, int] = {}
    elems = []
    for e in model.elements:
        key = frozenset(e.nodes)
        count = sum(1 for x in model.elements if frozenset(x.nodes) == key)
        k = pairs.get(key, 0)
        pairs[key] = k + 1
        elems.append((e.name, e.kind, e.nodes[0], e.nodes[1], (k - (count - 1) / 2) * 0.9))
    return Schematic(nodes, tuple(elems))


def plot_schematic(data: Schematic, plt):
    fig, ax = plt.subplots(figsize=(4.2, 1.6 + 1.1 * max(y for _, y in data.nodes.values())))
    ax.set_axis_off()
    xs = [x for x, _ in data.nodes.values()]
    for name, kind, a, b, off in data.elements:
        (xa, ya), (xb, yb) = data.nodes[a], data.nodes[b]
        if a == "base":
            xa = xb
        if b == "base":
            xb = xa
        xa, xb = xa + off, xb + off
        lo, hi = sorted([(ya, xa), (yb, xb)])
        y0, y1 = lo[0] + (0.35 if lo[0] > 0 else 0.0), hi[0] - 0.35
        x0, x1 = lo[1], hi[1]
        t = np.linspace(0, 1, 200)
        xm, ym = x0 + (x1 - x0) * t, y0 + (y1 - y0) * t
        if kind == "spring":
            zig = 0.15 * np.sign(np.sin(2 * np.pi * 6 * np.clip((t - 0.2) / 0.6, 0, 1))) * ((t > 0.2) & (t < 0.8))
            ax.plot(xm + zig, ym, color="C0")
        else:
            ax.plot([x0, x1], [y0, y1], color="C3")
            yc = (y0 + y1) / 2
            xc = (x0 + x1) / 2
            ax.add_patch(plt.Rectangle((xc - 0.18, yc - 0.25), 0.36, 0.4, fill=False, color="C3"))
            ax.plot([xc - 0.12, xc + 0.12], [yc + 0.05, yc + 0.05], color="C3", lw=2.5)
        ax.text((x0 + x1) / 2 + 0.25, (y0 + y1) / 2, name, fontsize=8, va="center")
    for n, (x, y) in data.nodes.items():
        if n == "base":
            continue
        ax.add_patch(plt.Rectangle((x - 0.8, y - 0.35), 1.6, 0.7, color="0.85", ec="0.2"))
        ax.text(x, y, n, ha="center", va="center", fontsize=9)
    span = (min(xs) - 1.5, max(xs) + 1.5)
    ax.fill_between(span, -0.25, 0, hatch="///", facecolor="none", edgecolor="0.4", lw=0)
    ax.plot(span, [0, 0], color="0.2")
    ax.text(span[0], -0.5, "base ($x_0$)", fontsize=8)
    ax.set_xlim(span[0] - 0.2, span[1] + 0.8)
    ax.set_ylim(-0.8, max(y for _, y in data.nodes.values()) + 0.8)
    ax.set_aspect("equal")
    return fig


def _fit(fig, top: float = 0.75, hspace: float = 0.55, left: float = 0.8, bottom: float = 0.5):
    """Fixed margins in inches (tight_layout would cost one more full draw of every figure)."""
    w, h = fig.get_size_inches()
    n = max(1, len(fig.axes) and len({ax.get_subplotspec().rowspan.start for ax in fig.axes
                                       if ax.get_subplotspec() is not None}))
    fig.subplots_adjust(left=left / w, right=1 - 0.2 / w, bottom=bottom / h, top=1 - top / h,
                        hspace=hspace * n / max(h - top - bottom, 0.5), wspace=0.45)


def _w_to_hz(w):
    return w / (2 * math.pi)


def _hz_to_w(f):
    return f * 2 * math.pi


def _hz_axis(ax):
    sec = ax.secondary_xaxis("top", functions=(_w_to_hz, _hz_to_w))
    sec.set_xlabel("frequency (Hz)", labelpad=2)
    sec.xaxis.set_minor_formatter(_null())


def _null():
    from matplotlib.ticker import NullFormatter

    return NullFormatter()


def _title(ax, text: str, top: bool = False):
    """A title at a fixed height (automatic placement costs a layout pass per axes)."""
    ax.set_title(text, y=1.0, pad=30 if top else 3)  # pad in points: above the Hz axis of a top panel


def _lean(ax):
    """No labels on minor ticks of the (many-decade) frequency axis: each is a mathtext parse and a layout box."""
    ax.xaxis.set_minor_formatter(_null())


def _marks(ax, a: Analysis):
    for w in sorted({float(ld.omega) for v in a.model.variants for ld in v.loads}):
        ax.axvline(w, color="0.6", lw=0.6, ls=":")


def _per_channel(fr: FrequencyResponse, a: Analysis, plt, values, ylabel, title, label, log_y: bool, height: float):
    """One panel per load channel, one line per coordinate."""
    nch = len(fr.channels)
    fig, axes = plt.subplots(nch, 1, figsize=(6.2, height * nch), sharex=True, squeeze=False)
    for k, (ax, ch) in enumerate(zip(axes[:, 0], fr.channels)):
        for i, c in enumerate(a.model.coordinates):
            (ax.loglog if log_y else ax.semilogx)(fr.omega, values[k, i], label=label(c))
        ax.set_ylabel(ylabel(ch))
        _title(ax, title(ch), k == 0)
        _lean(ax)
        _marks(ax, a)
        ax.legend(loc="best")
        if k == 0:
            _hz_axis(ax)
    axes[-1, 0].set_xlabel(r"angular frequency $\omega$ (rad/s)")
    _fit(fig)
    return fig


def plot_afc(fr: FrequencyResponse, a: Analysis, plt):
    return _per_channel(fr, a, plt, fr.amplitude, lambda ch: f"amplitude ({ch.unit})",
                        lambda ch: f"response to a {ch.label}", lambda c: f"$|{c[0]}_{{{c[1:]}}}|$", True, 2.2)


def plot_phase_response(fr: FrequencyResponse, a: Analysis, plt):
    return _per_channel(fr, a, plt, fr.phase_deg, lambda ch: "phase (deg)",
                        lambda ch: f"phase, {ch.label} (unwrapped)", lambda c: f"${c[0]}_{{{c[1:]}}}$", False, 2.0)


def plot_transmissibility(fr: FrequencyResponse, a: Analysis, plt):
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6.2, 4.6), sharex=True)
    tr = fr.transmissibility
    for k, ch in enumerate(fr.channels):
        if ch.kind == "force":
            ax1.loglog(fr.omega, tr[k], label=f"{ch.label}")
    ax1.axhline(1.0, color="0.3", lw=0.8, ls="--")
    ax1.set_ylabel(r"$|F_T / F|$")
    _title(ax1, "force transmissibility to the base", True)
    ax1.legend(loc="best")
    _hz_axis(ax1)
    for i, c in enumerate(a.model.coordinates):
        ax2.loglog(fr.omega, np.abs(fr.base_motion[i]), label=f"$|{c[0]}_{{{c[1:]}}} / x_0|$")
    ax2.axhline(1.0, color="0.3", lw=0.8, ls="--")
    ax2.set_ylabel("motion transmissibility")
    _title(ax2, "response to base motion")
    ax2.set_xlabel(r"angular frequency $\omega$ (rad/s)")
    ax2.legend(loc="best")
    for ax in (ax1, ax2):
        _marks(ax, a)
        _lean(ax)
    _fit(fig)
    return fig


def plot_reduction(cur: ReductionCurve, a: Analysis, plt):
    fig, axes = plt.subplots(3, 1, figsize=(6.2, 6.0), sharex=True)
    w0 = float(a.reduction.omega)
    axes[0].loglog(cur.omega, np.abs(cur.c), label=r"$|c(\omega)|$ (N/m)")
    axes[0].loglog(cur.omega, cur.modulus, label=r"$|K^*(\omega)|$ (N/m)")
    _title(axes[0], f"single-mass equivalent on {a.model.impedance.output}", True)
    axes[0].legend(loc="best")
    _hz_axis(axes[0])
    damped = bool(np.any(np.abs(cur.b) > 0))  # an undamped network has b = 0: no log axis for it
    (axes[1].loglog if damped else axes[1].semilogx)(cur.omega, np.abs(cur.b), color="C2", label=r"$b(\omega)$ (N s/m)")
    axes[1].legend(loc="best")
    axes[2].semilogx(cur.omega, cur.loss_angle_deg, color="C3")
    axes[2].set_ylabel("loss angle (deg)")
    axes[2].set_xlabel(r"angular frequency $\omega$ (rad/s)")
    for ax in axes:
        ax.axvline(w0, color="0.5", lw=0.8, ls="--")
        _lean(ax)
    _fit(fig)
    return fig


def plot_criterion(cur: ReductionCurve, a: Analysis, plt):
    fig, ax = plt.subplots(figsize=(6.2, 3.0))
    damped = bool(np.any(np.abs(cur.b) > 0))
    (ax.loglog if damped else ax.semilogx)(cur.omega, np.abs(cur.b), label=r"$b(\omega)$")
    ax.plot(cur.omega, cur.bound, label=r"$2\sqrt{c(\omega)\,m}$")
    ok = cur.holds
    ax.fill_between(cur.omega, 1e-300, 1, where=ok, transform=ax.get_xaxis_transform(), color="C2", alpha=0.12,
                    label="criterion (11) holds")
    ax.axvline(float(a.reduction.omega), color="0.5", lw=0.8, ls="--")
    ax.set_xlabel(r"angular frequency $\omega$ (rad/s)")
    ax.set_ylabel("N s/m")
    _title(ax, r"criterion (11): $b > 2\sqrt{c\,m}$", True)
    _lean(ax)
    ax.legend(loc="best")
    _hz_axis(ax)
    _fit(fig, top=0.8)
    return fig


def plot_time(gs: GeneralSolution, a: Analysis, plt):
    n = a.model.n
    fig, axes = plt.subplots(n, 1, figsize=(6.2, 1.9 * n + 0.4), sharex=True, squeeze=False)
    for i, (ax, c) in enumerate(zip(axes[:, 0], a.model.coordinates)):
        ax.plot(gs.t, gs.x[i], label="from the initial state", lw=0.9)
        ax.plot(gs.t, gs.x_steady[i], label="steady state", lw=0.8, ls="--")
        ax.set_ylabel(f"${c[0]}_{{{c[1:]}}}$ (m)")
        ax.legend(loc="upper right")
    axes[-1, 0].set_xlabel("time t (s)")
    _fit(fig, top=0.2, hspace=0.25)
    return fig


def plot_phase_plane(gs: GeneralSolution, a: Analysis, plt):
    n = a.model.n
    fig, axes = plt.subplots(1, n, figsize=(3.1 * n, 3.0), squeeze=False)
    for i, (ax, c) in enumerate(zip(axes[0], a.model.coordinates)):
        lab = f"{c[0]}_{{{c[1:]}}}"
        ax.plot(gs.x[i], gs.v[i], lw=0.7, label="from the initial state")
        ax.plot(gs.x_steady[i], gs.v_steady[i], lw=0.7, ls="--", label="steady state")
        ax.plot([0], [0], "k+")
        ax.set_xlabel(f"${lab}$ (m)")
        ax.set_ylabel(f"$v_{{{c[1:]}}}$ (m/s)")
        ax.ticklabel_format(style="sci", scilimits=(-2, 3))
    axes[0, 0].legend(loc="best")
    _fit(fig, top=0.2, left=0.9)
    return fig


def figure_data(a: Analysis) -> dict[str, object]:
    """The data twin of every figure, keyed by figure name."""
    fr = a.frequency_response()
    cur = a.reduction_curve()
    data: dict[str, object] = {"schematic": schematic_data(a.model), "afc": fr, "phase_response": fr,
                               "transmissibility": fr, "reduction": cur, "criterion": cur}
    for k, v in enumerate(a.model.variants, 1):
        if a.steady.get(v.name) is not None:
            gs = a.general_solution(v.name)
            data[f"time_v{k}"] = gs
            data[f"phase_v{k}"] = gs
    return data


_PLOTS = {"schematic": lambda d, a, plt: plot_schematic(d, plt), "afc": plot_afc,
          "phase_response": plot_phase_response, "transmissibility": plot_transmissibility,
          "reduction": plot_reduction, "criterion": plot_criterion}


_JOB: tuple | None = None  # (analysis, data, folder, formats) for forked workers


def _render_one(name: str) -> str:
    a, data, folder, formats = _JOB
    plt = _mpl()
    d = data[name]
    if name.startswith("time_"):
        fig = plot_time(d, a, plt)
    elif name.startswith("phase_v"):
        fig = plot_phase_plane(d, a, plt)
    else:
        fig = _PLOTS[name](d, a, plt)
    for fmt in formats:
        meta = {"Date": None} if fmt == "svg" else {"CreationDate": None, "ModDate": None} if fmt == "pdf" else {}
        fig.savefig(folder / f"{name}.{fmt}", format=fmt, metadata=meta)
    plt.close(fig)
    return name


def render_all(a: Analysis, folder: Path, formats: tuple[str, ...], data: dict | None = None,
               workers: int | None = None, background: bool = False):
    """Draw every figure into ``folder`` in each of ``formats`` (``svg``, ``pdf``, ``png``); returns name -> stem.

    Figures are independent, so where ``fork`` exists they are drawn by up to ``workers`` processes
    (default: the number of cores, at most 4); the files are the same bytes either way. With
    ``background=True`` it returns at once a function that waits for the figures (and re-raises).
    """
    global _JOB
    import multiprocessing as mp
    import os

    folder.mkdir(parents=True, exist_ok=True)
    data = figure_data(a) if data is None else data
    _mpl()
    _JOB = (a, data, folder, formats)
    names = list(data)
    n = workers if workers is not None else min(4, os.cpu_count() or 1)
    if n > 1 and len(names) > 2 and "fork" in mp.get_all_start_methods():
        pool = mp.get_context("fork").Pool(n)
        _JOB = None  # the children have their copy
        # the slowest figures first, so the workers finish together
        order = sorted(names, key=lambda k: k in ("schematic",) or k.startswith("time_"))
        pending = pool.map_async(_render_one, order, chunksize=1)
        pool.close()

        def wait() -> dict[str, str]:
            try:
                return {k: k for k in pending.get()}
            finally:
                pool.terminate()
                pool.join()

        return wait if background else wait()
    try:
        done = {k: k for k in (_render_one(k) for k in names)}
    finally:
        _JOB = None
    return (lambda: done) if background else done
