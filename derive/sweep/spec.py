"""What a sweep varies and how it samples: ``--vary NAME=LO:HI[:N][:log]`` and the ``[sweep]`` table, checked
once, at the boundary (one-line errors naming the source, the key and the rule; exit 2).

>>> ax = axis("b=1e3:1e5:40:log", {"b"})
>>> ax.name, ax.lo, ax.hi, ax.n, ax.log
('b', 1000.0, 100000.0, 40, True)
>>> axis("c1=1000:3000", {"c1"}).n          # N defaults to 21
21
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError

__all__ = ["Axis", "Tolerance", "SweepSpec", "axis", "tolerance", "spec_from", "METHODS", "MAX_DESIGNS",
           "DEFAULT_N"]

METHODS = ("grid", "lhs", "random")
DEFAULT_N = 21
#: designs a run may have without a scheduler (a cluster of the user's): about 1e8 designs take an hour on
#: one core; `--scheduler` lifts the limit
MAX_DESIGNS = 100_000_000
MAX_AXIS_POINTS = 100_000


@dataclass(frozen=True)
class Axis:
    """One varied parameter: ``n`` points from ``lo`` to ``hi`` inclusive, linear or log-spaced."""

    name: str
    lo: float
    hi: float
    n: int = DEFAULT_N
    log: bool = False

    def points(self) -> np.ndarray:
        return np.geomspace(self.lo, self.hi, self.n) if self.log else np.linspace(self.lo, self.hi, self.n)

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """Values at fractions ``u`` in [0, 1] of the range (log-uniform on a log axis)."""
        if self.log:
            return np.exp(np.log(self.lo) + u * (np.log(self.hi) - np.log(self.lo)))
        return self.lo + u * (self.hi - self.lo)


@dataclass(frozen=True)
class Tolerance:
    """Monte-Carlo scatter of one parameter around the design point: ``pct`` percent, ``dist`` normal (pct is
    one standard deviation) or uniform (pct is the half-width)."""

    name: str
    pct: float
    dist: str = "normal"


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
            return int(np.prod([a.n for a in self.axes], dtype=np.int64)) if self.axes else 1
        return int(self.samples or 1000)


def _fail(source: str, key: str, rule: str):
    raise ParameterError(source, key, rule)


def _number(text: str, source: str, key: str) -> float:
    try:
        x = float(text)
    except ValueError:
        _fail(source, key, f"{text!r} is not a number")
    if not math.isfinite(x):
        _fail(source, key, f"{text!r} is not a finite number")
    return x


def _known(name: str, known, source: str, key: str) -> None:
    if name not in known:
        near = difflib.get_close_matches(name, sorted(known), n=1)
        hint = f" (did you mean '{near[0]}'?)" if near else f" (parameters: {', '.join(sorted(known))})"
        _fail(source, key, f"unknown parameter {name!r}{hint}")


def axis(text: str, known, source: str = "--vary", key: str = "--vary") -> Axis:
    """Parse ``NAME=LO:HI[:N][:log]``; ``known`` are the names that may vary (masses and element values)."""
    name, sep, rng = str(text).partition("=")
    name = name.strip()
    if not sep or not name:
        _fail(source, key, f"{text!r}: write NAME=LO:HI[:N][:log], e.g. b=1e3:1e5:40:log")
    _known(name, known, source, key)
    parts = [p.strip() for p in rng.split(":")]
    log = bool(parts) and parts[-1] == "log"
    if log:
        parts = parts[:-1]
    if len(parts) not in (2, 3):
        _fail(source, key, f"{text!r}: write NAME=LO:HI[:N][:log], e.g. b=1e3:1e5:40:log")
    lo, hi = _number(parts[0], source, key), _number(parts[1], source, key)
    n = DEFAULT_N
    if len(parts) == 3:
        try:
            n = int(parts[2])
        except ValueError:
            _fail(source, key, f"{text!r}: N must be an integer, got {parts[2]!r}")
        if not 2 <= n <= MAX_AXIS_POINTS:
            _fail(source, key, f"{text!r}: N must be between 2 and {MAX_AXIS_POINTS}, got {n}")
    if not lo < hi:
        _fail(source, key, f"{text!r}: LO must be less than HI")
    if lo < 0 or (log and lo <= 0):
        _fail(source, key, f"{text!r}: bounds must be {'> 0 on a log scale' if log else '>= 0'}")
    return Axis(name, lo, hi, n, log)


def tolerance(text: str, known, source: str = "--tolerance", key: str = "--tolerance") -> Tolerance:
    """Parse ``NAME=PCT[:normal|uniform]``."""
    name, sep, rest = str(text).partition("=")
    name = name.strip()
    if not sep:
        _fail(source, key, f"{text!r}: write NAME=PCT[:normal|uniform], e.g. c0=15")
    _known(name, known, source, key)
    pct_text, _, dist = rest.partition(":")
    pct = _number(pct_text, source, key)
    if not 0 < pct < 100:
        _fail(source, key, f"{text!r}: PCT must be between 0 and 100")
    dist = dist or "normal"
    if dist not in ("normal", "uniform"):
        _fail(source, key, f"{text!r}: the distribution must be normal or uniform, not {dist!r}")
    return Tolerance(name, pct, dist)


_TABLE_KEYS = ("vary", "method", "samples", "seed", "tolerance", "n_omega", "chunk", "columns")

#: the metric columns every dataset has: the report's verdict shares, region map and histograms need them
REPORT_COLUMNS = ("stable", "paper_W_margin", "aperiodic", "criterion_11", "criterion_ratio", "W_min",
                  "peak_transmissibility")


def _columns(value, source: str, key: str) -> tuple[str, ...]:
    from .compiled import METRICS

    names = [x.strip() for x in value.split(",")] if isinstance(value, str) else value
    if not isinstance(names, list) or not all(isinstance(x, str) for x in names):
        _fail(source, key, 'must be a list of metric names, e.g. ["decay_rate", "amplitudes"]')
    allowed = [*METRICS, "amplitudes"]
    for n in names:
        if n not in allowed:
            near = difflib.get_close_matches(n, allowed, n=1)
            _fail(source, key, f"unknown column {n!r}" + (f" (did you mean '{near[0]}'?)" if near else
                                                         f" (allowed: {', '.join(allowed)})"))
    return tuple(dict.fromkeys(n for n in names if n))


def spec_from(table: dict | None, known, *, source: str, vary=(), method=None, samples=None, seed=None,
              tolerances=(), has_scheduler: bool = False, columns: str | None = None) -> SweepSpec:
    """The sweep of a ``[sweep]`` table, with command-line values overriding it."""
    table = dict(table or {})
    for k in table:
        if k not in _TABLE_KEYS:
            near = difflib.get_close_matches(k, _TABLE_KEYS, n=1)
            _fail(source, f"sweep.{k}", "unknown key" + (f" (did you mean '{near[0]}'?)" if near else
                                                         f" (allowed: {', '.join(_TABLE_KEYS)})"))
    if vary:
        axes = [axis(v, known) for v in vary]
    elif tolerances:  # --tolerance alone on the command line: a tolerance study around the design point
        axes = []
    else:
        items = table.get("vary", [])
        if not isinstance(items, list) or not all(isinstance(x, str) for x in items):
            _fail(source, "sweep.vary", 'must be a list of "NAME=LO:HI[:N][:log]" strings')
        axes = [axis(v, known, source, f"sweep.vary[{k}]") for k, v in enumerate(items)]
    names = [a.name for a in axes]
    if len(set(names)) != len(names):
        _fail(source if not vary else "--vary", "vary", f"a parameter is varied twice ({', '.join(names)})")
    method = method or table.get("method", "grid")
    if method not in METHODS:
        _fail(source if "method" in table else "--method", "method",
              f"unknown method {method!r} (allowed: {', '.join(METHODS)})")
    samples = samples if samples is not None else table.get("samples")
    if samples is not None and (isinstance(samples, bool) or not isinstance(samples, int) or samples < 1):
        _fail(source, "samples", f"must be a positive integer, got {samples!r}")
    seed = seed if seed is not None else table.get("seed", 0)
    if tolerances:
        tols = tuple(tolerance(t, known) for t in tolerances)
    else:
        items = table.get("tolerance", [])
        if not isinstance(items, list):
            _fail(source, "sweep.tolerance", 'must be a list of "NAME=PCT[:normal|uniform]" strings')
        tols = tuple(tolerance(t, known, source, f"sweep.tolerance[{k}]") for k, t in enumerate(items))
    n_omega = table.get("n_omega", 64)
    if isinstance(n_omega, bool) or not isinstance(n_omega, int) or not 11 <= n_omega <= 5000:
        _fail(source, "sweep.n_omega", f"must be an integer between 11 and 5000, got {n_omega!r}")
    chunk = table.get("chunk", 100_000)
    if isinstance(chunk, bool) or not isinstance(chunk, int) or not 100 <= chunk <= 10_000_000:
        _fail(source, "sweep.chunk", f"must be an integer between 100 and 10000000, got {chunk!r}")
    if not axes and not tols:
        _fail(source, "vary", "nothing to sweep: give --vary NAME=LO:HI[:N][:log] (or --tolerance), or a [sweep] "
                              "table with vary = [...]")
    if columns is not None:
        cols = _columns(columns, "--columns", "columns")
    elif "columns" in table:
        cols = _columns(table["columns"], source, "sweep.columns")
    else:
        cols = None
    spec = SweepSpec(tuple(axes), method, samples, int(seed), tols, n_omega, chunk, columns=cols)
    if spec.size > MAX_DESIGNS and not has_scheduler:
        hours = spec.size / 1e8 * 1.5
        _fail("--vary" if vary else source, "size",
              f"{spec.size:.3g} designs is more than {MAX_DESIGNS:.0e} without a scheduler (about {hours:.1f} h on "
              f"one core, {spec.size * 80 / 1e9:.0f} GB of Parquet): use --scheduler ADDRESS (a dask cluster), "
              "fewer points, or --method random --samples K")
    return spec
