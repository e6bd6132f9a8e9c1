"""The in-process run computes its first chunk among the others (issue 23 item 3): the exact check of that
chunk still comes before any part is written, and the dataset is the one of a single thread."""
from __future__ import annotations

import time

import numpy as np
import pytest

import derive
from derive.sweep import load_designs
from derive.sweep import run as R
from derive.sweep.compiled import SweepMismatch
from derive.sweep.spec import spec_from


def _spec():
    return spec_from({"vary": ["b=1e3:1e5:30:log", "c1=500:5000:20"], "chunk": 100}, {*derive.preset().values()},
                     source="t")


def test_threads_give_the_single_threads_dataset_and_check_the_first_chunk(tmp_path):
    model, spec = derive.preset(), _spec()
    one = R.run(model, spec, tmp_path / "one", threads=1)
    two = R.run(model, spec, tmp_path / "two", threads=2)
    assert (one.checked, two.checked, two.chunks) == (3, 3, 6)
    a, b = load_designs(tmp_path / "one"), load_designs(tmp_path / "two")
    assert list(a) == list(b)
    for k in a:
        assert np.array_equal(a[k], b[k], equal_nan=True), k


def test_a_failed_check_writes_no_part_while_the_other_chunks_were_computed(tmp_path, monkeypatch):
    model, spec = derive.preset(), _spec()
    made = []
    chunk = R._chunk

    def counted(cp, spec_, lo, hi):
        made.append(lo)
        return chunk(cp, spec_, lo, hi)

    def wrong(cp, params, metrics, picks):
        for _ in range(500):  # the second chunk is being made meanwhile (10 s at most: never, one at a time)
            if len(made) >= 2:
                break
            time.sleep(0.02)
        raise SweepMismatch("sweep: a design disagrees (as a bug would)")

    monkeypatch.setattr(R, "_chunk", counted)
    monkeypatch.setattr(R, "check", wrong)
    with pytest.raises(SweepMismatch):
        R.run(model, spec, tmp_path / "s", threads=2)
    assert len(made) >= 2  # the first chunk was not alone: another was made while it was checked
    assert not list((tmp_path / "s" / "designs.parquet").glob("part-*"))
