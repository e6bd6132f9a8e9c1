"""Designs in chunks, evaluated in this process or on a dask cluster, streamed to a Parquet dataset.

Each chunk is a range of design indices; its designs follow from the index alone (the grid's mixed radix,
or a per-chunk seeded generator), so any worker can make them and a resumed run makes the same ones. Every
finished chunk is one part file written whole (temporary name, then renamed): Ctrl-C keeps the finished parts
and the same command resumes after them (the run's description is kept beside them and must match).
"""
from __future__ import annotations

import json
import os
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ..core.analysis import analyze, frequency_grid
from ..core.model import Model
from ..errors import OutputError, ParameterError, writing
from ..guard import FIGURE_SUFFIXES, FIGURES, SWEEP_FILES, SWEEP_MARKER, SWEEP_PARTS, check_sweep_folder
from .compiled import LOOPS_FROM, Compiled, check, compile_model
from .spec import SweepSpec

__all__ = ["designs", "run", "RunResult", "grid_omega"]

PARTS = SWEEP_PARTS


def grid_omega(model: Model, n: int) -> np.ndarray:
    """The transmissibility grid of every design: the design point's analysis band, ``n`` log points."""
    w = frequency_grid(analyze(model))
    return np.geomspace(w[0], w[-1], n)


def designs(spec: SweepSpec, model: Model, lo: int, hi: int) -> dict[str, np.ndarray]:
    """The varied parameters of designs ``lo`` .. ``hi - 1``."""
    idx = np.arange(lo, hi, dtype=np.int64)
    out: dict[str, np.ndarray] = {}
    if spec.axes and spec.method == "grid":
        dims = [a.n for a in spec.axes]
        pos = np.unravel_index(idx, dims)
        for a, p in zip(spec.axes, pos):
            out[a.name] = a.points()[p]
    elif spec.axes:
        rng = np.random.default_rng([spec.seed, lo])
        u = rng.random((hi - lo, len(spec.axes)))
        if spec.method == "lhs":  # one stratum per design and axis, strata shuffled by a seeded permutation
            total = spec.size
            for k in range(len(spec.axes)):
                perm = np.random.default_rng([spec.seed, 10_000 + k]).permutation(total)[lo:hi]
                u[:, k] = (perm + u[:, k]) / total
        for k, a in enumerate(spec.axes):
            out[a.name] = a.from_unit(u[:, k])
    if spec.tolerances:
        base = model.values()
        rng = np.random.default_rng([spec.seed, 7, lo])
        for t in spec.tolerances:
            x0 = out.get(t.name, np.full(hi - lo, float(base[t.name])))
            z = rng.standard_normal(hi - lo) if t.dist == "normal" else rng.uniform(-1.0, 1.0, hi - lo)
            out[t.name] = np.maximum(x0 * (1.0 + t.pct / 100.0 * z), 0.0)
    return out


def _chunk(cp: Compiled, spec: SweepSpec, lo: int, hi: int) -> dict[str, np.ndarray]:
    params = designs(spec, cp.model, lo, hi)
    metrics = cp.evaluate(params, loops=spec.size >= LOOPS_FROM,  # one way for every chunk of a run
                          amplitudes=spec.columns is None or "amplitudes" in spec.columns)
    metrics = {k: v for k, v in metrics.items() if spec.keeps(k)}
    return {"design": np.arange(lo, hi, dtype=np.int64), **params, **metrics}


def _table(cols: dict[str, np.ndarray]):
    import pyarrow as pa

    return pa.table({k: pa.array(v) for k, v in cols.items()})


@dataclass(frozen=True)
class RunResult:
    out: Path
    designs: int
    chunks: int
    resumed: int
    seconds: float
    checked: int


def _describe(spec: SweepSpec, model: Model) -> dict:
    d = asdict(spec)
    d["model"] = model.as_dict()
    return json.loads(json.dumps(d, default=str))


def prepare(model: Model, spec: SweepSpec, out: Path, *, force: bool = False) -> None:
    """Make ``out`` the folder of this sweep, by :func:`derive.guard.check_sweep_folder`'s rules: a new or empty
    folder gets the run's description (``sweep.json``, the marker) before anything else; a marked one must
    describe this very run (then it resumes); with ``force``, a folder of derive sweep's files that lost its
    marker has them removed first (parts of an unknown run are never resumed)."""
    out = Path(out)
    params = model.source if Path(model.source).is_file() else None
    marked = check_sweep_folder(out, force=force, params=params)
    manifest = out / SWEEP_MARKER
    desc = _describe(spec, model)
    with writing(out, "the sweep"):
        if marked:
            if json.loads(manifest.read_text(encoding="utf-8")) != desc:
                raise OutputError(f"{out}: holds another sweep (its sweep.json differs): give another --out, or "
                                  "remove it to start again")
            return
        out.mkdir(parents=True, exist_ok=True)
        _clear(out)  # empty, or (force) derive sweep's own files only: checked above
        tmp = out / f".{SWEEP_MARKER}.tmp"
        tmp.write_text(json.dumps(desc, indent=2) + "\n", encoding="utf-8")
        os.replace(tmp, manifest)


def _clear(out: Path) -> None:
    """Remove the files of an unmarked sweep folder (derive sweep's names only, no links: checked)."""
    for name in SWEEP_FILES:
        p = out / name
        if p.is_file() and not p.is_symlink():
            p.unlink()
    for sub, keep in ((SWEEP_PARTS, lambda f: f.name.startswith("part-")),
                      (FIGURES, lambda f: f.suffix in FIGURE_SUFFIXES)):
        d = out / sub
        if d.is_dir() and not d.is_symlink():
            for f in d.iterdir():
                if f.is_file() and not f.is_symlink() and keep(f):
                    f.unlink()


def run(model: Model, spec: SweepSpec, out: Path, *, workers: int | None = None, scheduler: str | None = None,
        progress: Callable[[int, int, float], None] | None = None, checks: int = 3,
        threads: int | None = None, force: bool = False) -> RunResult:
    """Evaluate every design of ``spec`` into ``out/designs.parquet`` (a folder of part files): on a dask
    cluster with ``workers`` or ``scheduler``, else in this process by ``threads`` threads (default: one per
    core, at most 4; the compiled loops and numpy release the interpreter lock). ``out`` is checked and
    marked by :func:`prepare` (``force`` as there)."""
    import pyarrow.parquet as pq

    t0 = time.perf_counter()
    prepare(model, spec, out, force=force)
    omega = grid_omega(model, spec.n_omega)
    cp = compile_model(model, omega)
    total = spec.size
    chunk = min(spec.chunk, max(1000, total))
    bounds = [(lo, min(lo + chunk, total)) for lo in range(0, total, chunk)]
    folder = Path(out) / PARTS
    with writing(out, "the sweep"):
        folder.mkdir(exist_ok=True)
    for stale in folder.glob("part-*.parquet.tmp"):  # a part being written when a run was stopped
        stale.unlink()
    names = [folder / f"part-{k:06d}.parquet" for k in range(len(bounds))]
    todo = [k for k, p in enumerate(names) if not p.exists()]
    resumed = len(bounds) - len(todo)
    done = total - sum(bounds[k][1] - bounds[k][0] for k in todo)

    def finished(k: int, cols: dict | None) -> None:
        nonlocal done
        if cols is not None:  # None: a local worker wrote the part itself
            _write(pq, _table(cols), names[k])
        done += bounds[k][1] - bounds[k][0]
        if progress:
            progress(done, total, time.perf_counter() - t0)

    # the exact check: a few random designs of the first chunk to do, against derive.analyze (loudly)
    checked = 0
    if todo and checks:
        k = todo.pop(0)
        lo, hi = bounds[k]
        cols = _chunk(cp, spec, lo, hi)
        varied = designs(spec, model, lo, lo + 1)
        picks = np.random.default_rng([spec.seed, 99]).choice(hi - lo, size=min(checks, hi - lo), replace=False)
        checked = check(cp, {a: cols[a] for a in varied}, cols, picks)
        finished(k, cols)
    if scheduler or workers:
        _on_dask(cp, spec, bounds, todo, finished, workers=workers, scheduler=scheduler, names=names)
    else:
        _in_threads(cp, spec, bounds, todo, finished, names, threads or _cores())
    return RunResult(Path(out), total, len(bounds), resumed, time.perf_counter() - t0, checked)


def _cores() -> int:
    try:
        return max(1, min(4, len(os.sched_getaffinity(0))))
    except AttributeError:  # not on Linux
        return max(1, min(4, os.cpu_count() or 1))


def _in_threads(cp: Compiled, spec: SweepSpec, bounds, todo, finished, names, threads: int) -> None:
    """The chunks ``todo`` in this process; with several threads each writes its own part. A stop (Ctrl-C,
    SIGTERM) lets the running chunks finish their parts and starts no other."""
    if threads <= 1 or len(todo) <= 1:
        for k in todo:
            finished(k, _chunk(cp, spec, *bounds[k]))
        return
    import pyarrow.parquet as pq

    def job(k: int) -> int:
        _write(pq, _table(_chunk(cp, spec, *bounds[k])), names[k])
        return k

    ex = ThreadPoolExecutor(threads, thread_name_prefix="derive-sweep")
    try:
        queue, running = list(reversed(todo)), set()
        while queue or running:
            while queue and len(running) < threads:  # no more chunks in memory than threads
                running.add(ex.submit(job, queue.pop()))
            done, running = wait(running, return_when=FIRST_COMPLETED)
            for fut in done:
                finished(fut.result(), None)
    finally:
        ex.shutdown(wait=True, cancel_futures=True)


def _write(pq, table, path: Path) -> None:
    tmp = path.with_name(path.name + ".tmp")
    # no dictionary pages: nearly every value of a metric is distinct, and trying costs 3x the write time
    pq.write_table(table, tmp, use_dictionary=False)
    os.replace(tmp, path)  # a part is whole or absent


def _on_dask(cp: Compiled, spec: SweepSpec, bounds, todo, finished, *, workers, scheduler, names) -> None:
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    try:
        if scheduler:
            try:
                client = Client(scheduler, timeout="5s")
            except (OSError, TimeoutError) as exc:
                raise ParameterError("--scheduler", "", f"{scheduler}: no dask scheduler answers there ({exc})") from None
        else:
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
            client = Client(cluster)
        try:
            model, omega = cp.model, cp.omega
            # a local cluster shares this file system: its workers write their parts themselves (the client
            # converting every table would be a third process on two cores); a remote one sends them back
            local = cluster is not None
            futures = {client.submit(_remote_chunk, model, spec, omega, *bounds[k],
                                     str(names[k]) if local else None, pure=False): k for k in todo}
            for fut in as_completed(futures):
                finished(futures[fut], fut.result())
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()


def _remote_chunk(model: Model, spec: SweepSpec, omega: np.ndarray, lo: int, hi: int, path: str | None = None
                  ) -> dict | None:
    """A chunk on a dask worker: the topology is compiled once per worker process (compile_model keeps the
    last one); with ``path`` the worker writes the part (whole, then renamed) and returns None."""
    cp = compile_model(model, omega)
    cols = _chunk(cp, spec, lo, hi)
    if path is None:
        return cols
    import pyarrow.parquet as pq

    _write(pq, _table(cols), Path(path))
    return None
