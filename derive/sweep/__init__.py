"""``derive sweep``: the paper's parameter-selection criterion as a design map over many designs.

Stages: :mod:`.spec` (what varies, checked once; the ``[sweep]`` table's rules in
:mod:`derive.core.sweep_schema`), :mod:`.compiled` (the topology's closed forms as numpy, the metrics of a chunk)
with :mod:`.kernels` (roots and peaks, compiled loops) and :mod:`.load_cases` (a transient or random
variant's metrics, per design), :mod:`.run` (designs in chunks, in threads or on dask,
streamed to Parquet), :mod:`.boundary` (the verdicts' boundaries from their closed forms), :mod:`.report` (what
the report shows, as data), :mod:`.optimize` (the best designs), :mod:`.pipeline` (a whole sweep). The files
``sweep.md`` / ``.tex`` / ``.pdf`` are rendered by :mod:`derive.outputs.sweep_report`.

The package itself loads nothing heavy: ``from derive.sweep import kernels`` costs numba alone.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["load_designs"]


def load_designs(out: Path) -> dict:
    """Every column of a sweep's Parquet dataset as numpy arrays, in design order."""
    import pyarrow.dataset as ds

    table = ds.dataset(str(Path(out) / "designs.parquet"), format="parquet").to_table()
    order = np.argsort(table.column("design").to_numpy())
    return {name: table.column(name).to_numpy()[order] for name in table.column_names}
