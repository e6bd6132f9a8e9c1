"""``derive sweep``: the paper's parameter-selection criterion as a design map over many designs.

Stages: :mod:`.spec` (what varies, checked once), :mod:`.compiled` (the topology's closed forms as numpy,
the metrics of a chunk) with :mod:`.kernels` (roots and peaks, compiled loops), :mod:`.run` (designs in
chunks, in threads or on dask, streamed to Parquet), :mod:`.boundary` (the verdicts' boundaries from their
closed forms), :mod:`.report` (sweep.md / .tex / .pdf), :mod:`.optimize` (the best designs).
"""
from __future__ import annotations

from pathlib import Path

__all__ = ["sweep", "load_designs"]


def load_designs(out: Path) -> dict:
    """Every column of a sweep's Parquet dataset as numpy arrays, in design order."""
    import numpy as np
    import pyarrow.dataset as ds

    table = ds.dataset(str(Path(out) / "designs.parquet"), format="parquet").to_table()
    order = np.argsort(table.column("design").to_numpy())
    return {name: table.column(name).to_numpy()[order] for name in table.column_names}


def sweep(model, spec, out: Path, *, workers=None, scheduler=None, formats=("md", "tex", "pdf"), progress=None,
          goal=None, painter=None):
    """Run the sweep into ``out`` (resuming its finished chunks) and write its report; returns the result.
    With a ``goal`` (:class:`.optimize.Goal`) also the best designs, the refined one written as ``best.toml``."""
    from .report import digest, write_sweep_report
    from .run import run

    result = run(model, spec, Path(out), workers=workers, scheduler=scheduler, progress=progress)
    dig = digest(Path(out), spec, goal)  # one streamed pass: memory stays bounded for any number of designs
    best = _best(model, spec, goal, dig["top"], Path(out)) if goal is not None else None
    if formats:
        write_sweep_report(model, spec, dig, Path(out), result, formats, best=best, painter=painter)
    return result, best


def _best(model, spec, goal, top: list, out: Path) -> dict:
    import numpy as np

    from ..errors import ModelError
    from ..core.model import with_values
    from .compiled import check, compile_model
    from ..core.model import dumps
    from .optimize import feasible, refine
    from .run import grid_omega

    names = [a.name for a in spec.axes]
    if not top:
        raise ModelError(f"no sampled design satisfies {goal.text}: widen the ranges or relax the constraints")
    cp = compile_model(model, grid_omega(model, spec.n_omega))
    refined = refine(cp, spec, goal, top[0]) if spec.axes else dict(top[0])
    vals = {n: refined[n] for n in names}
    metrics = cp.evaluate({k: np.array([v]) for k, v in vals.items()})
    metrics["design"] = np.array([0])
    check(cp, {k: np.array([v]) for k, v in vals.items()}, metrics, [0])  # exact, or it raises
    if not feasible(metrics, goal.constraints)[0]:  # the optimizer never returns an infeasible point
        raise ModelError("the refined design breaks a constraint (a bug: please report it)")
    best_model = with_values(model, vals, source="sweep")
    text = dumps(best_model)
    (out / "best.toml").write_text(f"# derive sweep: the best design, {goal.sense}imize {goal.metric} subject to "
                                   f"{goal.text}\n" + text, encoding="utf-8")
    return {"goal": goal, "top": top, "refined": refined, "names": names, "file": "best.toml"}
