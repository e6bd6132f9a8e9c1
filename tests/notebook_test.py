"""Generated notebooks: structure, live execution, papermill-style parameters, the committed one."""
from __future__ import annotations

import json
import os
from pathlib import Path

import nbformat
import pytest

import derive
from derive.core.model import with_values
from derive.outputs.notebook import build, execute

ROOT = Path(__file__).resolve().parents[1]


def _results(nb) -> dict:
    cell = next(c for c in nb.cells if "results" in c.metadata.get("tags", []))
    text = "".join(o.get("text", "") for o in cell.outputs if o.get("output_type") == "stream")
    return json.loads(text)


def test_structure(paper):
    nb = build(paper)
    nbformat.validate(nb)
    params = [c for c in nb.cells if "parameters" in c.metadata.get("tags", [])]
    assert len(params) == 1 and "overrides" in params[0].source
    code = "\n".join(c.source for c in nb.cells if c.cell_type == "code")
    assert "derive.analyze" in code and "17882500" not in code  # the API derives; no numbers are pasted in
    assert nbformat.writes(build(paper)) == nbformat.writes(nb)  # deterministic


@pytest.mark.slow
def test_paper_notebook_executes_and_matches_results(paper, paper_analysis):
    nb = execute(build(paper))
    assert _results(nb) == json.loads(derive.to_json(paper_analysis))
    assert any(o.get("output_type") == "display_data" and "image/png" in o.get("data", {})
               for c in nb.cells if c.cell_type == "code" for o in c.outputs)


@pytest.mark.slow
def test_papermill_overrides_as_a_dict(one_mass, tmp_path):
    """papermill itself (issue 13), through its API: ``overrides`` arrives as a dict and must give the
    analysis of the overridden file. The text form (papermill's ``-p overrides '{...}'``) is checked by
    :func:`test_papermill_takes_a_preset_name_and_overrides_as_json_text`. The model is one mass (the
    notebook and the injection are the same for any file; its analyses cost the least)."""
    papermill = pytest.importorskip("papermill")
    model = derive.load(one_mass)
    src, out = tmp_path / "in.ipynb", tmp_path / "out.ipynb"
    nbformat.write(build(model), str(src))
    papermill.execute_notebook(str(src), str(out), parameters={"overrides": {"k": 9.0}},
                               cwd=str(tmp_path), progress_bar=False, kernel_name="python3")
    nb = nbformat.read(str(out), as_version=4)
    injected = next(c for c in nb.cells if "injected-parameters" in c.metadata.get("tags", []))
    assert 'overrides = "' not in injected.source  # a dict, not text
    assert dict(model.values())["k"] != 9.0
    want = derive.analyze(with_values(model, {"k": 9.0}))
    assert _results(nb) == json.loads(derive.to_json(want))
    assert _results(nb)["characteristic"]["Delta"] != json.loads(derive.to_json(derive.analyze(model)))[
        "characteristic"]["Delta"]


@pytest.mark.slow
def test_failing_cell_is_named(paper):
    nb = build(paper)
    nb.cells.insert(2, nbformat.v4.new_code_cell("raise ValueError('boom')"))
    with pytest.raises(derive.RenderError, match=r"cell \[2\].*boom"):
        execute(nb)


def test_committed_paper_notebook_is_current(paper, paper_analysis):
    path = ROOT / "reports" / "paper" / "paper.ipynb"
    nb = nbformat.read(str(path), as_version=4)
    fresh = build(paper)
    assert [c.source for c in nb.cells] == [c.source for c in fresh.cells], "regenerate: derive notebook --execute"
    assert _results(nb) == json.loads(derive.to_json(paper_analysis))


@pytest.mark.slow
def test_executed_notebooks_are_the_same_bytes_whatever_the_environment(tmp_path):
    """Issue 13: run to run, across PYTHONHASHSEED, umask, a fresh matplotlib config against a warm one, time
    zone and locale (before: the kernel's stdout arrived split into a varying number of stream outputs)."""
    import subprocess
    import sys

    params = ROOT / "tests" / "data" / "three_mass.toml"
    runs = [{"PYTHONHASHSEED": "0", "TZ": "UTC", "LC_ALL": "C.UTF-8", "umask": 0o022},
            {"PYTHONHASHSEED": "4242", "TZ": "Asia/Tokyo", "LC_ALL": "C", "umask": 0o077}]
    made = []
    for k, run in enumerate(runs):
        env = {**os.environ, **{key: v for key, v in run.items() if key != "umask"}}
        if k:  # a new, empty config: the font cache is built anew (against the first run's warm one)
            env["MPLCONFIGDIR"] = str(tmp_path / "mpl")
        out = tmp_path / f"n{k}.ipynb"
        subprocess.run([sys.executable, "-m", "derive.cli", "notebook", str(params), "--execute", "--out", str(out)],
                       env=env, cwd=tmp_path, check=True, capture_output=True, timeout=300,
                       preexec_fn=lambda mask=run["umask"]: os.umask(mask))
        made.append(out.read_bytes())
    assert made[0] == made[1]
    nb = nbformat.reads(made[0].decode(), as_version=4)
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert any(o.get("output_type") == "display_data" for o in outputs)  # figures are part of what is compared


@pytest.mark.slow
def test_the_notebook_names_its_parameter_file_relative_to_itself(tmp_path, monkeypatch):
    """Before: the notebook held the absolute path of the parameter file (a path of the author's machine, broken
    once the folder is moved or shared)."""
    import shutil
    import subprocess
    import sys

    from derive.outputs.notebook import load_params

    (tmp_path / "models").mkdir()
    shutil.copy(ROOT / "derive" / "presets" / "hydromount.toml", tmp_path / "models" / "mount.toml")
    out = tmp_path / "nb" / "mount.ipynb"
    res = subprocess.run([sys.executable, "-m", "derive.cli", "notebook", "models/mount.toml", "--out", "nb/mount.ipynb"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    text = out.read_text(encoding="utf-8")
    assert str(tmp_path) not in text
    nb = nbformat.read(str(out), as_version=4)
    assert nb.metadata["derive"]["params"] == "../models/mount.toml"
    assert "params = '../models/mount.toml'" in nb.cells[1].source
    moved = tmp_path / "moved"
    shutil.copytree(tmp_path, moved, ignore=shutil.ignore_patterns("moved"))
    monkeypatch.chdir(moved / "nb")  # Jupyter starts the kernel in the notebook's folder
    assert Path(load_params("../models/mount.toml").source) == (moved / "models" / "mount.toml").absolute()
    assert load_params("../models/mount.toml", here=moved / "nb").title.startswith("Hydraulic engine mount")


def test_a_preset_by_name_and_overrides_as_text(tmp_path, monkeypatch):
    """Before: papermill's `-p params hydromount` failed with "file not found" (the name was read as a path)."""
    from derive.outputs.notebook import build, load_params

    monkeypatch.chdir(tmp_path)
    m = load_params("hydromount", '{"k_r": 2.5e5}')
    assert m.name == "hydromount" and dict(m.values())["k_r"] == 250000
    assert build(derive.preset("hydromount"), tmp_path).cells[1].source.startswith("params = 'hydromount'")
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "p.toml").write_text(PAPER_TOML)
    assert build(derive.load(tmp_path / "a" / "p.toml"), tmp_path / "b").metadata["derive"]["params"] == "../a/p.toml"
    (tmp_path / "hydromount").write_text(PAPER_TOML)  # a file of that name in the notebook's folder wins
    assert load_params("hydromount").title == derive.preset("paper").title
    with pytest.raises(derive.ParameterError, match=r"^params: 'nothing\.toml' is neither a file in .* nor a preset"):
        load_params("nothing.toml")
    with pytest.raises(derive.ParameterError, match=r"^overrides: not JSON"):
        load_params("paper", "{c0: 1}")


PAPER_TOML = (ROOT / "derive" / "presets" / "paper.toml").read_text(encoding="utf-8")


@pytest.mark.slow
def test_papermill_takes_a_preset_name_and_overrides_as_json_text(tmp_path):
    """papermill's command line: ``-p params hydromount`` is a preset's name (before: "file not found", the
    name was read as a path) and ``-p overrides '{...}'`` arrives as a string (issue 13; before:
    AttributeError: 'str' object has no 'items'). One papermill run checks both: the notebook is the paper's,
    so only the preset named gives the hydromount analysis, and only the overrides applied change its
    Delta."""
    import subprocess
    import sys

    pytest.importorskip("papermill")
    src, out = tmp_path / "in.ipynb", tmp_path / "out.ipynb"
    nbformat.write(build(derive.preset("paper"), tmp_path), str(src))
    res = subprocess.run([sys.executable, "-m", "papermill", str(src), str(out), "-p", "params", "hydromount",
                          "-p", "overrides", '{"k_r": 250000.0}', "-k", "python3", "--no-progress-bar"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    nb = nbformat.read(str(out), as_version=4)
    injected = next(c for c in nb.cells if "injected-parameters" in c.metadata.get("tags", []))
    assert 'overrides = "' in injected.source  # the text form really was text
    hydro = derive.preset("hydromount")
    assert dict(hydro.values())["k_r"] != 250000.0
    got = _results(nb)
    assert got == json.loads(derive.to_json(derive.analyze(with_values(hydro, {"k_r": 250000.0}))))
    assert got["characteristic"]["Delta"] != json.loads(derive.to_json(derive.analyze(hydro)))[
        "characteristic"]["Delta"]


def test_a_relative_parameter_file_is_found_from_a_notebook_folder_not_made_yet(tmp_path):
    """Before: `derive notebook engine.toml --out newd/x.ipynb --execute` failed in cell 2 ('../engine.toml' is
    neither a file ...): the kernel looked through newd/.., and newd did not exist yet."""
    from derive.outputs.notebook import load_params

    from derive.core.model import preset_path

    (tmp_path / "engine.toml").write_text(preset_path("paper").read_text(encoding="utf-8"), encoding="utf-8")
    m = load_params("../engine.toml", here=tmp_path / "newd")
    assert m.values() == derive.preset("paper").values()


def test_a_failed_cell_is_one_line_without_terminal_colours():
    """Before: 'notebook cell [2] failed: \\x1b[31mParameterError\\x1b[39m: ...' (the kernel's ANSI colours)."""
    import nbformat

    from derive.errors import RenderError
    from derive.outputs.notebook import _failed

    class CellExecutionError(Exception):
        pass

    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_markdown_cell("m"), nbformat.v4.new_code_cell("x", outputs=[
        nbformat.v4.new_output("error", ename="ParameterError", evalue="bad", traceback=[])])]
    with pytest.raises(RenderError) as exc:
        _failed(CellExecutionError("Traceback\n\x1b[31mParameterError\x1b[39m: params: bad"), nb, CellExecutionError)
    assert str(exc.value) == "notebook cell [1] failed: ParameterError: params: bad"
