"""The README's table of every parameter-file key against the reader: each key the table lists is accepted
where the table puts it, and each key the reader accepts is in the table (issue 19)."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from derive.core import model as md
from derive.core.sweep_schema import TABLE_KEYS
from derive.errors import DeriveError

README = Path(__file__).parent.parent / "README.md"

#: where a key of the table lives (its prefix in the README) and the reader's keys there
GROUPS = {"": md._TOP_KEYS, "elements[].": md._ELEMENT_KEYS, "variants[].": md._VARIANT_KEYS,
          "variants[].loads[].": md._LOAD_KEYS, "variants[].initial.": ("x", "v"),
          "impedance.": md._IMPEDANCE_KEYS, "analysis.": md._ANALYSIS_KEYS, "sweep.": TABLE_KEYS}

BASE = """
title = "t"
[masses]
m1 = 1.0
[[elements]]
name = "c1"
kind = "spring"
between = ["base", "m1"]
value = 100.0
[[variants]]
name = "I"
loads = [ { kind = "force", on = "m1", amplitude = 1.0, omega = 3.0 } ]
[impedance]
[analysis]
[sweep]
vary = ["c1=50:150:3"]
"""


def _table_keys() -> list[str]:
    """The first cell's keys of every row of the table under "Every key" in "## Parameter files"."""
    text = README.read_text(encoding="utf-8")
    section = text.split("## Parameter files", 1)[1].split("\n## ", 1)[0]
    rows = section.split("Every key", 1)[1].split("\n\n", 2)[1].splitlines()
    assert rows[0].startswith("| key | unit | default | rule |"), rows[0]
    return [k for row in rows[2:] for k in re.findall(r"`([^`]+)`", row.split("|")[1])]


def _split(key: str) -> tuple[str, str]:
    head, _, last = key.rpartition(".")
    return (head + "." if head else ""), last


def test_the_table_names_every_key_the_reader_accepts_and_no_other():
    keys = _table_keys()
    assert len(keys) == len(set(keys))
    documented = {_split(k) for k in keys if not k.startswith("masses.")}
    documented |= {("", "masses")} if any(k.startswith("masses.") for k in keys) else set()
    for group in ("elements", "variants"):  # a [[table]] is documented by its keys
        if any(g == f"{group}[]." for g, _ in documented):
            documented.add(("", group))
    for group in ("loads", "initial"):
        if any(g.startswith(f"variants[].{group}") for g, _ in documented):
            documented.add(("variants[].", group))
    for group in ("impedance", "analysis", "sweep"):
        if any(g == f"{group}." for g, _ in documented):
            documented.add(("", group))
    accepted = {(g, k) for g, ks in GROUPS.items() for k in ks}
    assert documented - accepted == set(), "in the README, not accepted by the reader"
    assert accepted - documented == set(), "accepted by the reader, missing from the README's table"


def _with(key: str) -> str:
    """BASE with ``key`` set to a value of the wrong kind (an array) where the table puts it."""
    group, k = _split(key)
    line = f"{k} = [[]]"
    if group == "":
        return f"{line}\n{BASE}"
    if group == "variants[].loads[].":
        return BASE.replace("{ kind", f"{{ {k} = [[]], kind")
    if group == "variants[].initial.":
        return BASE.replace('name = "I"', f'name = "I"\ninitial = {{ {k} = [[]] }}')
    header = {"elements[].": "[[elements]]", "variants[].": "[[variants]]", "impedance.": "[impedance]",
              "analysis.": "[analysis]", "sweep.": "[sweep]"}[group]
    return BASE.replace(header, f"{header}\n{line}", 1)


@pytest.mark.parametrize("key", [k for k in _table_keys() if not k.startswith("masses.")])
def test_every_key_of_the_table_is_read_where_the_table_puts_it(key):
    group, k = _split(key)
    if re.search(rf"^{re.escape(k)} =|[{{,] {re.escape(k)} =", BASE, re.M) and group in ("", "variants[].loads[].") \
            or (group, k) in {("elements[].", x) for x in ("name", "kind", "between", "value")} \
            or (group, k) in {("variants[].", "name"), ("variants[].", "loads"), ("sweep.", "vary")}:
        md.loads(BASE, source="f.toml")  # the base file uses it already
        return
    try:
        md.loads(_with(key), source="f.toml")
    except DeriveError as exc:
        msg = str(exc)
        assert "unknown key" not in msg and "belongs in" not in msg, msg
        assert k in msg, msg  # refused for its value, by its name


def test_an_unknown_key_is_refused_in_each_table():
    for key in ("colour", "elements[].colour", "variants[].colour", "variants[].loads[].colour",
                "variants[].initial.colour", "impedance.colour", "analysis.colour", "sweep.colour"):
        with pytest.raises(DeriveError, match="unknown key"):
            md.loads(_with(key), source="f.toml")
