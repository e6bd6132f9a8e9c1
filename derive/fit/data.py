"""Measured dynamic stiffness: reading and checking ``DATA.csv`` for ``derive fit``.

A header row names the columns: the frequency as ``hz`` or ``omega`` (rad/s); K* as ``stiffness`` (|K*|, N/m)
and ``loss_angle_deg``, or as ``real`` and ``imag`` (N/m); optionally ``weight`` (> 0, default 1) and
``amplitude`` (m, > 0: one fit per amplitude). Rows are numbered as a spreadsheet numbers them (the header is
row 1). Every refusal is one line naming the file, the row or the column and the rule (exit 2).

>>> d = parse_csv("hz,stiffness,loss_angle_deg\\n1,2e5,3\\n2,2.1e5,4\\n", source="rig.csv")
>>> d.n_points, d.omega.round(3).tolist(), d.k.real.round(0).tolist()
(2, [6.283, 12.566], [199726.0, 209488.0])
>>> parse_csv("hz,stifness,loss_angle_deg\\n1,2e5,3\\n", source="rig.csv")
Traceback (most recent call last):
derive.fit.data.DataError: rig.csv: row 1: unknown column 'stifness' (did you mean 'stiffness'?); columns found: hz, stifness, loss_angle_deg
"""
from __future__ import annotations

import csv
import difflib
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ParameterError

__all__ = ["DataError", "Measurement", "read_csv", "parse_csv", "COLUMNS", "MAX_ROWS"]

#: every column a data file may have
COLUMNS = ("hz", "omega", "stiffness", "loss_angle_deg", "real", "imag", "weight", "amplitude")
#: at most this many data rows (a rig sweep has tens to thousands)
MAX_ROWS = 1_000_000
_FORMS = "the frequency as hz or omega, and K* as stiffness and loss_angle_deg, or as real and imag"


class DataError(ParameterError):
    """A data file breaks a rule (exit 2, like a bad parameter file): names the file, the row or column, the rule."""


@dataclass(frozen=True)
class Measurement:
    """Measured K*(omega) at ``n_points`` frequencies: ``omega`` (rad/s), ``k`` complex (N/m), ``weight``
    (1 where not given) and ``amplitude`` (m; None without that column); ``rows`` the spreadsheet row of each."""

    source: str
    omega: np.ndarray
    k: np.ndarray
    weight: np.ndarray
    amplitude: np.ndarray | None
    rows: np.ndarray
    columns: tuple[str, ...]

    @property
    def n_points(self) -> int:
        return int(self.omega.size)

    @property
    def f_hz(self) -> np.ndarray:
        return self.omega / (2 * np.pi)

    def subset(self, mask: np.ndarray) -> "Measurement":
        """The points where ``mask`` holds (one amplitude's)."""
        amp = None if self.amplitude is None else self.amplitude[mask]
        return Measurement(self.source, self.omega[mask], self.k[mask], self.weight[mask], amp, self.rows[mask],
                           self.columns)


def read_csv(path: str | Path) -> Measurement:
    """Read and check a data file (see the module)."""
    p = Path(path)
    src = str(path)
    if not p.exists():
        raise DataError(src, "", "data file not found")
    if p.is_dir():
        raise DataError(src, "", "is a directory, not a data file")
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise DataError(src, "", f"cannot be read ({exc.strerror or exc})") from None
    if b"\x00" in raw:
        raise DataError(src, "", "is a binary file (contains NUL bytes), not a CSV text file")
    try:
        text = raw.decode("utf-8-sig")  # a spreadsheet's export may start with a byte-order mark
    except UnicodeDecodeError as exc:
        raise DataError(src, "", f"is not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start})") from None
    return parse_csv(text, source=src)


def _columns(header: list[str], src: str) -> list[str]:
    names = [h.strip().lower() for h in header]
    found = ", ".join(h.strip() for h in header)
    if len(names) == 1 and any(s in header[0] for s in ";\t"):
        raise DataError(src, "row 1", f"columns must be separated by commas; found the header {header[0].strip()!r}")
    for h in names:
        if h not in COLUMNS:
            near = difflib.get_close_matches(h, COLUMNS, n=1)
            hint = f" (did you mean '{near[0]}'?)" if near else f" (allowed: {', '.join(COLUMNS)})"
            raise DataError(src, "row 1", f"unknown column {h!r}{hint}; columns found: {found}")
    dup = next((h for h in names if names.count(h) > 1), None)
    if dup:
        raise DataError(src, "row 1", f"column {dup!r} appears twice; columns found: {found}")
    freq = [h for h in ("hz", "omega") if h in names]
    polar = "stiffness" in names or "loss_angle_deg" in names
    cart = "real" in names or "imag" in names
    if len(freq) != 1:
        what = "both hz and omega (give one)" if freq else "no frequency column (hz or omega)"
        raise DataError(src, "row 1", f"{what}; columns found: {found}; expected {_FORMS}")
    if polar == cart or (polar and not {"stiffness", "loss_angle_deg"} <= set(names)) \
            or (cart and not {"real", "imag"} <= set(names)):
        raise DataError(src, "row 1", f"K* needs stiffness and loss_angle_deg, or real and imag (not a mixture); "
                                      f"columns found: {found}")
    return names


def _number(cell: str, src: str, row: int, col: str) -> float:
    try:
        x = float(cell)
    except ValueError:
        shown = repr(cell.strip()) if cell.strip() else "an empty cell"
        raise DataError(src, f"row {row}", f"{col}: must be a number, not {shown}") from None
    if not math.isfinite(x):
        raise DataError(src, f"row {row}", f"{col}: must be a finite number, not {cell.strip()!r}")
    return x


def parse_csv(text: str, *, source: str = "<data>") -> Measurement:
    """Check CSV text (see :func:`read_csv`); blank lines and lines starting with ``#`` are skipped."""
    src = source
    reader = csv.reader(io.StringIO(text))
    header = None
    rows: list[tuple[int, list[str]]] = []
    try:
        for cells in reader:
            line = reader.line_num
            if not cells or not "".join(cells).strip() or cells[0].lstrip().startswith("#"):
                continue
            if header is None:
                header = _columns(cells, src)
                continue
            if len(rows) >= MAX_ROWS:
                raise DataError(src, "", f"more than {MAX_ROWS:,} data rows; derive fit reads at most {MAX_ROWS:,}")
            rows.append((line, cells))
    except csv.Error as exc:
        raise DataError(src, f"row {reader.line_num}", f"not valid CSV ({exc})") from None
    if header is None:
        raise DataError(src, "", f"no header row; expected {_FORMS}")
    if not rows:
        raise DataError(src, "", "has a header but no data rows")
    values = {h: np.empty(len(rows)) for h in header}
    for k, (line, cells) in enumerate(rows):
        if len(cells) != len(header):
            raise DataError(src, f"row {line}", f"has {len(cells)} cells, the header {len(header)} "
                                                f"({', '.join(header)})")
        for h, cell in zip(header, cells):
            values[h][k] = _number(cell, src, line, h)
    lines = np.array([ln for ln, _ in rows], dtype=int)

    def positive(col: str) -> None:
        bad = np.flatnonzero(~(values[col] > 0))
        if bad.size:
            raise DataError(src, f"row {lines[bad[0]]}", f"{col}: must be positive, got {values[col][bad[0]]:g}")

    for col in ("hz", "omega", "stiffness", "weight", "amplitude"):
        if col in values:
            positive(col)
    omega = values["omega"] if "omega" in values else 2 * np.pi * values["hz"]
    if "stiffness" in values:
        k = values["stiffness"] * np.exp(1j * np.radians(values["loss_angle_deg"]))
    else:
        k = values["real"] + 1j * values["imag"]
        bad = np.flatnonzero(k == 0)
        if bad.size:
            raise DataError(src, f"row {lines[bad[0]]}", "real and imag: K* = 0 (the residual is relative to |K*|)")
    weight = values.get("weight", np.ones(len(rows)))
    return Measurement(src, omega, k, weight, values.get("amplitude"), lines, tuple(header))
