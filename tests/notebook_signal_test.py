"""A notebook of a file with a measured record (``shape = "signal"``): the record's CSV is found from wherever the
notebook is written and moved to, because the parameter file names it relative to itself (the notebook, in turn,
names the parameter file relative to itself: tests/notebook_test.py). Built, not executed: the parameters cell and
``load_params`` are what the kernel runs first, in the notebook's folder."""
from __future__ import annotations

import shutil
from pathlib import Path

import nbformat
import numpy as np
import pytest

import derive
from derive.outputs.notebook import build, load_params

RECORD_FILE = (Path(__file__).parent / "data" / "engine_on_body.toml").read_text() + """
[[variants]]
name = "road"
loads = [{ kind = "base_acceleration", shape = "signal", file = "data/road.csv" }]
[analysis]
t_end = 0.2
"""


@pytest.mark.slow  # three analyses of a record: ~3 s
def test_a_moved_notebook_finds_the_parameter_file_and_its_record(tmp_path, monkeypatch):
    models = tmp_path / "project" / "models"
    (models / "data").mkdir(parents=True)
    t = np.linspace(0.0, 0.1, 201)
    np.savetxt(models / "data" / "road.csv", np.c_[t, 4.9 * np.sin(2 * np.pi * 12 * t)], delimiter=",",
               header="t,a", comments="")
    (models / "mount.toml").write_text(RECORD_FILE)
    nbdir = tmp_path / "project" / "notebooks"
    nbdir.mkdir()
    monkeypatch.chdir(tmp_path / "project")
    nb = build(derive.load("models/mount.toml"), where=nbdir)
    nbformat.write(nb, str(nbdir / "mount.ipynb"))
    moved = tmp_path / "elsewhere"
    shutil.copytree(tmp_path / "project", moved)
    monkeypatch.chdir(moved / "notebooks")  # Jupyter starts the kernel in the notebook's folder
    cell = next(c for c in nbformat.read(str(moved / "notebooks" / "mount.ipynb"), as_version=4).cells
                if "parameters" in c.metadata.get("tags", []))
    scope: dict = {}
    exec(cell.source, scope)  # the notebook's own parameters cell (our generated text, not a user's file)
    model = load_params(scope["params"], scope["overrides"])
    got = derive.analyze(model).load_cases["road"]
    # the record read from the moved copy: the same peaks as the original file analysed where it was written
    want = derive.analyze(derive.load(tmp_path / "project" / "models" / "mount.toml")).load_cases["road"]
    assert [p.relative_displacement for p in got.peaks] == [p.relative_displacement for p in want.peaks]
    assert got.peaks[0].relative_displacement > 0
    (tmp_path / "project" / "models" / "data" / "road.csv").unlink()  # and it was the moved copy that was read
    again = derive.analyze(load_params(scope["params"], scope["overrides"])).load_cases["road"]
    assert again.peaks[0].relative_displacement == got.peaks[0].relative_displacement
