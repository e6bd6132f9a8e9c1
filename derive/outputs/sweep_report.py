"""The sweep's report files: ``sweep.md``, ``sweep.tex``, ``sweep.pdf`` and ``figures/``, rendered from the data
of :mod:`derive.sweep.report` by the templates ``sweep.md.j2`` / ``sweep.tex.j2`` (:mod:`.render`).

User text (the title, the parameters' names, the file's name) reaches a document only through the templates'
escaping filters, and never a file name: a figure is named after its kind and, where a varied name is a plain
identifier, that name (``region_b_c1``), else the parameter's place (``region_p1_p2``).

>>> figure_slug("c1", 0), figure_slug("x)[click](javascript:alert(1))(", 1), figure_slug("a/b", 0)
('c1', 'p2', 'p1')
"""
from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path
from typing import Any

from ..core.formatting import latex_name, tex_escape
from ..core.model import Model
from ..errors import OutputError, writing
from ..guard import check_sweep_folder
from ..sweep.report import (metric_sensitivities, region_data, sensitivities, study_data, tolerance_data,
                            varied_names)
from ..sweep.spec import SweepSpec
from .painter import Painter
from .figures import units
from .plots import Frame
from .render import compile_pdf, needs_unicode, render_template

__all__ = ["write_sweep_report", "sweep_context", "figure_slug", "FORMATS"]

FORMATS = ("md", "tex", "pdf")
_IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,39}")


def figure_slug(name: str, index: int) -> str:
    """The part of a figure's file name that stands for the parameter ``name`` (the ``index``-th varied one):
    the name itself when it is a plain identifier, else ``p<index + 1>``; never anything a path, a Markdown link
    or TeX could read."""
    return name if _IDENTIFIER.fullmatch(name) else f"p{index + 1}"


def _texname(name: str) -> str:
    t = latex_name(name)
    return f"${t}$" if t else tex_escape(name)


def _sensitivities(model: Model, spec: SweepSpec, names: list[str], best: dict | None) -> list[dict]:
    """The closed forms' sensitivities, and a goal's metric's (numerically) when it is not among them."""
    if not names:
        return []
    rows = sensitivities(model, names)
    if best is not None and best["goal"].metric not in {r["metric"] for r in rows}:
        rows.append(metric_sensitivities(model, spec, best["goal"].metric, names))
    return rows


def figure_twins(model: Model, spec: SweepSpec, dig: dict, best: dict | None = None) -> dict[str, object]:
    """Figure name -> data twin of the sweep's figures (region map, 1-D study, tolerance histograms); the
    region map marks the refined best design of ``best`` (:func:`derive.sweep.pipeline.best_design`)."""
    cols = dig["cols"]
    twins: dict[str, object] = {}
    slugs = [figure_slug(a.name, k) for k, a in enumerate(spec.axes)]
    if (rm := region_data(cols, spec, model, dig.get("stride", (1, 1)))) is not None:
        if best is not None and all(a.name in best["refined"] for a in spec.axes[:2]):
            rm = replace(rm, best=tuple(float(best["refined"][a.name]) for a in spec.axes[:2]))
        twins[f"region_{slugs[0]}_{slugs[1]}"] = rm
    if (sd := study_data(cols, spec, model)) is not None:
        twins[f"study_{slugs[0]}"] = sd
    if (sc := tolerance_data(cols, spec, model)) is not None:
        twins["tolerance"] = sc
    return twins


def sweep_context(model: Model, spec: SweepSpec, dig: dict, result, twins: dict[str, object],
                  best: dict | None = None) -> dict[str, Any]:
    """What the templates show: user text raw (each template escapes it), names in LaTeX where they are maths."""
    names = varied_names(spec)
    rm = next((v for k, v in twins.items() if k.startswith("region_")), None)
    ctx: dict[str, Any] = {
        "title": model.title, "source": Path(model.source).name, "designs": dig["total"],
        "method": spec.method, "sampled": dig["sampled"], "checked": result.checked,
        "axes": [{"name": a.name, "tex": _texname(a.name), "lo": a.lo, "hi": a.hi, "n": a.n,
                  "scale": "log" if a.log else "linear"} for a in spec.axes],
        "tolerances": [{"name": t.name, "tex": _texname(t.name), "pct": t.pct, "dist": t.dist}
                       for t in spec.tolerances], "redrawn": dig.get("redrawn", 0),
        "summary": dig["summary"], "sens": _sensitivities(model, spec, names, best), "sens_names": names,
        "sens_tex": [_texname(n) for n in names],
        "best": None if best is None else {
            "metric": best["goal"].metric, "sense": best["goal"].sense, "names": best["names"],
            "names_tex": [_texname(n) for n in best["names"]],
            "constraints": best["goal"].text, "top": best["top"], "refined": best["refined"], "file": best["file"],
            "on_bounds": [{**b, "tex": _texname(b["name"])} for b in best.get("on_bounds", ())]},
        "curves": [{"label": c.label, "key": c.key} for c in (rm.curves if rm is not None else ())],
        "load_case": None if not dig.get("load_case") else {
            **dig["load_case"], "variant": spec.variant, "output": model.impedance.output,
            "kind": next(v.case for v in model.variants if v.name == spec.variant)},
    }
    for fmt, suffix in (("md", "svg"), ("tex", "pdf")):
        for kind in ("region", "study", "tolerance"):
            name = next((k for k in twins if k.startswith(kind)), None)
            ctx[f"{kind}_{fmt}"] = f"{name}.{suffix}" if name else None
    return ctx


def write_sweep_report(model: Model, spec: SweepSpec, dig: dict, out: Path, result,
                       formats: tuple[str, ...] = FORMATS, best: dict | None = None,
                       painter: Painter | None = None) -> list[Path]:
    """sweep.md / sweep.tex / sweep.pdf and their figures in ``out`` (a sweep's folder, checked again: derive
    sweep's own files only); ``dig`` is :func:`derive.sweep.report.digest` of the dataset. The figures are drawn
    by ``painter`` (a started :class:`.painter.Painter`: the CLI forks one before SymPy loads) while the text is
    written, else in this process. Returns the files written."""
    bad = [f for f in formats if f not in FORMATS]
    if bad:
        raise OutputError(f"--format: unknown format {bad[0]!r} (allowed: {', '.join(FORMATS)})")
    out = Path(out)
    params = model.source if Path(model.source).is_file() else None
    check_sweep_folder(out, params=params)
    twins = figure_twins(model, spec, dig, best)
    texts = [fmt for fmt in ("md", "tex") if fmt in formats or (fmt == "tex" and "pdf" in formats)]
    suffixes = tuple({"md": "svg", "tex": "pdf"}[fmt] for fmt in texts)
    figs = out / "figures"
    with writing(out, "the sweep's report"):
        figs.mkdir(parents=True, exist_ok=True)
    own = painter is None
    painter = Painter(workers=1) if own else painter
    frame = Frame(tuple(model.coordinates), (), float(model.impedance.omega), model.impedance.output,
                  units=units(model))
    painter.paint(twins, frame, figs, suffixes)
    ctx = sweep_context(model, spec, dig, result, twins, best)
    ctx["unicode"] = needs_unicode(ctx)
    made = []
    with writing(out, "the sweep's report"):
        for fmt in texts:
            text = render_template(f"sweep.{fmt}.j2", fmt, {**ctx, "fmt": fmt})
            (out / f"sweep.{fmt}").write_text(text, encoding="utf-8")
            made.append(out / f"sweep.{fmt}")
        painter.wait()  # every figure is on disk before the PDF includes them
        if "pdf" in formats:
            made.append(compile_pdf(out, "sweep"))
            if "tex" not in formats:
                (out / "sweep.tex").unlink()
                made.remove(out / "sweep.tex")
    return made
