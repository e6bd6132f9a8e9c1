"""A whole ``derive sweep``: the run (resumed where it stopped), one streamed pass over its dataset for the
report, and with a goal the best designs, the refined one written as ``best.toml``. The report's files are
rendered from this by :func:`derive.outputs.sweep_report.write_sweep_report`."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ..core.model import Model, dumps, with_values
from ..errors import ModelError, writing
from ..guard import check_sweep_folder
from . import load_cases
from .compiled import check, compile_model
from .optimize import Goal, feasible, refine
from .report import digest
from .run import RunResult, grid_omega, run
from .spec import SweepSpec

__all__ = ["Outcome", "sweep", "best_design", "on_bounds", "BEST_FILE"]

BEST_FILE = "best.toml"


@dataclass(frozen=True)
class Outcome:
    """A finished sweep: the run, the digest of its dataset (:func:`.report.digest`), the best designs or None."""

    result: RunResult
    digest: dict
    best: dict | None


def sweep(model: Model, spec: SweepSpec, out: Path, *, workers: int | None = None, scheduler: str | None = None,
          progress: Callable[[int, int, float], None] | None = None, goal: Goal | None = None,
          force: bool = False) -> Outcome:
    """Run the sweep into ``out`` (resuming its finished chunks; ``force`` as in
    :func:`derive.guard.check_sweep_folder`), digest it and, with a ``goal``, find and write the best design."""
    out = Path(out)
    load_cases.check_goal(model, spec, goal)  # before anything is written
    result = run(model, spec, out, workers=workers, scheduler=scheduler, progress=progress, force=force)
    dig = digest(out, spec, goal)  # one streamed pass: memory stays bounded for any number of designs
    best = best_design(model, spec, goal, dig["top"], out) if goal is not None else None
    return Outcome(result, dig, best)


def best_design(model: Model, spec: SweepSpec, goal: Goal, top: list, out: Path) -> dict:
    """The best sampled design ``top[0]`` refined within the ranges, checked exactly, written as ``best.toml``."""
    names = [a.name for a in spec.axes]
    if not top:
        raise ModelError(f"no sampled design satisfies {goal.text}: widen the ranges or relax the constraints")
    cp = compile_model(model, grid_omega(model, spec.n_omega))
    refined = refine(cp, spec, goal, top[0]) if spec.axes else dict(top[0])
    vals = {n: refined[n] for n in names}
    metrics = load_cases.metrics_at(cp, spec, vals)
    params = {k: np.array([v]) for k, v in vals.items()}
    check(cp, params, metrics, [0])  # exact, or it raises
    cases = load_cases.run_columns(spec, model)
    if cases:
        load_cases.check(model, spec.variant, params, metrics, [0], cases)
        refined.update({n: float(metrics[n][0]) for n in cases if n not in refined})
    if not feasible(metrics, goal.constraints)[0]:  # the optimizer never returns an infeasible point
        raise ModelError("the refined design breaks a constraint (a bug: please report it)")
    text = dumps(with_values(model, vals, source="sweep"))
    params = model.source if Path(model.source).is_file() else None
    check_sweep_folder(out, params=params)  # still derive's: nothing appeared there meanwhile
    with writing(out, "the best design"):
        (out / BEST_FILE).write_text(f"# derive sweep: the best design, {goal.sense}imize {goal.metric} subject to "
                                     f"{goal.text}\n" + text, encoding="utf-8")
    return {"goal": goal, "top": top, "refined": refined, "names": names, "file": BEST_FILE,
            "on_bounds": on_bounds(spec, vals)}


def on_bounds(spec: SweepSpec, vals: dict[str, float], rel: float = 1e-6) -> list[dict]:
    """The range bounds a design sits on (within ``rel`` of the range): there the optimum may lie outside the
    ranges, and widening them may find a better design."""
    out = []
    for a in spec.axes:
        x, span = vals[a.name], a.hi - a.lo
        for end, bound in (("lower", a.lo), ("upper", a.hi)):
            if abs(x - bound) <= rel * max(span, abs(bound)):
                out.append({"name": a.name, "end": end, "bound": bound})
    return out
