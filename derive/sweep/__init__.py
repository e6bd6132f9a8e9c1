"""``derive sweep``: the paper's parameter-selection criterion as a design map over many designs.

Stages: :mod:`.spec` (what varies, checked once), :mod:`.compiled` (the topology's closed forms as numpy,
the metrics of a chunk), :mod:`.run` (designs in chunks, in-process or on dask, streamed to Parquet),
:mod:`.report` (sweep.md / .tex / .pdf).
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


def sweep(model, spec, out: Path, *, workers=None, scheduler=None, formats=("md", "tex", "pdf"), progress=None):
    """Run the sweep into ``out`` (resuming its finished chunks) and write its report; returns the result."""
    from .report import write_sweep_report
    from .run import run

    result = run(model, spec, Path(out), workers=workers, scheduler=scheduler, progress=progress)
    if formats:
        write_sweep_report(model, spec, load_designs(out), Path(out), result, formats)
    return result
