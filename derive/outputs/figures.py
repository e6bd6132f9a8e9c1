"""Figures: the data twin of every plot (computed here from an :class:`~derive.core.analysis.Analysis`) and
their rendering by :mod:`derive.outputs.plots` in the figure process of :mod:`derive.outputs.painter`; both need nothing
but numpy and matplotlib.

Which figures a model gets, and under which file names, is :func:`figure_names`: a network with many coordinates
gets its frequency responses in several figures of at most :data:`~derive.outputs.plots.MAX_CHANNELS` load
channels (``afc``, ``afc_2``, ...) and its time histories and phase portraits in figures of at most
:data:`~derive.outputs.plots.MAX_COORDINATES` coordinates (``time_v1``, ``time_v1_2``, ...).

>>> from derive import analyze, preset
>>> sorted(figure_data(analyze(preset("paper"))))[:3]
['afc', 'criterion', 'phase_response']
"""
from __future__ import annotations

import itertools
from pathlib import Path

from ..core.analysis import Analysis
from ..core.model import Model
from ..core.mounts import has_base_inerters, scheme_comparison, stiffness_curve
from ..sweep.report import report_section
from . import load_cases
from .painter import Painter
from .plots import (MAX_CHANNELS, MAX_COORDINATES, SCHEMATIC_SCALE, SYMBOL_HALF, Frame, Label, Part, Schematic,
                    SchematicElement, _em, coordinate_labels, mass_label, name_label, part_name, plot_afc,
                    plot_criterion, plot_phase_plane, plot_phase_response, plot_reduction, plot_schematic, plot_time,
                    plot_transmissibility, split_items)

__all__ = ["Frame", "Schematic", "Part", "frame", "units", "schematic_data", "figure_names", "figure_data", "render_all",
           "plot_schematic", "plot_afc", "plot_phase_response", "plot_transmissibility", "plot_reduction",
           "plot_criterion", "plot_time", "plot_phase_plane"]


def frame(a: Analysis) -> Frame:
    """The model facts the plots label: coordinates and their labels, load frequencies, the reduction's
    frequency and mass."""
    m = a.model
    xs, vs = coordinate_labels(m.mass_names, m.nodes)
    omegas = tuple(sorted({float(ld.omega) for v in m.variants for ld in v.loads if ld.omega > 0}))  # harmonic
    return Frame(tuple(m.coordinates), omegas,
                 float(a.reduction.omega), m.impedance.output, dofs=tuple(m.dofs), x_labels=xs, v_labels=vs,
                 dof_labels=tuple(name_label(d) for d in m.dofs), units=units(m),
                 frequency_unit=m.settings.frequency_unit, amplitude_scale=m.settings.amplitude_scale)


#: what an element's value is in, by its kind
_UNITS = {"spring": "N/m", "damper": "N s/m", "inerter": "kg"}


def units(m: Model) -> tuple[tuple[str, str], ...]:
    """The unit of every parameter a sweep can vary: masses in kg, each element's value by its kind."""
    return (*((n, "kg") for n in m.mass_names),
            *((e.name, _UNITS[e.kind]) for e in m.elements if e.kind in _UNITS))


# -- which figures -------------------------------------------------------------------------------------------

def _sweep_map(a: Analysis):
    if not a.model.sweep:
        return None

    sec = report_section(a.model)  # computed once per model
    return None if sec is None else sec["map"]


def _span(names: list[str]) -> str:
    return names[0] if len(names) == 1 else f"{names[0]} to {names[-1]}"


def _loads(dofs: tuple[str, ...], items: tuple[int, ...]) -> str:
    """The unit loads of a frequency figure's channels: "unit forces on m5 to m7, unit base acceleration"."""
    on = [dofs[i] for i in items if i < len(dofs)]
    words = []
    if on:
        words.append(f"unit force on {on[0]}" if len(on) == 1 else
                     f"unit forces on {on[0]} and {on[1]}" if len(on) == 2 else f"unit forces on {_span(on)}")
    if len(dofs) in items:
        words.append("unit base acceleration")
    return ", ".join(words)


#: Above this many coordinates the report's frequency figures show the load channels the variants use (and the
#: base), and its time histories and phase portraits at most this many coordinates (see shown_coordinates):
#: every receptance of a 12-mass chain is 13 x 12 curves, 8 pages of figures nobody reads.
MANY = 6


def shown_channels(m: Model) -> list[int]:
    """The load channels the frequency figures show: all of them up to :data:`MANY` coordinates; beyond, the
    unit force on each loaded junction and the unit base acceleration (channel ``len(m.dofs)``)."""
    nd = len(m.dofs)
    if nd <= MANY:
        return list(range(nd + 1))
    used = {nd if ld.on is None else m.dofs.index(ld.on) for v in m.variants for ld in v.loads}
    return sorted(used | {nd})


def shown_coordinates(a: Analysis, v) -> list[int]:
    """The coordinates a variant's time histories and phase portraits show: all up to :data:`MANY`; beyond,
    the loaded junctions, the impedance output and then the largest steady-state amplitudes, :data:`MANY` in
    all, in the order of the coordinates."""
    m = a.model
    n = len(m.coordinates)
    if n <= MANY:
        return list(range(n))
    amp = [0.0] * n
    for t in a.steady[v.name].terms:
        i = m.coordinates.index(t.coordinate)
        amp[i] += float(t.sin) ** 2 + float(t.cos) ** 2
    first = [m.dofs.index(ld.on) for ld in v.loads if ld.on in m.dofs] + [m.dofs.index(m.impedance.output)]
    order = list(dict.fromkeys(first + sorted(range(n), key=lambda i: -amp[i])))
    return sorted(order[:MANY])


def _plan(a: Analysis, sweep: bool = True) -> list[tuple[str, str, str, tuple[int, ...] | None, int, int]]:
    """Every figure: (name, description, source of its data twin, items of a part or None, part, parts);
    without ``sweep`` not the design map (whether there is one is known once it is computed)."""
    m = a.model
    out: list[tuple[str, str, str, tuple[int, ...] | None, int, int]] = [
        ("schematic", "Schematic of the network", "schematic", None, 1, 1)]
    nd = len(m.dofs)
    channels = shown_channels(m)
    for base, words in (("afc", "Amplitude-frequency characteristics"), ("phase_response", "Phase")):
        runs = split_items(len(channels), MAX_CHANNELS)
        groups = [tuple(channels[i] for i in run) for run in runs]
        whole = len(channels) == nd + 1 and len(groups) == 1
        for p, items in enumerate(groups, 1):
            more = ("" if whole else f", part {p} of {len(groups)}: {_loads(m.dofs, items)}" if len(groups) > 1
                    else f": {_loads(m.dofs, items)}")
            out.append((part_name(base, p), words + more, "fr", None if whole else items, p, len(groups)))
    out += [("transmissibility", "Transmissibility", "fr", None, 1, 1),
            ("reduction", "Reduced stiffness, damping and loss angle", "cur", None, 1, 1),
            ("criterion", "Criterion (11) over frequency", "cur", None, 1, 1)]
    if not m.is_plain:
        out.append(("stiffness", "Dynamic stiffness and loss angle", "stiffness", None, 1, 1))
        if has_base_inerters(m):
            out.append(("schemes", "The network and its mass-only scheme", "schemes", None, 1, 1))
    if sweep and _sweep_map(a) is not None:
        out.append(("sweep_map", "Design map", "sweep_map", None, 1, 1))
    coords = list(m.coordinates)
    for k, v in enumerate(m.variants, 1):
        if a.steady.get(v.name) is None:
            continue
        shown = shown_coordinates(a, v)
        whole = len(shown) == len(coords)
        groups = [tuple(shown[i] for i in run) for run in split_items(len(shown), MAX_COORDINATES)]
        for base, words in ((f"time_v{k}", "Time histories"), (f"phase_v{k}", "Phase trajectories")):
            for p, items in enumerate(groups, 1):
                more = ("" if whole and len(groups) == 1 else
                        f", {', '.join(coords[i] for i in items)}" if not whole else
                        f", {_span([coords[i] for i in items])}")
                out.append((part_name(base, p), f"{words}, variant {v.name}{more}", f"gs:{v.name}",
                            None if whole and len(groups) == 1 else items, p, len(groups)))
    out += [(name, words, key, None, 1, 1) for name, words, key in load_cases.plan(a)]  # shocks, records, PSDs
    return out


def figure_names(a: Analysis, of: str | None = None) -> list[tuple[str, str]]:
    """``(file name, description)`` of every figure :func:`figure_data` draws for ``a``, in report order.

    ``of`` keeps one figure and its parts: ``figure_names(a, "afc")`` is ``[("afc", ...), ("afc_2", ...)]``
    for a network with more than :data:`~derive.outputs.plots.MAX_CHANNELS` load channels,
    ``figure_names(a, "time_v1")`` the time histories of the first variant. The descriptions are plain text
    (with the model's own names in them: escape them for the target).

    >>> from derive import analyze, preset
    >>> figure_names(analyze(preset("paper")), "afc")
    [('afc', 'Amplitude-frequency characteristics')]
    """
    plan = _plan(a)
    return [(name, words) for name, words, *_ in plan
            if of is None or name == of or (name.startswith(of + "_") and name[len(of) + 1:].isdigit())]


#: the data twins that take a cold process long to compute (a design map's sweep, a shock's integration): sent
#: to the figure process after the others, which are drawn meanwhile
_SLOW = ("sweep_map", "lc:")


def figure_data(a: Analysis, which: str = "all") -> dict[str, object]:
    """The data twin of every figure, keyed by figure name (:func:`figure_names`); a figure of a set that
    shares one data twin gets a :class:`~derive.outputs.plots.Part` of it. ``which`` is ``"quick"`` for
    those whose twins are quick to compute, ``"slow"`` for the others (:data:`_SLOW`), ``"all"`` for both."""
    sources: dict[str, object] = {}

    def source(key: str):
        if key not in sources:
            if key == "schematic":
                sources[key] = schematic_data(a.model)
            elif key == "fr":
                sources[key] = a.frequency_response()
            elif key == "cur":
                sources[key] = a.reduction_curve()
            elif key == "stiffness":
                sources[key] = stiffness_curve(a)
            elif key == "schemes":
                sources[key] = scheme_comparison(a)
            elif key == "sweep_map":
                sources[key] = _sweep_map(a)
            elif key.startswith("lc:"):  # a load case without a steady state (derive.outputs.load_cases)
                sources[key] = load_cases.twin(a, key)
            else:
                sources[key] = a.general_solution(key[3:])
        return sources[key]

    data: dict[str, object] = {}
    for name, _, key, items, part, parts in _plan(a, sweep=which != "quick"):
        if which != "all" and (which == "slow") != key.startswith(_SLOW):
            continue
        twin = source(key)
        data[name] = twin if items is None else Part(twin, items, part, parts)
    return data


def render_all(a: Analysis, folder: Path, formats: tuple[str, ...], data: dict | None = None,
               workers: int | None = None, painter: Painter | None = None):
    """Draw every figure into ``folder`` in each of ``formats`` (``svg``, ``pdf``, ``png``).

    With a started ``painter`` (the caller's, who also closes it) it returns at once a function that waits
    for the figures and returns their names; without one it draws them, by a forked process with up to
    ``workers`` drawers where it can, and returns the names. The files are the same bytes either way; a
    failed figure is a RenderError.
    """
    if painter is not None:
        if data is not None:
            painter.paint(data, frame(a), folder, formats)
            return painter.wait
        # the quick twins first: they are drawn while the slow ones (a design map) are computed here
        fr = frame(a)
        painter.paint(figure_data(a, "quick"), fr, folder, formats, more=True)
        painter.paint(figure_data(a, "slow"), fr, folder, formats)
        order = [name for name, *_ in _plan(a)]

        def wait() -> list[str]:
            drawn = set(painter.wait())
            return [k for k in order if k in drawn]

        return wait
    data = figure_data(a) if data is None else data
    with Painter(workers).start() as p:
        p.paint(data, frame(a), folder, formats)
        return p.wait()


# -- the network picture --------------------------------------------------------------------------------------
#
# Layers: every junction at its distance (in elements) from the base, a row per distance (so an element joins
# two neighbouring rows, or two junctions of one row, never more). In each row the junctions are ordered so that
# as few elements cross as can be (every order of a row of up to six, else by the neighbours' mean place).
# Then every element between rows is a vertical rod, and each box is as wide as the rods it holds: the x of
# every rod and box edge is the solution of difference constraints (rods in a layer apart by their symbols and
# labels, a box around its rods and its label, neighbouring boxes apart), the mean of the leftmost and the
# rightmost solutions. Elements within a row join neighbouring boxes side to side (parallel ones stacked), or
# arc over the row (nested, each at its own height). Elements of a layer that would cross whatever the order
# (a cycle of four across two rows) are drawn slanted, box centre to box centre.

_EM8 = 8 / 72 / SCHEMATIC_SCALE  # an element label's em (8 pt), in drawing units
_EM9 = 9 / 72 / SCHEMATIC_SCALE  # a mass label's em (9 pt)
_GAP = 1.3  # room for an element between two rows (and between the ground and the first row)
_PAD = 0.25  # from a box's side to the rod nearest it
_MASS_H, _NODE_H = 0.62, 0.44  # box heights
_STACK, _STACK_LABELLED = 0.48, 0.8  # between side-by-side elements: two (labels outside), three or more
_ARC = 0.8  # between the heights of elements arcing over a row
_TEXT_H = 0.34  # a label's height
_LABEL_GAP = 0.1  # between a symbol and its label
_MAX_W, _MAX_H = 6.3, 9.3  # inches: the largest picture at its design size (A4, 2 cm margins, a caption)


def _element_label(e) -> Label:
    lab = name_label(e.name)
    if e.ratio == 1:
        return lab
    r = f"{float(e.ratio):g}"  # acts on x_b - r x_a: a lever in series
    if lab.math:
        return Label(lab.text[:-1] + r"\,{\times}" + r + "$", True)
    return Label(f"{lab.text} ×{r}")


def _cut(p, q, r, s) -> float | None:
    """Where (as a fraction of pq) segment rs crosses segment pq, or None."""
    d = (q[0] - p[0]) * (s[1] - r[1]) - (q[1] - p[1]) * (s[0] - r[0])
    if abs(d) < 1e-12:
        return None
    t = ((r[0] - p[0]) * (s[1] - r[1]) - (r[1] - p[1]) * (s[0] - r[0])) / d
    u = ((r[0] - p[0]) * (q[1] - p[1]) - (r[1] - p[1]) * (q[0] - p[0])) / d
    return t if 0.0 < t < 1.0 and 0.0 <= u <= 1.0 else None


def _width(lab: Label, em: float = _EM8) -> float:
    return _em(lab) * em


class _Layout:
    """The layered layout of one network (see the comment above)."""

    def __init__(self, model: Model):
        self.model = model
        self.massless = set(model.nodes)
        self.level = self._levels()
        top = max(self.level.values(), default=0)
        self.rows: list[list[str]] = [[] for _ in range(top + 1)]  # rows[0] is the base
        for n in model.dofs:
            self.rows[self.level[n]].append(n)
        self.rows[0] = ["base"]
        self.labels = {e.name: _element_label(e) for e in model.elements}
        self.groups: dict[frozenset, list[int]] = {}
        for k, e in enumerate(model.elements):
            self.groups.setdefault(frozenset(e.nodes), []).append(k)
        self.neighbours: dict[str, set[str]] = {n: set() for n in ["base", *model.dofs]}
        for key in self.groups:
            a, b = sorted(key) if len(key) == 2 else (next(iter(key)),) * 2
            self.neighbours[a].add(b)
            self.neighbours[b].add(a)

    # -- levels and orders
    def _levels(self) -> dict[str, int]:
        level = {"base": 0}
        frontier = ["base"]
        while frontier:
            nxt = []
            for a in frontier:
                for e in self.model.elements:
                    if a in e.nodes:
                        b = e.nodes[1] if e.nodes[0] == a else e.nodes[0]
                        if b not in level:
                            level[b] = level[a] + 1
                            nxt.append(b)
            frontier = nxt
        for n in self.model.dofs:  # validation forbids a junction without a path to the base; be safe anyway
            level.setdefault(n, 1)
        return level

    def pair(self, key: frozenset) -> tuple[str, str]:
        """``(lower, upper)`` of a group's two junctions (by row, then by place)."""
        a, b = sorted(key, key=lambda n: (self.level[n], n))
        return a, b

    def _row_cost(self, L: int, pos: dict[str, int]) -> int:
        """Crossings (and arcs) that the order of row ``L`` decides."""
        cost = 0
        for layer in (L - 1, L):  # the layers below and above the row
            if layer < 1:
                continue
            gs = [(pos[lo], pos[hi], len(ks)) for key, ks in self.groups.items() if len(key) == 2
                  for lo, hi in [self.pair(key)] if self.level[lo] == layer and self.level[hi] == layer + 1]
            for (a1, b1, c1), (a2, b2, c2) in itertools.combinations(gs, 2):
                if (a1 - a2) * (b1 - b2) < 0:
                    cost += 10 * c1 * c2
        arcs = []
        for key, ks in self.groups.items():
            if len(key) == 2:
                p, q = key
                if self.level[p] == L == self.level[q]:
                    i, j = sorted((pos[p], pos[q]))
                    if j - i > 1:
                        arcs.append((i, j, len(ks)))
                        cost += 3 * len(ks) * (j - i - 1)
        for (i1, j1, c1), (i2, j2, c2) in itertools.combinations(arcs, 2):
            if i1 < i2 < j1 < j2 or i2 < i1 < j2 < j1:
                cost += 10 * c1 * c2
        if arcs and L + 1 < len(self.rows):  # arcs over junctions with elements going up cross them
            ups = {n: sum(len(ks) for key, ks in self.groups.items() if n in key and len(key) == 2
                          and any(self.level[o] == L + 1 for o in key)) for n in self.rows[L]}
            for i, j, c in arcs:
                cost += 10 * c * sum(ups[n] for n in self.rows[L] if i < pos[n] < j)
        return cost

    def order(self) -> None:
        pos = {n: k for row in self.rows for k, n in enumerate(row)}
        for sweep in range(4):
            seq = range(1, len(self.rows)) if sweep % 2 == 0 else range(len(self.rows) - 1, 0, -1)
            for L in seq:
                row = self.rows[L]
                if len(row) < 2:
                    continue
                if len(row) <= 6:
                    best, best_cost = list(row), self._row_cost(L, pos)
                    for perm in itertools.permutations(row):
                        trial = {**pos, **{n: k for k, n in enumerate(perm)}}
                        c = self._row_cost(L, trial)
                        if c < best_cost:
                            best, best_cost = list(perm), c
                else:  # by the neighbours' mean place in the rows next to it (stable: ties keep the order)
                    def mean(n: str) -> float:
                        near = [pos[o] for o in self.neighbours[n] if o != "base" and abs(self.level[o] - L) == 1]
                        return sum(near) / len(near) if near else pos[n]

                    best = sorted(row, key=mean)
                self.rows[L] = best
                pos.update({n: k for k, n in enumerate(best)})
        self.pos = pos

    # -- which way each element goes
    def classify(self) -> None:
        pos, level = self.pos, self.level
        self.ground: dict[str, list[int]] = {}  # junction of row 1 -> its elements to the base
        self.up: list[tuple[str, str, list[int]]] = []  # (lower, upper, elements): vertical rods
        self.slant: list[tuple[str, str, list[int]]] = []
        self.side: list[tuple[str, str, list[int]]] = []  # (left, right, elements): neighbours in a row
        self.arcs: list[tuple[str, str, int]] = []  # (left, right, element) over a row
        for key, ks in self.groups.items():
            if "base" in key:
                (n,) = [x for x in key if x != "base"] or ["base"]
                self.ground.setdefault(n, []).extend(ks)
                continue
            lo, hi = self.pair(key)
            if level[lo] != level[hi]:
                self.up.append((lo, hi, ks))
            elif abs(pos[lo] - pos[hi]) == 1:
                left, right = sorted((lo, hi), key=pos.get)
                self.side.append((left, right, ks))
            else:
                left, right = sorted((lo, hi), key=pos.get)
                self.arcs += [(left, right, k) for k in ks]
        # a layer's vertical rods may not cross: the group crossing most others (of those, the one of fewest
        # elements) is drawn slanted, until none do
        for L in range(1, len(self.rows)):
            layer = [g for g in self.up if level[g[0]] == L]
            while True:
                cross = {id(g): 0 for g in layer}
                for g, h in itertools.combinations(layer, 2):
                    if (pos[g[0]] - pos[h[0]]) * (pos[g[1]] - pos[h[1]]) < 0:
                        cross[id(g)] += 1
                        cross[id(h)] += 1
                worst = max(layer, key=lambda g: (cross[id(g)], -len(g[2])), default=None)  # fewest elements
                if worst is None or cross[id(worst)] == 0:
                    break
                layer.remove(worst)
                self.up.remove(worst)
                self.slant.append(worst)
        # arcs: each at the lowest height above the arcs it spans and clear of the arcs beside it
        self.arc_level: dict[int, int] = {}
        placed: list[tuple[int, int, int, int]] = []  # i, j, level, element
        for left, right, k in sorted(self.arcs, key=lambda t: (pos[t[1]] - pos[t[0]], pos[t[0]], t[2])):
            i, j = pos[left], pos[right]
            row = level[left]
            inside = [lv for (i2, j2, lv, k2) in placed if level[self.model.elements[k2].nodes[0]] == row
                      and i <= i2 and j2 <= j]
            lv = 1 + max(inside, default=0)
            while any(lv == lv2 and i < j2 and i2 < j and level[self.model.elements[k2].nodes[0]] == row
                      for (i2, j2, lv2, k2) in placed):
                lv += 1
            placed.append((i, j, lv, k))
            self.arc_level[k] = lv

    # -- x: rods, legs and box edges from difference constraints
    def items(self) -> list[list[tuple]]:
        """The rods and arc legs of each layer, left to right: (kind, element, owners, left room, right room)."""
        layers: list[list[tuple]] = [[] for _ in range(len(self.rows))]
        half = SYMBOL_HALF
        for n in self.rows[1] if len(self.rows) > 1 else []:
            for k in self.ground.get(n, []):
                lab = self.labels[self.model.elements[k].name]
                layers[0].append(("rod", k, (n,), half, half + _LABEL_GAP + _width(lab)))
        for L in range(1, len(self.rows)):
            for n in self.rows[L]:
                left_arcs = sorted((k for a, b, k in self.arcs if b == n), key=lambda k: self.arc_level[k])
                right_arcs = sorted((k for a, b, k in self.arcs if a == n), key=lambda k: -self.arc_level[k])
                ups = sorted(((hi, k) for lo, hi, ks in self.up if lo == n for k in ks),
                             key=lambda t: (self.pos[t[0]], t[1]))
                for k in left_arcs:
                    layers[L].append(("leg", k, (n,), 0.12, 0.12))
                for hi, k in ups:
                    lab = self.labels[self.model.elements[k].name]
                    layers[L].append(("rod", k, (n, hi), half, half + _LABEL_GAP + _width(lab)))
                for k in right_arcs:
                    layers[L].append(("leg", k, (n,), 0.12, 0.12))
        return layers

    def box_width(self, n: str) -> float:
        lab = self.node_label(n)
        return max(_width(lab, _EM8 if n in self.massless else _EM9) + 0.4, 0.7 if n in self.massless else 1.0)

    def node_label(self, n: str) -> Label:
        if n in self.massless:
            xs, _ = coordinate_labels((), (n,))
            return xs[0]
        return mass_label(n)

    def side_gap(self, ks: list[int]) -> float:
        return max(1.4, max(_width(self.labels[self.model.elements[k].name]) for k in ks) + 0.5)

    def solve_x(self, layers: list[list[tuple]]) -> tuple[dict, dict]:
        ids: dict[tuple, int] = {}

        def var(key) -> int:
            return ids.setdefault(key, len(ids))

        edges: list[tuple[int, int, float]] = []
        for n in self.model.dofs:
            edges.append((var(("l", n)), var(("r", n)), self.box_width(n)))
        for L, layer in enumerate(layers):
            for k, it in enumerate(layer):
                x = var(("x", L, k))
                for n in it[2]:
                    edges.append((var(("l", n)), x, _PAD))
                    edges.append((x, var(("r", n)), _PAD))
                if k:
                    prev = layer[k - 1]
                    edges.append((var(("x", L, k - 1)), x, prev[4] + it[3] + 0.12))
        for L in range(1, len(self.rows)):
            row = self.rows[L]
            for p, q in zip(row, row[1:]):
                ks = next((ks for a, b, ks in self.side if (a, b) == (p, q)), None)
                edges.append((var(("r", p)), var(("l", q)), self.side_gap(ks) if ks else 0.6))
        legs: dict[int, list[int]] = {}
        for L, layer in enumerate(layers):
            for k, it in enumerate(layer):
                if it[0] == "leg":
                    legs.setdefault(it[1], []).append(var(("x", L, k)))
        for k, (a, b) in legs.items():
            edges.append((a, b, 1.4))  # room for the arc's symbol
        n = len(ids)
        out = [[] for _ in range(n)]
        indeg = [0] * n
        for a, b, c in edges:
            out[a].append((b, c))
            indeg[b] += 1
        order, queue = [], [i for i in range(n) if indeg[i] == 0]
        while queue:
            i = queue.pop()
            order.append(i)
            for j, _ in out[i]:
                indeg[j] -= 1
                if indeg[j] == 0:
                    queue.append(j)
        if len(order) < n:
            return None, None
        lo = [0.0] * n
        for i in order:
            for j, c in out[i]:
                lo[j] = max(lo[j], lo[i] + c)
        tail = [0.0] * n
        for i in reversed(order):
            for j, c in out[i]:
                tail[i] = max(tail[i], c + tail[j])
        width = max((lo[i] + tail[i] for i in range(n)), default=0.0)
        x = [(lo[i] + width - tail[i]) / 2 for i in range(n)]  # the mean of the leftmost and rightmost layouts
        return ids, x

    def schematic(self) -> Schematic:
        self.order()
        self.classify()
        layers = self.items()
        ids, x = self.solve_x(layers)
        if ids is None:  # contradictory rods (not expected): every element between rows slanted
            self.slant += self.up
            self.up = []
            layers = self.items()
            ids, x = self.solve_x(layers)
        X = lambda key: x[ids[key]]  # noqa: E731
        els = self.model.elements
        # heights: a box holds its side-by-side elements; a row is as tall as its tallest box
        stack = {}
        for a, b, ks in self.side:
            for n in (a, b):
                stack[n] = max(stack.get(n, 1), len(ks))
        h = {}
        for n in self.model.dofs:
            k = stack.get(n, 1)
            step = _STACK if k <= 2 else _STACK_LABELLED
            h[n] = max(_NODE_H if n in self.massless else _MASS_H, (k - 1) * step + 0.3)
        Y: dict[int, float] = {}
        band: dict[int, float] = {}
        y_top = 0.0
        for L in range(1, len(self.rows)):
            H = max(h[n] for n in self.rows[L])
            Y[L] = y_top + _GAP + H / 2
            levels = [self.arc_level[k] for a, b, k in self.arcs if self.level[a] == L]
            band[L] = (max(levels) * _ARC + 0.25) if levels else 0.0
            y_top = Y[L] + H / 2 + band[L]
        box = {n: (X(("l", n)), Y[self.level[n]] - h[n] / 2, X(("r", n)), Y[self.level[n]] + h[n] / 2)
               for n in self.model.dofs}
        geo: dict[int, tuple] = {}  # element -> (path, symbol segment (p0, p1) or None: on the longest, label side)

        def vertical(k: int, xk: float, y0: float, y1: float, sym_lo: float | None = None):
            lo = y0 if sym_lo is None else sym_lo
            geo[k] = ([(xk, y0), (xk, y1)], (xk, lo, xk, y1), "right")

        for L, layer in enumerate(layers):
            for i, it in enumerate(layer):
                kind, k, owners = it[0], it[1], it[2]
                xk = X(("x", L, i))
                if kind == "rod" and L == 0:
                    vertical(k, xk, 0.0, box[owners[0]][1])
                elif kind == "rod":
                    lo_n, hi_n = owners
                    vertical(k, xk, box[lo_n][3], box[hi_n][1], sym_lo=box[lo_n][3] + band[L])
                else:
                    geo.setdefault(("legs", k), []).append((xk, box[owners[0]][3]))
        for lo_n, hi_n, ks in self.slant:
            c0, c1 = (box[lo_n][0] + box[lo_n][2]) / 2, (box[hi_n][0] + box[hi_n][2]) / 2
            rise = box[hi_n][1] - box[lo_n][3]
            # parallel slanted elements 0.55 apart across their slant, not along the box edge
            step = 0.55 * ((c1 - c0) ** 2 + rise ** 2) ** 0.5 / max(abs(rise), 1e-9)
            room = min(box[lo_n][2] - box[lo_n][0], box[hi_n][2] - box[hi_n][0]) - 2 * _PAD
            step = min(step, room / max(len(ks) - 1, 1))
            for j, k in enumerate(ks):
                off = (j - (len(ks) - 1) / 2) * step
                geo[k] = ([(c0 + off, box[lo_n][3]), (c1 + off, box[hi_n][1])], "slant", "right")
        for a, b, ks in self.side:
            step = _STACK if len(ks) <= 2 else _STACK_LABELLED
            yc = Y[self.level[a]]
            for j, k in enumerate(ks):
                y = yc + ((len(ks) - 1) / 2 - j) * step
                side = "above" if (j == 0 or len(ks) > 2) else "below"
                geo[k] = ([(box[a][2], y), (box[b][0], y)], None, side)
        for a, b, k in self.arcs:
            (xa, ya), (xb, yb) = sorted(geo.pop(("legs", k)))
            L = self.level[a]
            yh = Y[L] + max(h[n] for n in self.rows[L]) / 2 + 0.25 + (self.arc_level[k] - 0.5) * _ARC
            geo[k] = ([(xa, ya), (xa, yh), (xb, yh), (xb, yb)], "arc", "above")
        elements = []
        segs = [(k, s) for k, (path, _, _) in geo.items() for s in zip(path, path[1:])]
        for k, e in enumerate(els):
            path, sym, side = geo[k]
            if sym == "arc":  # the symbol where no other element crosses the arc
                (xa, yh), (xb, _) = path[1], path[2]
                cuts = sorted({xa, xb, *(p[0] for k2, (p, q) in segs if k2 != k and p[0] == q[0]
                                         and min(p[1], q[1]) < yh < max(p[1], q[1]) and xa < p[0] < xb)})
                g0, g1 = max(zip(cuts, cuts[1:]), key=lambda t: t[1] - t[0])
                c, half = (g0 + g1) / 2, min(0.5, 0.4 * (g1 - g0))
                sym = (c - half, yh, c + half, yh)
            elif sym in (None, "slant"):  # centred on the rod (side by side), or where nothing crosses it (slanted)
                (x0, y0), (x1, y1) = path[0], path[-1]
                t0, t1 = 0.0, 1.0
                if sym == "slant":
                    cuts = sorted({0.0, 1.0, *(t for k2, (p, q) in segs if k2 != k
                                               for t in [_cut((x0, y0), (x1, y1), p, q)] if t is not None)})
                    t0, t1 = max(zip(cuts, cuts[1:]), key=lambda c: c[1] - c[0])
                cx, cy = x0 + (t0 + t1) / 2 * (x1 - x0), y0 + (t0 + t1) / 2 * (y1 - y0)
                length = ((x1 - x0) ** 2 + (y1 - y0) ** 2) ** 0.5 * (t1 - t0)
                f = min(0.5, 0.32 * length) / max(((x1 - x0) ** 2 + (y1 - y0) ** 2) ** 0.5, 1e-9)
                sym = (cx - f * (x1 - x0), cy - f * (y1 - y0), cx + f * (x1 - x0), cy + f * (y1 - y0))
            else:  # a vertical rod: the symbol centred on its part above any arcs
                xk, lo, _, hi = sym
                cy, half = (lo + hi) / 2, min(0.5, 0.33 * (hi - lo))
                sym = (xk, cy - half, xk, cy + half)
            cx, cy = (sym[0] + sym[2]) / 2, (sym[1] + sym[3]) / 2
            off = SYMBOL_HALF + _LABEL_GAP
            anchor = {"right": (cx + off, cy, "left", "center"), "above": (cx, cy + off, "center", "bottom"),
                      "below": (cx, cy - off, "center", "top")}[side]
            if path[0] != path[-1] and e.nodes[0] != "base" and self._reversed(e, path):
                path = path[::-1]
            elements.append(SchematicElement(e.name, e.kind, e.nodes[0], e.nodes[1],
                                             tuple((float(px), float(py)) for px, py in path),
                                             tuple(float(v) for v in sym), self.labels[e.name],
                                             (float(anchor[0]), float(anchor[1]), anchor[2], anchor[3])))
        return self._finish(box, elements)

    def _reversed(self, e, path) -> bool:
        """Whether ``path`` runs from ``e``'s second junction to its first (it is then turned round)."""
        a = e.nodes[0]
        if a not in self.level or a == "base":
            return False
        return self.level[a] > self.level[e.nodes[1]] or (
            self.level[a] == self.level[e.nodes[1]] and self.pos[a] > self.pos[e.nodes[1]])

    def _finish(self, box: dict, elements: list[SchematicElement]) -> Schematic:
        xs = [v for b in box.values() for v in (b[0], b[2])] or [0.0, 1.0]
        g0, g1 = min(xs) - 0.5, max(xs) + 0.5
        pts = [(g0, -0.3 - _TEXT_H - 0.05), (g1, 0.0)]  # the ground line and the base's label under it
        base_w = _width(Label("base ($x_{0}$)", True)) + 0.1
        pts.append((g0 + base_w, 0.0))
        for b in box.values():
            pts += [(b[0], b[1]), (b[2], b[3])]
        for el in elements:
            pts += list(el.path)
            x0, y0, x1, y1 = el.symbol
            pts += [(min(x0, x1) - SYMBOL_HALF, min(y0, y1) - SYMBOL_HALF), (max(x0, x1) + SYMBOL_HALF,
                                                                             max(y0, y1) + SYMBOL_HALF)]
            tx, ty, ha, va = el.anchor
            w = _width(el.label)
            lx = tx if ha == "left" else tx - w / 2
            ly = {"center": ty - _TEXT_H / 2, "bottom": ty, "top": ty - _TEXT_H}[va]
            pts += [(lx, ly), (lx + w, ly + _TEXT_H)]
        ex0 = min(p[0] for p in pts) - 0.15
        ex1 = max(p[0] for p in pts) + 0.15
        ey0 = min(p[1] for p in pts) - 0.1
        ey1 = max(p[1] for p in pts) + 0.15
        scale = min(SCHEMATIC_SCALE, _MAX_W / (ex1 - ex0), _MAX_H / (ey1 - ey0))
        labels = tuple((n, self.node_label(n)) for n in self.model.dofs)
        return Schematic({n: tuple(float(v) for v in b) for n, b in box.items()}, tuple(elements),
                         tuple(self.model.nodes), labels, (float(g0), float(g1)),
                         (float(ex0), float(ey0), float(ex1), float(ey1)), float(scale))


def schematic_data(model: Model) -> Schematic:
    """The network picture's data twin: junctions in rows by their distance from the base, ordered for as few
    crossings as can be, every element between rows a vertical rod, parallel elements side by side, elements
    within a row joining neighbours side to side or arcing over the row (see the comment above)."""
    return _Layout(model).schematic()
