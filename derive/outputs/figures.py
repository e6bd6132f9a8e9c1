"""Figures: the data twin of every plot (computed here from an :class:`~derive.core.analysis.Analysis`) and
their rendering by :mod:`derive.outputs.plots` in the figure process of :mod:`derive.outputs.painter`; both need nothing
but numpy and matplotlib.

>>> from derive import analyze, preset
>>> sorted(figure_data(analyze(preset("paper"))))[:3]
['afc', 'criterion', 'phase_response']
"""
from __future__ import annotations

from pathlib import Path

from ..core.analysis import Analysis
from ..core.model import Model
from .painter import Painter
from .plots import (Frame, Schematic, plot_afc, plot_criterion, plot_phase_plane, plot_phase_response,
                    plot_reduction, plot_schematic, plot_time, plot_transmissibility)

__all__ = ["Frame", "Schematic", "frame", "schematic_data", "figure_data", "render_all", "plot_schematic",
           "plot_afc", "plot_phase_response", "plot_transmissibility", "plot_reduction", "plot_criterion",
           "plot_time", "plot_phase_plane"]


def frame(a: Analysis) -> Frame:
    """The model facts the plots label: coordinates, load frequencies, the reduction's frequency and mass."""
    m = a.model
    return Frame(tuple(m.coordinates), tuple(sorted({float(ld.omega) for v in m.variants for ld in v.loads})),
                 float(a.reduction.omega), m.impedance.output)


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
    for m in model.dofs:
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
        gap = 0.9 if model.is_plain else 1.4  # room for a lever's "×r" in the labels
        elems.append((e.name, e.kind, e.nodes[0], e.nodes[1], (k - (count - 1) / 2) * gap))
    ratios = tuple(float(e.ratio) for e in model.elements) if not model.is_plain else ()
    return Schematic(nodes, tuple(elems), tuple(model.nodes), ratios)


def figure_data(a: Analysis) -> dict[str, object]:
    """The data twin of every figure, keyed by figure name."""
    fr = a.frequency_response()
    cur = a.reduction_curve()
    data: dict[str, object] = {"schematic": schematic_data(a.model), "afc": fr, "phase_response": fr,
                               "transmissibility": fr, "reduction": cur, "criterion": cur}
    if not a.model.is_plain:  # a mount's own figures: |K*| with notch and peak; the mass-only scheme
        from ..core.mounts import has_base_inerters, scheme_comparison, stiffness_curve

        data["stiffness"] = stiffness_curve(a)
        if has_base_inerters(a.model):
            data["schemes"] = scheme_comparison(a)
    if a.model.sweep:  # the [sweep] table's design map (derive sweep writes the full dataset)
        from ..sweep.report import report_section

        sec = report_section(a.model)
        if sec is not None and sec["map"] is not None:
            data["sweep_map"] = sec["map"]
    for k, v in enumerate(a.model.variants, 1):
        if a.steady.get(v.name) is not None:
            gs = a.general_solution(v.name)
            data[f"time_v{k}"] = gs
            data[f"phase_v{k}"] = gs
    return data


def render_all(a: Analysis, folder: Path, formats: tuple[str, ...], data: dict | None = None,
               workers: int | None = None, painter: Painter | None = None):
    """Draw every figure into ``folder`` in each of ``formats`` (``svg``, ``pdf``, ``png``).

    With a started ``painter`` (the caller's, who also closes it) it returns at once a function that waits
    for the figures and returns their names; without one it draws them, by a forked process with up to
    ``workers`` drawers where it can, and returns the names. The files are the same bytes either way; a
    failed figure is a RenderError.
    """
    data = figure_data(a) if data is None else data
    if painter is not None:
        painter.paint(data, frame(a), folder, formats)
        return painter.wait
    with Painter(workers).start() as p:
        p.paint(data, frame(a), folder, formats)
        return p.wait()
