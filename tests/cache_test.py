"""The on-disk cache of pure results (derive.core.cache): a hit is the value the computation returns."""
from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest

from derive.core import cache


def test_a_value_is_computed_once_then_read(tmp_path, monkeypatch):
    monkeypatch.setenv("DERIVE_CACHE", str(tmp_path / "c"))
    calls = []

    def compute():
        calls.append(1)
        return {"x": (1, 2.5), "y": [None]}

    assert cache.cached("t", "k", compute) == {"x": (1, 2.5), "y": [None]}
    assert cache.cached("t", "k", compute) == {"x": (1, 2.5), "y": [None]}
    assert len(calls) == 1
    assert cache.cached("t", "other key", compute) and len(calls) == 2
    assert oct((tmp_path / "c").stat().st_mode & 0o777) == "0o700"


@pytest.mark.parametrize("value", ["0", "off"])
def test_off_computes_every_time(tmp_path, monkeypatch, value):
    monkeypatch.setenv("DERIVE_CACHE", value)
    calls = []
    for _ in range(2):
        cache.cached("t", "k", lambda: calls.append(1) or 3)
    assert len(calls) == 2


def test_a_folder_others_can_write_is_never_read(tmp_path, monkeypatch):
    d = tmp_path / "c"
    monkeypatch.setenv("DERIVE_CACHE", str(d))
    cache.cached("t", "k", lambda: 1)
    d.chmod(0o777)
    assert cache.cached("t", "k", lambda: 2) == 2


def test_a_folder_that_cannot_be_made_is_no_error(tmp_path, monkeypatch):
    (tmp_path / "file").write_text("")
    monkeypatch.setenv("DERIVE_CACHE", str(tmp_path / "file" / "c"))
    assert cache.cached("t", "k", lambda: 5) == 5


def test_a_damaged_entry_is_computed_again(tmp_path, monkeypatch):
    d = tmp_path / "c"
    monkeypatch.setenv("DERIVE_CACHE", str(d))
    cache.cached("t", "k", lambda: 1)
    (f,) = d.glob("t-*.pickle")
    f.write_bytes(b"not a pickle")
    assert cache.cached("t", "k", lambda: 2) == 2
    assert cache.cached("t", "k", lambda: 3) == 2  # replaced by the new value


def test_old_entries_are_removed(tmp_path, monkeypatch):
    d = tmp_path / "c"
    monkeypatch.setenv("DERIVE_CACHE", str(d))
    seen: set = set()
    for k in range(cache.KEEP + 3):
        cache.cached("t", str(k), lambda: k)
        (new,) = set(d.glob("t-*.pickle")) - seen
        os.utime(new, (1000 + k, 1000 + k))  # the order they were written in, whatever the clock's resolution
        seen = set(d.glob("t-*.pickle"))
    assert len(seen) == cache.KEEP
    assert cache.cached("t", str(cache.KEEP + 2), lambda: None) == cache.KEEP + 2  # the newest kept


def test_the_cached_errata_and_map_are_the_computed_ones(tmp_path, monkeypatch):
    from derive import analyze, preset
    from derive.audit import paper
    from derive.sweep import report

    monkeypatch.setenv("DERIVE_CACHE", str(tmp_path / "c"))
    a = analyze(preset("paper"))
    fresh = paper._report_data(a, True)
    assert paper.report_data(a, notation=True) == fresh  # computed and stored
    assert paper.report_data(a, notation=True) == fresh  # read back
    report._SECTION.clear()
    first = report.report_section(a.model)
    report._SECTION.clear()
    again = report.report_section(a.model)  # from the disk
    assert again is not first and again.keys() == first.keys()
    assert all(again[k] == first[k] for k in first if k != "map")
    assert _same(again["map"], first["map"])


def _same(x, y) -> bool:
    """Equal, arrays by their elements (NaN equal to NaN), dataclasses and sequences item by item."""
    if isinstance(y, np.ndarray):
        return isinstance(x, np.ndarray) and x.dtype == y.dtype and np.array_equal(x, y, equal_nan=y.dtype.kind in "fc")
    if dataclasses.is_dataclass(y):
        return type(x) is type(y) and all(_same(getattr(x, f.name), getattr(y, f.name)) for f in dataclasses.fields(y))
    if isinstance(y, (tuple, list)):
        return type(x) is type(y) and len(x) == len(y) and all(_same(a, b) for a, b in zip(x, y))
    return x == y or (x != x and y != y)
