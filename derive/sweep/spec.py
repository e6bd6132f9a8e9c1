"""What a sweep varies and how it samples: ``--vary NAME=LO:HI[:N][:log]`` and the ``[sweep]`` table (its rules
in :mod:`derive.core.sweep_schema`, checked when the file is read), the command line overriding the table; checked
once, at the boundary (one-line errors naming the source, the key and the rule; exit 2).

>>> ax = axis("b=1e3:1e5:40:log", {"b"})
>>> ax.name, ax.lo, ax.hi, ax.n, ax.log
('b', 1000.0, 100000.0, 40, True)
>>> spec_from({"vary": ["b=1:2:5", "c1=1:2:4"]}, {"b", "c1"}, source="f.toml").size
20
"""
from __future__ import annotations

import math

from dataclasses import dataclass

from ..core.sweep_schema import columns as parse_columns
from ..core.sweep_schema import (DEFAULT_N, MAX_AXIS_POINTS, METHODS, REPORT_COLUMNS, Axis, Tolerance, axis,
                                 check_samples, check_seed, no_repeats, parse_table, tolerance)
from ..errors import ParameterError
from .load_cases import MAX_DESIGNS as MAX_LOAD_DESIGNS
from .load_cases import RATE, check_metrics, variant_case, wanted

__all__ = ["Axis", "Tolerance", "SweepSpec", "axis", "tolerance", "spec_from", "METHODS", "MAX_DESIGNS",
           "DEFAULT_N", "MAX_AXIS_POINTS", "REPORT_COLUMNS"]

#: designs a run may have without a scheduler (a cluster of the user's): about 1e8 designs take an hour on
#: one core; `--scheduler` lifts the limit
MAX_DESIGNS = 100_000_000


@dataclass(frozen=True)
class SweepSpec:
    axes: tuple[Axis, ...]
    method: str = "grid"
    samples: int | None = None  # lhs / random: how many designs
    seed: int = 0
    tolerances: tuple[Tolerance, ...] = ()
    n_omega: int = 64  # the coarse grid of the transmissibility peak search (the roots find sharp peaks)
    chunk: int = 100_000
    columns: tuple[str, ...] | None = None  # metric columns to write besides REPORT_COLUMNS; None: all
    variant: str | None = None  # the load case of peak_relative_displacement, peak_acceleration, rms_acceleration

    def keeps(self, column: str) -> bool:
        """Whether the dataset has this metric column."""
        if self.columns is None or column in REPORT_COLUMNS or column in self.columns:
            return True
        return column.startswith("amp_") and "amplitudes" in self.columns

    @property
    def size(self) -> int:
        if self.tolerances and not self.axes:
            return int(self.samples or 10_000)
        if self.method == "grid":
            return math.prod(a.n for a in self.axes)  # exact: 4 axes of 65,536 points wrapped to 0 in int64
        return int(self.samples or 1000)


def spec_from(table: dict | None, known, *, source: str, vary=(), method=None, samples=None, seed=None,
              tolerances=(), has_scheduler: bool = False, columns: str | None = None, variant: str | None = None,
              model=None) -> SweepSpec:
    """The sweep of a ``[sweep]`` table, with command-line values overriding it: ``vary`` replaces the table's
    axes, ``tolerances`` its tolerances (``--tolerance`` alone: a tolerance study around the design point).
    ``variant`` (``--variant``) replaces the table's load case; with ``model`` it is checked against the file's
    variants (:func:`.load_cases.variant_case`), and so are the load-case columns asked for."""
    t = parse_table(dict(table or {}), known, source=source, complete=False)
    if vary:
        axes = tuple(axis(v, known, "--vary") for v in vary)
        no_repeats([a.name for a in axes], "--vary", "", "varied")
    elif tolerances:  # --tolerance alone on the command line: a tolerance study around the design point
        axes = ()
    else:
        axes = t.axes
    if tolerances:
        tols = tuple(tolerance(x, known, "--tolerance") for x in tolerances)
        no_repeats([x.name for x in tols], "--tolerance", "", "given a tolerance")
    else:
        tols = t.tolerances
    if method is not None and method not in METHODS:
        raise ParameterError("--method", "", f"unknown method {method!r} (allowed: {', '.join(METHODS)})")
    method = method or t.method or "grid"
    samples = check_samples(samples, "--samples", "") if samples is not None else t.samples
    seed = check_seed(seed, "--seed", "") if seed is not None else (t.seed or 0)
    if not axes and not tols:
        raise ParameterError(source, "vary", "nothing to sweep: give --vary NAME=LO:HI[:N][:log] (or --tolerance), "
                                             "or a [sweep] table with vary = [...]")
    cols = parse_columns(columns, "--columns", "") if columns is not None else t.columns
    var = variant if variant is not None else t.variant
    spec = SweepSpec(axes, method, samples, int(seed), tols, t.n_omega, t.chunk, columns=cols, variant=var)
    if model is not None:
        case = (variant_case(model, var, "--variant" if variant is not None else source,
                             "" if variant is not None else "sweep.variant") if var is not None else None)
        check_metrics(cols or (), case, var, "--columns" if columns is not None else source)
        if var is not None and wanted(spec, case) and spec.size > MAX_LOAD_DESIGNS and not has_scheduler:
            minutes = spec.size / RATE / 60
            raise ParameterError("--vary" if vary else source, "size",
                                 f"{spec.size} designs with load-case metrics ({', '.join(wanted(spec, case))}) is "
                                 f"more than {MAX_LOAD_DESIGNS} without a scheduler (a matrix-exponential problem per "
                                 f"design: about {minutes:.0f} min at {RATE:g} designs/s): use fewer points, "
                                 "--method lhs --samples K, --columns without them, or --scheduler ADDRESS")
    if spec.size > MAX_DESIGNS and not has_scheduler:
        hours = spec.size / 1e8 * 1.5
        raise ParameterError("--vary" if vary else source, "size",
                             f"{spec.size:.3g} designs is more than {MAX_DESIGNS:.0e} without a scheduler (about "
                             f"{hours:.1f} h on one core, {spec.size * 80 / 1e9:.0f} GB of Parquet): use --scheduler "
                             "ADDRESS (a dask cluster), fewer points, or --method random --samples K")
    return spec
