"""``fit(model, data, free)``: the network's values that reproduce a measured K*, as plain data.

The data are checked against the model first (one line each, exit 2): every ``--free`` name is a parameter of
the file (a suggestion otherwise), positive (the fit works in ln p), not the output mass (its inertia is not
in K*), and there are at least as many points as free values. A parameter file used for a fit must say which
mass the rig measured at (``[impedance] output``): derive's default, the last mass, is no guess to fit to.
"""
from __future__ import annotations

import difflib
import json
import math
import time
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..core.model import UNITS, Model, dumps, with_values
from ..errors import ModelError, ParameterError
from .data import DataError, Measurement
from .solve import (CORRELATION_LIMIT, INADEQUATE_RATIO, REL_STDERR_LIMIT, RESIDUAL_FLOOR, BOUND_DECADES,
                    compiled, data_scatter, solve)

__all__ = ["Parameter", "FitResult", "fit", "check_free", "to_json", "fitted_toml", "SCHEMA", "KELVIN_VOIGT", "FitCurves", "curves"]

SCHEMA = "derive.fit/1"
#: a Kelvin-Voigt mount (a spring and a damper under one mass) for examples: K* = k + i omega b
KELVIN_VOIGT = """title = "Kelvin-Voigt mount"
[masses]
top = 1.0
[[elements]]
name = "k"
kind = "spring"
between = ["base", "top"]
value = 1.0e5
[[elements]]
name = "b"
kind = "damper"
between = ["base", "top"]
value = 50.0
[impedance]
output = "top"
"""


@dataclass(frozen=True)
class Parameter:
    """One fitted value: ``stderr`` from the Jacobian (delta method, ``value * sigma_ln``), ``ci95`` the 95 %
    interval ``exp(ln value +- t sigma_ln)`` (None for an end beyond the double range)."""

    name: str
    unit: str
    start: float
    value: float
    stderr: float
    ci95: tuple[float | None, float | None]
    at_bound: bool

    @property
    def relative_stderr(self) -> float:
        return self.stderr / self.value


@dataclass(frozen=True)
class FitResult:
    """A fit: the fitted model (every other value as in the file), its parameters with their uncertainties,
    the fitted K* at the data's points, the residual, the data's own scatter, the warnings; with an
    ``amplitude`` column the same per amplitude in ``by_amplitude`` (the top level fits all points at once)."""

    model: Model
    start: Model
    data: Measurement
    parameters: tuple[Parameter, ...]
    correlation: np.ndarray
    k_fit: np.ndarray
    residual: np.ndarray  # (K_fit - K_meas) / |K_meas| at each point, unweighted
    rms_residual: float  # sqrt(mean |residual|^2): the typical relative misfit of K*
    scatter: float | None  # the data's own scatter, relative, per component (None below 3 frequencies)
    misfit_ratio: float | None  # the residual per component over that scatter
    warnings: tuple[str, ...]
    starts: int
    agreeing: int
    seconds: float
    by_amplitude: tuple[tuple[float, "FitResult"], ...] = ()

    @property
    def free(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)


def _unit(model: Model, name: str) -> str:
    kinds = {e.name: e.kind for e in model.elements}
    return UNITS[kinds[name]] if name in kinds else "kg"


def _declared_output(model: Model) -> None:
    """The file names the measured mass: ``[impedance] output`` (derive otherwise takes the last mass)."""
    p = Path(model.source)
    if not p.is_file():
        return  # a model made in Python: its output is what the caller built
    try:
        table = tomllib.loads(p.read_text(encoding="utf-8")).get("impedance")
    except (OSError, ValueError):
        return  # it was read once already; a file changed meanwhile is load()'s business
    if not (isinstance(table, dict) and "output" in table):
        raise ParameterError(model.source, "impedance.output", "missing: derive fit needs the mass whose K* was "
                             f"measured (the mount's top on the rig), e.g. [impedance] output = "
                             f"\"{model.mass_names[-1]}\"")


def check_free(model: Model, free) -> tuple[str, ...]:
    """The ``--free`` names, checked against the model (ParameterError, exit 2)."""
    names = tuple(n.strip() for n in (free.split(",") if isinstance(free, str) else free))
    known = list(model.values())
    if not names or any(not n for n in names):
        raise ParameterError("--free", "", "give one or more parameter names, comma-separated (e.g. k_r,b_r)")
    for n in names:
        if n not in known:
            near = difflib.get_close_matches(n, known, n=1)
            hint = f"did you mean '{near[0]}'?" if near else f"known: {', '.join(known)}"
            raise ParameterError("--free", n, f"unknown parameter ({hint})")
        if names.count(n) > 1:
            raise ParameterError("--free", n, "given twice")
        if n == model.impedance.output:
            raise ParameterError("--free", n, "is the [impedance] output mass, whose own inertia is not part of K* "
                                              "(the data cannot determine it)")
        if not model.values()[n] > 0:
            raise ParameterError("--free", n, f"its value in {Path(model.source).name} is 0: the fit works in "
                                              "ln(value) from the file's values; give a positive start")
    return names


def fit(model: Model, data: Measurement, free, *, n_starts: int = 8, seed: int = 0) -> FitResult:
    """Fit the ``free`` values of ``model`` to ``data`` (see :mod:`derive.fit.solve` for the method).

    Parameters
    ----------
    model : Model
        The network; its values are the start, every value not in ``free`` stays as it is.
    data : Measurement
        The measured K* (:func:`derive.fit.data.read_csv`); with amplitudes, each is also fitted on its own.
    free : str or sequence of str
        The names to fit (``"k_r,b_r"`` or ``("k_r", "b_r")``): elements and masses, not the output mass.
    n_starts, seed
        The Latin-hypercube starts besides the file's values, and their seed (the same fit on every run).

    Returns
    -------
    FitResult

    Raises
    ------
    ParameterError
        A bad ``free`` name, a zero start, fewer points than free values, no ``[impedance] output`` (exit 2).
    ModelError
        K* is not finite at the data's frequencies from any start (exit 3).

    >>> from derive.core.model import loads
    >>> kv = loads(KELVIN_VOIGT, source="kv")
    >>> w = np.geomspace(2 * np.pi, 100 * np.pi, 45)
    >>> k = 3e5 + 1j * w * 200.0    # measured: k = 3e5 N/m, b = 200 N s/m
    >>> r = fit(kv, Measurement("rig.csv", w, k, np.ones(45), None, np.arange(2, 47), ()), "k,b")
    >>> [(p.name, round(p.value)) for p in r.parameters], r.warnings
    ([('k', 300000), ('b', 200)], ())
    """
    names = check_free(model, free)
    _declared_output(model)
    t0 = time.perf_counter()
    if data.amplitude is None:
        return _fit_one(model, data, names, n_starts, seed, t0)
    groups = []
    for amp in np.unique(data.amplitude):
        sub = data.subset(data.amplitude == amp)
        if sub.n_points < len(names):
            raise DataError(data.source, "amplitude", f"{amp:g} m has {sub.n_points} points, fewer than the "
                                                      f"{len(names)} free parameters")
        groups.append((float(amp), _fit_one(model, sub, names, n_starts, seed, time.perf_counter())))
    whole = _fit_one(model, data, names, n_starts, seed, t0)
    return replace(whole, by_amplitude=tuple(groups))


def _fit_one(model: Model, data: Measurement, names: tuple[str, ...], n_starts: int, seed: int,
             t0: float) -> FitResult:
    if data.n_points < len(names):
        raise DataError(data.source, "", f"{data.n_points} points, fewer than the {len(names)} free parameters "
                                         f"({', '.join(names)})")
    sm = compiled(model, names)
    start = sm.values(model)
    try:
        sol = solve(sm, data, start, n_starts=n_starts, seed=seed)
    except ArithmeticError:
        raise ModelError(f"{model.source}: K* is not finite at the data's frequencies from any start (a resonance "
                         "of the network with the output held fixed on a data point)") from None
    fitted = with_values(model, {n: float(sol.values[sm.names.index(n)]) for n in names}, source="the fit")
    sig_ln = np.sqrt(np.maximum(np.diag(sol.log_cov), 0.0))
    params = []
    for i, n in enumerate(names):
        v = float(sol.values[sm.names.index(n)])
        half = sol.t95 * sig_ln[i]
        ci = tuple(_finite(v * math.exp(s * half)) if s * half < 700 else None for s in (-1, 1))
        params.append(Parameter(n, _unit(model, n), float(start[sm.names.index(n)]), v, float(v * sig_ln[i]),
                                ci, sol.at_bound[i]))
    d = np.sqrt(np.diag(sol.log_cov))
    with np.errstate(all="ignore"):
        corr = sol.log_cov / np.outer(d, d)
    corr = np.clip(np.nan_to_num(corr), -1.0, 1.0)
    np.fill_diagonal(corr, 1.0)
    rms = float(np.sqrt(np.mean(np.abs(sol.residual) ** 2)))
    scatter = _scatter(data)
    per_component = rms / math.sqrt(2)
    ratio = per_component / scatter if scatter else None
    warns = _warnings(params, corr, per_component, scatter, ratio)
    return FitResult(fitted, model, data, tuple(params), corr, sol.k_fit, sol.residual, rms, scatter, ratio,
                     tuple(warns), sol.starts, sol.agreeing, time.perf_counter() - t0)


@dataclass(frozen=True)
class FitCurves:
    """The fitted and the starting K* on a fine log grid over the data's band (what the report draws)."""

    f_hz: np.ndarray
    fitted: np.ndarray
    start: np.ndarray


def curves(r: FitResult, n: int = 400) -> FitCurves:
    """K* of the fitted model and of the file's values over the data's band, ``n`` log-spaced points."""
    lo, hi = float(r.data.omega.min()), float(r.data.omega.max())
    w = np.geomspace(lo, hi, n) if hi > lo else np.array([lo])
    sm = compiled(r.start, r.free)
    with np.errstate(all="ignore"):
        return FitCurves(w / (2 * np.pi), sm(w, sm.values(r.model)), sm(w, sm.values(r.start)))


def _scatter(data: Measurement) -> float | None:
    """The data's own scatter; with amplitudes, within each amplitude (between them is the amplitude's effect)."""
    if data.amplitude is None:
        return data_scatter(data.omega, data.k)
    each = [data_scatter(data.omega[data.amplitude == a], data.k[data.amplitude == a])
            for a in np.unique(data.amplitude)]
    each = [s for s in each if s is not None]
    return float(np.sqrt(np.mean(np.square(each)))) if each else None


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def _warnings(params, corr, per_component: float, scatter, ratio) -> list[str]:
    out = []
    for p in params:
        if p.relative_stderr > REL_STDERR_LIMIT:
            out.append(f"{p.name} is poorly identified: its standard error is {_pct(p.relative_stderr)} of its "
                       f"value (above {_pct(REL_STDERR_LIMIT)})")
        if p.at_bound:
            side = "above" if p.value > p.start else "below"
            out.append(f"{p.name} ended at the fit's bound, {10 ** BOUND_DECADES:g} times {side} its start "
                       f"({p.start:.4g} {p.unit}): the data push it out of any plausible range; check its start "
                       "and the model")
    for i in range(len(params)):
        for j in range(i + 1, len(params)):
            if abs(corr[i, j]) > CORRELATION_LIMIT:
                out.append(f"{params[i].name} and {params[j].name} are correlated ({corr[i, j]:+.3f}): the data "
                           "determine a combination of the two, not each; fix one of them")
    if ratio is not None and ratio > INADEQUATE_RATIO and per_component > RESIDUAL_FLOOR:
        out.append(f"the model does not reproduce the data: its residual ({_pct(per_component)} per component) is "
                   f"{ratio:.1f} times the data's own scatter ({_pct(scatter)}); the data have a feature the "
                   "network lacks (e.g. a decoupler's notch): its standard errors understate the uncertainty")
    return out


def _pct(x: float) -> str:
    return f"{100 * x:.3g} %"


def _parameters_json(r: FitResult) -> dict:
    return {p.name: {"value": p.value, "stderr": p.stderr, "ci95": list(p.ci95), "unit": p.unit, "start": p.start,
                     "at_bound": p.at_bound} for p in r.parameters}


def _summary_json(r: FitResult) -> dict:
    names = r.free
    return {"parameters": _parameters_json(r), "rms_residual": r.rms_residual, "n_points": r.data.n_points,
            "correlation": {a: {b: float(r.correlation[i, j]) for j, b in enumerate(names)}
                            for i, a in enumerate(names)},
            "warnings": list(r.warnings), "data_scatter": r.scatter, "misfit_ratio": r.misfit_ratio,
            "starts": r.starts, "starts_at_best": r.agreeing}


def to_json(r: FitResult, *, params: str, data: str) -> str:
    """``fit.json``: the issue's keys (``parameters``, ``rms_residual``, ``n_points``, ``correlation``,
    ``warnings``), the data's scatter, the starts; with amplitudes, ``amplitudes`` per amplitude (m)."""
    doc = {"schema": SCHEMA, "params": params, "data": data, **_summary_json(r)}
    if r.by_amplitude:
        doc["amplitudes"] = [{"amplitude": a, **_summary_json(g)} for a, g in r.by_amplitude]
    return json.dumps(doc, indent=2, allow_nan=False) + "\n"


def fitted_toml(r: FitResult, *, params: str, data: str, command: str) -> str:
    """``fitted.toml``: the fitted model as a parameter file (:func:`derive.core.model.dumps`, so that every
    derive command reads it), after comment lines saying where its values came from."""
    head = [f"# Fitted by `{command}`", f"# to the measured K* in {data} ({r.data.n_points} points, relative residual "
            f"{_pct(r.rms_residual)} rms), starting from {params}.", "# Fitted values (95 % intervals):"]
    for p in r.parameters:
        lo, hi = (f"{x:.4g}" if x is not None else "?" for x in p.ci95)
        head.append(f"#   {p.name} = {p.value:.6g} {p.unit}  [{lo}, {hi}]")
    head += [f"# warning: {w}" for w in r.warnings]
    # a TOML comment may hold no control character but the tab: a path's newline cannot end the comment
    return "\n".join("".join(c if c >= " " and c != "\x7f" else "?" for c in line) for line in head) + "\n" \
        + dumps(r.model)
