"""derive sweep (issue 20): it replaces only what it wrote, and no name a user gives reaches a path, a link or
TeX unescaped."""
from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest

import derive
from derive.cli import main
from derive.core.model import preset_path
from derive.guard import is_sweep_manifest
from derive.outputs import render
from derive.sweep import load_designs
from derive.sweep.run import run
from derive.sweep.spec import spec_from

HAS_TEX = shutil.which("latexmk") is not None
SAFE_FIGURE = re.compile(r"^(region|study)_[A-Za-z][A-Za-z0-9_]*\.(svg|pdf)$|^tolerance\.(svg|pdf)$")


def _paper_text() -> str:
    text = preset_path("paper").read_text(encoding="utf-8")
    return text[: text.index("[sweep]")]


def _file_with_name(tmp_path: Path, name: str, title: str | None = None) -> Path:
    """The paper's parameters with the spring c1 renamed ``name`` (a TOML literal string: no escapes)."""
    text = _paper_text().replace('name = "c1"', f"name = '{name}'")
    if title is not None:
        text = re.sub(r'^title = .*$', f"title = '{title}'", text, count=1, flags=re.M)
    f = tmp_path / "p.toml"
    f.write_text(text, encoding="utf-8")
    assert dict(derive.load(f).values()).keys() >= {name}  # a name the parameter rules allow
    return f


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("derive: error: ") and "\n" not in err, err
    return err


# --------------------------------------------------------------------------- what the sweep may replace

@pytest.mark.parametrize("mine", ["best.toml", "sweep.md", "sweep.tex", "sweep.pdf"])
def test_a_users_file_of_a_sweep_name_in_an_unmarked_folder_is_never_replaced(tmp_path, capsys, mine):
    out = tmp_path / "s"
    out.mkdir()
    (out / mine).write_text("mine", encoding="utf-8")
    code = main(["sweep", "paper", "--vary", "b=1e3:1e5:3", "--out", str(out), "--format", "md",
                 "--minimize", "peak_transmissibility"])
    assert code == 5
    assert "no sweep.json" in _one_line_error(capsys)
    assert [p.name for p in out.iterdir()] == [mine] and (out / mine).read_text(encoding="utf-8") == "mine"


def test_a_folder_holding_another_file_is_refused_even_with_force(tmp_path, capsys):
    out = tmp_path / "s"
    out.mkdir()
    (out / "notes.txt").write_text("mine", encoding="utf-8")
    (out / "sweep.md").write_text("mine", encoding="utf-8")
    assert main(["sweep", "paper", "--vary", "b=1e3:1e5:3", "--out", str(out), "--format", "md", "--force"]) == 5
    assert "notes.txt" in _one_line_error(capsys)
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt", "sweep.md"]
    assert (out / "sweep.md").read_text(encoding="utf-8") == "mine"


def test_a_sweep_json_that_is_not_derives_is_no_marker(tmp_path, capsys):
    out = tmp_path / "s"
    out.mkdir()
    (out / "sweep.json").write_text('{"mine": true}', encoding="utf-8")
    (out / "sweep.md").write_text("mine", encoding="utf-8")
    assert not is_sweep_manifest(out / "sweep.json")
    assert main(["sweep", "paper", "--vary", "b=1e3:1e5:3", "--out", str(out), "--format", "md"]) == 5
    _one_line_error(capsys)
    assert (out / "sweep.md").read_text(encoding="utf-8") == "mine"


def test_the_library_run_follows_the_same_rules(tmp_path):
    model = derive.preset()
    spec = spec_from(None, set(model.values()), source="t", vary=["b=1e3:1e5:3"])
    out = tmp_path / "s"
    out.mkdir()
    (out / "sweep.md").write_text("mine", encoding="utf-8")
    with pytest.raises(derive.OutputError, match="no sweep.json"):
        run(model, spec, out)
    assert [p.name for p in out.iterdir()] == ["sweep.md"]


@pytest.mark.slow
def test_the_sweep_writes_its_marker_first_and_resumes_its_own_folder(tmp_path, capsys):
    out = tmp_path / "s"
    args = ["sweep", "paper", "--vary", "b=1e3:1e5:3", "--out", str(out), "--format", "md"]
    assert main(args) == 0
    assert is_sweep_manifest(out / "sweep.json")
    assert main(args) == 0  # its own folder: resumed, the report written again
    assert "chunks kept from before" in capsys.readouterr().err


@pytest.mark.slow
def test_force_replaces_an_unmarked_folder_of_sweep_files_and_never_resumes_its_parts(tmp_path):
    first, out = tmp_path / "first", tmp_path / "s"
    assert main(["sweep", "paper", "--vary", "b=1e3:1e5:4", "--out", str(first), "--format", "md"]) == 0
    shutil.copytree(first, out)
    (out / "sweep.json").unlink()  # derive's files, the marker lost
    args = ["sweep", "paper", "--vary", "c1=500:5000:3", "--out", str(out), "--format", "md"]
    assert main(args) == 5
    assert main([*args, "--force"]) == 0
    cols = load_designs(out)
    assert len(cols["design"]) == 3 and "c1" in cols and "b" not in cols  # the old parts are gone
    assert is_sweep_manifest(out / "sweep.json")


# --------------------------------------------------------------------------- names into paths, links, TeX

NAMES = ["x)[click](javascript:alert(1))(", r"x\csname @@input\endcsname", "a/b", "../up", "αβγ", "k $x$ `y`"]


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("axes", [1, 2])
def test_a_varied_name_never_reaches_a_path_a_link_or_tex_unescaped(tmp_path, name, axes):
    f = _file_with_name(tmp_path, name)
    out = tmp_path / "s"
    vary = ["--vary", f"{name}=500:5000:3"] + (["--vary", "b=1e3:1e5:3"] if axes == 2 else [])
    assert main(["sweep", str(f), *vary, "--out", str(out), "--format", "md,tex"]) == 0
    figures = sorted(p.name for p in (out / "figures").iterdir())
    assert figures and all(SAFE_FIGURE.match(n) for n in figures), figures
    md = (out / "sweep.md").read_text(encoding="utf-8")
    targets = re.findall(r"(?<!\\)\]\(([^)]*)\)", md)  # links: an unescaped ] then (
    assert targets and all(t.startswith("figures/") and SAFE_FIGURE.match(t[8:]) for t in targets), targets
    assert not re.search(r"(?<!\\)\]\(javascript", md) and "<a " not in md
    tex = (out / "sweep.tex").read_text(encoding="utf-8")
    graphics = re.findall(r"\\includegraphics\[[^]]*\]\{([^}]*)\}", tex)
    assert graphics and all(g.startswith("figures/") and SAFE_FIGURE.match(g[8:]) for g in graphics), graphics
    assert "\\csname" not in tex and "\\endcsname" not in tex  # escaped: \textbackslash{}csname
    for fig in graphics:
        assert (out / fig).is_file()


@pytest.mark.slow
@pytest.mark.skipif(not HAS_TEX, reason="needs TeX Live")
@pytest.mark.parametrize("name,title", [(r"x\csname @@input\endcsname", None), ("αβγ", "Гидроопора")])
def test_the_pdf_of_such_a_sweep_is_made_greek_and_cyrillic_by_lualatex(tmp_path, name, title):
    f = _file_with_name(tmp_path, name, title)
    out = tmp_path / "s"
    assert main(["sweep", str(f), "--vary", f"{name}=500:5000:3", "--vary", "b=1e3:1e5:3", "--out", str(out),
                 "--format", "md,tex,pdf"]) == 0
    assert (out / "sweep.pdf").stat().st_size > 10_000
    preamble = (out / "sweep.tex").read_text(encoding="utf-8").split(r"\begin{document}")[0]
    assert ("fontspec" in preamble) == (title is not None)
    assert sorted(p.name for p in out.iterdir()) == ["designs.parquet", "figures", "sweep.json", "sweep.md",
                                                     "sweep.pdf", "sweep.tex"]  # no LaTeX byproducts


@pytest.mark.slow
def test_a_greek_or_cyrillic_text_chooses_the_unicode_preamble(tmp_path):
    f = _file_with_name(tmp_path, "αβγ")
    out = tmp_path / "s"
    assert main(["sweep", str(f), "--vary", "αβγ=500:5000:3", "--out", str(out), "--format", "tex"]) == 0
    tex = (out / "sweep.tex").read_text(encoding="utf-8")
    assert render.font_preamble(True) in tex and r"\usepackage[utf8]{inputenc}" not in tex
    assert main(["sweep", "paper", "--vary", "b=1e3:1e5:3", "--out", str(tmp_path / "p"), "--format", "tex"]) == 0
    assert render.font_preamble(False) in (tmp_path / "p" / "sweep.tex").read_text(encoding="utf-8")


# --------------------------------------------------------------------------- the varied names are checked

@pytest.mark.parametrize("flag,value,hint", [
    ("--vary", "bb=1:2", "did you mean 'b'?"),
    ("--tolerance", "c00=5", "did you mean 'c0'?"),
    ("--vary", "zzz=1:2", "(parameters: b, b1, c0, c1, m1, m2)"),
    ("--tolerance", "zzz=5", "(parameters: b, b1, c0, c1, m1, m2)"),
    ("--vary", "b\x1b[31m=1:2", "unknown parameter"),
    ("--seed", "-1", "must be a non-negative integer"),
])
def test_names_that_are_not_parameters_are_one_line_exit_2(tmp_path, capsys, flag, value, hint):
    out = tmp_path / "s"
    assert main(["sweep", "paper", flag, value, "--out", str(out), "--format", "md"]) == 2
    err = _one_line_error(capsys)
    assert hint in err and f"{flag}: " in err and f"{flag}: {flag}" not in err, err
    assert "\x1b" not in err
    assert not out.exists()


@pytest.mark.parametrize("table,rule", [
    ('seed = "x"', "sweep.seed: must be a non-negative integer"),
    ('vary = ["b=1:2", "b=3:4"]', "varied twice"),
    ('tolerance = ["c0=5", "c0=6"]', "given a tolerance twice"),
    ('vary = [3]', "sweep.vary[0]: must be a"),
    ('vary = ["bx=1:2"]', "unknown parameter 'bx'"),
])
def test_the_sweep_table_is_checked_when_the_file_is_read(tmp_path, capsys, table, rule):
    f = tmp_path / "p.toml"
    f.write_text(_paper_text() + f"\n[sweep]\n{table}\n", encoding="utf-8")
    assert main(["analyze", str(f)]) == 2
    assert rule in _one_line_error(capsys)


# --------------------------------------------------------------------------- rendering

def test_the_templates_are_strict_and_text_is_escaped():
    with pytest.raises(derive.RenderError, match="sweep.md.j2"):
        render.render_template("sweep.md.j2", "md", {})
    env = render.environment("tex")
    assert env.filters["text"](r"\input{x}") == r"\textbackslash{}input\{x\}"
    assert env.filters["num_or_dash"](float("nan")) == "--" and env.filters["num"](2.5) == "2.5"


def test_the_sweep_and_the_report_choose_their_fonts_alike():
    """One preamble logic: both LaTeX templates take their fonts from render.font_preamble."""
    for name in ("sweep.tex.j2", "report.tex.j2"):
        text = (render.templates_dir() / name).read_text(encoding="utf-8")
        assert r"\VAR{font_preamble(unicode)}" in text.split(r"\begin{document}")[0], name
    assert "fontspec" in render.font_preamble(True) and "fontspec" not in render.font_preamble(False)


@pytest.mark.skipif(not HAS_TEX, reason="needs TeX Live")
def test_latex_errors_are_one_line_and_leave_nothing_behind_and_tex_reads_nothing_outside(tmp_path):
    (tmp_path / "bad.tex").write_text("\\documentclass{article}\\begin{document}\\undefinedmacro\\end{document}\n")
    with pytest.raises(derive.RenderError, match=r"LaTeX failed on bad.tex: ! Undefined control sequence"):
        render.compile_pdf(tmp_path, "bad")
    (tmp_path / "peek.tex").write_text("\\documentclass{article}\\begin{document}\\input{/etc/hostname}"
                                       "\\end{document}\n")
    with pytest.raises(derive.RenderError, match="LaTeX failed on peek.tex"):
        render.compile_pdf(tmp_path, "peek")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.tex", "peek.tex"]


def test_a_description_left_by_the_run_is_derives_marker(tmp_path):
    model = derive.preset()
    spec = spec_from(None, set(model.values()), source="t", vary=["b=1e3:1e5:3"])
    run(model, spec, tmp_path / "s", checks=0)
    desc = json.loads((tmp_path / "s" / "sweep.json").read_text(encoding="utf-8"))
    assert desc["axes"][0]["name"] == "b" and is_sweep_manifest(tmp_path / "s" / "sweep.json")


# -- sizes are bounded before anything is allocated (issue 20) ------------------------------------------------

def test_four_axes_of_65536_points_are_counted_exactly_and_refused(capsys):
    """65536**4 = 2**64 wrapped to 0 in int64, passed the limit and ended in exit 70 (reproduced first)."""
    vary = ["b=1e3:1e5:65536", "c1=500:5000:65536", "c0=1e4:3e4:65536", "m2=50:90:65536"]
    model = derive.preset()
    assert spec_from(None, set(model.values()), source="x", vary=vary, has_scheduler=True).size == 2**64
    args = ["sweep", "paper"] + [a for v in vary for a in ("--vary", v)] + ["--out", "never-written"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "1.84e+19 designs" in err and "more than 1e+08" in err
    assert not Path("never-written").exists()


@pytest.mark.slow
def test_report_evaluates_a_large_sweep_table_on_a_bounded_grid(tmp_path):
    """A file whose [sweep] asks for 1e7 designs: derive report built them all in memory (2.3 GB); now at
    most REPORT_DESIGNS, on a coarser grid over the same ranges, and the report says how many of how many."""
    from derive.sweep.report import REPORT_DESIGNS, bounded, report_section
    from derive.outputs.report import render

    f = tmp_path / "big.toml"
    f.write_text(_paper_text() + '[sweep]\nvary = ["b=1e3:1e5:4000:log", "c1=500:5000:2500"]\n', encoding="utf-8")
    model = derive.load(f)
    sec = report_section(model)
    assert sec["designs"] == 10_000_000 and 0 < sec["evaluated"] <= REPORT_DESIGNS
    assert [ax["n"] for ax in sec["axes"]] == [4000, 2500]  # the file's own axes are reported
    spec = spec_from(json.loads(model.sweep), set(model.values()), source=str(f), has_scheduler=True)
    coarse = bounded(spec)
    assert [(a.lo, a.hi, a.log) for a in coarse.axes] == [(a.lo, a.hi, a.log) for a in spec.axes]
    text = render(derive.analyze(model), "md")
    assert f"the report evaluates {sec['evaluated']} of them" in text


@pytest.mark.parametrize("extra", [["--workers", "256"], ["--workers", "0"],
                                   ["--workers", "1", "--scheduler", "tcp://127.0.0.1:8786"]])
def test_workers_are_bounded_by_the_cores_and_exclude_a_scheduler(extra, capsys, tmp_path):
    """--workers 256 was accepted on a 2-core machine (0.2-0.3 GB a process); with --scheduler it was ignored."""
    import os

    if extra[1] == "256" and (os.cpu_count() or 1) >= 256:
        pytest.skip("a machine with 256 cores")
    assert main(["sweep", "paper", "--vary", "b=1e3:1e5:3", "--out", str(tmp_path / "s"), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("derive: ") and "--workers" in err
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize("name", ["stable", "design", "W_min", "amp_I_x1_eta"])
def test_a_varied_name_that_is_a_column_is_refused_in_one_line(name, tmp_path, capsys):
    """An element named like a column (stable, design, ...) gave exit 70: the varied column overwrote the metric
    and the run's check against derive.analyze failed (reproduced first)."""
    f = _file_with_name(tmp_path, name)
    assert main(["sweep", str(f), "--vary", f"{name}=500:5000:3", "--out", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "is also a column of the sweep's dataset" in err
    assert main(["sweep", str(f), "--tolerance", f"{name}=5", "--out", str(tmp_path / "t")]) == 2
    assert "is also a column" in capsys.readouterr().err
