"""Drawing (matplotlib, Agg): every figure from its plain data twin.

Nothing here needs SymPy: the data are :mod:`derive.core.curves` arrays, a :class:`Schematic` and a :class:`Frame`
(the few model facts a plot labels), so the figure process (:mod:`derive.outputs.painter`) can be forked before
the caller loads SymPy. Output is deterministic: a fixed SVG hash salt, no dates in SVG/PDF metadata, fixed
fonts, sizes and margins; the same data give the same bytes, drawn in one process or several.

The text is Computer Modern, as in the report: matplotlib's own ``cmr10`` and its mathtext ``cm`` fonts, embedded
in each PDF as TrueType (Type 42) subsets and drawn as outlines in each SVG (no font is needed to view it).
The style is derive's alone: a ``matplotlibrc`` in the working folder, ``MATPLOTLIBRC`` or ``MPLCONFIGDIR`` does
not change a figure (:func:`_mpl` starts from matplotlib's defaults). Names are typeset by
:mod:`derive.core.names` (``x_engine``, ``m_1``); mathtext is parsed only where a label has maths
(:class:`Label`), and a name that is not maths is shown as written, ``$`` and all.
"""
from __future__ import annotations

import functools
import logging
import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, NamedTuple

import numpy as np

from ..core.curves import (FrequencyResponse, GeneralSolution, ReductionCurve, RegionMap, ResponsePSD, Scatter,
                           SchemeComparison, ShockHistory, ShockSpectrum, StiffnessCurve, Study)
from ..core.names import coordinate_sub, is_word, mass_tex, tex_name
from ..errors import STORAGE, RenderError

__all__ = ["Label", "Frame", "Part", "Schematic", "SchematicElement", "name_label", "mass_label",
           "coordinate_labels", "split_items", "part_name", "MAX_CHANNELS", "MAX_COORDINATES", "figure", "draw",
           "plot_schematic", "plot_afc", "plot_phase_response", "plot_transmissibility", "plot_reduction",
           "plot_criterion", "plot_time", "plot_phase_plane"]


class Label(NamedTuple):
    """A text as a figure shows it: with ``math`` it is mathtext (maths between ``$``, from
    :mod:`derive.core.names`), else it is shown literally, every ``$`` included."""

    text: str
    math: bool = False


def name_label(name: str) -> Label:
    """A name in running text: its symbol (``m1`` -> m₁, ``k_r`` -> k_r, ``eta`` -> η), a word as written
    (``engine``: upright, as ``\\mathrm`` would set it, without mathtext), anything else literally."""
    if is_word(name):
        return Label(name)
    t = tex_name(name)
    return Label(f"${t}$", True) if t is not None else Label(name)


def mass_label(name: str) -> Label:
    """A mass's symbol as the report prints it (``m1`` -> m₁, ``engine`` -> m_engine), else the name literally."""
    t = mass_tex(name)
    return Label(f"${t}$", True) if t is not None else Label(name)


def coordinate_labels(masses: tuple[str, ...], nodes: tuple[str, ...]) -> tuple[tuple[Label, ...], tuple[Label, ...]]:
    """The displacement and velocity labels of every coordinate (the masses', numbered from 1, then the massless
    nodes'): ``$x_{1}$``, ``$v_{\\mathrm{engine}}$``; ``x[my mass]`` for a name that is not maths."""
    xs, vs = [], []
    for name, index in [(m, i + 1) for i, m in enumerate(masses)] + [(n, None) for n in nodes]:
        sub = coordinate_sub(name, index)
        if sub is None:
            xs.append(Label(f"x[{name}]"))
            vs.append(Label(f"v[{name}]"))
        else:
            xs.append(Label(f"$x_{{{sub}}}$", True))
            vs.append(Label(f"$v_{{{sub}}}$", True))
    return tuple(xs), tuple(vs)


@dataclass(frozen=True)
class Frame:
    """What the plots say about the model: coordinate names, load frequencies to mark (rad/s), the
    reduction's evaluation frequency and output mass, and how each coordinate is labelled.

    ``dofs`` are the junctions of the coordinates (masses, then massless nodes), ``x_labels`` / ``v_labels`` each
    coordinate's displacement / velocity label, ``dof_labels`` each junction's name as running text (a load's
    "unit force on m₁"). Left out, the labels follow from ``coordinates`` (``x1`` -> x₁, a node's name)."""

    coordinates: tuple[str, ...]
    load_omegas: tuple[float, ...]
    reduction_omega: float
    output: str
    dofs: tuple[str, ...] = ()
    x_labels: tuple[Label, ...] = ()
    v_labels: tuple[Label, ...] = ()
    dof_labels: tuple[Label, ...] = ()
    units: tuple[tuple[str, str], ...] = ()  # (parameter name, its unit): masses kg, springs N/m, ...
    frequency_unit: str = "rad/s"  # of every frequency axis, the same in every figure: "rad/s" or "Hz"
    amplitude_scale: str = "linear"  # the amplitude-frequency characteristics on log axes, or "dB"

    def fx(self, w):
        """A frequency in rad/s on the figures' frequency axis (Hz when the report is in Hz)."""
        return w / (2 * math.pi) if self.frequency_unit == "Hz" else w

    def fh(self, hz):
        """A frequency in Hz on the figures' frequency axis (rad/s unless the report is in Hz)."""
        return hz if self.frequency_unit == "Hz" else hz * (2 * math.pi)

    @property
    def funit(self) -> str:
        return self.frequency_unit

    def __post_init__(self):
        if len(self.x_labels) != len(self.coordinates) or len(self.v_labels) != len(self.coordinates):
            n = 0
            while n < len(self.coordinates) and self.coordinates[n] == f"x{n + 1}":
                n += 1
            xs, vs = coordinate_labels(tuple(f"m{i + 1}" for i in range(n)), tuple(self.coordinates[n:]))
            object.__setattr__(self, "x_labels", xs)
            object.__setattr__(self, "v_labels", vs)
        if len(self.dof_labels) != len(self.dofs):
            object.__setattr__(self, "dof_labels", tuple(name_label(d) for d in self.dofs))

    def junction(self, name: str | None) -> Label:
        """How the junction ``name`` is named in a label (its symbol, or the name as written)."""
        if name in self.dofs:
            return self.dof_labels[self.dofs.index(name)]
        return name_label(name or "")


#: at most this many load channels (panels) in one amplitude or phase figure: more make afc_2, afc_3, ...
MAX_CHANNELS = 4
#: at most this many coordinates (panels) in one time-history or phase-portrait figure: time_v1_2, ...
MAX_COORDINATES = 12


@dataclass(frozen=True)
class Part:
    """The data twin of one figure of a set that shares one data twin (``afc``, ``afc_2``, ...): ``items`` are
    the load channels (frequency figures) or the coordinates (time histories, phase portraits) it draws,
    0-based; it is part ``part`` of ``parts``."""

    data: object
    items: tuple[int, ...]
    part: int = 1
    parts: int = 1


def split_items(n: int, most: int) -> list[tuple[int, ...]]:
    """``range(n)`` in as few runs of at most ``most`` as there can be, as even as they can be.

    >>> split_items(13, 4), split_items(3, 4)
    ([(0, 1, 2, 3), (4, 5, 6), (7, 8, 9), (10, 11, 12)], [(0, 1, 2)])
    """
    k = max(1, -(-n // most))
    size, extra = divmod(n, k)
    out, at = [], 0
    for g in range(k):
        m = size + (g < extra)
        out.append(tuple(range(at, at + m)))
        at += m
    return out


def part_name(base: str, part: int) -> str:
    """The file name of part ``part`` (from 1) of figure ``base``: ``afc``, ``afc_2``, ``time_v1_3``."""
    return base if part == 1 else f"{base}_{part}"


def _unpart(d, n: int) -> tuple[object, tuple[int, ...]]:
    """``(data twin, items drawn)`` of a figure's data: a :class:`Part` or a whole data twin (``n`` items)."""
    return (d.data, tuple(d.items)) if isinstance(d, Part) else (d, tuple(range(n)))


# -- text: Computer Modern, mathtext only where a label has maths --------------------------------------------

#: characters matplotlib's cmr10 draws as themselves (it is TeX's OT1 font: `<`, `|`, `_`, `{`, `"`, ... and most
#: of Latin-1 are other glyphs there); a literal text with any other character is set in STIX instead
_CM_SAFE = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789 !#$%&'()*+,-./:;=?@[]`\n")


def _cm_safe(s: str) -> bool:
    return all(c in _CM_SAFE for c in s)


def _plain(lab: Label) -> str:
    """A rough plain-text form of a mathtext label (``$x_{\\mathrm{engine}}$`` -> ``x_engine``)."""
    if not lab.math:
        return lab.text
    s = lab.text.replace("\\mathrm", "").replace("\\", "").replace("$", "")
    return s.replace("{", "").replace("}", "")


def _cat(*parts) -> Label:
    """Labels (and literal strings) joined into one label: mathtext if any part is maths."""
    labs = [p if isinstance(p, Label) else Label(p) for p in parts]
    if not any(lab.math for lab in labs):
        return Label("".join(lab.text for lab in labs))
    if not all(lab.math or _cm_safe(lab.text) for lab in labs):  # a literal part cmr10 cannot set: all literal
        return Label("".join(_plain(lab) for lab in labs))
    return Label("".join(lab.text if lab.math else lab.text.replace("$", r"\$") for lab in labs), True)


def _wrap(lab: Label, tex: tuple[str, str], plain: tuple[str, str]) -> Label:
    """``lab`` inside delimiters: ``tex`` around maths (``$|x_{1}|$``), ``plain`` around a literal text."""
    if lab.math and lab.text.startswith("$") and lab.text.endswith("$") and lab.text.count("$") == 2:
        return Label("$" + tex[0] + lab.text[1:-1] + tex[1] + "$", True)
    return _cat(plain[0], lab, plain[1])


def _lab(x) -> Label:
    return x if isinstance(x, Label) else Label(x)


def _text(ax, x, y, label, **kw):
    lab = _lab(label)
    return ax.text(x, y, lab.text, parse_math=lab.math, **kw)


def _xlabel(ax, label, **kw):
    lab = _lab(label)
    ax.set_xlabel(lab.text, parse_math=lab.math, **kw)


def _ylabel(ax, label, **kw):
    lab = _lab(label)
    ax.set_ylabel(lab.text, parse_math=lab.math, **kw)


def _line(ax, fn, *args, label=None, **kw):
    """``fn(*args)`` on ``ax`` (``ax.plot``, ``ax.loglog``, ...) with a legend label that is a :class:`Label`."""
    if label is not None:
        lab = _lab(label)
        if lab.math:
            ax.__dict__.setdefault("_derive_math", set()).add(lab.text)
        kw["label"] = lab.text
    return fn(*args, **kw)


def _legend(ax, *args, math_=None, **kw):
    """A legend whose labels are literal text unless :func:`_line` said they are maths: derive's style says so,
    but a notebook draws with the user's rcParams (``m$$1`` failed there)."""
    leg = ax.legend(*args, **kw)
    math_ = ax.__dict__.get("_derive_math", set()) if math_ is None else math_
    for t in leg.get_texts():
        t.set_parse_math(t.get_text() in math_)
    return leg


def _em(lab: Label) -> float:
    """The width of a label in ems, roughly (a Computer Modern character is about half an em)."""
    s = lab.text
    if not lab.math:
        return 0.5 * len(s)
    w, i, sub = 0.0, 0, 0
    while i < len(s):
        c = s[i]
        if c == "\\":
            j = i + 1
            while j < len(s) and s[j].isalpha():
                j += 1
            word = s[i + 1:j]
            if word not in ("mathrm", "mathdefault", "left", "right"):
                w += (0.35 if sub else 0.5) if word in ("", ",") or j == i + 1 else (0.7 if sub else 1.0) * 0.6
            i = max(j, i + 2) if j == i + 1 else j
            continue
        if c in "_^":
            sub = 2 if i + 1 < len(s) and s[i + 1] == "{" else 1
            i += 1
            continue
        if c == "{":
            i += 1
            continue
        if c == "}":
            sub = 0
            i += 1
            continue
        if c != "$":
            w += 0.35 if sub else 0.5
            if sub == 1:
                sub = 0
        i += 1
    return w


# -- matplotlib with derive's style ---------------------------------------------------------------------------

_STYLE = {
    # mathtext where a text has $...$: tick labels (cmr10 has no minus sign; 10^-3) and derive's maths labels;
    # every text that holds a user's words is made with parse_math=False (see Label)
    "text.parse_math": True,
    # cmr10 has no minus sign: a plain tick label's minus (and only that, in derive's own texts) is STIX's; a
    # log axis's labels (10^-3) are mathtext; mathtext's minus is cmsy10's
    "font.family": ["cmr10", "STIXGeneral", "DejaVu Serif"], "font.size": 9, "mathtext.fontset": "cm",
    "axes.formatter.use_mathtext": False, "axes.unicode_minus": True,
    "svg.hashsalt": "derive", "svg.fonttype": "path",  # the cm fonts' glyphs as outlines: no font needed to view
    "pdf.fonttype": 42, "ps.fonttype": 42,  # TrueType subsets, not Type 3
    "pdf.compression": 1,  # zlib level 6 costs ~5x the time of level 1 for ~10% smaller figures
    "axes.grid": True, "grid.alpha": 0.3, "figure.dpi": 100, "savefig.bbox": "standard",
    "path.simplify": True, "axes.titlesize": 9, "legend.fontsize": 8, "lines.linewidth": 1.2,
}


def _mpl():
    """pyplot on the Agg backend with derive's fixed style; returns the ``pyplot`` module.

    The style starts from matplotlib's own defaults, not from whatever matplotlibrc matplotlib read at import
    (the working folder's, ``MATPLOTLIBRC``, ``MPLCONFIGDIR``'s, the user's): ``text.usetex`` or a line width
    there changes no figure of derive's.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    matplotlib.rcdefaults()
    matplotlib.rcParams.update(_STYLE)
    global _SCALED_PARSE
    _SCALED_PARSE = True  # derive's own figures: one outline parse per label, scaled (see _share_mathtext)
    _share_mathtext()
    _share_font_subsets()
    # fontTools, subsetting matplotlib's cm fonts (dated 1970): "'created' timestamp seems very low"
    logging.getLogger("fontTools.ttLib.tables._h_e_a_d").setLevel(logging.ERROR)
    # matplotlib's advice for cmr10 (mathtext tick labels, for the minus sign): the minus is STIX's instead
    warnings.filterwarnings("ignore", message="cmr10 font should ideally be used with mathtext")
    return plt


_PARSE_SIZE = 100.0  # matplotlib's TextToPath.FONT_SCALE: the size at which SVG outlines are parsed
#: set by :func:`_mpl` (derive's own figures, the figure process): outline parses at 100 pt, scaled; until then
#: (a notebook's kernel, whose inline backend draws PNGs) every parse is kept exactly as matplotlib makes it
_SCALED_PARSE = False


def _shares_mathtext(plot: Callable) -> Callable:
    """``plot`` (a ``plot_*`` function, called by a notebook with its own pyplot) with :func:`_share_mathtext`
    installed first: the same figures as before, each label parsed once per process."""
    @functools.wraps(plot)
    def call(*args, **kwargs):
        _share_mathtext()
        return plot(*args, **kwargs)

    return call


def _mathtext_rc() -> tuple:
    """The rcParams a mathtext parse reads besides its font properties (a custom fontset's fonts, the fallback)."""
    import matplotlib as mpl

    return tuple((k, str(mpl.rcParams[k])) for k in sorted(mpl.rcParams) if k.startswith("mathtext."))


@functools.lru_cache(maxsize=None)
def _share_mathtext() -> None:
    """One mathtext parse per label and process, instead of one per renderer and size.

    matplotlib caches a parse per parser, and every renderer (each figure, each format) has its own parser: the
    same ``10^{-3}`` was parsed again for every figure, a few ms each, and twice (the SVG's outlines at 100 pt,
    the PDF at 9 pt). With :data:`_SCALED_PARSE` (derive's figure process) an outline parse is kept per
    expression, dpi and font properties at 100 pt, and scaled to the size asked for (outlines are linear in the
    size; both formats then place the glyphs alike). It keeps the fonts' file names, not matplotlib's font
    objects: those cannot cross a fork (the figure process parses before it forks its drawers), each process
    opens its own (``get_font``, as mathtext does). Without it (a notebook: the inline backend draws each figure
    twice, for its tight box and its PNG, each time with a new renderer) each parse is kept as matplotlib made
    it, for the same expression, size and settings: the same pictures, parsed once.
    """
    from matplotlib import mathtext
    from matplotlib.font_manager import get_font

    parser = mathtext.MathTextParser
    inner = getattr(parser.__dict__.get("_parse_cached"), "__wrapped__", None)
    if inner is None:  # another matplotlib: its own cache only
        return
    store: dict[tuple, tuple] = {}
    exact: dict[tuple, object] = {}

    def _parse_cached(self, s, dpi, prop, antialiased, load_glyph_flags):
        if not _SCALED_PARSE or self._output_type != "vector" or prop is None:
            key = (self._output_type, s, dpi, prop, antialiased, load_glyph_flags, _mathtext_rc())
            if key not in exact:  # what matplotlib's cache would return (prop is parse()'s own copy)
                exact[key] = inner(self, s, dpi, prop, antialiased, load_glyph_flags)
            return exact[key]
        size = prop.get_size_in_points()
        at = prop
        if size != _PARSE_SIZE:
            at = prop.copy()
            at.set_size(_PARSE_SIZE)
        key = (s, dpi, at, antialiased, load_glyph_flags)
        kept = store.get(key)
        if kept is None:
            vp = inner(self, s, dpi, at, antialiased, load_glyph_flags)
            kept = store[key] = (type(vp), vp.width, vp.height, vp.depth,
                                 tuple((g[0].fname, *g[1:]) for g in vp.glyphs), tuple(tuple(r) for r in vp.rects))
        kind, width, height, depth, glyphs, rects = kept
        k = size / _PARSE_SIZE
        return kind(width * k, height * k, depth * k,
                    [(get_font(g[0]), g[1] * k, *g[2:-2], g[-2] * k, g[-1] * k) for g in glyphs],
                    [tuple(v * k for v in r) for r in rects])

    _parse_cached.__wrapped__ = inner  # matplotlib's own parse, as functools would name it
    parser._parse_cached = _parse_cached


#: mathtext that most figures have, parsed once in the figure process before it forks its drawers
_COMMON_MATH = ((9.0, (r"angular frequency $\omega$ (rad/s)", "amplitude (s$^{2}$)", r"$|F_{\mathrm{T}} / F|$",
                       r"$|K^{*}|$ (N/m)", "time $t$ (s)", r"criterion (11): $b > 2\sqrt{c\, m}$")),
                (8.0, (r"$|c(\omega)|$ (N/m)", r"$|K^{*}(\omega)|$ (N/m)", r"$b(\omega)$ (N s/m)", r"$b(\omega)$",
                       r"$2\sqrt{c(\omega)\, m}$", "base ($x_{0}$)")))


def _warm_mathtext() -> None:
    """Parse the log axes' tick labels (10^-12 ... 10^12) and the common axis labels into the shared cache."""
    from matplotlib.font_manager import FontProperties
    from matplotlib.mathtext import MathTextParser

    parser = MathTextParser("path")
    for k in range(-12, 13):  # at the size every other size is scaled from
        parser.parse(f"$\\mathdefault{{10^{{{k}}}}}$", 72, FontProperties(size=_PARSE_SIZE))
    for _, texts in _COMMON_MATH:
        for s in texts:
            parser.parse(s, 72, FontProperties(size=_PARSE_SIZE))


@functools.lru_cache(maxsize=None)
def _share_font_subsets() -> None:
    """One TrueType subset per font and glyph set and process, instead of one per PDF (fontTools takes 5 to 50 ms
    a subset): the cm fonts' few glyphs (a minus, an omega, the digits) recur from figure to figure."""
    from matplotlib.backends import _backend_pdf_ps as pdf_ps

    inner, results = getattr(pdf_ps, "get_glyphs_subset", None), getattr(pdf_ps, "SubsetResults", None)
    if inner is None or results is None or not hasattr(results, "_as_cm"):  # another matplotlib: its own way
        return

    class Saved:
        """A subset already saved: what matplotlib's font_as_file writes (TTFont.save) is its bytes."""

        def __init__(self, data: bytes):
            self.data = data

        def save(self, fh, reorderTables=False):
            fh.write(self.data)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

    cache: dict[tuple, tuple[bytes, dict]] = {}

    def get_glyphs_subset(fontfile, glyphs):
        glyphs = frozenset(glyphs)
        key = (str(getattr(fontfile, "path", fontfile)), getattr(fontfile, "face_index", 0), glyphs)
        hit = cache.get(key)
        if hit is None:
            with inner(fontfile, set(glyphs)) as sub:
                hit = cache[key] = (pdf_ps.font_as_file(sub.font).getvalue(), dict(sub.glyph_index_map))
        return results(Saved(hit[0]), dict(hit[1]))._as_cm()

    pdf_ps.get_glyphs_subset = get_glyphs_subset


_LITERAL_FONTS = ["STIXGeneral", "DejaVu Serif"]  # a serif with Latin, Greek, Cyrillic and ASCII's signs


def _texts_in_cm(fig) -> None:
    """A literal text that cmr10 cannot set (``k_r``, ``|x|``, a Greek or Cyrillic name) in STIX.
    (The texts are gathered by hand: ``fig.findobj`` would make a tick at every tick location.)"""
    texts = list(fig.texts)
    for leg in fig.legends:
        texts += [*leg.get_texts(), leg.get_title()]
    for ax in [*fig.axes, *(c for a in fig.axes for c in a.child_axes)]:
        texts += [ax.title, ax._left_title, ax._right_title, ax.xaxis.label, ax.yaxis.label, *ax.texts]
        leg = ax.get_legend()
        if leg is not None:
            texts += [*leg.get_texts(), leg.get_title()]
    for t in texts:
        if not t.get_parse_math() and not _cm_safe(t.get_text()):
            t.set_fontfamily(_LITERAL_FONTS)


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
                # a range of under a decade or so: matplotlib would label the minor ticks (2x10^3 3x10^3 ...,
                # crowded); a few plain, evenly spaced ticks instead, and no minor ones
                _plain_log_ticks(axis)
                continue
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


def _plain_tick(v: float, pos=None) -> str:
    """A tick label: ``%g`` from 0.01 to 9999, else mantissa times a power of ten in mathtext."""
    if v <= 0 or not np.isfinite(v):
        return ""
    if 1e-2 <= v < 1e4:
        return f"{v:g}"
    e = math.floor(math.log10(v) + 1e-9)
    mant = round(v / 10.0 ** e, 3)
    return f"$10^{{{e}}}$" if mant == 1 else f"${mant:g}\\times10^{{{e}}}$"


def _plain_log_ticks(axis) -> None:
    """A log axis of less than a decade or so: at most five ticks at round values, plain numbers
    ("200 300 400", "2x10^5 4x10^5": no offset text, which would collide with a Hz axis on top), no minor ticks."""
    from matplotlib.ticker import FuncFormatter, MaxNLocator, NullFormatter, NullLocator

    axis.set_major_locator(MaxNLocator(nbins=4, steps=[1, 2, 2.5, 5, 10]))
    axis.set_major_formatter(FuncFormatter(_plain_tick))
    axis.set_minor_locator(NullLocator())
    axis.set_minor_formatter(NullFormatter())


# -- the network picture ----------------------------------------------------------------------------------------

#: inches per drawing unit at a schematic's design size (its texts 8 and 9 pt)
SCHEMATIC_SCALE = 0.38
SYMBOL_HALF = 0.2  # half the width of a spring, damper or inerter symbol, in drawing units


class SchematicElement(NamedTuple):
    """One element as drawn: its rod ``path`` (from node ``a``'s box edge to ``b``'s; the base's end on the
    ground line), the part of it that carries the symbol, and where its label goes."""

    name: str
    kind: str  # spring, damper, inerter
    a: str
    b: str
    path: tuple[tuple[float, float], ...]
    symbol: tuple[float, float, float, float]  # x0, y0, x1, y1: a piece of one segment of the path
    label: Label
    anchor: tuple[float, float, str, str]  # x, y, horizontal and vertical alignment of the label


@dataclass(frozen=True)
class Schematic:
    """The network picture, laid out (by :func:`derive.outputs.figures.schematic_data`), in drawing units with
    y up and the ground line at y = 0: a box per junction, an element's rod, symbol and label; drawn at
    ``scale`` inches per unit."""

    boxes: dict[str, tuple[float, float, float, float]]  # x0, y0, x1, y1 of each mass's / massless node's box
    elements: tuple[SchematicElement, ...]
    massless: tuple[str, ...] = ()  # drawn as white boxes
    labels: tuple[tuple[str, Label], ...] = ()  # each box's label
    ground: tuple[float, float] = (-1.0, 1.0)  # x span of the ground line
    extent: tuple[float, float, float, float] = (-1.0, -1.0, 1.0, 1.0)  # x0, y0, x1, y1 of the whole picture
    scale: float = SCHEMATIC_SCALE

    @property
    def nodes(self) -> dict[str, tuple[float, float]]:
        """Each box's centre; the base at the ground line's."""
        out = {"base": ((self.ground[0] + self.ground[1]) / 2, 0.0)}
        for n, (x0, y0, x1, y1) in self.boxes.items():
            out[n] = ((x0 + x1) / 2, (y0 + y1) / 2)
        return out

    @property
    def size(self) -> tuple[float, float]:
        """The figure's width and height in inches."""
        x0, y0, x1, y1 = self.extent
        return (x1 - x0) * self.scale, (y1 - y0) * self.scale


def _symbol(ax, kind: str, p0: np.ndarray, p1: np.ndarray, color: str, zorder: float = 3) -> None:
    """A spring, damper or inerter from ``p0`` to ``p1`` (the rod's ends outside it are drawn by the caller)."""
    length = float(np.hypot(*(p1 - p0)))
    u = (p1 - p0) / max(length, 1e-9)
    nrm = np.array([-u[1], u[0]])
    c = (p0 + p1) / 2
    if kind == "spring":
        k = 12  # half-waves
        t = np.concatenate([[0.0, 0.12], 0.12 + (np.arange(k) + 0.5) / k * 0.76, [0.88, 1.0]])
        amp = np.concatenate([[0.0, 0.0], 0.15 * (-1.0) ** np.arange(k), [0.0, 0.0]])
        pts = p0 + np.outer(t, p1 - p0) + np.outer(amp, nrm)
        ax.plot(pts[:, 0], pts[:, 1], color=color, zorder=zorder)
        return
    h = length / 2
    if kind == "inerter":  # rod, a flywheel box with two bars (the inerter symbol)
        ax.plot([p0[0], p1[0]], [p0[1], p1[1]], color=color, zorder=zorder)
        s = min(0.22, 0.45 * h)
        box = [c + a * u + q * nrm for a, q in ((-s, -0.16), (s, -0.16), (s, 0.16), (-s, 0.16), (-s, -0.16))]
        ax.fill(*np.array(box).T, facecolor="white", edgecolor=color, zorder=zorder + 0.5)
        for a in (-0.35 * s, 0.35 * s):
            bar = np.array([c + a * u - 0.16 * nrm, c + a * u + 0.16 * nrm])
            ax.plot(bar[:, 0], bar[:, 1], color=color, lw=1.5, zorder=zorder + 1)
        return
    # a dashpot: rod to the closed end of a cylinder, a piston inside it, its rod out of the open end
    s = min(0.25, 0.6 * h)
    bottom, piston = c - s * u, c + 0.2 * s * u
    ax.plot([p0[0], bottom[0]], [p0[1], bottom[1]], color=color, zorder=zorder)
    ax.plot([piston[0], p1[0]], [piston[1], p1[1]], color=color, zorder=zorder)
    cyl = [c + a * u + q * nrm for a, q in ((0.65 * s, -0.18), (-s, -0.18), (-s, 0.18), (0.65 * s, 0.18))]
    ax.plot(*np.array(cyl).T, color=color, zorder=zorder)
    bar = np.array([piston - 0.12 * nrm, piston + 0.12 * nrm])
    ax.plot(bar[:, 0], bar[:, 1], color=color, lw=2.5, zorder=zorder)


_KIND_COLOR = {"spring": "C0", "damper": "C3", "inerter": "C2"}


def plot_schematic(data: Schematic, plt):
    """The network: masses as grey boxes, massless nodes as white ones, each element's symbol on its rod."""
    from matplotlib.patches import Rectangle

    w, h = data.size
    fig = plt.figure(figsize=(w, h))
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    ax.set_axis_off()
    big = data.scale / SCHEMATIC_SCALE  # texts keep their size relative to the drawing
    for el in data.elements:
        color = _KIND_COLOR.get(el.kind, "C0")
        x0, y0, x1, y1 = el.symbol
        p0, p1 = np.array([x0, y0]), np.array([x1, y1])
        path = np.array(el.path, dtype=float)
        if el.kind == "spring":  # the rod up to the symbol and on from it; the zigzag between
            k = _segment_of(path, p0, p1)
            before = np.vstack([path[:k + 1], p0])
            after = np.vstack([p1, path[k + 1:]])
            ax.plot(before[:, 0], before[:, 1], color=color, zorder=2)
            ax.plot(after[:, 0], after[:, 1], color=color, zorder=2)
        else:
            ax.plot(path[:, 0], path[:, 1], color=color, zorder=2)
        _symbol(ax, el.kind, p0, p1, color)
        tx, ty, ha, va = el.anchor
        _text(ax, tx, ty, el.label, fontsize=8 * big, ha=ha, va=va, zorder=6)
    labels = dict(data.labels)
    for n, (x0, y0, x1, y1) in data.boxes.items():
        massless = n in data.massless
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor="white" if massless else "0.85",
                               edgecolor="0.2", lw=0.9 if massless else 1.0, zorder=4))
        _text(ax, (x0 + x1) / 2, (y0 + y1) / 2, labels.get(n, Label(n)), ha="center", va="center",
              fontsize=(8 if massless else 9) * big, zorder=5)
    g0, g1 = data.ground
    ax.fill_between((g0, g1), -0.22, 0, hatch="///", facecolor="none", edgecolor="0.4", lw=0)
    ax.plot((g0, g1), (0, 0), color="0.2", zorder=2)
    _text(ax, g0, -0.3, Label("base ($x_{0}$)", True), fontsize=8 * big, ha="left", va="top")
    ex0, ey0, ex1, ey1 = data.extent
    ax.set_xlim(ex0, ex1)
    ax.set_ylim(ey0, ey1)
    return fig


def _segment_of(path: np.ndarray, p0: np.ndarray, p1: np.ndarray) -> int:
    """The index of the path's segment that holds the symbol from ``p0`` to ``p1``."""
    best, at = 0, math.inf
    mid = (p0 + p1) / 2
    for k in range(len(path) - 1):
        a, b = path[k], path[k + 1]
        d = b - a
        t = float(np.clip(np.dot(mid - a, d) / max(float(np.dot(d, d)), 1e-18), 0.0, 1.0))
        dist = float(np.hypot(*(a + t * d - mid)))
        if dist < at - 1e-12:
            best, at = k, dist
    return best


# -- plots ------------------------------------------------------------------------------------------------------

def _fit(fig, top: float = 0.75, hspace: float = 0.55, left: float = 0.8, bottom: float = 0.5, right: float = 0.2):
    """Fixed margins in inches (tight_layout would cost one more full draw of every figure)."""
    w, h = fig.get_size_inches()
    n = max(1, len(fig.axes) and len({ax.get_subplotspec().rowspan.start for ax in fig.axes
                                       if ax.get_subplotspec() is not None}))
    fig.subplots_adjust(left=left / w, right=1 - right / w, bottom=bottom / h, top=1 - top / h,
                        hspace=hspace * n / max(h - top - bottom, 0.5), wspace=0.45)


def _grid(plt, n: int, cols: int, width: float, panel_h: float, *, left: float, right: float, gap_x: float,
          gap_y: float, top: float, bottom: float, sharex: bool = False):
    """``n`` axes in rows of ``cols``, placed by fixed margins and gaps in inches (first row on top); returns
    the figure and the axes in reading order."""
    rows = -(-n // cols)
    height = top + bottom + rows * panel_h + (rows - 1) * gap_y
    fig = plt.figure(figsize=(width, height))
    aw = (width - left - right - (cols - 1) * gap_x) / cols
    axes = []
    for k in range(n):
        r, c = divmod(k, cols)
        x0 = left + c * (aw + gap_x)
        y0 = height - top - (r + 1) * panel_h - r * gap_y
        share = axes[0] if sharex and axes else None
        axes.append(fig.add_axes((x0 / width, y0 / height, aw / width, panel_h / height), sharex=share))
    return fig, axes


_DASHES = ("-", "--", "-.", ":")


def _style(i: int) -> dict:
    """The line of coordinate ``i``: the ten colours, then the same dashed, dash-dotted, dotted."""
    return {"color": f"C{i % 10}", "ls": _DASHES[(i // 10) % len(_DASHES)]}


def _side_legend_width(labels: list[Label], ncol: int, size: float = 8.0) -> float:
    """Inches a legend of ``labels`` in ``ncol`` columns needs beside the axes (handle, text, padding)."""
    em = size / 72
    text = max((_em(lab) for lab in labels), default=1.0) * em
    return 0.1 + ncol * (text + 3.3 * em) + (ncol - 1) * 2.0 * em


_LEG_ROW = 0.17  # inches per row of a legend above the panels (8 pt entries)
_LEG_PAD = 0.06  # from the figure's top edge to that legend, and from the legend to what is below it


def _top_rows(labels: list[Label], width: float = 6.2) -> tuple[int, int]:
    """``(ncol, rows)`` of a legend of ``labels`` set in one block across a figure ``width`` inches wide."""
    n = max(1, len(labels))
    em = 8.0 / 72
    texts = [_em(lab) for lab in labels] or [1.0]
    for ncol in range(n, 0, -1):
        rows = -(-n // ncol)
        cols = [max(texts[c:c + rows]) for c in range(0, n, rows)]  # matplotlib fills the columns in turn
        if em * (sum(cols) + len(cols) * 2.8 + (len(cols) - 1) * 1.5) <= width - 0.3:
            return ncol, rows
    return 1, n


def _top_height(labels: list[Label], width: float = 6.2) -> float:
    """Inches a legend above the panels takes from the top of the figure."""
    return 2 * _LEG_PAD + _top_rows(labels, width)[1] * _LEG_ROW


def _top_legend(ax, labels: list[Label], handles=None):
    """The legend of ``ax`` (or of ``handles`` labelled ``labels``) above everything, outside every panel: it
    cannot hide a curve or a marker. The figure must have :func:`_top_height` inches at its top for it."""
    fig = ax.figure
    w, h = fig.get_size_inches()
    ncol, _ = _top_rows(labels, w)
    kw = {"loc": "upper center", "bbox_to_anchor": (0.5, 1 - _LEG_PAD / h), "bbox_transform": fig.transFigure,
          "ncol": ncol, "frameon": False, "borderaxespad": 0.0, "borderpad": 0.0, "columnspacing": 1.5}
    if handles is None:
        return _legend(ax, **kw)
    labs = [_lab(x) for x in labels]
    return _legend(ax, handles, [x.text for x in labs], math_={x.text for x in labs if x.math}, **kw)


def _side_columns(n: int, height: float, size: float = 8.0) -> int:
    """Columns for ``n`` legend entries to fit in ``height`` inches."""
    per = max(1, int(height / (1.45 * size / 72)))
    return max(1, -(-n // per))


def _w_to_hz(w):
    return w / (2 * math.pi)


def _hz_to_w(f):
    return f * 2 * math.pi


def _null():
    from matplotlib.ticker import NullFormatter

    return NullFormatter()


def _title(ax, text, top: bool = False):
    """A title at a fixed height (automatic placement costs a layout pass per axes)."""
    # pad in points: above the Hz axis of a top panel; user names in titles are literal, never mathtext
    lab = _lab(text)
    ax.set_title(lab.text, y=1.0, pad=30 if top else 3, parse_math=lab.math)


def _lean(ax):
    """No labels on minor ticks of a frequency axis (they would crowd it; unlabelled, they are drawn as marks)."""
    ax.xaxis.set_minor_formatter(_null())


def _marks(ax, f: Frame):
    for w in f.load_omegas:
        ax.axvline(f.fx(w), color="0.6", lw=0.6, ls=":")


OMEGA_AXIS = Label(r"angular frequency $\omega$ (rad/s)", True)
HZ_AXIS = Label("frequency (Hz)")


def _faxis(f: Frame) -> Label:
    return HZ_AXIS if f.frequency_unit == "Hz" else OMEGA_AXIS


def _channel(f: Frame, ch) -> Label:
    """A load channel in words: "unit force on m₁", "unit base acceleration"."""
    if ch.kind == "force":
        return _cat("unit force on ", f.junction(ch.on))
    return Label("unit base acceleration")


def _per_channel(d, f: Frame, plt, values, ylabel, title, label, log_y: bool, height: float):
    """One panel per load channel (of a :class:`Part`: its channels), one line per coordinate."""
    fr, chans = _unpart(d, len(d.channels) if isinstance(d, FrequencyResponse) else 0)
    vals = values(fr.H[list(chans)])
    n = vals.shape[1]
    labels = [label(f.x_labels[i]) if i < len(f.x_labels) else Label(f"x{i + 1}") for i in range(n)]
    nch = len(chans)
    many = n > 5  # then one legend beside the first panels, outside the curves
    ncol = _side_columns(n, height * nch - 1.0) if many else 1
    right = _side_legend_width(labels, ncol) + 0.15 if many else 0.2
    lh = 0.0 if many else _top_height(labels)  # a short legend goes above the panels, outside the curves
    fig, axes = plt.subplots(nch, 1, figsize=(6.2, height * nch + lh), sharex=True, squeeze=False)
    for k, (ax, c) in enumerate(zip(axes[:, 0], chans)):
        ch = fr.channels[c]
        fn = ax.loglog if log_y else ax.semilogx
        for i in range(n):
            _line(ax, fn, f.fx(fr.omega), vals[k, i], label=labels[i], **(_style(i) if n > 10 else {}))
        _ylabel(ax, ylabel(ch))
        _title(ax, title(ch))
        _lean(ax)
        _marks(ax, f)
        if k == 0:  # the same lines in every panel: one legend (each one costs a layout per format)
            if many:
                _legend(ax, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, ncol=ncol)
            else:
                _top_legend(ax, labels)
    _xlabel(axes[-1, 0], _faxis(f))
    _fit(fig, right=right, top=0.35 + max(0.0, lh - 0.15))
    return fig


def _amplitude_unit(ch) -> Label:
    return Label("amplitude (m/N)") if ch.kind == "force" else Label("amplitude (s$^{2}$)", True)


def _db(H: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore"):  # a zero of the response is -inf dB: a gap in the curve
        return 20 * np.log10(np.abs(H))


def _db_unit(ch) -> Label:
    return Label("amplitude (dB re 1 m/N)") if ch.kind == "force" else Label("amplitude (dB re 1 s$^{2}$)", True)


def plot_afc(fr, f: Frame, plt):
    """Amplitudes |X_i| per unit load: one panel per load channel (a :class:`Part`'s channels); in dB
    (20 log10 of the amplitude in its unit) when ``f.amplitude_scale`` says so."""
    if f.amplitude_scale == "dB":
        return _per_channel(fr, f, plt, _db, _db_unit, lambda ch: _cat("response to a ", _channel(f, ch)),
                            lambda lab: _wrap(lab, ("|", "|"), ("|", "|")), False, 2.2)
    return _per_channel(fr, f, plt, np.abs, _amplitude_unit, lambda ch: _cat("response to a ", _channel(f, ch)),
                        lambda lab: _wrap(lab, ("|", "|"), ("|", "|")), True, 2.2)


def _phase_deg(H: np.ndarray) -> np.ndarray:
    return np.degrees(np.unwrap(np.angle(H), axis=-1))


def plot_phase_response(fr, f: Frame, plt):
    """Phases of the responses (unwrapped): one panel per load channel (a :class:`Part`'s channels)."""
    return _per_channel(fr, f, plt, _phase_deg, lambda ch: "phase (deg)",
                        lambda ch: _cat("phase, ", _channel(f, ch), " (unwrapped)"), lambda lab: lab, False, 2.0)


def plot_transmissibility(fr: FrequencyResponse, f: Frame, plt):
    forces = [k for k, ch in enumerate(fr.channels) if ch.kind == "force"]
    n = len(f.coordinates)
    many = max(len(forces), n) > 5
    # the legends beside the panels (inside, they covered curves): short entries, the junction's name, |x/x0|
    top = [f.junction(fr.channels[k].on) for k in forces]
    bottom = [_wrap(f.x_labels[i], ("|", " / x_{0}|"), ("|", " / x0|")) for i in range(n)]
    entries = max(len(forces), n)
    panel = min(3.4, max(1.9, 0.17 * entries + 0.3)) if many else 1.9  # room beside a panel for its legend
    ncol = max(_side_columns(len(top), panel), _side_columns(len(bottom), panel))
    right = max(_side_legend_width(top, ncol), _side_legend_width(bottom, ncol), 0.95) + 0.15
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6.2, 4.6 + 2 * (panel - 1.9)), sharex=True)
    tr = np.abs(fr.transmitted[forces])
    for j, k in enumerate(forces):
        _line(ax1, ax1.loglog, f.fx(fr.omega), tr[j], label=top[j], **(_style(j) if len(forces) > 10 else {}))
    ax1.axhline(1.0, color="0.3", lw=0.8, ls="--")
    _ylabel(ax1, Label(r"$|F_{\mathrm{T}} / F|$", True))  # transmitted over applied force
    _title(ax1, "force transmissibility to the base")
    side = {"loc": "upper left", "bbox_to_anchor": (1.02, 1.0), "borderaxespad": 0.0, "ncol": ncol}
    _legend(ax1, **(side | {"title": "unit force on", "title_fontsize": 8}))
    for i in range(n):
        _line(ax2, ax2.loglog, f.fx(fr.omega), np.abs(fr.base_motion[i]), label=bottom[i], **(_style(i) if n > 10 else {}))
    ax2.axhline(1.0, color="0.3", lw=0.8, ls="--")
    _ylabel(ax2, "motion transmissibility")
    _title(ax2, "response to base motion")
    _xlabel(ax2, _faxis(f))
    _legend(ax2, **side)
    for ax in (ax1, ax2):
        _marks(ax, f)
        _lean(ax)
    _fit(fig, right=right, top=0.35)
    return fig


def plot_reduction(cur: ReductionCurve, f: Frame, plt):
    labels = [Label(r"$|c(\omega)|$ (N/m)", True), Label(r"$|K^{*}(\omega)|$ (N/m)", True),
              Label(r"$b(\omega)$ (N s/m)", True), Label(r"reduction frequency $\omega_{0}$", True)]
    lh = _top_height(labels)
    fig, axes = plt.subplots(3, 1, figsize=(6.2, 6.0 + lh), sharex=True)
    w0, x = f.fx(f.reduction_omega), f.fx(cur.omega)
    handles = [*_line(axes[0], axes[0].loglog, x, np.abs(cur.c), label=labels[0]),
               *_line(axes[0], axes[0].loglog, x, cur.modulus, label=labels[1])]
    _title(axes[0], _cat("single-mass equivalent on ", f.junction(f.output)))
    damped = bool(np.any(np.abs(cur.b) > 0))  # an undamped network has b = 0: no log axis for it
    handles += _line(axes[1], axes[1].loglog if damped else axes[1].semilogx, x, np.abs(cur.b), color="C2",
                     label=labels[2])
    axes[2].semilogx(x, cur.loss_angle_deg, color="C3")
    _ylabel(axes[2], "loss angle (deg)")
    _xlabel(axes[2], _faxis(f))
    for ax in axes:
        mark = ax.axvline(w0, color="0.5", lw=0.8, ls="--")
        _lean(ax)
    _top_legend(axes[0], labels, [*handles, mark])  # one legend above the panels, over no curve
    _fit(fig, top=0.35 + lh - 0.15)
    return fig


def plot_criterion(cur: ReductionCurve, f: Frame, plt):
    ok = np.asarray(cur.holds, bool)
    undefined = np.asarray(cur.c) <= 0  # c(omega) <= 0: no real 2 sqrt(c m), (11) says nothing there
    labels = [Label(r"$b(\omega)$", True), Label(r"$2\sqrt{c(\omega)\, m}$", True)]
    if np.any(ok):
        labels.append(Label("criterion (11) holds"))
    if np.any(undefined):
        labels.append(Label(r"$c \leq 0$: (11) undefined", True))
    labels.append(Label(r"reduction frequency $\omega_{0}$", True))
    lh = _top_height(labels)
    fig, ax = plt.subplots(figsize=(6.2, 3.0 + lh))
    damped = bool(np.any(np.abs(cur.b) > 0))
    x = f.fx(cur.omega)
    handles = [*_line(ax, ax.loglog if damped else ax.semilogx, x, np.abs(cur.b), label=labels[0]),
               *_line(ax, ax.plot, x, cur.bound, label=labels[1])]
    if np.any(ok):  # an entry only for a band that is drawn
        handles.append(ax.fill_between(x, 1e-300, 1, where=ok, transform=ax.get_xaxis_transform(),
                                       color="C2", alpha=0.12, lw=0))
    if np.any(undefined):
        handles.append(ax.fill_between(x, 1e-300, 1, where=undefined, transform=ax.get_xaxis_transform(),
                                       facecolor="0.85", edgecolor="0.55", hatch="//", lw=0, alpha=0.6))
    handles.append(ax.axvline(f.fx(f.reduction_omega), color="0.5", lw=0.8, ls="--"))
    _xlabel(ax, _faxis(f))
    _ylabel(ax, "N s/m")
    _title(ax, Label(r"criterion (11): $b > 2\sqrt{c\, m}$", True))
    _lean(ax)
    _top_legend(ax, labels, handles)
    _fit(fig, top=0.4 + lh - 0.15)
    return fig


def _scaled(*arrays: np.ndarray) -> tuple[float, int]:
    """``(factor, e)``: the data times ``factor`` = 10^-e reads 1 to 10 at most (e = 0 from 0.01 to 999), so that
    an axis says "(10^-4 m)" in its label instead of an offset text that narrow panels have no room for."""
    big = max((float(np.nanmax(np.abs(a))) for a in arrays if a.size and np.any(np.isfinite(a))), default=0.0)
    if not np.isfinite(big) or big == 0.0:
        return 1.0, 0
    e = math.floor(math.log10(big))
    return (1.0, 0) if -2 <= e <= 2 else (10.0 ** -e, e)


def _with_unit(lab: Label, e: int, unit: str) -> Label:
    return _cat(lab, f" ({unit})") if e == 0 else _cat(lab, Label(f" ($10^{{{e}}}$ {unit})", True))


def _typeset(tex: str, text: str) -> Label:
    """derive's own words with $maths$ as mathtext where matplotlib can set them, else their plain-text form."""
    if "$" not in tex:
        return Label(tex) if _cm_safe(tex) else Label(text)
    from matplotlib.font_manager import FontProperties
    from matplotlib.mathtext import MathTextParser

    try:
        MathTextParser("path").parse(tex, 72, FontProperties(size=_PARSE_SIZE))
    except ValueError:
        return Label(text)
    return Label(tex, True)


def _coordinates_of(d, f: Frame) -> tuple[GeneralSolution, tuple[int, ...]]:
    return _unpart(d, len(f.coordinates))


def plot_time(d, f: Frame, plt):
    """x(t) of each coordinate (of a :class:`Part`: its coordinates): from the initial state and the steady state;
    one column up to four panels, two columns beyond."""
    gs, items = _coordinates_of(d, f)
    m = len(items)
    cols = 1 if m <= 4 else 2
    fig, axes = _grid(plt, m, cols, 6.2, 1.5 if cols == 1 else 1.05, left=0.85, right=0.15, gap_x=0.85,
                      gap_y=0.3, top=0.45, bottom=0.45, sharex=True)
    rows = -(-m // cols)
    for k, (ax, i) in enumerate(zip(axes, items)):
        k_x, e_x = _scaled(gs.x[i], gs.x_steady[i])
        ax.plot(gs.t, k_x * gs.x[i], label="from the initial state", lw=0.9)
        ax.plot(gs.t, k_x * gs.x_steady[i], label="steady state", lw=0.8, ls="--")
        _ylabel(ax, _with_unit(f.x_labels[i], e_x, "m"))
        r, c = divmod(k, cols)
        last = r == rows - 1 or k + cols >= m  # the lowest panel of its column: the time axis is labelled
        if last:
            _xlabel(ax, Label("time $t$ (s)", True))
        else:
            ax.tick_params(labelbottom=False)
    _shared_legend(fig, axes, cols)  # the same two lines in every panel
    return fig


def _shared_legend(fig, axes, cols: int) -> None:
    """The legend of lines that every panel has, above the panels (in a panel it covered the curves)."""
    w, h = fig.get_size_inches()
    handles, labels = axes[0].get_legend_handles_labels()
    leg = fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 1 - 0.04 / h), ncol=len(labels),
                     frameon=False)
    for t in leg.get_texts():
        t.set_parse_math(False)


def plot_phase_plane(d, f: Frame, plt):
    """v against x of each coordinate (of a :class:`Part`: its coordinates), at most three in a row."""
    gs, items = _coordinates_of(d, f)
    m = len(items)
    cols = m if m <= 2 else (2 if m == 4 else 3)
    panel = {1: 2.6, 2: 2.2, 3: 1.55}[cols]
    fig, axes = _grid(plt, m, cols, 6.2, panel, left=0.75, right=0.1, gap_x=0.7, gap_y=0.6,
                      top=0.5, bottom=0.5)
    for ax, i in zip(axes, items):
        k_x, e_x = _scaled(gs.x[i], gs.x_steady[i])
        k_v, e_v = _scaled(gs.v[i], gs.v_steady[i])
        ax.plot(k_x * gs.x[i], k_v * gs.v[i], lw=0.7, label="from the initial state")
        ax.plot(k_x * gs.x_steady[i], k_v * gs.v_steady[i], lw=0.7, ls="--", label="steady state")
        ax.plot([0], [0], "k+")
        _xlabel(ax, _with_unit(f.x_labels[i], e_x, "m"))
        _ylabel(ax, _with_unit(f.v_labels[i], e_v, "m/s"))
    _shared_legend(fig, axes, cols)  # above the panels: in one it hid the start and the curves
    return fig


def plot_stiffness(sc: StiffnessCurve, f: Frame, plt):
    """|K*| and the loss angle against frequency in Hz, the notch (dashed), the peak (dotted) and the largest loss
    angle marked; their values in a legend above the panels, where no curve or line is drawn."""
    marks = [(xs, ls, what + ("es" if what == "notch" and len(xs) > 1 else "s" if what == "peak" and len(xs) > 1
                             else "")) for xs, ls, what in ((sc.notches_hz, "--", "notch"), (sc.peaks_hz, ":", "peak"))
             if len(xs)]
    u = f.funit
    labels = [Label(f"{what} {', '.join(f'{f.fh(x):.3g}' for x in xs)} {u}") for xs, _, what in marks]
    if sc.loss_peak is not None:
        fz, deg = f.fh(sc.loss_peak[0]), sc.loss_peak[1]
        labels.append(Label(f"largest loss angle ${deg:.3g}^{{\\circ}}$ at {fz:.3g} {u}", True))
    lh = _top_height(labels) if labels else 0.0
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6.2, 4.6 + lh), sharex=True)
    ax1.semilogy(f.fh(sc.f_hz), sc.modulus, color="C0")
    _ylabel(ax1, Label(r"$|K^{*}|$ (N/m)", True))
    ax2.plot(f.fh(sc.f_hz), sc.loss_deg, color="C3")
    _ylabel(ax2, "loss angle (deg)")
    _xlabel(ax2, _faxis(f))
    handles = []
    for xs, ls, _ in marks:  # notches dashed, peaks dotted
        for x in xs:
            for ax in (ax1, ax2):
                h = ax.axvline(f.fh(x), color="0.4", lw=0.8 if ls == "--" else 1.0, ls=ls)
        handles.append(h)
    if sc.loss_peak is not None:
        handles += ax2.plot([fz], [deg], "o", color="C3", ms=4)
    title = _cat("dynamic stiffness at ", f.junction(sc.output))
    ax1.set_title(title.text, y=1.0, pad=3, parse_math=title.math)
    if labels:
        _top_legend(ax1, labels, handles)
    for ax in (ax1, ax2):
        _lean(ax)
    _fit(fig, top=0.18 + lh)
    return fig


def plot_schemes(sc: SchemeComparison, f: Frame, plt):
    """The network against its mass-only scheme: the same |K*|, another base-excited |X/X0|."""
    labels = [Label("network (inerter to the base)"), Label("mass-only scheme")]
    lh = _top_height(labels)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6.2, 4.6 + lh), sharex=True)
    x = f.fh(sc.f_hz)
    ax1.semilogy(x, sc.k_network, color="C0", label="network (inerter to the base)")
    ax1.semilogy(x, sc.k_mass_only, color="C1", ls="--", label="mass-only scheme")
    _ylabel(ax1, Label(r"$|K^{*}|$ (N/m)", True))
    _title(ax1, "base fixed: the same dynamic stiffness")
    _top_legend(ax1, labels)  # the same two lines in both panels: one legend above them
    ax2.semilogy(x, sc.t_network, color="C0", label="network")
    ax2.semilogy(x, sc.t_mass_only, color="C1", ls="--", label="mass-only scheme")
    _ylabel(ax2, _cat(Label(r"$|X/X_{0}|$", True), " at ", f.junction(sc.output)))
    _xlabel(ax2, _faxis(f))
    for ax in (ax1, ax2):
        _lean(ax)
    _fit(fig, top=0.35 + lh)
    return fig


_REGIONS = ("red: unstable", "yellow: stable", r"light green: + margin $W > 3$ or (11)", "green: all three")
#: a boundary's colour, dashes and width; drawn in this order, each narrower than the one before, so that two
#: boundaries that coincide show as a wide line with a narrow one inside it
_BOUNDARY = {"criterion_11": ("C1", "-", 3.4), "margin": ("C0", "--", 2.2), "aperiodic": ("C4", "-.", 1.3),
             "stable": ("C3", ":", 1.3)}


def _with_param_unit(name: str, f: Frame) -> Label:
    unit = dict(f.units).get(name)
    return name_label(name) if unit is None else _cat(name_label(name), f" ({unit})")


def _edges(c: np.ndarray) -> np.ndarray:
    """The cell edges of centres ``c`` as ``pcolormesh(shading="nearest")`` puts them: halfway between two
    centres (in data units, also on a log axis), the outer ones half a spacing outside."""
    if c.size < 2:
        return np.array([c[0] - 0.5, c[0] + 0.5], dtype=float)
    h = np.diff(c) * 0.5
    return np.concatenate(([c[0] - h[0]], c[:-1] + h, [c[-1] + h[-1]]))


def _regions(ax, x: np.ndarray, y: np.ndarray, code: np.ndarray, colors) -> None:
    """The map ``code`` (rows along ``y``, columns along ``x``; colour ``colors[c]`` for code c, clipped to the
    list, NaN left blank) as ``pcolormesh(..., shading="nearest")`` draws it, but one filled path per colour
    made of each row's runs of equal code: a QuadMesh is one path per cell in SVG and PDF (3000 cells of a
    60 x 50 map took a quarter of a report's drawing time), and the runs show no seams between cells."""
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path as MPath

    ex, ey = _edges(np.asarray(x, dtype=float)), _edges(np.asarray(y, dtype=float))
    rects: dict[int, list] = {}
    for j, row in enumerate(np.asarray(code, dtype=float)):
        cut = np.flatnonzero(np.diff(row) != 0) + 1  # NaN != NaN: every NaN cell is a run of its own
        for lo, hi in zip(np.r_[0, cut], np.r_[cut, row.size]):
            if np.isnan(row[lo]):
                continue
            k = int(min(max(row[lo], 0), len(colors) - 1))
            x0, x1, y0, y1 = ex[lo], ex[hi], ey[j], ey[j + 1]
            rects.setdefault(k, []).append(((x0, y0), (x1, y0), (x1, y1), (x0, y1)))
    for k in sorted(rects):
        patch = PathPatch(MPath.make_compound_path_from_polys(np.array(rects[k])), facecolor=colors[k],
                          edgecolor="none", linewidth=0, antialiased=False, zorder=1)
        ax.add_patch(patch)
        # as pcolormesh's mesh: the axes end at the map's edges, without margins
        patch.sticky_edges.x[:] = [min(ex[0], ex[-1]), max(ex[0], ex[-1])]
        patch.sticky_edges.y[:] = [min(ey[0], ey[-1]), max(ey[0], ey[-1])]
    ax.update_datalim(((min(ex[0], ex[-1]), min(ey[0], ey[-1])), (max(ex[0], ex[-1]), max(ey[0], ey[-1]))))


def plot_region(rm: RegionMap, f: Frame, plt):
    """Verdict regions of a grid sweep, the closed-form boundary of (11) and contours of the peak."""
    from matplotlib.colors import ListedColormap

    order = list(_BOUNDARY)
    curves = sorted(rm.curves, key=lambda bd: order.index(bd.key) if bd.key in order else len(order))
    labels = [_cat(_typeset(bd.label, bd.text), " (closed form)") for bd in curves] + [Label("the file's design")]
    if rm.best is not None:
        labels.append(Label("the best design (refined)"))
    lh = _top_height(labels)
    fig, ax = plt.subplots(figsize=(6.2, 4.6 + lh))
    X, Y = np.meshgrid(rm.x, rm.y)
    cmap = ListedColormap(["#f4cccc", "#fff2cc", "#d9ead3", "#b6d7a8"])
    if rm.code.size > 4096:  # a raster inside the vector file: a 1000 x 1000 grid would be a million rectangles
        ax.pcolormesh(X, Y, rm.code, cmap=cmap, vmin=-0.5, vmax=3.5, shading="nearest", rasterized=True)
    else:
        _regions(ax, rm.x, rm.y, rm.code, cmap.colors)
    if np.any(np.isfinite(rm.ratio)) and np.nanmin(rm.ratio) < 1 < np.nanmax(rm.ratio):
        cs = ax.contour(X, Y, rm.ratio, levels=[1.0], colors="k", linewidths=0.8)
        for t in ax.clabel(cs, fmt={1.0: r"$b = 2\sqrt{c\,m}$"}, fontsize=7):
            t.set_parse_math(True)
    if np.any(np.isfinite(rm.peak)):
        lv = np.unique(np.round(np.nanpercentile(rm.peak, [10, 30, 50, 70, 90]), 3))
        if lv.size > 1:
            c2 = ax.contour(X, Y, rm.peak, levels=lv, colors="0.35", linewidths=0.7, linestyles="--")
            ax.clabel(c2, fontsize=6, fmt="%.3g")
    handles = []
    for k, bd in enumerate(curves):  # the closed forms' curves over the sampled map (the (11) one on its contour)
        color, ls, lw = _BOUNDARY.get(bd.key, ("k", "-", 1.0))
        handles += ax.plot(bd.x, bd.y, color=color, ls=ls, lw=lw, alpha=0.75 if lw > 2 else 1.0, zorder=2.2 + 0.01 * k,
                           solid_capstyle="butt")
    handles += ax.plot([rm.point[0]], [rm.point[1]], "k*", ms=10)
    if rm.best is not None:  # white-filled, so that it shows on every region's colour and beside the star
        handles += ax.plot([rm.best[0]], [rm.best[1]], "o", ms=8, mfc="white", mec="k", mew=1.6, zorder=3,
                           clip_on=False)  # within the ranges, often on a bound: drawn whole
    if rm.x_log:
        ax.set_xscale("log")
    if rm.y_log:
        ax.set_yscale("log")
    _xlabel(ax, _with_param_unit(rm.x_name, f))
    _ylabel(ax, _with_param_unit(rm.y_name, f))
    codes = {int(c) for c in np.unique(rm.code[np.isfinite(rm.code)]) if 0 <= c < len(_REGIONS)}
    key = "; ".join(_REGIONS[c] for c in sorted(codes))  # only the colours the map shows
    _title(ax, Label(key, "$" in key))  # no Hz axis on top: the title just above the map
    _top_legend(ax, labels, handles)  # above the map: inside, it covered regions and contours
    _lean(ax)
    _fit(fig, top=0.3 + lh, left=0.9)
    return fig


def plot_scatter(sc: Scatter, f: Frame, plt):
    """Histograms of the metrics of a tolerance run: the nominal design and each verdict's threshold marked."""
    fig, axes = plt.subplots(len(sc.names), 1, figsize=(6.2, 1.9 * len(sc.names) + 0.6))
    axes = np.atleast_1d(axes)
    labels = [Label("nominal design")] + [Label(f"threshold {lim:g}") for lim in sc.limits if lim is not None]
    right = _side_legend_width(labels, 1) + 0.15  # legends beside the panels: inside, they covered bars
    for ax, name, v, x0, lim in zip(axes, sc.names, sc.values, sc.nominal, sc.limits):
        v = v[np.isfinite(v)]
        if v.size:
            ax.hist(v, bins=50, color="C0", alpha=0.75)
        ax.axvline(x0, color="k", lw=1.2, label="nominal design")
        if lim is not None:
            ax.axvline(lim, color="C3", lw=1.0, ls="--", label=f"threshold {lim:g}")
        _xlabel(ax, name)
        _ylabel(ax, "designs")
        _legend(ax, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
        _lean(ax)
    _fit(fig, top=0.3, hspace=0.9, right=right)
    return fig


def plot_study(sd: Study, f: Frame, plt):
    """Margins, the criterion ratio, the peak and the roots of Q against the one varied parameter."""
    fig, axes = plt.subplots(4, 1, figsize=(6.2, 8.0), sharex=True)
    x = sd.x
    side = {"loc": "upper left", "bbox_to_anchor": (1.02, 1.0), "borderaxespad": 0.0}  # beside, not over, the data
    right = _side_legend_width([Label(r"complex pair: $-\mathrm{Re}\,\lambda$", True)], 1) + 0.15
    for ax, y, label, lim in ((axes[0], sd.W_min, Label("min $W$", True), 3.0),
                              (axes[1], sd.criterion_ratio, Label(r"$b / (2\sqrt{c\,m})$", True), 1.0),
                              (axes[2], sd.peak, Label("peak $|X/X_{0}|$", True), None)):
        ax.plot(x, y, color="C0")
        fin = y[np.isfinite(y)]
        if fin.size and fin.min() > 0 and fin.max() > 100 * fin.min():  # e.g. W over decades of a damper
            ax.set_yscale("log")
        if lim is not None:
            ax.axhline(lim, color="0.5", ls="--", lw=0.8, label=f"threshold {lim:g}")
            _legend(ax, **side)
        _ylabel(ax, label)
    ax = axes[3]
    lam = sd.roots
    rate = -lam.real
    osc = np.abs(lam.imag) > 1e-7 * np.abs(lam)
    shown = rate > 0
    xx = np.broadcast_to(x[:, None], lam.shape)
    _line(ax, ax.scatter, xx[shown & ~osc], rate[shown & ~osc], s=3, color="C0",
          label=Label(r"real root: $-\lambda$", True))
    _line(ax, ax.scatter, xx[shown & osc], rate[shown & osc], s=3, color="C3",
          label=Label(r"complex pair: $-\mathrm{Re}\,\lambda$", True))
    if np.any(shown):
        ax.set_yscale("log")
    _ylabel(ax, "decay rates (1/s)")
    _xlabel(ax, name_label(sd.name))
    _legend(ax, **side)
    for a in axes:
        a.axvline(sd.point, color="k", lw=0.8, ls=":")
        if sd.log:
            a.set_xscale("log")
    lab = _cat("dotted: the file's ", name_label(sd.name))
    axes[0].set_title(lab.text, loc="left", fontsize=8, parse_math=lab.math)
    _fit(fig, top=0.4, hspace=0.35, right=right)
    return fig


_PLOTS: dict[str, Callable] = {"schematic": lambda d, f, plt: plot_schematic(d, plt), "afc": plot_afc,
                               "phase_response": plot_phase_response, "transmissibility": plot_transmissibility,
                               "reduction": plot_reduction, "criterion": plot_criterion, "time": plot_time,
                               "phase": plot_phase_plane, "stiffness": plot_stiffness, "schemes": plot_schemes,
                               "sweep_map": plot_region, "tolerance": plot_scatter, "study": plot_study}


def _kind(name: str) -> str:
    """``time_v2`` -> ``time``, ``phase_v1`` -> ``phase``, a part ``afc_2`` -> ``afc``, ``time_v1_3`` -> ``time``;
    other names are their own kind."""
    if name.startswith(("region_", "study_")):  # a sweep's figures, named after their parameters
        return "sweep_map" if name.startswith("region_") else "study"
    head, _, tail = name.rpartition("_")
    if head and tail.isdigit():
        name = head
    return name.split("_v")[0] if name.startswith(("time_v", "phase_v", *_LOAD_CASE_KINDS)) else name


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
    """What every figure gets before it is saved: literal texts in a font that has their characters, minor
    ticks as marks."""
    _texts_in_cm(fig)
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


# -- load cases without a steady state (issue 21): shocks, records, random vibration ---------------------------

_LOAD_CASE_KINDS = ("shock_v", "record_v", "srs_v", "psd_v")  # per variant: shock_v2 is variant 2's, of kind shock


def plot_shock(d: ShockHistory, f: Frame, plt):
    """A transient variant against time: the record (a ``signal`` variant), then ``x_i - x0`` of each shown
    coordinate, the accelerations (the base's dotted) and the transmitted force, one panel each."""
    rec = d.record_t is not None
    labels = [f.x_labels[i] for i in d.items]
    lh = _top_height(labels)
    n = 3 + rec
    fig, axes = plt.subplots(n, 1, figsize=(6.2, 1.55 * n + 0.55 + lh), sharex=True)
    axes = list(axes)
    if rec:
        ax = axes.pop(0)
        ax.plot(d.record_t, d.record_y, color="0.25", lw=0.7)
        _ylabel(ax, "record")
        _title(ax, Label("the record: " + d.record_label.replace("^2", "$^{2}$"), "^2" in d.record_label))
    k_x, e_x = _scaled(d.relative)
    k_a, e_a = _scaled(d.acceleration, *(() if d.base_acceleration is None else (d.base_acceleration,)))
    k_f, e_f = _scaled(d.force)
    handles = []
    for j, i in enumerate(d.items):
        handles += _line(axes[0], axes[0].plot, d.t, k_x * d.relative[j], label=labels[j], **_style(j))
        axes[1].plot(d.t, k_a * d.acceleration[j], **_style(j))
    _ylabel(axes[0], _with_unit(Label("$x_i - x_{0}$", True), e_x, "m"))
    _title(axes[0], "displacement relative to the base")
    if d.base_acceleration is not None:
        axes[1].plot(d.t, k_a * d.base_acceleration, color="0.4", lw=0.8, ls=":")
    _ylabel(axes[1], Label(r"$\ddot{x}_i$ (" + ("" if e_a == 0 else f"$10^{{{e_a}}}$ ") + "m/s$^{2}$)", True))
    _title(axes[1], "absolute acceleration")
    axes[2].plot(d.t, k_f * d.force, color="C3")
    _ylabel(axes[2], _with_unit(Label(r"$F_{\mathrm{T}}$", True), e_f, "N"))
    _title(axes[2], "force transmitted to the base")
    _xlabel(axes[2], Label("time $t$ (s)", True))
    _top_legend(axes[0], labels, handles)
    _fit(fig, top=0.35 + lh - 0.15, hspace=0.5)
    return fig


def plot_srs(d: ShockSpectrum, f: Frame, plt):
    """The maximax shock response spectrum of the isolated mass's acceleration (and of the base's, dashed)."""
    lab = f.x_labels[d.output] if d.output < len(f.x_labels) else Label(f"x{d.output + 1}")
    labels = [_cat("SRS of ", _wrap(lab, (r"\ddot{", "}"), ("", "''")))]
    if d.base is not None:
        labels.append(Label(r"SRS of the base acceleration $\ddot{x}_{0}$", True))
    lh = _top_height(labels)
    fig, ax = plt.subplots(figsize=(6.2, 3.2 + lh))
    x = f.fh(d.f_hz)
    handles = _line(ax, ax.loglog, x, d.response, label=labels[0], color="C0")
    if d.base is not None:
        handles += _line(ax, ax.loglog, x, d.base, label=labels[1], color="0.4", ls="--")
    _xlabel(ax, Label(f"natural frequency $f_n$ ({f.funit})", True) if f.funit == "Hz" else
            Label(r"natural frequency $\omega_n$ (rad/s)", True))
    _ylabel(ax, Label("peak acceleration (m/s$^{2}$)", True))
    _title(ax, f"maximax, {round(100 * d.zeta):g} % damping")
    _lean(ax)
    _top_legend(ax, labels, handles)
    _fit(fig, top=0.4 + lh - 0.15)
    return fig


def plot_psd(d: ResponsePSD, f: Frame, plt):
    """One-sided response PSDs of a random variant: accelerations (the base's dotted), relative displacements
    and the transmitted force, one panel each, on log axes."""
    labels = [f.x_labels[i] for i in d.items]
    lh = _top_height(labels)
    fig, axes = plt.subplots(3, 1, figsize=(6.2, 6.4 + lh), sharex=True)
    x = f.fh(d.f_hz)
    handles = []
    pos = lambda y: np.where(y > 0, y, np.nan)  # noqa: E731 (a zero of a PSD: a gap on log axes)
    for j in range(len(d.items)):
        handles += _line(axes[0], axes[0].loglog, x, pos(d.acceleration[j]), label=labels[j], **_style(j))
        axes[1].loglog(x, pos(d.relative[j]), **_style(j))
    if d.base_acceleration is not None:
        axes[0].loglog(x, pos(d.base_acceleration), color="0.4", lw=0.8, ls=":")
    _ylabel(axes[0], Label("(m/s$^{2}$)$^{2}$/Hz", True))
    _title(axes[0], "absolute acceleration")
    _ylabel(axes[1], Label("m$^{2}$/Hz", True))
    _title(axes[1], "displacement relative to the base")
    axes[2].loglog(x, pos(d.force), color="C3")
    _ylabel(axes[2], Label("N$^{2}$/Hz", True))
    _title(axes[2], "force transmitted to the base")
    _xlabel(axes[2], _faxis(f))
    for ax in axes:
        _lean(ax)
    _top_legend(axes[0], labels, handles)
    _fit(fig, top=0.35 + lh - 0.15)
    return fig


_PLOTS.update({"shock": plot_shock, "record": plot_shock, "srs": plot_srs, "psd": plot_psd})
__all__ += ["plot_shock", "plot_srs", "plot_psd"]

# the plot functions as a notebook calls them (figures.plot_afc(fr, frame, plt)): each label parsed once (the
# figure process draws through _PLOTS, with _mpl's shared parse already in place)
for _name in [n for n in __all__ if n.startswith("plot_")]:
    globals()[_name] = _shares_mathtext(globals()[_name])
del _name
