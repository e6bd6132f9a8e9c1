"""Best designs: ``--minimize METRIC`` (or ``--maximize``) ``--subject-to "CONSTRAINT,..."`` over a sweep.

Constraints come from a fixed vocabulary, parsed, never evaluated: a verdict column (``stable``, ``aperiodic``,
``paper_W_margin``, ``hutchinson_kurtz``, ``paper_W_necessary``, ``criterion_11``), or a numeric column, a
comparison and a number (``W_min>3``, ``peak_transmissibility<=1.5``). The best sampled designs are listed; the
best one is refined with scipy.optimize (bounded, in log coordinates on log axes) on the compiled metrics, checked
exactly with ``derive.analyze``, and written as a parameter file ``best.toml`` that ``derive report`` takes.

>>> parse_constraints("stable, W_min > 3,criterion_ratio>=1.2", "--subject-to")
[('stable', None, None), ('W_min', '>', 3.0), ('criterion_ratio', '>=', 1.2)]
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from ..core.sweep_schema import NUMERIC_COLUMNS, VERDICT_COLUMNS
from ..errors import ParameterError
from .load_cases import metrics_at, run_columns

__all__ = ["parse_constraints", "Goal", "feasible", "best_designs", "refine"]

_CMP = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(<=|>=|<|>)\s*([-+0-9.eE]+)\s*$")


def parse_constraints(text: str | None, source: str) -> list[tuple[str, str | None, float | None]]:
    out = []
    for part in (text or "").split(","):
        part = part.strip()
        if not part:
            continue
        if part in VERDICT_COLUMNS:
            out.append((part, None, None))
            continue
        m = _CMP.match(part)
        if not m or m.group(1) not in NUMERIC_COLUMNS:
            raise ParameterError(source, "", f"{part!r} is not a constraint: give a verdict "
                                             f"({', '.join(VERDICT_COLUMNS)}) or NAME<op>NUMBER with NAME one of "
                                             f"{', '.join(NUMERIC_COLUMNS)} and op one of < <= > >=")
        try:
            value = float(m.group(3))
        except ValueError:
            raise ParameterError(source, "", f"{part!r}: {m.group(3)!r} is not a number") from None
        out.append((m.group(1), m.group(2), value))
    return out


@dataclass(frozen=True)
class Goal:
    metric: str
    sense: str  # "min" or "max"
    constraints: tuple

    @property
    def text(self) -> str:
        """The constraints in words: ``stable, W_min > 3``, or ``none``."""
        return ", ".join(c[0] + (f" {c[1]} {c[2]:g}" if c[1] else "") for c in self.constraints) or "none"

    @staticmethod
    def parse(minimize: str | None, maximize: str | None, subject_to: str | None) -> "Goal | None":
        if minimize and maximize:
            raise ParameterError("--minimize", "", "give --minimize or --maximize, not both")
        name = minimize or maximize
        if name is None:
            if subject_to:
                raise ParameterError("--subject-to", "", "needs --minimize METRIC or --maximize METRIC")
            return None
        flag = "--minimize" if minimize else "--maximize"
        if name not in NUMERIC_COLUMNS:
            raise ParameterError(flag, "", f"unknown metric {name!r} (one of {', '.join(NUMERIC_COLUMNS)})")
        return Goal(name, "min" if minimize else "max", tuple(parse_constraints(subject_to, "--subject-to")))


def feasible(cols: dict, constraints) -> np.ndarray:
    ok = np.ones(len(cols["design"]), dtype=bool)
    for name, op, value in constraints:
        x = np.asarray(cols[name])
        if op is None:
            ok &= x.astype(bool)
        else:
            with np.errstate(invalid="ignore"):
                ok &= {"<": x < value, "<=": x <= value, ">": x > value, ">=": x >= value}[op] & np.isfinite(x)
    return ok


def best_designs(cols: dict, goal: Goal, names: list[str], k: int = 10) -> list[dict]:
    """The ``k`` best feasible sampled designs (parameter values and the metric)."""
    ok = feasible(cols, goal.constraints) & np.isfinite(np.asarray(cols[goal.metric], float))
    idx = np.nonzero(ok)[0]
    vals = np.asarray(cols[goal.metric], float)[idx]
    order = idx[np.argsort(vals if goal.sense == "min" else -vals, kind="stable")][:k]
    return [{"design": int(cols["design"][i]), goal.metric: float(cols[goal.metric][i]),
             **{n: float(cols[n][i]) for n in names}} for i in order]


def refine(cp, spec, goal: Goal, start: dict) -> dict:
    """scipy.optimize from the best sampled design, within the axes' bounds; constraints as an infinite
    penalty (a step outside them is refused). Returns the refined parameter values and the metric."""
    from scipy.optimize import minimize

    axes = spec.axes
    sign = 1.0 if goal.sense == "min" else -1.0

    def to_x(vals):
        return np.array([math.log(vals[a.name]) if a.log else vals[a.name] for a in axes])

    def to_vals(x):
        return {a.name: (math.exp(v) if a.log else v) for a, v in zip(axes, x)}

    needed = [goal.metric, *(c[0] for c in goal.constraints)]
    costly = any(n in run_columns(spec, cp.model) for n in needed)  # a matrix-exponential problem per step

    def f(x):
        cols = metrics_at(cp, spec, to_vals(x), needed)
        if not feasible(cols, goal.constraints)[0] or not np.isfinite(cols[goal.metric][0]):
            return 1e300
        return sign * float(cols[goal.metric][0])

    bounds = [((math.log(a.lo), math.log(a.hi)) if a.log else (a.lo, a.hi)) for a in axes]
    x0 = to_x(start)
    res = minimize(f, x0, method="Powell", bounds=bounds,
                   options={"xtol": 1e-6, "ftol": 1e-10, "maxfev": 300 if costly else 4000})
    x = res.x if res.fun <= f(x0) else x0
    return {**to_vals(x), goal.metric: sign * float(f(x))}
