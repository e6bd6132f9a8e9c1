"""Measured records and tabulated spectra read from CSV files: a header row, then two numeric columns.

A record is time (s) in the first column and the value in the second, linear between samples and zero outside
them; a spectrum is frequency (Hz) and a one-sided PSD. Every problem is one :class:`ParameterError` naming the
file, the row (counted as a text editor counts lines, the header being row 1) and the rule.

>>> import tempfile, os
>>> with tempfile.TemporaryDirectory() as d:
...     p = os.path.join(d, "r.csv")
...     _ = open(p, "w").write("t,a\\n0,0\\n0.01,1\\n0.02,0\\n")
...     r = read_record(p)
>>> r.t.tolist(), r.y.tolist()
([0.0, 0.01, 0.02], [0.0, 1.0, 0.0])
"""
from __future__ import annotations

import io
import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from ...errors import ParameterError

__all__ = ["Record", "PSD", "read_record", "read_table", "psd_from", "load_fields", "case_of", "MAX_ROWS",
           "PULSES", "TRANSIENT_SHAPES", "RANDOM"]

#: a load's ``shape`` beyond the harmonic ``sin`` and ``cos``: pulses (``amplitude``, ``duration`` s) from t = 0,
#: a step (``amplitude``), a measured record (``file``) and a random load (``psd`` or ``psd_file``)
PULSES = ("half_sine", "haversine", "rectangular", "triangular")
TRANSIENT_SHAPES = PULSES + ("step", "signal")
RANDOM = "random"
#: the keys each kind of shape takes besides kind and on (harmonic keys: omega, hz, phase, phase_deg, symbol)
_SHAPE_KEYS = {**{p: ("amplitude", "duration") for p in PULSES}, "step": ("amplitude",), "signal": ("file",),
               RANDOM: ("psd", "psd_file")}
_HARMONIC_KEYS = ("omega", "hz", "phase", "phase_deg", "symbol")

#: data rows a CSV may hold (a 1e7-row record is 0.3 GB of text; more is refused before it is parsed)
MAX_ROWS = 10_000_000


@dataclass(frozen=True, eq=False)
class Record:
    """Samples ``y`` at strictly increasing times ``t`` (s, from 0): linear between them, zero outside.

    Compared and hashed by identity (it holds arrays), so a load that carries one stays hashable.
    """

    file: str
    t: np.ndarray
    y: np.ndarray

    def __call__(self, t: np.ndarray) -> np.ndarray:
        """The value at times ``t`` (linear between samples, zero outside)."""
        return np.interp(t, self.t, self.y, left=0.0, right=0.0)


def read_table(path: str | Path, *, what: str = "record") -> tuple[np.ndarray, np.ndarray]:
    """The first two columns of a CSV with a header row, as floats; every problem one ParameterError.

    Checks: the file exists and is text; at least two data rows and at most :data:`MAX_ROWS`; every cell of
    the two columns a finite number; the first column strictly increasing.
    """
    src = str(path)
    p = Path(path)
    if not p.is_file():
        raise ParameterError(src, "", "file not found" if not p.exists() else "is not a file")
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise ParameterError(src, "", f"cannot be read ({exc.strerror or exc})") from None
    if b"\x00" in raw:
        raise ParameterError(src, "", "is a binary file (contains NUL bytes), not a CSV text file")
    lines = raw.count(b"\n") + (0 if raw.endswith(b"\n") else 1)
    if lines - 1 > MAX_ROWS:
        raise ParameterError(src, f"row {MAX_ROWS + 2}", f"more than {MAX_ROWS} data rows (the limit)")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ParameterError(src, "", f"is not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start})"
                             ) from None
    head, _, body = text.partition("\n")
    if not head.strip():
        raise ParameterError(src, "row 1", "the header row is missing (the first row names the columns)")
    try:  # fast path: numpy's C parser; on any failure the rows are scanned for the first bad one
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "input contained no data": told below as a rule
            data = np.loadtxt(io.StringIO(body), delimiter=",", usecols=(0, 1), ndmin=2, dtype=float)
    except (ValueError, IndexError):
        data = None
    if data is None or (data.size and not np.isfinite(data).all()):
        _scan(src, body)
    if data.shape[0] < 2:
        raise ParameterError(src, f"row {data.shape[0] + 2}", f"a {what} needs at least two data rows")
    x, y = data[:, 0].copy(), data[:, 1].copy()
    bad = np.flatnonzero(np.diff(x) <= 0)
    if bad.size:
        r = int(bad[0]) + 1
        raise ParameterError(src, f"row {_row(body, r)}", f"the first column must increase strictly "
                                                        f"({x[r]:g} follows {x[r - 1]:g})")
    return x, y


def _row(body: str, k: int) -> int:
    """The file row of data row ``k`` (0-based, blank lines skipped as numpy skips them)."""
    n = -1
    for i, ln in enumerate(body.splitlines()):
        if ln.strip():
            n += 1
            if n == k:
                return i + 2
    return k + 2


def _scan(src: str, body: str) -> None:
    """Find the first bad cell row by row (only after the fast parser failed) and raise its ParameterError."""
    for i, ln in enumerate(body.splitlines()):
        if not ln.strip():
            continue
        cells = ln.split(",")
        if len(cells) < 2:
            raise ParameterError(src, f"row {i + 2}", f"needs two columns (time, value), found {len(cells)}")
        for j, c in enumerate(cells[:2]):
            try:
                v = float(c)
            except ValueError:
                raise ParameterError(src, f"row {i + 2}", f"column {j + 1}: {c.strip()[:30]!r} is not a number"
                                     ) from None
            if math.isnan(v):
                raise ParameterError(src, f"row {i + 2}", f"column {j + 1}: NaN (every cell must be a number)")
            if not math.isfinite(v):
                raise ParameterError(src, f"row {i + 2}", f"column {j + 1}: {c.strip()} (every cell must be "
                                                          "finite)")
    raise ParameterError(src, "", "cannot be read as two numeric columns")


def read_record(path: str | Path) -> Record:
    """A measured record (time in s from 0, value): see :func:`read_table`; times must be >= 0."""
    t, y = read_table(path, what="record")
    if t[0] < 0:
        raise ParameterError(str(path), "row 2", f"time {t[0]:g} s is negative (the response starts at rest at "
                                                 "t = 0)")
    return Record(str(path), t, y)


@dataclass(frozen=True)
class PSD:
    """A one-sided power spectral density: points ``(hz, G)``, log-log between them, zero outside."""

    hz: tuple[float, ...]
    G: tuple[float, ...]

    @staticmethod
    def of(points: Sequence[Sequence[float]]) -> "PSD":
        return PSD(tuple(float(p[0]) for p in points), tuple(float(p[1]) for p in points))

    def __call__(self, f: np.ndarray) -> np.ndarray:
        f = np.asarray(f, dtype=float)
        lf, lg = np.log(self.hz), np.log(self.G)
        with np.errstate(divide="ignore"):
            out = np.exp(np.interp(np.log(f), lf, lg))
        return np.where((f >= self.hz[0]) & (f <= self.hz[-1]), out, 0.0)

    def as_list(self) -> list[list[float]]:
        return [[f, g] for f, g in zip(self.hz, self.G)]


def psd_from(value: Any, source: str, key: str, *, base: str | None = None) -> PSD:
    """A PSD from a parameter file's ``psd = [[hz, G], ...]`` or, with ``base`` (the folder of the parameter
    file), from ``psd_file``; every problem one ParameterError naming the file, the key or row and the rule."""
    if base is not None:
        path = Path(base) / str(value)
        hz, G = read_table(path, what="spectrum")
        src, where = str(path), lambda k: f"row {k + 2}"  # noqa: E731
    else:
        if not isinstance(value, list) or len(value) < 2:
            raise ParameterError(source, key, "must be an array of at least two [hz, G] pairs")
        for k, p in enumerate(value):
            if (not isinstance(p, list) or len(p) != 2
                    or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in p)):
                raise ParameterError(source, f"{key}[{k}]", "must be a pair of numbers [hz, G]")
            if not all(math.isfinite(x) for x in p):
                raise ParameterError(source, f"{key}[{k}]", "must be finite numbers")
        hz, G = np.array([p[0] for p in value], float), np.array([p[1] for p in value], float)
        src, where = source, lambda k: f"{key}[{k}]"  # noqa: E731
    for k in range(hz.size):
        if not hz[k] > 0:
            raise ParameterError(src, where(k), f"frequency {hz[k]:g} Hz must be > 0 (the PSD is log-log)")
        if not G[k] > 0:
            raise ParameterError(src, where(k), f"PSD value {G[k]:g} must be > 0 (log-log interpolation; "
                                                "leave a band out to make it zero)")
        if k and not hz[k] > hz[k - 1]:
            raise ParameterError(src, where(k), f"frequencies must increase strictly ({hz[k]:g} Hz follows "
                                                f"{hz[k - 1]:g} Hz)")
    return PSD(tuple(hz.tolist()), tuple(G.tolist()))


def case_of(shape: str) -> str:
    """``"harmonic"``, ``"transient"`` or ``"random"``: the load case a shape belongs to."""
    return "transient" if shape in TRANSIENT_SHAPES else RANDOM if shape == RANDOM else "harmonic"


def load_fields(ld: dict, where: str, shape: str, source: str, number: Callable[..., Any]) -> dict[str, Any]:
    """The fields of a non-harmonic load of a parameter file, validated (one ParameterError each).

    ``number(value, key, rule=...)`` is the reader's exact number; ``source`` the parameter file (a ``file``
    or ``psd_file`` is relative to its folder).
    """
    if not isinstance(shape, str) or shape not in _SHAPE_KEYS:
        raise ParameterError(source, f"{where}.shape", f"unknown shape {str(shape)[:30]!r} (allowed: sin, cos, "
                                                       f"{', '.join(_SHAPE_KEYS)})")
    for k in ld:
        if k in _HARMONIC_KEYS:
            raise ParameterError(source, f"{where}.{k}", f"is for harmonic loads (shape sin or cos), not a {shape} "
                                                         f"(which takes {' and '.join(_SHAPE_KEYS[shape])})")
        if k not in ("kind", "on", "shape", *_SHAPE_KEYS[shape]):
            raise ParameterError(source, f"{where}.{k}", f"is not a key of a {shape} load (it takes "
                                                         f"{' and '.join(_SHAPE_KEYS[shape])})")
    base = Path(source).parent
    out: dict[str, Any] = {}
    if shape == RANDOM:
        if ("psd" in ld) == ("psd_file" in ld):
            raise ParameterError(source, where, "a random load needs exactly one of 'psd' ([[hz, G], ...]) or "
                                                "'psd_file' (a CSV of hz, G)")
        if "psd" in ld:
            out["psd"] = psd_from(ld["psd"], source, f"{where}.psd")
        else:
            if not isinstance(ld["psd_file"], str):
                raise ParameterError(source, f"{where}.psd_file", "must be a file name (a string)")
            out["psd"], out["file"] = psd_from(ld["psd_file"], source, f"{where}.psd_file", base=str(base)), \
                ld["psd_file"]
        return out
    if shape == "signal":
        if "file" not in ld:
            raise ParameterError(source, where, "missing key 'file' (a CSV of time in s and the value)")
        if not isinstance(ld["file"], str):
            raise ParameterError(source, f"{where}.file", "must be a file name (a string)")
        out["record"], out["file"] = read_record(base / ld["file"]), ld["file"]
        return out
    if "amplitude" not in ld:
        raise ParameterError(source, where, "missing key 'amplitude'")
    out["amplitude"] = number(ld["amplitude"], f"{where}.amplitude")
    if shape != "step":
        if "duration" not in ld:
            raise ParameterError(source, where, f"missing key 'duration' (the {shape} pulse's length in s)")
        out["duration"] = number(ld["duration"], f"{where}.duration", rule="positive")
    return out
