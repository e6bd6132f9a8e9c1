"""Designs in chunks, evaluated in this process or on a dask cluster, streamed to a Parquet dataset.

Each chunk is a range of design indices; its designs follow from the index alone (the grid's mixed radix,
or a per-chunk seeded generator), so any worker can make them and a resumed run makes the same ones. Every
finished chunk is one part file written whole (temporary name, then renamed): Ctrl-C keeps the finished parts
and the same command resumes after them (the run's description is kept beside them and must match).
"""
from __future__ import annotations

import contextlib
import hashlib
import itertools
import json
import logging
import os
import re
import threading
import time
from concurrent.futures import FIRST_COMPLETED, CancelledError, ThreadPoolExecutor, wait
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ..core.analysis import analyze, frequency_grid
from ..core.model import MAX_MAGNITUDE, MIN_MAGNITUDE, Model
from ..core.model import UNITS as ELEMENT_UNITS
from ..errors import OutputError, ParameterError, writing
from ..guard import FIGURE_SUFFIXES, FIGURES, SWEEP_FILES, SWEEP_MARKER, SWEEP_PARTS, check_sweep_folder
from ..stopping import checkpoint, children_ignore_stops, deferred
from . import load_cases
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
    return _designs(spec, model, lo, hi)[0]


def _designs(spec: SweepSpec, model: Model, lo: int, hi: int) -> tuple[dict[str, np.ndarray], int]:
    """:func:`designs`, and how many tolerance draws were redrawn (:func:`_scatter`)."""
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
                u[:, k] = (permuted(idx, total, (spec.seed, k)) + u[:, k]) / total
        for k, a in enumerate(spec.axes):
            out[a.name] = a.from_unit(u[:, k])
    if not spec.tolerances:
        return out, 0
    scattered, again = _scatter(spec, model, lo, hi, out)
    out.update(scattered)
    return out, again



def _mix(x: np.ndarray) -> np.ndarray:
    """splitmix64's finaliser: a bijective scramble of 64-bit words (wrapping arithmetic)."""
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


def permuted(idx: np.ndarray, n: int, key: tuple[int, int]) -> np.ndarray:
    """A seeded permutation of 0 .. n-1 evaluated at ``idx`` alone: a 4-round Feistel network on the smallest
    even power of two >= n, walked along its cycle until the value falls below n. O(1) per index, so a chunk
    costs its own size (a whole permutation per chunk made LHS quadratic: 1e7 designs took 99 s).

    >>> sorted(permuted(np.arange(10), 10, (0, 0))) == list(range(10))
    True
    """
    half = max(1, (int(n - 1).bit_length() + 1) // 2)
    mask = np.uint64((1 << half) - 1)
    keys = [_mix(np.array([(key[0] * 1_000_003 + key[1]) * 4 + r + 1], dtype=np.uint64))[0] for r in range(4)]
    with np.errstate(over="ignore"):
        def once(x: np.ndarray) -> np.ndarray:
            left, right = x >> np.uint64(half), x & mask
            for kr in keys:
                left, right = right, left ^ (_mix(right ^ kr) & mask)
            return (left << np.uint64(half)) | right

        x = once(np.asarray(idx, dtype=np.uint64))
        out = x >= np.uint64(n)
        while np.any(out):  # cycle-walking: the domain is < 4 n, so a few rounds on average
            x[out] = once(x[out])
            out = x >= np.uint64(n)
    return x.astype(np.int64)


def _scatter(spec: SweepSpec, model: Model, lo: int, hi: int, at: dict[str, np.ndarray]
             ) -> tuple[dict[str, np.ndarray], int]:
    """The toleranced values of designs ``lo`` .. ``hi - 1`` around ``at`` (or the file's values), and how
    many draws were redrawn: the distribution is truncated to the parameter rules (a value in [1e-15, 1e15]),
    each draw outside them drawn again (``--tolerance m1=99`` clamped 16 % of the masses to exactly 0)."""
    base = model.values()
    rng = np.random.default_rng([spec.seed, 7, lo])
    out, redrawn = {}, 0
    for t in spec.tolerances:
        x0 = at.get(t.name, np.full(hi - lo, float(base[t.name])))

        def draw(k: int) -> np.ndarray:
            return rng.standard_normal(k) if t.dist == "normal" else rng.uniform(-1.0, 1.0, k)

        x = x0 * (1.0 + t.pct / 100.0 * draw(hi - lo))
        for _ in range(200):  # P(outside) < 0.17 per round for PCT < 100: 200 rounds leave none
            bad = np.nonzero(~((x >= MIN_MAGNITUDE) & (x <= MAX_MAGNITUDE)))[0]
            if not bad.size:
                break
            redrawn += int(bad.size)
            x[bad] = x0[bad] * (1.0 + t.pct / 100.0 * draw(bad.size))
        out[t.name] = x
    return out, redrawn


def check_rules(spec: SweepSpec, model: Model, source: str = "--vary") -> None:
    """Every value a sweep samples obeys the parameter rules (a mass > 0, an element >= 0, a magnitude 0 or in
    [1e-15, 1e15]): the axes' ranges are checked here (tolerances are truncated to them when drawn)."""
    masses = {n for n, _ in model.masses}
    for a in spec.axes:
        what = "a mass" if a.name in masses else "an element's value"
        if a.name in masses and not a.lo > 0:
            raise ParameterError(source, a.name, f"{what} must be > 0 (the parameter rules), the range starts at "
                                                   f"{a.lo:g}")
        if a.hi > MAX_MAGNITUDE:
            raise ParameterError(source, a.name, f"{what} must be at most 1e15 in magnitude (the parameter rules), "
                                                   f"the range ends at {a.hi:g}")
        if 0 < a.lo < MIN_MAGNITUDE:
            raise ParameterError(source, a.name, f"{what} must be 0 or at least 1e-15 in magnitude (the parameter "
                                                   f"rules), the range starts at {a.lo:g}")


def _chunk(cp: Compiled, spec: SweepSpec, lo: int, hi: int) -> tuple[dict[str, np.ndarray], int]:
    """The columns of designs ``lo`` .. ``hi - 1``, and how many tolerance draws were redrawn."""
    params, again = _designs(spec, cp.model, lo, hi)
    metrics = cp.evaluate(params, loops=spec.size >= LOOPS_FROM,  # one way for every chunk of a run
                          amplitudes=spec.columns is None or "amplitudes" in spec.columns)
    metrics = {k: v for k, v in metrics.items() if spec.keeps(k)}
    names = load_cases.run_columns(spec, cp.model)
    if names:  # a matrix-exponential problem per design (the stable ones)
        metrics.update(load_cases.evaluate(cp.model, spec.variant, params, metrics["stable"], names))
    return {"design": np.arange(lo, hi, dtype=np.int64), **params, **metrics}, again


#: the key of a part's schema metadata that binds it to its run: {"run": fingerprint, "lo": .., "hi": ..}
PART_KEY = b"derive.sweep"


#: the unit of every metric column (Parquet field metadata ``unit``; ``1``: a number or a verdict)
METRIC_UNITS = {"decay_rate": "1/s", "peak_omega": "rad/s", "peak_relative_displacement": "m",
                "peak_acceleration": "m/s^2", "rms_acceleration": "m/s^2"}


def column_units(model: Model) -> dict[str, str]:
    """The unit of the columns a sweep of ``model`` may write, other than the metrics' (:data:`METRIC_UNITS`,
    else ``1``) and the amplitudes' (``m``): the design index ``1``, a mass ``kg``, an element by its kind."""
    return {"design": "1", **{n: "kg" for n, _ in model.masses},
            **{e.name: ELEMENT_UNITS[e.kind].replace(" ", "*") for e in model.elements}}


def _unit(name: str, units: dict[str, str]) -> str:
    return units.get(name) or ("m" if name.startswith("amp_") else METRIC_UNITS.get(name, "1"))


def _table(chunk: tuple[dict[str, np.ndarray], int], run: str, lo: int, hi: int, units: dict[str, str]):
    """A chunk's columns as a table bound to its run and designs (and its count of redrawn values), each
    field with its ``unit``."""
    import pyarrow as pa

    cols, again = chunk
    arrays = [pa.array(v) for v in cols.values()]
    fields = [pa.field(k, a.type, metadata={"unit": _unit(k, units)}) for k, a in zip(cols, arrays)]
    table = pa.Table.from_arrays(arrays, schema=pa.schema(fields))
    bound = {"run": run, "lo": lo, "hi": hi, "redrawn": again}
    return table.replace_schema_metadata({PART_KEY: json.dumps(bound).encode()})


def fingerprint(desc: dict) -> str:
    """The run a description (``sweep.json``'s content) stands for: a hash of its canonical JSON (the model's
    values, topology and loads, and the spec). Every part carries it."""
    return hashlib.sha256(json.dumps(desc, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def part_binding(path: Path, *, whole: bool = False) -> dict | None:
    """A part's binding (its run, first and last design + 1, rows), or None when the file is no whole part of
    any run (truncated, garbage, written before parts were bound). With ``whole``, every data page is read
    too and checked against its CRC, and the ``design`` column must be the bound designs: a part whose footer
    is intact but whose data is damaged (one flipped byte was kept, silently wrong; a damaged page header
    exited 70 in the report) is None."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        meta = pq.read_metadata(path)
        bound = json.loads((meta.schema.to_arrow_schema().metadata or {})[PART_KEY])
        out = {"run": str(bound["run"]), "lo": int(bound["lo"]), "hi": int(bound["hi"]), "rows": meta.num_rows,
               "redrawn": int(bound.get("redrawn", 0))}
        if whole:
            table = pq.ParquetFile(path, page_checksum_verification=True).read()
            design = table.column("design").to_numpy()
            if table.num_rows != out["rows"] or not np.array_equal(design, np.arange(out["lo"], out["hi"])):
                return None
        return out
    except (OSError, KeyError, TypeError, ValueError, pa.ArrowException):
        return None


@dataclass(frozen=True)
class RunResult:
    out: Path
    designs: int
    chunks: int
    resumed: int
    seconds: float
    checked: int
    recomputed: int = 0  # parts found damaged or of another run, and made again
    removed: int = 0  # parts of the sweep's names past the run's last chunk (nothing to make again): removed


def _describe(spec: SweepSpec, model: Model) -> dict:
    d = asdict(spec)
    if d["variant"] is None:  # a run without load-case metrics: described as before they existed (it resumes)
        del d["variant"]
    d["model"] = model.as_dict()
    if spec.method == "lhs":  # the strata's permutation (a run of the quadratic one is another run)
        d["permutation"] = "feistel-4/splitmix64"
    return json.loads(json.dumps(d, default=str))


def prepare(model: Model, spec: SweepSpec, out: Path, *, force: bool = False) -> str:
    """Make ``out`` the folder of this sweep, by :func:`derive.guard.check_sweep_folder`'s rules: a new or empty
    folder gets the run's description (``sweep.json``, the marker) before anything else; a marked one must
    describe this very run (then it resumes); with ``force``, a folder of derive sweep's files that lost its
    marker has them removed first (parts of an unknown run are never resumed). Returns the run's
    :func:`fingerprint`."""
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
            return fingerprint(desc)
        out.mkdir(parents=True, exist_ok=True)
        _clear(out)  # empty, or (force) derive sweep's own files only: checked above
        tmp = out / f".{SWEEP_MARKER}.tmp"
        tmp.write_text(json.dumps(desc, indent=2) + "\n", encoding="utf-8")
        os.replace(tmp, manifest)
    return fingerprint(desc)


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


class Chunks:
    """The chunks of a run, never listed: chunk ``k`` is designs ``k * size`` .. and its part's file name
    follows from ``k`` (a run of 1e12 designs has 1e7 chunks: their list took 8 GB before connecting)."""

    def __init__(self, total: int, size: int, folder: Path):
        self.total, self.size, self.folder = total, size, folder
        self.count = -(-total // size)

    def bounds(self, k: int) -> tuple[int, int]:
        return k * self.size, min((k + 1) * self.size, self.total)

    def path(self, k: int) -> Path:
        return self.folder / f"part-{k:06d}.parquet"


def run(model: Model, spec: SweepSpec, out: Path, *, workers: int | None = None, scheduler: str | None = None,
        progress: Callable[[int, int, float], None] | None = None, checks: int = 3,
        threads: int | None = None, force: bool = False) -> RunResult:
    """Evaluate every design of ``spec`` into ``out/designs.parquet`` (a folder of part files): on a dask
    cluster with ``workers`` or ``scheduler``, else in this process by ``threads`` threads (default: one per
    core, at most 4; the compiled loops and numpy release the interpreter lock). ``out`` is checked and
    marked by :func:`prepare` (``force`` as there). A scheduler is connected to first, within a deadline. A
    stop (Ctrl-C, SIGTERM: :func:`derive.stopping.checkpoint`) starts no other chunk; the parts written stay."""
    import pyarrow.parquet as pq

    t0 = time.perf_counter()
    check_rules(spec, model)
    client = connect(scheduler) if scheduler is not None else None  # before any work, with a deadline
    try:
        run_id = prepare(model, spec, out, force=force)
        omega = grid_omega(model, spec.n_omega)
        cp = compile_model(model, omega)
        total = spec.size
        folder = Path(out) / PARTS
        names = load_cases.run_columns(spec, model)
        size = min(spec.chunk, max(1000, total))
        chunks = Chunks(total, min(size, load_cases.CHUNK) if names else size, folder)
        with writing(out, "the sweep"):
            folder.mkdir(exist_ok=True)
            for stale in folder.glob("part-*.parquet.tmp"):  # a part being written when a run was stopped
                stale.unlink()
            kept, recomputed, removed = _kept(chunks, run_id)
        todo = (k for k in range(chunks.count) if k not in kept)
        units = column_units(model)
        done = sum(chunks.bounds(k)[1] - chunks.bounds(k)[0] for k in kept)

        def finished(k: int, chunk_: tuple | None) -> None:
            nonlocal done
            if chunk_ is not None:  # None: a local worker wrote the part itself
                _write(pq, _table(chunk_, run_id, *chunks.bounds(k), units), chunks.path(k), out)
            lo, hi = chunks.bounds(k)
            done += hi - lo
            if progress:
                progress(done, total, time.perf_counter() - t0)
            checkpoint()  # a stop recorded meanwhile (e.g. inside a finaliser): no further chunk

        # the exact check: a few random designs of the first chunk to do, against derive.analyze (loudly)
        first = next(todo, None) if checks else None

        def verify(chunk_: tuple) -> int:
            lo, hi = chunks.bounds(first)
            cols = chunk_[0]
            varied = designs(spec, model, lo, lo + 1)
            picks = np.random.default_rng([spec.seed, 99]).choice(hi - lo, size=min(checks, hi - lo), replace=False)
            done_ = check(cp, {a: cols[a] for a in varied}, cols, picks)
            if names:  # and the load-case metrics against derive.analyze's load_cases
                load_cases.check(model, spec.variant, {a: cols[a] for a in varied}, cols, picks, names)
            return done_

        checked = 0
        local = client is None and not workers
        if first is not None and local and (threads or _cores()) > 1:
            # the first chunk among the others (no core idle meanwhile); no part is written before it is checked
            checked = _in_threads(cp, spec, chunks, todo, finished, threads or _cores(), run_id, out,
                                  first=first, verify=verify)
        else:
            if first is not None:
                chunk_ = _chunk(cp, spec, *chunks.bounds(first))
                checked = verify(chunk_)
                finished(first, chunk_)
            if not local:
                _on_dask(cp, spec, chunks, todo, finished, workers=workers, client=client, run_id=run_id, out=out)
            else:
                _in_threads(cp, spec, chunks, todo, finished, threads or _cores(), run_id, out)
    finally:
        if client is not None:
            _quietly(client.close)
    return RunResult(Path(out), total, chunks.count, len(kept), time.perf_counter() - t0, checked, recomputed,
                     removed)


#: the name of a part the sweep writes: chunk k's is ``part-{k:06d}.parquet`` (:meth:`Chunks.path`)
_PART_NAME = re.compile(r"part-(\d+)\.parquet")


def _kept(chunks: Chunks, run_id: str) -> tuple[set[int], int, int]:
    """The chunks whose parts are kept, how many parts were damaged or of another run (removed: their chunks
    are made again), and how many parts past the run's last chunk were removed (nothing to make again). A part
    is kept only when its binding names this run and its own designs, with every row: a part of another
    model, swapped with another part, truncated or garbage can never enter the dataset. Only files of the
    sweep's own names are removed: another ``part-*.parquet`` (``part-7.parquet``, ``part-a.parquet``) would
    be read into the dataset, so it is refused in one line, before anything is removed. Reads the folder once
    (the parts there, never the chunks' list)."""
    ours: list[tuple[int, str]] = []
    for e in os.scandir(chunks.folder):
        name = e.name
        if not (name.startswith("part-") and name.endswith(".parquet")):
            continue
        m = _PART_NAME.fullmatch(name)
        k = int(m.group(1)) if m else -1
        if m is None or name != f"part-{k:06d}.parquet":
            raise OutputError(f"{Path(e.path)}: not a part derive sweep writes (part-NNNNNN.parquet, six digits "
                              "or more), and a sweep's dataset reads every .parquet file here: move it away")
        ours.append((k, e.path))
    kept, bad, past = set(), 0, 0
    for k, path in ours:
        if k >= chunks.count:  # a chunk this run does not have: nothing to make again
            os.unlink(path)
            past += 1
            continue
        b = part_binding(Path(path), whole=True)
        lo, hi = chunks.bounds(k)
        if b is None or b["run"] != run_id or (b["lo"], b["hi"]) != (lo, hi) or b["rows"] != hi - lo:
            os.unlink(path)
            bad += 1
        else:
            kept.add(k)
    return kept, bad, past


def _cores() -> int:
    try:
        return max(1, min(4, len(os.sched_getaffinity(0))))
    except AttributeError:  # not on Linux
        return max(1, min(4, os.cpu_count() or 1))


def _in_threads(cp: Compiled, spec: SweepSpec, chunks: Chunks, todo, finished, threads: int, run_id: str,
                out: Path, first: int | None = None, verify: Callable[[tuple], int] | None = None) -> int:
    """The chunks ``todo`` (an iterator) in this process; with several threads each writes its own part. A
    stop (Ctrl-C, SIGTERM) lets the running chunks finish their parts and starts no other. With ``first``,
    that chunk comes first, and ``verify`` (the exact check: it raises on a disagreement) is called on it as
    soon as it is made, while the others are computed: no part is written before it returns (then this
    thread writes the first one). Returns ``verify``'s count (0 without)."""
    if threads <= 1:
        for k in todo:
            finished(k, _chunk(cp, spec, *chunks.bounds(k)))
        return 0
    import pyarrow.parquet as pq

    checked = 0
    passed = threading.Event()  # the first chunk checked (set, and ``failed`` empty): the parts may be written
    failed: list = []
    if first is None:
        passed.set()
    else:
        todo = itertools.chain([first], todo)

    def job(k: int) -> tuple[int, tuple | None]:
        chunk_ = _chunk(cp, spec, *chunks.bounds(k))
        if k == first:
            return k, chunk_
        passed.wait()
        if not failed:
            _write(pq, _table(chunk_, run_id, *chunks.bounds(k), column_units(cp.model)), chunks.path(k), out)
        return k, None

    ex = ThreadPoolExecutor(threads, thread_name_prefix="derive-sweep")
    try:
        running: set = set()
        more = True
        while more or running:
            while more and len(running) < threads:  # no more chunks in memory than threads
                k = next(todo, None)
                if k is None:
                    more = False
                else:
                    running.add(ex.submit(job, k))
            if not running:
                break
            done, running = wait(running, return_when=FIRST_COMPLETED)
            for fut in sorted(done, key=lambda f: f.result()[0] != first):  # the first one's check before the rest
                k, chunk_ = fut.result()
                if k == first:
                    checked = verify(chunk_)
                    finished(k, chunk_)
                    passed.set()
                else:
                    finished(k, None)
    finally:
        if not passed.is_set():  # the check failed or the run was stopped: the waiting chunks write nothing
            failed.append(True)
            passed.set()
        ex.shutdown(wait=True, cancel_futures=True)
    return checked


def _write(pq, table, path: Path, out: Path | None = None) -> None:
    """A part, whole or absent: written under a temporary name, then renamed. A full or read-only disk is the
    one-line OutputError (exit 5), the temporary file removed."""
    tmp = path.with_name(path.name + ".tmp")
    with writing(out if out is not None else path.parent.parent, "the sweep"):
        try:
            # no dictionary pages: nearly every value of a metric is distinct, and trying costs 3x the write time
            # page CRCs: a resume reads every kept part whole and recomputes one whose data is damaged
            pq.write_table(table, tmp, use_dictionary=False, write_page_checksum=True)
        except BaseException:
            with contextlib.suppress(OSError):
                tmp.unlink()
            raise
        with deferred():  # never cut in two by a stop
            os.replace(tmp, path)


#: seconds a scheduler has to answer the connection (an address that accepts and stays silent hung for ever)
CONNECT_SECONDS = 15.0
_ADDRESS = re.compile(r"^(?:(tcp|tls)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9](?:[A-Za-z0-9.-]*[A-Za-z0-9])?):(\d{1,5})$")


def scheduler_address(text: str) -> str:
    """``text`` as a dask scheduler address (``tcp://HOST:PORT``, ``tls://HOST:PORT`` or ``HOST:PORT``), or a
    one-line ParameterError naming the rule.

    >>> scheduler_address("10.0.0.5:8786"), scheduler_address("tls://[::1]:8786")
    ('tcp://10.0.0.5:8786', 'tls://[::1]:8786')
    """
    m = _ADDRESS.match(text) if isinstance(text, str) else None
    if m is None or not 1 <= int(m.group(3)) <= 65535:
        raise ParameterError("--scheduler", "", f"{text!r} is not a scheduler address: write tcp://HOST:PORT (a host "
                                                "name or address, a port 1-65535), e.g. tcp://10.0.0.5:8786")
    return f"{m.group(1) or 'tcp'}://{m.group(2)}:{m.group(3)}"


def connect(scheduler: str, seconds: float = CONNECT_SECONDS):
    """A dask client of the scheduler at ``scheduler`` (checked by :func:`scheduler_address`), or a one-line
    ParameterError: nothing answers, or it accepts and gives no answer within ``seconds`` (the client is made
    in a thread with that deadline: dask's own timeout bounds the TCP connection, not the handshake)."""
    address = scheduler_address(scheduler)
    from dask.distributed import Client

    box: dict = {}

    def attempt() -> None:
        try:
            box["client"] = Client(address, timeout=f"{max(1.0, seconds / 3):.0f}s")
        except BaseException as exc:  # handed to the caller
            box["error"] = exc

    t = threading.Thread(target=attempt, name="derive-connect", daemon=True)
    t.start()
    t.join(seconds)
    if t.is_alive():
        raise ParameterError("--scheduler", "", f"{scheduler}: accepted the connection but gave no dask answer "
                                                f"within {seconds:.0f} s (not a dask scheduler?)")
    exc = box.get("error")
    if exc is not None:
        if isinstance(exc, (OSError, TimeoutError, ValueError, TypeError)):
            raise ParameterError("--scheduler", "", f"{scheduler}: no dask scheduler answers there "
                                                    f"({_one_line(exc)})") from None
        raise exc
    return box["client"]


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())[:200] or type(exc).__name__


def _quietly(close) -> None:
    """Close a dask client or cluster, its own logging of the teardown silenced (a stop would print pages)."""
    quiet = [logging.getLogger(n) for n in ("distributed", "tornado", "asyncio")]
    levels = [lg.level for lg in quiet]
    for lg in quiet:
        lg.setLevel(logging.CRITICAL + 1)
    try:
        with contextlib.suppress(Exception):
            close()
    finally:
        for lg, level in zip(quiet, levels):
            lg.setLevel(level)


#: seconds between looks at a remote cluster while no chunk finishes, and the longest it may have no worker
#: (the workers of a scheduler all lost: collecting the chunks waited for ever)
POLL_SECONDS = 10.0
WORKERLESS_SECONDS = 60.0


def _lost(client, why: str) -> ParameterError:
    return ParameterError("--scheduler", "", f"{client.scheduler.address}: {why}; the finished chunks are kept: "
                                             "run the same command to resume")


def _has_workers(client, seconds: float | None = None) -> None:
    """Return when the scheduler of ``client`` has a worker within ``seconds``, else the one-line error."""
    seconds = WORKERLESS_SECONDS if seconds is None else seconds
    try:
        client.wait_for_workers(1, timeout=seconds)
    except (TimeoutError, OSError) as exc:
        raise _lost(client, f"no dask worker for {seconds:.0f} s ({_one_line(exc)})") from None


def _collected(fut, client):
    """A finished chunk's result; on a remote cluster (``client``), a chunk lost with its workers (killed,
    cancelled, the connection closed) is the one-line error, never a dask traceback."""
    if client is None:
        return fut.result()
    from distributed.comm import CommClosedError
    from distributed.scheduler import KilledWorker

    try:
        return fut.result()
    except (KilledWorker, CancelledError, CommClosedError, OSError) as exc:
        raise _lost(client, f"a chunk was lost with its workers ({type(exc).__name__}: {_one_line(exc)})") from None


def _on_dask(cp: Compiled, spec: SweepSpec, chunks: Chunks, todo, finished, *, workers, client, run_id,
             out: Path) -> None:
    """The chunks ``todo`` on ``client``'s cluster, or on a local one of ``workers`` processes; at most a few
    chunks per worker in flight (submitted as others finish: the chunks are never listed)."""
    from dask.distributed import Client, LocalCluster
    from dask.distributed import wait as dask_wait

    cluster = None
    own = client is None
    try:
        if own:
            # the terminal's Ctrl-C reaches the workers too: they never get it, this process stops them; a stop
            # meanwhile is handled once the cluster is whole (a half-started one leaked its semaphores)
            with children_ignore_stops():
                # any free port: without a dashboard the scheduler's HTTP server still took 8787, and a second
                # sweep with --workers on the machine printed dask's 4-line "Port 8787 is already in use". Only
                # critical logs: a chunk's error reaches the client; a stop while the workers compute had them
                # log a 30-line "Failed to communicate with scheduler during heartbeat" as it closed
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                       dashboard_address=":0", silence_logs=logging.CRITICAL)
            client = Client(cluster)
        model, omega = cp.model, cp.omega
        # a local cluster shares this file system: its workers write their parts themselves (the client
        # converting every table would be a third process on two cores); a remote one sends them back
        local = cluster is not None
        window = 2 * max(1, workers or len(client.scheduler_info().get("workers", {})) or 4)

        def submit(k: int):
            fut = client.submit(_remote_chunk, model, spec, omega, *chunks.bounds(k),
                                str(chunks.path(k)) if local else None, run_id, pure=False)
            which[fut] = k
            return fut

        which: dict = {}
        inflight = {submit(k) for k in itertools.islice(todo, window)}
        while inflight:
            try:
                done, inflight = dask_wait(inflight, timeout=POLL_SECONDS, return_when="FIRST_COMPLETED")
            except TimeoutError:  # nothing finished meanwhile: a remote cluster must still have a worker
                if not own:
                    _has_workers(client)
                continue
            for fut in done:
                k = which.pop(fut)
                finished(k, _collected(fut, client if not own else None))
                nxt = next(todo, None)
                if nxt is not None:
                    inflight.add(submit(nxt))
    finally:
        if own and client is not None:
            _quietly(client.close)
        if cluster is not None:
            _quietly(cluster.close)


def _remote_chunk(model: Model, spec: SweepSpec, omega: np.ndarray, lo: int, hi: int, path: str | None = None,
                  run_id: str | None = None) -> tuple | None:
    """A chunk on a dask worker: the topology is compiled once per worker process (compile_model keeps the
    last one); with ``path`` the worker writes the part (whole, then renamed) and returns None."""
    cp = compile_model(model, omega)
    chunk_ = _chunk(cp, spec, lo, hi)
    if path is None:
        return chunk_
    import pyarrow.parquet as pq

    _write(pq, _table(chunk_, run_id, lo, hi, column_units(model)), Path(path))
    return None
