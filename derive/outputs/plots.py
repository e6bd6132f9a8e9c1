"""Drawing (matplotlib, Agg): every figure from its plain data twin.

Nothing here needs SymPy: the data are :mod:`derive.core.curves` arrays, a :class:`Schematic` and a :class:`Frame`
(the few model facts a plot labels), so the figure process (:mod:`derive.outputs.painter`) can be forked before
the caller loads SymPy. Output is deterministic: a fixed SVG hash salt, no dates in SVG/PDF metadata, fixed
fonts, sizes and margins; the same data give the same bytes, drawn in one process or several.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ..core.curves import (FrequencyResponse, GeneralSolution, ReductionCurve, RegionMap, Scatter, SchemeComparison, Study,
                     StiffnessCurve)
from ..errors import STORAGE, RenderError

__all__ = ["Frame", "Schematic", "figure", "draw", "plot_schematic", "plot_afc", "plot_phase_response",
           "plot_transmissibility", "plot_reduction", "plot_criterion", "plot_time", "plot_phase_plane"]


@dataclass(frozen=True)
class Frame:
    """What the plots say about the model: coordinate names, load frequencies to mark (rad/s), the
    reduction's evaluation frequency and output mass."""

    coordinates: tuple[str, ...]
    load_omegas: tuple[float, ...]
    reduction_omega: float
    output: str


_SUB = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")
_SUP = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")


def _sub(name: str) -> str:
    """``x12`` -> ``x₁₂``: coordinate names with Unicode subscripts (no mathtext: see :func:`_mpl`)."""
    return name[0] + name[1:].translate(_SUB)


def _sci(label: str) -> str:
    """A log-axis tick label from matplotlib's mathtext form, in Unicode: ``$\\mathdefault{10^{-3}}$`` -> 10⁻³."""
    if not (label.startswith("$\\mathdefault{") and label.endswith("}$")):
        return label
    body = label[len("$\\mathdefault{"):-2].replace("\\times", "×")
    head, _, exp = body.partition("^{")
    out = head + exp.rstrip("}").translate(_SUP) if exp else head
    return out.replace("-", "−") if out.startswith("-") else out


def _unicode(inner):
    """matplotlib's own formatter, its labels written in Unicode instead of mathtext (same ticks, same text)."""
    from matplotlib.ticker import Formatter

    class Unicode(Formatter):
        def set_axis(self, axis):
            super().set_axis(axis)
            inner.set_axis(axis)

        def set_locs(self, locs):
            inner.set_locs(locs)

        def __call__(self, x, pos=None):
            return _sci(inner(x, pos))

        def format_ticks(self, values):
            return [_sci(t) for t in inner.format_ticks(values)]

        def __getattr__(self, name):  # format_data, get_offset, labelOnlyBase, ...
            return getattr(inner, name)

    return Unicode()


def _plain_text(fig) -> None:
    """Every log axis labelled without mathtext: a mathtext layout costs ~10 ms per label and output format."""
    from matplotlib.ticker import LogFormatterMathtext

    for ax in [*fig.axes, *(c for a in fig.axes for c in a.child_axes)]:  # child: the Hz axis
        for axis in (ax.xaxis, ax.yaxis):
            for get, put in ((axis.get_major_formatter, axis.set_major_formatter),
                             (axis.get_minor_formatter, axis.set_minor_formatter)):
                f = get()
                if isinstance(f, LogFormatterMathtext):
                    put(_unicode(f))


def _minor_marks(fig) -> None:
    """Minor ticks of log axes drawn as one marker line per axis.

    The marks are the ones matplotlib draws (its minor locations, its TICKDOWN/TICKLEFT markers, sizes and
    colours), but matplotlib builds five artists for every tick, and that was a third of the drawing time.
    Limits are frozen first so that the marks cannot move them.
    """
    import matplotlib as mpl
    from matplotlib import lines
    from matplotlib.ticker import NullLocator

    rc = mpl.rcParams
    for ax in fig.axes:
        ax.set_xlim(ax.get_xlim())
        ax.set_ylim(ax.get_ylim())
        axes = [(ax, ax.xaxis, "x", 0.0, lines.TICKDOWN, None), (ax, ax.yaxis, "y", 0.0, lines.TICKLEFT, None)]
        for sec in ax.child_axes:  # the Hz axis on top: its marks go on the parent, at y = 1
            sec.set_xlim(*(_w_to_hz(x) for x in ax.get_xlim()))  # as its draw will set them
            axes.append((ax, sec.xaxis, "x", 1.0, lines.TICKUP, _hz_to_w))
        for host, axis, xy, at, marker, to_host in axes:
            if "log" not in axis.get_scale():
                continue
            lo, hi = sorted(axis.get_view_interval())
            locs = [v for v in axis.get_minorticklocs() if lo <= v <= hi]
            if any(axis.get_minor_formatter().format_ticks(locs)):
                continue  # a range of under a decade or so: the minor ticks carry the labels, keep them
            axis.set_minor_locator(NullLocator())
            if not locs:
                continue
            if to_host is not None:
                locs = [to_host(v) for v in locs]
            pos, other = (locs, [at] * len(locs))
            xs, ys, tr = (pos, other, host.get_xaxis_transform()) if xy == "x" else (other, pos, host.get_yaxis_transform())
            host.add_artist(lines.Line2D(xs, ys, transform=tr, marker=marker, linestyle="none", clip_on=False,
                                         markersize=rc[f"{xy}tick.minor.size"], color=rc[f"{xy}tick.color"],
                                         markeredgewidth=rc[f"{xy}tick.minor.width"], zorder=2.5))


def _mpl():
    """pyplot on the Agg backend with derive's fixed style; returns the ``pyplot`` module."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    matplotlib.rcParams.update({
        "text.parse_math": False,  # user names are shown literally, and mathtext is the slowest text path
        "svg.hashsalt": "derive", "svg.fonttype": "none", "pdf.fonttype": 3, "font.size": 9,
        "pdf.compression": 1,  # zlib level 6 costs ~5x the time of level 1 for ~10% smaller figures
        "axes.grid": True, "grid.alpha": 0.3, "figure.dpi": 100, "savefig.bbox": "standard",
        "path.simplify": True, "axes.titlesize": 9, "legend.fontsize": 8, "lines.linewidth": 1.2,
    })
    return plt


@dataclass(frozen=True)
class Schematic:
    """Node positions and element drawing order for the network picture."""

    nodes: dict[str, tuple[float, float]]
    elements: tuple[tuple[str, str, str, str, float], ...]  # name, kind, a, b, horizontal offset
    massless: tuple[str, ...] = ()  # nodes drawn as small circles
    ratios: tuple[float, ...] = ()  # each element's ratio (empty: all 1)


def _ends(data: Schematic, a: str, b: str, off: float) -> tuple[np.ndarray, np.ndarray]:
    """Where an element's drawing starts and ends: box edge to box edge (or the ground line)."""
    (xa, ya), (xb, yb) = data.nodes[a], data.nodes[b]
    half = {n: (0.2 if n in data.massless else 0.35) for n in (a, b)}
    if a == "base":
        xa = xb
    if b == "base":
        xb = xa
    if ya == yb:  # masses side by side: horizontal, parallel elements stacked
        (xl, nl), (xr, nr) = sorted(((xa, a), (xb, b)))
        wl, wr = (0.2 if nl in data.massless else 0.8), (0.2 if nr in data.massless else 0.8)
        return np.array([xl + wl, ya + off / 2]), np.array([xr - wr, ya + off / 2])
    (ylo, xlo, nlo), (yhi, xhi, nhi) = sorted([(ya, xa + off, a), (yb, xb + off, b)])
    return (np.array([xlo, ylo + (half[nlo] if ylo > 0 else 0.0)]), np.array([xhi, yhi - half[nhi]]))


def plot_schematic(data: Schematic, plt):
    fig, ax = plt.subplots(figsize=(4.2, 1.6 + 1.1 * max(y for _, y in data.nodes.values())))
    ax.set_axis_off()
    xs = [x for x, _ in data.nodes.values()]
    ratios = data.ratios or (1.0,) * len(data.elements)
    for (name, kind, a, b, off), r in zip(data.elements, ratios):
        p0, p1 = _ends(data, a, b, off)
        u = (p1 - p0) / max(float(np.hypot(*(p1 - p0))), 1e-9)  # along the element
        nrm = np.array([u[1], -u[0]]) if u[1] > 0 or (u[1] == 0 and u[0] < 0) else np.array([-u[1], u[0]])
        if u[1] == 0 and off < 0:  # the lower of side-by-side elements: its zigzag and label face down
            nrm = -nrm
        t = np.linspace(0, 1, 200)[:, None]
        c = (p0 + p1) / 2
        if kind == "spring":
            zig = 0.15 * np.sign(np.sin(2 * np.pi * 6 * np.clip((t - 0.2) / 0.6, 0, 1))) * ((t > 0.2) & (t < 0.8))
            pts = p0 + (p1 - p0) * t + zig * nrm
            ax.plot(pts[:, 0], pts[:, 1], color="C0")
        elif kind == "inerter":  # rod, a flywheel box with two bars (the inerter symbol)
            ax.plot([p0[0], p1[0]], [p0[1], p1[1]], color="C2")
            box = [c + s * u + q * nrm for s, q in ((-0.2, -0.16), (0.2, -0.16), (0.2, 0.16), (-0.2, 0.16), (-0.2, -0.16))]
            ax.fill(*np.array(box).T, facecolor="white", edgecolor="C2", zorder=3)
            for s_ in (-0.07, 0.07):
                bar = np.array([c + s_ * u - 0.16 * nrm, c + s_ * u + 0.16 * nrm])
                ax.plot(bar[:, 0], bar[:, 1], color="C2", lw=1.5, zorder=4)
        else:  # a dashpot: rod, cylinder open at one end, piston
            ax.plot([p0[0], p1[0]], [p0[1], p1[1]], color="C3")
            cyl = [c + s * u + q * nrm for s, q in ((0.15, -0.18), (-0.25, -0.18), (-0.25, 0.18), (0.15, 0.18))]
            ax.plot(*np.array(cyl).T, color="C3")
            piston = np.array([c + 0.05 * u - 0.12 * nrm, c + 0.05 * u + 0.12 * nrm])
            ax.plot(piston[:, 0], piston[:, 1], color="C3", lw=2.5)
        tx, ty = c + 0.3 * nrm
        label = name if r == 1 else f"{name} ×{r:g}"  # acts on x_b - r x_a: a lever in series
        ax.text(tx, ty, label, fontsize=8, va="center", ha="left" if nrm[0] > 0.5 else "center", parse_math=False)
    for n, (x, y) in data.nodes.items():
        if n == "base":
            continue
        if n in data.massless:  # a junction without mass
            ax.add_patch(plt.Circle((x, y), 0.2, facecolor="white", edgecolor="0.2", zorder=5))
            ax.text(x + 0.3, y, n, ha="left", va="center", fontsize=8, style="italic", parse_math=False)
            continue
        ax.add_patch(plt.Rectangle((x - 0.8, y - 0.35), 1.6, 0.7, color="0.85", ec="0.2"))
        ax.text(x, y, n, ha="center", va="center", fontsize=9, parse_math=False)
    span = (min(xs) - 1.5, max(xs) + 1.5)
    ax.fill_between(span, -0.25, 0, hatch="///", facecolor="none", edgecolor="0.4", lw=0)
    ax.plot(span, [0, 0], color="0.2")
    ax.text(span[0], -0.5, "base (x₀)", fontsize=8)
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
    _lean(sec)


def _null():
    from matplotlib.ticker import NullFormatter

    return NullFormatter()


def _legend(ax, **kw):
    """A legend whose labels (user names among them) are literal text, never mathtext: derive's style says so,
    but a notebook draws with the user's rcParams (``m$$1`` failed there)."""
    leg = ax.legend(**kw)
    for t in leg.get_texts():
        t.set_parse_math(False)
    return leg


def _title(ax, text: str, top: bool = False):
    """A title at a fixed height (automatic placement costs a layout pass per axes)."""
    # pad in points: above the Hz axis of a top panel; user names in titles are literal, never mathtext
    ax.set_title(text, y=1.0, pad=30 if top else 3, parse_math=False)


def _lean(ax):
    """No labels on minor ticks of a frequency axis (they would crowd it; unlabelled, they are drawn as marks)."""
    ax.xaxis.set_minor_formatter(_null())


def _marks(ax, f: Frame):
    for w in f.load_omegas:
        ax.axvline(w, color="0.6", lw=0.6, ls=":")


def _per_channel(fr: FrequencyResponse, f: Frame, plt, values, ylabel, title, label, log_y: bool, height: float):
    """One panel per load channel, one line per coordinate."""
    nch = len(fr.channels)
    fig, axes = plt.subplots(nch, 1, figsize=(6.2, height * nch), sharex=True, squeeze=False)
    for k, (ax, ch) in enumerate(zip(axes[:, 0], fr.channels)):
        for i, c in enumerate(f.coordinates):
            (ax.loglog if log_y else ax.semilogx)(fr.omega, values[k, i], label=label(c))
        ax.set_ylabel(ylabel(ch))
        _title(ax, title(ch), k == 0)
        _lean(ax)
        _marks(ax, f)
        if k == 0:  # the same lines in every panel: one legend (each one costs a layout per format)
            _legend(ax, loc="best")
            _hz_axis(ax)
    axes[-1, 0].set_xlabel("angular frequency ω (rad/s)")
    _fit(fig)
    return fig


def plot_afc(fr: FrequencyResponse, f: Frame, plt):
    return _per_channel(fr, f, plt, fr.amplitude, lambda ch: f"amplitude ({ch.unit.replace('^2', '²')})",
                        lambda ch: f"response to a {ch.label}", lambda c: f"|{_sub(c)}|", True, 2.2)


def plot_phase_response(fr: FrequencyResponse, f: Frame, plt):
    return _per_channel(fr, f, plt, fr.phase_deg, lambda ch: "phase (deg)",
                        lambda ch: f"phase, {ch.label} (unwrapped)", lambda c: _sub(c), False, 2.0)


def plot_transmissibility(fr: FrequencyResponse, f: Frame, plt):
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6.2, 4.6), sharex=True)
    tr = fr.transmissibility
    for k, ch in enumerate(fr.channels):
        if ch.kind == "force":
            ax1.loglog(fr.omega, tr[k], label=f"{ch.label}")
    ax1.axhline(1.0, color="0.3", lw=0.8, ls="--")
    ax1.set_ylabel("|Fₜ / F|")  # transmitted over applied force
    _title(ax1, "force transmissibility to the base", True)
    _legend(ax1, loc="best")
    _hz_axis(ax1)
    for i, c in enumerate(f.coordinates):
        ax2.loglog(fr.omega, np.abs(fr.base_motion[i]), label=f"|{_sub(c)} / x₀|")
    ax2.axhline(1.0, color="0.3", lw=0.8, ls="--")
    ax2.set_ylabel("motion transmissibility")
    _title(ax2, "response to base motion")
    ax2.set_xlabel("angular frequency ω (rad/s)")
    _legend(ax2, loc="best")
    for ax in (ax1, ax2):
        _marks(ax, f)
        _lean(ax)
    _fit(fig)
    return fig


def plot_reduction(cur: ReductionCurve, f: Frame, plt):
    fig, axes = plt.subplots(3, 1, figsize=(6.2, 6.0), sharex=True)
    w0 = f.reduction_omega
    axes[0].loglog(cur.omega, np.abs(cur.c), label="|c(ω)| (N/m)")
    axes[0].loglog(cur.omega, cur.modulus, label="|K*(ω)| (N/m)")
    _title(axes[0], f"single-mass equivalent on {f.output}", True)
    _legend(axes[0], loc="best")
    _hz_axis(axes[0])
    damped = bool(np.any(np.abs(cur.b) > 0))  # an undamped network has b = 0: no log axis for it
    (axes[1].loglog if damped else axes[1].semilogx)(cur.omega, np.abs(cur.b), color="C2", label="b(ω) (N s/m)")
    _legend(axes[1], loc="best")
    axes[2].semilogx(cur.omega, cur.loss_angle_deg, color="C3")
    axes[2].set_ylabel("loss angle (deg)")
    axes[2].set_xlabel("angular frequency ω (rad/s)")
    for ax in axes:
        ax.axvline(w0, color="0.5", lw=0.8, ls="--")
        _lean(ax)
    _fit(fig)
    return fig


def plot_criterion(cur: ReductionCurve, f: Frame, plt):
    fig, ax = plt.subplots(figsize=(6.2, 3.0))
    damped = bool(np.any(np.abs(cur.b) > 0))
    (ax.loglog if damped else ax.semilogx)(cur.omega, np.abs(cur.b), label="b(ω)")
    ax.plot(cur.omega, cur.bound, label="2√(c(ω) m)")
    ok = cur.holds
    ax.fill_between(cur.omega, 1e-300, 1, where=ok, transform=ax.get_xaxis_transform(), color="C2", alpha=0.12,
                    label="criterion (11) holds")
    ax.axvline(f.reduction_omega, color="0.5", lw=0.8, ls="--")
    ax.set_xlabel("angular frequency ω (rad/s)")
    ax.set_ylabel("N s/m")
    _title(ax, "criterion (11): b > 2√(c m)", True)
    _lean(ax)
    _legend(ax, loc="best")
    _hz_axis(ax)
    _fit(fig, top=0.8)
    return fig


def plot_time(gs: GeneralSolution, f: Frame, plt):
    n = len(f.coordinates)
    fig, axes = plt.subplots(n, 1, figsize=(6.2, 1.9 * n + 0.4), sharex=True, squeeze=False)
    for i, (ax, c) in enumerate(zip(axes[:, 0], f.coordinates)):
        ax.plot(gs.t, gs.x[i], label="from the initial state", lw=0.9)
        ax.plot(gs.t, gs.x_steady[i], label="steady state", lw=0.8, ls="--")
        ax.set_ylabel(f"{_sub(c)} (m)")
    _legend(axes[0, 0], loc="upper right")  # the same two lines in every panel
    axes[-1, 0].set_xlabel("time t (s)")
    _fit(fig, top=0.2, hspace=0.25)
    return fig


def plot_phase_plane(gs: GeneralSolution, f: Frame, plt):
    n = len(f.coordinates)
    fig, axes = plt.subplots(1, n, figsize=(3.1 * n, 3.0), squeeze=False)
    for i, (ax, c) in enumerate(zip(axes[0], f.coordinates)):
        ax.plot(gs.x[i], gs.v[i], lw=0.7, label="from the initial state")
        ax.plot(gs.x_steady[i], gs.v_steady[i], lw=0.7, ls="--", label="steady state")
        ax.plot([0], [0], "k+")
        ax.set_xlabel(f"{_sub(c)} (m)")
        ax.set_ylabel(f"{_sub('v' + c[1:])} (m/s)")
        ax.ticklabel_format(style="sci", scilimits=(-2, 3))
    _legend(axes[0, 0], loc="best")
    _fit(fig, top=0.2, left=0.9)
    return fig


def plot_stiffness(sc: StiffnessCurve, f: Frame, plt):
    """|K*| and the loss angle against frequency in Hz, the notch and the peak marked."""
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6.2, 4.6), sharex=True)
    ax1.semilogy(sc.f_hz, sc.modulus, color="C0")
    ax1.set_ylabel("|K*| (N/m)")
    _title(ax1, f"dynamic stiffness at {sc.output}", True)
    ax2.plot(sc.f_hz, sc.loss_deg, color="C3")
    ax2.set_ylabel("loss angle (deg)")
    ax2.set_xlabel("frequency (Hz)")
    for fz, what in [(x, "notch") for x in sc.notches_hz] + [(x, "peak") for x in sc.peaks_hz]:
        for ax in (ax1, ax2):
            ax.axvline(fz, color="0.4", lw=0.8, ls="--")
        ax1.annotate(f"{what} {fz:.3g} Hz", (fz, float(np.interp(fz, sc.f_hz, sc.modulus))), xytext=(4, 6),
                     textcoords="offset points", fontsize=8)
    if sc.loss_peak is not None:
        fz, deg = sc.loss_peak
        ax2.plot([fz], [deg], "o", color="C3", ms=4)
        ax2.annotate(f"{deg:.3g}° at {fz:.3g} Hz", (fz, deg), xytext=(6, -10), textcoords="offset points", fontsize=8)
    for ax in (ax1, ax2):
        _lean(ax)
    _fit(fig)
    return fig


def plot_schemes(sc: SchemeComparison, f: Frame, plt):
    """The network against its mass-only scheme: the same |K*|, another base-excited |X/X0|."""
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6.2, 4.6), sharex=True)
    ax1.semilogy(sc.f_hz, sc.k_network, color="C0", label="network (inerter to the base)")
    ax1.semilogy(sc.f_hz, sc.k_mass_only, color="C1", ls="--", label="mass-only scheme")
    ax1.set_ylabel("|K*| (N/m)")
    _title(ax1, "base fixed: the same dynamic stiffness", True)
    _legend(ax1, loc="best")
    ax2.semilogy(sc.f_hz, sc.t_network, color="C0", label="network")
    ax2.semilogy(sc.f_hz, sc.t_mass_only, color="C1", ls="--", label="mass-only scheme")
    ax2.set_ylabel(f"|X/X0| at {sc.output}")
    ax2.set_xlabel("frequency (Hz)")
    _legend(ax2, loc="best")
    for ax in (ax1, ax2):
        _lean(ax)
    _fit(fig)
    return fig


def plot_region(rm: RegionMap, f: Frame, plt):
    """Verdict regions of a grid sweep, the closed-form boundary of (11) and contours of the peak."""
    from matplotlib.colors import ListedColormap

    fig, ax = plt.subplots(figsize=(6.2, 4.6))
    X, Y = np.meshgrid(rm.x, rm.y)
    cmap = ListedColormap(["#f4cccc", "#fff2cc", "#d9ead3", "#b6d7a8"])
    # a raster inside the vector file: a 1000 x 1000 grid would otherwise be a million SVG rectangles
    ax.pcolormesh(X, Y, rm.code, cmap=cmap, vmin=-0.5, vmax=3.5, shading="nearest", rasterized=rm.code.size > 4096)
    if np.any(np.isfinite(rm.ratio)) and np.nanmin(rm.ratio) < 1 < np.nanmax(rm.ratio):
        cs = ax.contour(X, Y, rm.ratio, levels=[1.0], colors="k", linewidths=1.6)
        ax.clabel(cs, fmt={1.0: "b = 2√(cm)"}, fontsize=7)
    if np.any(np.isfinite(rm.peak)):
        lv = np.unique(np.round(np.nanpercentile(rm.peak, [10, 30, 50, 70, 90]), 3))
        if lv.size > 1:
            c2 = ax.contour(X, Y, rm.peak, levels=lv, colors="0.35", linewidths=0.7, linestyles="--")
            ax.clabel(c2, fontsize=6, fmt="%.3g")
    styles = {"criterion_11": ("C1", "--", 1.2), "margin": ("C0", "-", 1.2), "aperiodic": ("C4", "-.", 1.2),
              "stable": ("C3", ":", 1.4)}
    for bd in rm.curves:  # the closed forms' curves over the sampled map (the (11) one on its contour)
        color, ls, lw = styles.get(bd.key, ("k", "-", 1.0))
        ax.plot(bd.x, bd.y, color=color, ls=ls, lw=lw, label=bd.text + " (closed form)")
    ax.plot([rm.point[0]], [rm.point[1]], "k*", ms=10, label="the file's design")
    if rm.x_log:
        ax.set_xscale("log")
    if rm.y_log:
        ax.set_yscale("log")
    ax.set_xlabel(rm.x_name)
    ax.set_ylabel(rm.y_name)
    _title(ax, "red: unstable · yellow: stable · light green: + margin W > 3 or (11) · green: all three", True)
    _legend(ax, loc="upper right")  # "best" would test every one of a million cells for overlap
    _lean(ax)
    _fit(fig, top=0.6, left=0.9)
    return fig


def plot_scatter(sc: Scatter, f: Frame, plt):
    """Histograms of the metrics of a tolerance run: the nominal design and each verdict's threshold marked."""
    fig, axes = plt.subplots(len(sc.names), 1, figsize=(6.2, 1.9 * len(sc.names) + 0.6))
    axes = np.atleast_1d(axes)
    for ax, name, v, x0, lim in zip(axes, sc.names, sc.values, sc.nominal, sc.limits):
        v = v[np.isfinite(v)]
        if v.size:
            ax.hist(v, bins=50, color="C0", alpha=0.75)
        ax.axvline(x0, color="k", lw=1.2, label="nominal design")
        if lim is not None:
            ax.axvline(lim, color="C3", lw=1.0, ls="--", label=f"threshold {lim:g}")
        ax.set_xlabel(name)
        ax.set_ylabel("designs")
        _legend(ax, loc="upper right")
        _lean(ax)
    _fit(fig, top=0.3, hspace=0.9)
    return fig


def plot_study(sd: Study, f: Frame, plt):
    """Margins, the criterion ratio, the peak and the roots of Q against the one varied parameter."""
    fig, axes = plt.subplots(4, 1, figsize=(6.2, 8.0), sharex=True)
    x = sd.x
    for ax, y, label, lim in ((axes[0], sd.W_min, "min W", 3.0), (axes[1], sd.criterion_ratio, "b/(2√(cm))", 1.0),
                              (axes[2], sd.peak, "peak |X/X0|", None)):
        ax.plot(x, y, color="C0")
        fin = y[np.isfinite(y)]
        if fin.size and fin.min() > 0 and fin.max() > 100 * fin.min():  # e.g. W over decades of a damper
            ax.set_yscale("log")
        if lim is not None:
            ax.axhline(lim, color="0.5", ls="--", lw=0.8, label=f"threshold {lim:g}")
            _legend(ax, loc="best" if x.size < 2000 else "upper right")
        ax.set_ylabel(label)
    ax = axes[3]
    lam = sd.roots
    rate = -lam.real
    osc = np.abs(lam.imag) > 1e-7 * np.abs(lam)
    shown = rate > 0
    xx = np.broadcast_to(x[:, None], lam.shape)
    ax.scatter(xx[shown & ~osc], rate[shown & ~osc], s=3, color="C0", label="real root: −λ")
    ax.scatter(xx[shown & osc], rate[shown & osc], s=3, color="C3", label="complex pair: −Re λ")
    if np.any(shown):
        ax.set_yscale("log")
    ax.set_ylabel("decay rates (1/s)")
    ax.set_xlabel(sd.name)
    _legend(ax, loc="upper right")
    for a in axes:
        a.axvline(sd.point, color="k", lw=0.8, ls=":")
        if sd.log:
            a.set_xscale("log")
    axes[0].set_title(f"dotted: the file's {sd.name}", loc="left", fontsize=8, parse_math=False)
    _fit(fig, top=0.4, hspace=0.35)
    return fig


_PLOTS: dict[str, Callable] = {"schematic": lambda d, f, plt: plot_schematic(d, plt), "afc": plot_afc,
                               "phase_response": plot_phase_response, "transmissibility": plot_transmissibility,
                               "reduction": plot_reduction, "criterion": plot_criterion, "time": plot_time,
                               "phase": plot_phase_plane, "stiffness": plot_stiffness, "schemes": plot_schemes,
                               "sweep_map": plot_region, "tolerance": plot_scatter, "study": plot_study}


def _kind(name: str) -> str:
    """``time_v2`` -> ``time``, ``phase_v1`` -> ``phase``; other names are their own kind."""
    if name.startswith(("region_", "study_")):  # a sweep's figures, named after their parameters
        return "sweep_map" if name.startswith("region_") else "study"
    return name.split("_v")[0] if name.startswith(("time_v", "phase_v")) else name


_META = {"svg": {"Date": None}, "pdf": {"CreationDate": None, "ModDate": None}}  # no dates: same bytes


def _both(fa, fb):
    """Call ``fb`` then ``fa`` (whose result counts), each with its own half of any two-part context."""
    def call(*args, **kw):
        fb(*[x._b if isinstance(x, _TeeGC) else x for x in args], **kw)
        return fa(*[x._a if isinstance(x, _TeeGC) else x for x in args], **kw)

    return call


class _TeeGC:
    """A graphics context that is two: every setting goes to both, every reading comes from the first."""

    def __init__(self, a, b):
        self._a, self._b = a, b

    def __getattr__(self, name):
        fa = getattr(self._a, name)
        return fa if not callable(fa) or name.startswith("get_") else _both(fa, getattr(self._b, name))


class _Tee:
    """One traversal of the figure drawing into two renderers (the SVG's answers every question).

    Laying out ticks, labels and legends is the same work for every vector format at 72 dpi; drawn once for
    both it costs ~15% less. Only Text.draw asks which way y runs (SVG down, PDF up): its y is mirrored
    for the second renderer.
    """

    def __init__(self, a, b):
        self._a, self._b = a, b

    def new_gc(self):
        return _TeeGC(self._a.new_gc(), self._b.new_gc())

    def draw_text(self, gc, x, y, s, prop, angle, ismath=False, mtext=None):
        self._a.draw_text(gc._a, x, y, s, prop, angle, ismath=ismath, mtext=mtext)
        if self._a.flipy() != self._b.flipy():
            y = self._a.get_canvas_width_height()[1] - y
        self._b.draw_text(gc._b, x, y, s, prop, angle, ismath=ismath, mtext=mtext)

    def __getattr__(self, name):
        fa = getattr(self._a, name)
        if not callable(fa) or not name.startswith(("draw_", "open_group", "close_group", "start_", "stop_")):
            return fa
        return _both(fa, getattr(self._b, name))


def _save_svg_and_pdf(fig, svg: Path, pdf: Path) -> None:
    """``savefig`` to SVG and to PDF with one drawing of the figure (matplotlib's print_svg/print_pdf, merged)."""
    from matplotlib.backends.backend_mixed import MixedModeRenderer
    from matplotlib.backends.backend_pdf import PdfFile, RendererPdf
    from matplotlib.backends.backend_svg import RendererSVG

    dpi = fig.dpi
    fig.dpi = 72  # both formats count in points
    try:
        width, height = fig.get_size_inches()
        with open(svg, "w", encoding="utf-8") as fh:
            file = PdfFile(str(pdf), metadata=_META["pdf"])
            try:
                file.newPage(width, height)
                rs = MixedModeRenderer(fig, width, height, dpi,
                                       RendererSVG(width * 72, height * 72, fh, image_dpi=dpi, metadata=_META["svg"]))
                rp = MixedModeRenderer(fig, width, height, dpi, RendererPdf(file, dpi, height, width))
                fig.draw(_Tee(rs, rp))
                rs.finalize()
                rp.finalize()
                file.finalize()
            finally:
                file.close()
    finally:
        fig.dpi = dpi


def _save(fig, folder: Path, name: str, formats: tuple[str, ...]) -> None:
    rest = list(formats)
    if "svg" in rest and "pdf" in rest:
        try:
            _save_svg_and_pdf(fig, folder / f"{name}.svg", folder / f"{name}.pdf")
            rest = [f for f in rest if f not in ("svg", "pdf")]
        except (AttributeError, TypeError, ImportError):  # another matplotlib's internals: one savefig each
            pass
    for fmt in rest:
        fig.savefig(folder / f"{name}.{fmt}", format=fmt, metadata=_META.get(fmt, {}))


def _finish(fig) -> None:
    """What every figure gets before it is saved: Unicode log labels, minor ticks as marks."""
    _plain_text(fig)
    _minor_marks(fig)


def figure(name: str, data: object, frame: Frame, plt):
    """The finished figure ``name`` (a kind from ``_PLOTS``, e.g. ``afc`` or ``time_v2``), ready to save."""
    fig = _PLOTS[_kind(name)](data, frame, plt)
    _finish(fig)
    return fig


def draw(name: str, data: object, frame: Frame, folder: Path, formats: tuple[str, ...]) -> str:
    """Draw figure ``name`` from its data into ``folder/name.<fmt>`` for each format (svg, pdf, png)."""
    plt = _mpl()
    try:
        _save(figure(name, data, frame, plt), Path(folder), name, tuple(formats))
    except OSError as exc:
        if exc.errno in STORAGE:  # the disk refused the file: an output error (exit 5), not a drawing one
            raise
        raise RenderError(f"figure {name}: {type(exc).__name__}: {exc}") from None
    except (ValueError, OverflowError, RuntimeError) as exc:  # matplotlib on data it cannot draw
        raise RenderError(f"figure {name}: {type(exc).__name__}: {exc}") from None
    finally:
        plt.close("all")
    return name
