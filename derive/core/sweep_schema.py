"""The ``[sweep]`` table of a parameter file and the sweep's vocabulary, checked when the file is read.

What a sweep may say: ``NAME=LO:HI[:N][:log]`` axes and ``NAME=PCT[:normal|uniform]`` tolerances over the
file's parameters (masses and element values), a method, and the metric names (:data:`METRICS`). Parsed into
plain data (:class:`SweepTable`); every rule broken is one :class:`~derive.errors.ParameterError` naming the
source, the key and the rule (exit 2). :mod:`derive.sweep.spec` builds a run from it, with the command line's
values overriding the table's.

>>> ax = axis("b=1e3:1e5:40:log", {"b"})
>>> ax.name, ax.lo, ax.hi, ax.n, ax.log
('b', 1000.0, 100000.0, 40, True)
>>> axis("c1=1000:3000", {"c1"}).n          # N defaults to 21
21
>>> parse_table({"vary": ["b=1:2:3"], "seed": 4}, {"b"}, source="f.toml").seed
4
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError

__all__ = ["Axis", "Tolerance", "SweepTable", "axis", "tolerance", "columns", "parse_table", "METHODS",
           "DEFAULT_N", "MAX_AXIS_POINTS", "TABLE_KEYS", "METRICS", "REPORT_COLUMNS", "VERDICT_COLUMNS",
           "NUMERIC_COLUMNS", "DISTRIBUTIONS", "LOAD_CASE_METRICS"]

METHODS = ("grid", "lhs", "random")
DISTRIBUTIONS = ("normal", "uniform")
DEFAULT_N = 21
MAX_AXIS_POINTS = 100_000
TABLE_KEYS = ("vary", "method", "samples", "seed", "tolerance", "n_omega", "chunk", "columns", "variant")

#: the metric columns of a sweep, with what they mean (README, sweep report); ``amp_<variant>_<coordinate>_
#: <symbol>`` columns besides (the steady-state amplitudes, chosen together as ``amplitudes``)
METRICS = {
    "stable": "asymptotically stable (Routh-Hurwitz on Q; the single-design 'stable')",
    "aperiodic": "stable and every root of Q real (no oscillation)",
    "W_min": "smallest of the paper's W_i = s_{i+1}/s_i (NaN where undefined)",
    "Omega_min": "smallest of the Omega_i = a_i^2/(a_{i-1} a_{i+1})",
    "paper_W_necessary": "all a_k > 0 and every W_i > 1 (the paper's 'sufficient' conditions: only necessary)",
    "paper_W_margin": "all a_k > 0 and every W_i > 3 (the paper's margin, a heuristic)",
    "hutchinson_kurtz": "all a_k > 0 and every Omega_i > 4 (sufficient for aperiodicity)",
    "decay_rate": "slowest decay rate, -max Re(lambda) (1/s)",
    "damping_ratio_min": "smallest damping ratio of an oscillatory root (NaN when there is none)",
    "criterion_ratio": "b / (2 sqrt(c m)) of the reduction at [impedance] omega (NaN where c <= 0); > 1: (11) holds",
    "criterion_11": "criterion (11) holds: b > 2 sqrt(c m)",
    "peak_transmissibility": "largest |X/X0| of the impedance output under base motion on the analysis band",
    "peak_omega": "where it occurs (rad/s)",
    "peak_relative_displacement": "largest |x_o - x0| of the impedance output (the isolated mass) under the transient "
                                  "variant ([sweep] variant), over [0, t_end] (m)",
    "peak_acceleration": "largest |x_o''| of the impedance output under the transient variant (m/s^2)",
    "rms_acceleration": "RMS of x_o'' of the impedance output under the random variant (m/s^2)",
}
#: the metrics of a load case (``[sweep] variant`` or ``--variant``), with the kind of variant each needs
LOAD_CASE_METRICS = {"peak_relative_displacement": "transient", "peak_acceleration": "transient",
                     "rms_acceleration": "random"}
#: the metric columns every dataset has: the report's verdict shares, region map and histograms need them
REPORT_COLUMNS = ("stable", "paper_W_margin", "aperiodic", "criterion_11", "criterion_ratio", "W_min",
                  "peak_transmissibility")
#: the yes/no metrics (a constraint by name) and the numeric ones (a goal, or a constraint with a bound)
VERDICT_COLUMNS = ("stable", "aperiodic", "paper_W_margin", "hutchinson_kurtz", "paper_W_necessary", "criterion_11")
NUMERIC_COLUMNS = ("W_min", "Omega_min", "decay_rate", "damping_ratio_min", "criterion_ratio",
                   "peak_transmissibility", "peak_omega", *LOAD_CASE_METRICS)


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
class SweepTable:
    """A checked ``[sweep]`` table: what it gives, None (or empty) where it is silent."""

    axes: tuple[Axis, ...] = ()
    method: str | None = None
    samples: int | None = None
    seed: int | None = None
    tolerances: tuple[Tolerance, ...] = ()
    n_omega: int = 64
    chunk: int = 100_000
    columns: tuple[str, ...] | None = None
    variant: str | None = None  # the load case of the load-case metrics (LOAD_CASE_METRICS)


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


def known_name(name: str, known, source: str, key: str) -> None:
    """``name`` must be one of the parameters ``known`` (else a one-line error with the nearest name)."""
    if name not in known:
        near = difflib.get_close_matches(name, sorted(known), n=1)
        hint = f" (did you mean '{near[0]}'?)" if near else f" (parameters: {', '.join(sorted(known))})"
        _fail(source, key, f"unknown parameter {name!r}{hint}")
    if name in METRICS or name == "design" or name.startswith("amp_"):  # its column would clash with a metric's
        _fail(source, key, f"{name!r} is also a column of the sweep's dataset (design, the metrics, amp_*): rename "
                           "that element or mass in the parameter file to vary it")


def _named(text, form: str, example: str, known, source: str, key: str) -> tuple[str, str]:
    """``NAME=REST`` split, the name a parameter that may vary (:func:`known_name`); one-line errors naming
    ``form`` and an ``example``."""
    if not isinstance(text, str):
        _fail(source, key, f'must be a "{form}" string, not {type(text).__name__}')
    name, sep, rest = text.partition("=")
    name = name.strip()
    if not sep or not name:
        _fail(source, key, f"{text!r}: write {form}, e.g. {example}")
    known_name(name, known, source, key)
    return name, rest


def axis(text: str, known, source: str = "--vary", key: str = "") -> Axis:
    """Parse ``NAME=LO:HI[:N][:log]``; ``known`` are the names that may vary (masses and element values)."""
    name, rng = _named(text, "NAME=LO:HI[:N][:log]", "b=1e3:1e5:40:log", known, source, key)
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


def tolerance(text: str, known, source: str = "--tolerance", key: str = "") -> Tolerance:
    """Parse ``NAME=PCT[:normal|uniform]``."""
    name, rest = _named(text, "NAME=PCT[:normal|uniform]", "c0=15", known, source, key)
    pct_text, _, dist = rest.partition(":")
    pct = _number(pct_text, source, key)
    if not 0 < pct < 100:
        _fail(source, key, f"{text!r}: PCT must be between 0 and 100")
    dist = dist.strip() or "normal"
    if dist not in DISTRIBUTIONS:
        _fail(source, key, f"{text!r}: the distribution must be normal or uniform, not {dist!r}")
    return Tolerance(name, pct, dist)


def columns(value, source: str, key: str) -> tuple[str, ...]:
    """The metric columns asked for: a list of names (or their comma-separated text), ``amplitudes`` for every
    amplitude column."""
    names = [x.strip() for x in value.split(",")] if isinstance(value, str) else value
    if not isinstance(names, list) or not all(isinstance(x, str) for x in names):
        _fail(source, key, 'must be a list of metric names, e.g. ["decay_rate", "amplitudes"]')
    allowed = [*METRICS, "amplitudes"]
    for n in names:
        if n and n not in allowed:
            near = difflib.get_close_matches(n, allowed, n=1)
            _fail(source, key, f"unknown column {n!r}" + (f" (did you mean '{near[0]}'?)" if near else
                                                         f" (allowed: {', '.join(allowed)})"))
    return tuple(dict.fromkeys(n for n in names if n))


def check_seed(seed, source: str, key: str) -> int:
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        _fail(source, key, f"must be a non-negative integer, got {seed!r}")
    return seed


def check_samples(samples, source: str, key: str) -> int:
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        _fail(source, key, f"must be a positive integer, got {samples!r}")
    return samples


def no_repeats(names: list[str], source: str, key: str, what: str) -> None:
    if len(set(names)) != len(names):
        _fail(source, key, f"a parameter is {what} twice ({', '.join(names)})")


def parse_table(table: dict, known, *, source: str, complete: bool = True) -> SweepTable:
    """The ``[sweep]`` table ``table`` checked against the parameters ``known``; ``complete``: it must say
    what to sweep by itself (a file's table; the command line may add to it)."""
    if not isinstance(table, dict):
        _fail(source, "sweep", f"must be a table, not {type(table).__name__}")
    for k in table:
        if k not in TABLE_KEYS:
            near = difflib.get_close_matches(str(k), TABLE_KEYS, n=1)
            _fail(source, f"sweep.{k}", "unknown key" + (f" (did you mean '{near[0]}'?)" if near else
                                                         f" (allowed: {', '.join(TABLE_KEYS)})"))
    items = table.get("vary", [])
    if not isinstance(items, list):
        _fail(source, "sweep.vary", 'must be a list of "NAME=LO:HI[:N][:log]" strings')
    axes = tuple(axis(v, known, source, f"sweep.vary[{k}]") for k, v in enumerate(items))
    no_repeats([a.name for a in axes], source, "sweep.vary", "varied")
    method = table.get("method")
    if method is not None and method not in METHODS:
        _fail(source, "sweep.method", f"unknown method {method!r} (allowed: {', '.join(METHODS)})")
    samples = table.get("samples")
    if samples is not None:
        check_samples(samples, source, "sweep.samples")
    seed = table.get("seed")
    if seed is not None:
        check_seed(seed, source, "sweep.seed")
    items = table.get("tolerance", [])
    if not isinstance(items, list):
        _fail(source, "sweep.tolerance", 'must be a list of "NAME=PCT[:normal|uniform]" strings')
    tols = tuple(tolerance(t, known, source, f"sweep.tolerance[{k}]") for k, t in enumerate(items))
    no_repeats([t.name for t in tols], source, "sweep.tolerance", "given a tolerance")
    n_omega = table.get("n_omega", 64)
    if isinstance(n_omega, bool) or not isinstance(n_omega, int) or not 11 <= n_omega <= 5000:
        _fail(source, "sweep.n_omega", f"must be an integer between 11 and 5000, got {n_omega!r}")
    chunk = table.get("chunk", 100_000)
    if isinstance(chunk, bool) or not isinstance(chunk, int) or not 100 <= chunk <= 10_000_000:
        _fail(source, "sweep.chunk", f"must be an integer between 100 and 10000000, got {chunk!r}")
    cols = columns(table["columns"], source, "sweep.columns") if "columns" in table else None
    variant = table.get("variant")
    if variant is not None and (not isinstance(variant, str) or not variant.strip()):
        _fail(source, "sweep.variant", f"must be the name of a variant of the file (a string), got {variant!r}")
    if complete and not axes and not tols:
        _fail(source, "sweep.vary", "nothing to sweep: give vary = [\"NAME=LO:HI[:N][:log]\", ...] or "
                                    "tolerance = [\"NAME=PCT\", ...]")
    return SweepTable(axes, method, samples, seed, tols, n_omega, chunk, cols, variant)
