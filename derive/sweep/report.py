"""What the sweep's report shows, as plain data: the verdict shares, the data twins of its figures (region
map, 1-D study, tolerance histograms: :mod:`derive.core.curves`), the symbolic sensitivities at the design point,
and the section ``derive report`` adds for a file with a ``[sweep]`` table. Rendered into ``sweep.md``,
``sweep.tex`` and ``sweep.pdf`` by :mod:`derive.outputs.sweep_report`.
"""
from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import sympy as sp

from ..core.analysis import analyze
from ..core.cache import cached
from ..core.curves import RegionMap, Scatter, Study
from ..core.derivation import OMEGA
from ..core.impedance import reduction_symbolic
from ..core.model import Model
from ..core.stability import indices
from ..core.sweep_schema import LOAD_CASE_METRICS
from .boundary import boundaries
from .compiled import analysis_peak, compile_model
from .load_cases import metrics_at
from .optimize import best_designs
from .run import check_rules, designs, grid_omega, part_binding
from .spec import SweepSpec, spec_from

__all__ = ["digest", "summary", "sensitivities", "metric_sensitivities", "region_data", "study_data", "tolerance_data", "report_section",
           "bounded", "VERDICTS", "varied_names"]

VERDICTS = (("stable", "stable"), ("paper_W_margin", "margin W > 3"), ("aperiodic", "aperiodic"),
            ("criterion_11", "(11) holds"))


PLANE = ("stable", "paper_W_margin", "criterion_11", "criterion_ratio", "peak_transmissibility")
TOLERANCE = ("criterion_ratio", "W_min", "peak_transmissibility")
MAX_SAMPLE = 1_000_000  # rows a histogram is drawn from (a uniform subsample beyond)
MAP_CELLS = 500  # points along each axis of the region map at most (every s-th grid point beyond)


def digest(out: Path, spec: SweepSpec, goal=None) -> dict:
    """What the report needs of a sweep's dataset, in one streamed pass (memory bounded whatever its size):
    the verdict counts, the rows of the region map's plane, the 1-D study's rows, a subsample for the
    tolerance histograms, and the best feasible designs."""
    import pyarrow.dataset as ds

    data = ds.dataset(str(Path(out) / "designs.parquet"), format="parquet")
    names = varied_names(spec)
    total = data.count_rows()
    counts = {k: 0 for k, _ in VERDICTS}
    keep: dict[str, list] = {}
    step = max(1, total // MAX_SAMPLE)
    rest = math.prod(a.n for a in spec.axes[2:]) if spec.method == "grid" else 1
    plane = spec.method == "grid" and len(spec.axes) >= 2
    n2 = spec.axes[1].n if plane else 1
    s1, s2 = ((-(-spec.axes[0].n // MAP_CELLS), -(-spec.axes[1].n // MAP_CELLS)) if plane else (1, 1))
    study = spec.method == "grid" and len(spec.axes) == 1
    top: list = []
    # only the columns the report shows (a goal's ranking may look at any metric: then all of them)
    wanted = None if goal is not None else sorted(set(PLANE) | set(TOLERANCE) | {"design", "W_min", *names, *counts})
    cases = [n for n in LOAD_CASE_METRICS if n in data.schema.names]  # the load-case metrics' NaN designs
    if wanted is not None:
        wanted += cases
    nan = 0
    for batch in data.to_batches(columns=wanted, batch_size=1 << 20):
        cols = {n: batch.column(n).to_numpy(zero_copy_only=False) for n in batch.schema.names}
        for k in counts:
            counts[k] += int(np.sum(cols[k]))
        if cases:  # a design without a bounded response (not stable) or that the core refused
            nan += int(np.sum(np.any(np.stack([np.isnan(cols[n].astype(float)) for n in cases]), axis=0)))
        d = cols["design"]
        if plane:  # the map's plane (other axes at their first value), every s-th point along each axis
            pidx = d // rest
            sel = (d % rest == 0) & ((pidx // n2) % s1 == 0) & ((pidx % n2) % s2 == 0)
        else:
            sel = np.ones(d.size, bool) if study else (d % step == 0)
        for n in set(PLANE) | set(TOLERANCE) | {"design", "W_min", *names}:
            keep.setdefault(n, []).append(cols[n][sel])
        if goal is not None:  # the best of each batch; the best of those at the end
            top += best_designs(cols, goal, names)
    picked = {n: np.concatenate(v) if v else np.array([]) for n, v in keep.items()}
    order = np.argsort(picked["design"], kind="stable")
    picked = {n: v[order] for n, v in picked.items()}
    if goal is not None:
        top.sort(key=lambda r: (r[goal.metric] if goal.sense == "min" else -r[goal.metric], r["design"]))
        top = top[:10]
    shares = [{"key": k, "label": lbl, "count": counts[k], "share": counts[k] / total if total else 0.0}
              for k, lbl in VERDICTS]
    # tolerance draws outside the parameter rules, drawn again (the truncation), as each part recorded them
    again = sum((part_binding(Path(f)) or {}).get("redrawn", 0) for f in data.files) if spec.tolerances else 0
    return {"total": total, "summary": shares, "cols": picked, "top": top, "stride": (s1, s2),
            "sampled": None if step == 1 or plane or study else int(picked["design"].size), "redrawn": again,
            "load_case": {"columns": cases, "nan": nan} if cases else None}


def varied_names(spec: SweepSpec) -> list[str]:
    """The parameters a sweep changes: its axes, then those with a tolerance only."""
    axes = [a.name for a in spec.axes]
    return axes + [t.name for t in spec.tolerances if t.name not in axes]


def summary(cols: dict[str, np.ndarray]) -> list[dict]:
    """What share of the designs passes each verdict."""
    n = len(cols["design"])
    return [{"key": k, "label": lbl, "count": int(np.sum(cols[k])), "share": float(np.mean(cols[k])) if n else 0.0}
            for k, lbl in VERDICTS]


def sensitivities(model: Model, names: list[str]) -> list[dict]:
    """d ln(metric) / d ln(parameter) at the design point, from the closed forms (SymPy derivatives).

    Metrics: the reduction's criterion ratio b/(2 sqrt(c m)), the paper's W_i and Omega_i.
    """
    a = analyze(model)
    d = a.derivation
    at = {d.symbols[k]: v for k, v in model.values().items()}
    c, b = reduction_symbolic(model)
    m = d.symbols[model.impedance.output]
    ratio = (b / (2 * sp.sqrt(c * m))).subs(OMEGA, model.impedance.omega)
    s, W, Om, _ = indices(d.char.delta)
    metrics = [("criterion_ratio", r"b/(2\sqrt{c m})", ratio)]
    metrics += [(f"W_{i + 1}", rf"W_{{{i + 1}}}", w) for i, w in enumerate(W) if w is not None]
    metrics += [(f"Omega_{i + 1}", rf"\Omega_{{{i + 1}}}", o) for i, o in enumerate(Om) if o is not None]
    rows = []
    for key, tex, expr in metrics:
        value = _real(expr.xreplace(at))
        # no value (the reduced stiffness c <= 0 at [impedance] omega, normal above a mount's resonance: the
        # ratio's sqrt is imaginary; or an index's denominator 0): NaN, never a crash
        note = None if math.isfinite(value) else (
            "the reduced stiffness c is not positive at [impedance] omega: no criterion ratio"
            if key == "criterion_ratio" else "undefined at the design point")
        row = {"metric": key, "tex": tex, "value": value, "s": {}, "note": note}
        for nm in names:
            p = d.symbols[nm]
            der = _real(sp.diff(expr, p).xreplace(at)) if math.isfinite(value) else math.nan
            row["s"][nm] = der * float(at[p]) / value if math.isfinite(value) and value != 0 else math.nan
        rows.append(row)
    return rows


def metric_sensitivities(model: Model, spec: SweepSpec, metric: str, names: list[str], h: float = 1e-4) -> dict:
    """d ln(metric) / d ln(parameter) at the design point for a sweep metric without a closed form (a goal's,
    e.g. the peak transmissibility): central differences of the compiled metric, a step of ``h`` in ln(p)."""
    cp = compile_model(model, grid_omega(model, spec.n_omega))
    vals = {n: float(v) for n, v in model.values().items() if n in names}

    def at(scale: dict[str, float]) -> float:
        return float(metrics_at(cp, spec, {n: vals[n] * scale.get(n, 1.0) for n in names}, [metric])[metric][0])

    value = at({})
    row = {"metric": metric, "tex": r"\text{" + metric.replace("_", r"\_") + "}", "value": value, "s": {},
           "note": None}
    for n in names:
        up, down = at({n: math.exp(h)}), at({n: math.exp(-h)})
        ok = value > 0 and up > 0 and down > 0 and vals[n] > 0
        row["s"][n] = (math.log(up) - math.log(down)) / (2 * h) if ok else math.nan
    if not math.isfinite(value):
        row["note"] = "undefined at the design point"
    return row


def _real(x) -> float:
    """A closed form's value at a design as a float; NaN when it is not a finite real number."""
    z = complex(sp.N(x)) if x.is_number else complex("nan")
    return z.real if z.imag == 0 and math.isfinite(z.real) else math.nan


def region_data(cols: dict[str, np.ndarray], spec: SweepSpec, model: Model, stride: tuple[int, int] = (1, 1)):
    """The data twin of the region map: the first two varied parameters of a grid sweep (the others at their
    first value), or None."""
    if spec.method != "grid" or len(spec.axes) < 2:
        return None
    ax1, ax2 = spec.axes[0], spec.axes[1]
    rest = [a.n for a in spec.axes[2:]]
    shape = (ax1.n, ax2.n, *rest)
    first = (slice(None), slice(None), *([0] * len(rest)))

    p1, p2 = ax1.points()[:: stride[0]], ax2.points()[:: stride[1]]

    def grid(k):
        x = np.asarray(cols[k])
        if x.size == p1.size * p2.size:  # the plane's rows only (a digest of a large sweep)
            return x.reshape(p1.size, p2.size).T
        return x.reshape(shape)[first].T  # rows: axis 2, columns: axis 1

    code = grid("stable").astype(int) + (grid("stable") & grid("paper_W_margin")).astype(int) \
        + (grid("stable") & grid("criterion_11")).astype(int)
    vals = model.values()
    curves = boundaries(model, (ax1.name, ax1.lo, ax1.hi, ax1.log), (ax2.name, ax2.lo, ax2.hi, ax2.log))
    return RegionMap(ax1.name, ax2.name, p1, p2, ax1.log, ax2.log, code,
                     grid("criterion_ratio"), grid("peak_transmissibility"),
                     (float(vals[ax1.name]), float(vals[ax2.name])), tuple(curves))


def study_data(cols: dict[str, np.ndarray], spec: SweepSpec, model: Model):
    """The data twin of the one-parameter study (a 1-D grid), with every root of Q; or None."""
    if spec.method != "grid" or len(spec.axes) != 1:
        return None
    ax0 = spec.axes[0]
    x = np.asarray(cols[ax0.name], float)
    lam = compile_model(model, grid_omega(model, spec.n_omega)).roots({ax0.name: x})
    return Study(ax0.name, ax0.log, x, np.asarray(cols["W_min"], float), np.asarray(cols["criterion_ratio"], float),
                 np.asarray(cols["peak_transmissibility"], float), lam, float(model.values()[ax0.name]))


def tolerance_data(cols: dict[str, np.ndarray], spec: SweepSpec, model: Model):
    """The data twin of a tolerance run's histograms (no varied axes): criterion ratio, min W, peak; or None."""
    if not spec.tolerances or spec.axes:
        return None
    a = analyze(model)
    W = [float(x) for x in a.stability.W if x is not None]
    peak = analysis_peak(a, grid_omega(model, spec.n_omega))
    ratio = a.reduction.damping_ratio
    return Scatter(("criterion_ratio", "W_min", "peak_transmissibility"),
                   tuple(np.asarray(cols[k], float) for k in ("criterion_ratio", "W_min", "peak_transmissibility")),
                   (float("nan") if ratio is None else ratio, min(W) if W else float("nan"), peak), (1.0, 3.0, None))


_SECTION: dict = {}


#: Designs ``derive report`` evaluates of a file's ``[sweep]`` at most, in memory (1e7 took 2.3 GB, 1e8 was
#: killed): a larger grid is evaluated on a coarser grid over the same ranges, a larger sample on its first
#: designs; ``derive sweep`` evaluates every design.
REPORT_DESIGNS = 250_000


def bounded(spec: SweepSpec, limit: int = REPORT_DESIGNS) -> SweepSpec:
    """``spec`` with at most ``limit`` designs: the longest axes of a grid halved in turn (ends kept), a sample
    cut to its first ``limit`` designs.

    >>> from derive.sweep.spec import Axis
    >>> s = bounded(SweepSpec((Axis("b", 1.0, 2.0, 4000), Axis("c", 1.0, 2.0, 2500))))
    >>> [a.n for a in s.axes], s.size <= REPORT_DESIGNS
    ([500, 313], True)
    """
    if spec.size <= limit:
        return spec
    if spec.method != "grid" or not spec.axes:
        return replace(spec, samples=limit)
    ns = [a.n for a in spec.axes]
    while math.prod(ns) > limit and max(ns) > 2:
        i = max(range(len(ns)), key=lambda j: ns[j])
        ns[i] = (ns[i] + 1) // 2
    return replace(spec, axes=tuple(replace(a, n=n) for a, n in zip(spec.axes, ns)))


def report_section(model: Model) -> dict | None:
    """For ``derive report`` of a file with a ``[sweep]`` table: the sweep evaluated in memory (no Parquet), its
    region map's data twin and the verdict shares; None without a table. Computed once per model."""
    if not model.sweep:
        return None
    key = (model, model.sweep)
    hit = _SECTION.get(key)
    if hit is not None:
        return hit
    full = spec_from(json.loads(model.sweep), set(model.values()), source=model.source, has_scheduler=True)
    check_rules(full, model, f"{model.source}: sweep.vary")
    spec = bounded(full)

    def evaluated() -> tuple:
        cp = compile_model(model, grid_omega(model, spec.n_omega))
        params = designs(spec, model, 0, spec.size)
        cols = {"design": np.arange(spec.size), **params, **cp.evaluate(params)}
        return region_data(cols, spec, model), summary(cols)

    # kept on disk between runs (derive.core.cache): a pure function of the model and derive's code, and a
    # third of a cold report's own work otherwise (compiling the closed forms, the boundary curves)
    region, shares = cached("report-map", repr(model), evaluated)
    out = {"map": region, "summary": shares, "designs": full.size,
           "evaluated": spec.size,
           "axes": [{"name": a.name, "lo": a.lo, "hi": a.hi, "n": a.n, "log": a.log} for a in full.axes],
           "command": "derive sweep " + Path(model.source).name}
    _SECTION.clear()
    _SECTION[key] = out
    return out
