"""A sweep is one model (issue 20): every part is bound to the run that made it, so no damage to a sweep's
folder (sweep.json lost, replaced or garbage; parts truncated, garbage, swapped or of another run) and no change
of the parameters can make a resumed run mix two datasets."""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import derive
from derive.core.model import with_values
from derive.sweep import load_designs
from derive.sweep.run import part_binding, run
from derive.sweep.spec import spec_from

MODEL = derive.preset()
SPECS = {k: spec_from({"vary": [v], "chunk": 100}, set(MODEL.values()), source="t")
         for k, v in (("a", "b=1e3:1e5:400:log"), ("b", "b=2e3:2e5:400:log"))}


def _fresh(tmp: Path, key: str) -> dict:
    out = tmp / f"fresh-{key}"
    if not out.exists():
        run(MODEL, SPECS[key], out, checks=0, threads=1)
    return load_designs(out)


def _same(a: dict, b: dict) -> bool:
    return list(a) == list(b) and all(np.array_equal(a[k], b[k], equal_nan=True) for k in a)


def test_parts_are_bound_to_their_run_and_designs(tmp_path):
    run(MODEL, SPECS["a"], tmp_path / "s", checks=0, threads=1)
    parts = sorted((tmp_path / "s" / "designs.parquet").glob("part-*.parquet"))
    bindings = [part_binding(p) for p in parts]
    assert len({b["run"] for b in bindings}) == 1 and [(b["lo"], b["hi"], b["rows"]) for b in bindings] == [
        (lo, lo + 100, 100) for lo in range(0, 400, 100)]


@pytest.mark.slow
def test_a_part_of_another_model_is_never_resumed(tmp_path):
    """sweep.json removed, the file's values changed, and the old parts copied back with another run's
    sweep.json: before, the parts were kept ("10 of 10 chunks kept") and the dataset mixed two models."""
    other = with_values(MODEL, {"c0": 3e4}, source="t")
    run(other, SPECS["a"], tmp_path / "old", checks=0, threads=1)
    run(MODEL, SPECS["a"], tmp_path / "new", checks=0, threads=1)
    want = load_designs(tmp_path / "new")
    for part in (tmp_path / "old" / "designs.parquet").glob("part-*.parquet"):  # the old model's parts
        shutil.copy(part, tmp_path / "new" / "designs.parquet" / part.name)
    res = run(MODEL, SPECS["a"], tmp_path / "new", checks=0, threads=1)
    assert res.resumed == 0 and res.recomputed == 4
    assert _same(load_designs(tmp_path / "new"), want)


DAMAGE = st.lists(st.sampled_from(["drop_json", "garbage_json", "other_json", "truncate", "garbage_part",
                                   "swap", "foreign_part", "drop_part", "empty_part"]), min_size=1, max_size=4)


@pytest.mark.slow
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                 HealthCheck.too_slow])
@given(damage=DAMAGE, then=st.sampled_from(["a", "b"]), force=st.booleans(), pick=st.integers(0, 3))
def test_resume_after_random_damage_never_yields_a_mixed_dataset(tmp_path_factory, damage, then, force, pick):
    tmp = tmp_path_factory.mktemp("r")
    base = tmp_path_factory.getbasetemp()
    fresh = {k: _fresh(base, k) for k in SPECS}
    out = tmp / "s"
    run(MODEL, SPECS["a"], out, checks=0, threads=1)
    parts = sorted((out / "designs.parquet").glob("part-*.parquet"))
    foreign = sorted((base / "fresh-b" / "designs.parquet").glob("part-*.parquet"))
    for d in damage:
        p = parts[pick]
        if d == "drop_json":
            (out / "sweep.json").unlink(missing_ok=True)
        elif d == "garbage_json":
            (out / "sweep.json").write_bytes(b"\xff{not json")
        elif d == "other_json":
            shutil.copy(base / "fresh-b" / "sweep.json", out / "sweep.json")
        elif d in ("truncate", "empty_part") and p.exists():
            data = p.read_bytes()
            p.write_bytes(data[: len(data) // 2] if d == "truncate" else b"")
        elif d == "garbage_part":
            p.write_bytes(b"PAR1" + bytes(range(256)) * 8 + b"PAR1")
        elif d == "swap" and parts[0].exists() and parts[3].exists():
            a, b = parts[0].read_bytes(), parts[3].read_bytes()
            parts[0].write_bytes(b)
            parts[3].write_bytes(a)
        elif d == "foreign_part":
            shutil.copy(foreign[pick], p)
        elif d == "drop_part":
            p.unlink(missing_ok=True)
    try:
        run(MODEL, SPECS[then], out, checks=0, threads=1, force=force)
    except derive.DeriveError as exc:  # refused in one line, a bad-input or output-location error
        assert exc.exit_code in (2, 5) and "\n" not in str(exc), exc
        return
    assert _same(load_designs(out), fresh[then])  # exactly the current run's dataset, nothing of another


@pytest.mark.parametrize("text", ["{", "[]", '{"axes": [], "method": "grid", "tolerances": [], "model": 3}', "\x00"])
def test_a_bad_sweep_json_is_refused_in_one_line(tmp_path, text):
    out = tmp_path / "s"
    run(MODEL, SPECS["a"], out, checks=0, threads=1)
    (out / "sweep.json").write_text(text, encoding="utf-8")
    with pytest.raises(derive.OutputError, match="no sweep.json of a sweep") as exc:
        run(MODEL, SPECS["a"], out, checks=0, threads=1)
    assert "\n" not in str(exc.value)


def _flip(part: Path, at: int, mask: int = 0x01) -> None:
    data = bytearray(part.read_bytes())
    data[at] ^= mask
    part.write_bytes(bytes(data))


@pytest.mark.slow
@pytest.mark.parametrize("damage", ["one_byte", "page_header"])
def test_a_part_with_damaged_data_and_an_intact_footer_is_recomputed(tmp_path, damage):
    """The binding lives in the footer: a part whose data pages were damaged but whose footer was intact was
    kept on resume. One flipped byte in a page gave a silently wrong dataset; a damaged page header exited 70
    (OSError: Couldn't deserialize thrift) when the report read it."""
    out = tmp_path / "s"
    run(MODEL, SPECS["a"], out, checks=0, threads=1)
    want = load_designs(out)
    part = sorted((out / "designs.parquet").glob("part-*.parquet"))[1]
    assert part_binding(part, whole=True) is not None
    if damage == "one_byte":
        _flip(part, 300)
    else:
        for at in range(200, 1400):
            _flip(part, at, 0x5A)
    assert part_binding(part) is not None  # the footer alone still binds it
    res = run(MODEL, SPECS["a"], out, checks=0, threads=1)
    assert (res.resumed, res.recomputed) == (3, 1)
    assert _same(load_designs(out), want)
