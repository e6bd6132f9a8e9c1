"""The report: templates, golden snippets, escaping, PDF, and the committed paper report being current."""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import derive
from derive.outputs.report import render, templates_dir, write_report

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = Path(__file__).parent / "golden"
DATA = Path(__file__).parent / "data"
HAVE_TEX = shutil.which("latexmk") is not None and shutil.which("pdftotext") is not None
needs_tex = pytest.mark.skipif(not HAVE_TEX and not os.environ.get("CI"), reason="TeX Live not installed")


def test_every_template_resolves():
    d = templates_dir()
    for name in ("report.md.j2", "report.tex.j2"):
        assert (d / name).is_file()


@pytest.mark.slow
def test_installed_templates_resolve_through_the_package(tmp_path):
    """Outside the checkout (cwd elsewhere), the installed package must carry and find its templates and preset."""
    code = ("import derive, derive.outputs.report as r; p = r.templates_dir(); print(derive.__file__); print(p); "
            "print(derive.core.model.preset_path('paper'))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path,
                         env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"})
    if res.returncode != 0 and "No module named 'derive'" in res.stderr:
        pytest.skip("derive is not installed in this environment")
    assert res.returncode == 0, res.stderr
    pkg, tdir, preset = (Path(x) for x in res.stdout.split())
    assert (tdir / "report.md.j2").is_file() and (tdir / "report.tex.j2").is_file() and preset.is_file()
    if ROOT not in pkg.parents:  # a real (non-editable) install: the templates came with the package
        assert ROOT not in tdir.parents


def _section(text: str, start: str, end: str) -> str:
    i = text.index(start)
    return text[i: text.index(end, i + len(start))]


def _golden(name: str, got: str):
    path = GOLDEN / name
    if os.environ.get("DERIVE_UPDATE_GOLDEN"):
        path.write_text(got, encoding="utf-8")
    assert got == path.read_text(encoding="utf-8"), f"{name} changed; rerun with DERIVE_UPDATE_GOLDEN=1 if intended"


@pytest.fixture(scope="module")
def rendered(paper_analysis):
    return {fmt: render(paper_analysis, fmt) for fmt in ("md", "tex")}


@pytest.mark.slow
def test_golden_equations_of_motion(rendered):
    _golden("paper_eom.md", _section(rendered["md"], "## 2. Equations of motion", "## 3."))
    _golden("paper_eom.tex", _section(rendered["tex"], r"\section{Equations of motion}", r"\section{"))


def test_golden_stability_table(rendered):
    _golden("paper_stability.md", _section(rendered["md"], "| test | proves |", "## 5."))
    _golden("paper_stability.tex", _section(rendered["tex"], r"test & proves", r"\section{Solutions}"))


def test_markdown_math_is_github_friendly(rendered):
    md = rendered["md"]
    fences = md.count("```math") + md.count("```toml")  # maths, and the parameter file check-paper found
    assert fences == md.count("```") // 2  # every fenced block is maths or TOML, all closed
    assert "\\begin{aligned}" in md and "DERIVEPH" not in md


@pytest.fixture(scope="module")
def special_report(tmp_path_factory):
    model = derive.load(DATA / "special_chars.toml")
    out = tmp_path_factory.mktemp("special") / "r"
    fmts = ("md", "tex", "pdf") if HAVE_TEX else ("md", "tex")
    write_report(derive.analyze(model), out, fmts)
    return model, out


@pytest.mark.slow
def test_special_characters_are_escaped_in_markdown(special_report):
    model, out = special_report
    md = (out / "report.md").read_text()
    assert "<b>" not in md and "&lt;b&gt;" in md
    assert md.splitlines()[0].startswith("# Mount \\_ % \\$ &amp; \\# \\{ \\} \\\\ \\~ \\^")


@needs_tex
def test_special_characters_compile_and_print_literally(special_report):
    model, out = special_report
    tex = (out / "report.tex").read_text()
    assert r"\input{/etc/passwd}" not in tex and r"\textbackslash{}input\{/etc/passwd\}" in tex
    text = subprocess.run(["pdftotext", "-layout", str(out / "report.pdf"), "-"], capture_output=True, text=True,
                          check=True).stdout
    flat = re.sub(r"\s+", " ", text)
    assert r"Mount _ % $ & # { } \ ~ ^ \input{/etc/passwd} <b>bold</b>" in flat
    for name in ("m_1%", "M$&#", "case_#1 & {2}"):
        assert name in flat, name
    assert "root:" not in text  # /etc/passwd was not read


@pytest.mark.slow
def test_three_mass_report(three_report):
    out, files = three_report
    names = {p.name for p in files}
    assert {"report.md", "report.tex", "results.json", "afc.svg", "afc.pdf", "time_v2.svg"} <= names
    md = (out / "report.md").read_text()
    assert "x_{3}" in md and "Variant road" in md


@pytest.fixture(scope="module")
def paper_md(paper_analysis, tmp_path_factory):
    """The paper's Markdown report, written once by ``write_report``; tests copy it (a report folder as derive
    leaves it) instead of waiting for its figures again, and never write into it."""
    out = tmp_path_factory.mktemp("paper_md") / "r"
    write_report(paper_analysis, out, ("md",))
    return out


@pytest.mark.slow
def test_report_refuses_a_foreign_folder_and_is_atomic(paper_analysis, paper_md, tmp_path):
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "thesis.docx").write_text("precious")
    with pytest.raises(derive.OutputError, match="--force"):
        write_report(paper_analysis, foreign, ("md",))
    assert (foreign / "thesis.docx").read_text() == "precious"
    out = tmp_path / "r"
    shutil.copytree(paper_md, out)  # the report write_report(paper_analysis, out, ("md",)) leaves
    before = (out / "report.md").read_bytes()
    import derive.outputs.report as rep

    def boom(*a, **k):
        raise derive.RenderError("simulated failure")

    orig = rep.render
    rep.render = boom
    try:
        with pytest.raises(derive.RenderError):
            write_report(paper_analysis, out, ("md",))
    finally:
        rep.render = orig
    assert (out / "report.md").read_bytes() == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".derive-")]


@pytest.mark.slow
def test_a_failed_move_puts_the_previous_report_back(paper_analysis, paper_md, tmp_path, monkeypatch):
    out = tmp_path / "r"
    shutil.copytree(paper_md, out)  # the report write_report(paper_analysis, out, ("md",)) leaves
    before = {p.name: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    real = Path.rename

    def rename(self, target):
        if self.name.startswith(".derive-") and not self.name.startswith(".derive-old-"):
            raise PermissionError(13, "Permission denied", str(self))  # the new report cannot move in
        return real(self, target)

    monkeypatch.setattr(Path, "rename", rename)
    with pytest.raises(derive.OutputError, match=r"r: cannot write the report: Permission denied"):
        write_report(paper_analysis, out, ("md",), title="the new one")
    assert {p.name: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    assert sorted(x.name for x in tmp_path.iterdir()) == ["r"]


@pytest.mark.slow
def test_a_stop_during_the_move_takes_effect_after_it(paper_analysis, paper_md, tmp_path, monkeypatch):
    """SIGTERM between moving the old report aside and the new one in: held back, so one report is in place."""
    import signal

    out = tmp_path / "r"
    shutil.copytree(paper_md, out)  # the report write_report(paper_analysis, out, ("md",)) leaves
    real = Path.rename
    moves = []

    def rename(self, target):
        moves.append(Path(target).name)
        if self == out:  # the previous report moves aside: the signal arrives now
            os.kill(os.getpid(), signal.SIGTERM)
        return real(self, target)

    def stop(*_):
        raise SystemExit(143)

    monkeypatch.setattr(Path, "rename", rename)
    previous = signal.signal(signal.SIGTERM, stop)
    try:
        with pytest.raises(SystemExit):
            write_report(paper_analysis, out, ("md",), title="the new one")
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert moves[-1] == "r", moves  # the stop took effect after the new report moved in
    assert "the new one" in (out / "report.md").read_text(), moves
    assert sorted(x.name for x in tmp_path.iterdir()) == ["r"]


@needs_tex
def _committed_is_current(out: Path, name: str) -> Path:
    """Compares every file of reports/<name> with ``out``, a fresh ``derive report <name>`` (the worker's
    shared build, :func:`conftest.preset_report`, whose LaTeX log and build record are not the report's);
    the PDF by its text."""
    committed = ROOT / "reports" / name
    made = [p for p in sorted(out.rglob("*")) if p.is_file() and p.suffix != ".ipynb"
            and p.relative_to(out).parts[0] not in ("_latex", "_build.json")]
    assert {p.relative_to(out) for p in made} >= {Path("report.md"), Path("report.tex"), Path("report.pdf"),
                                                  Path("results.json")}
    for p in made:
        rel = p.relative_to(out)
        ref = committed / rel
        assert ref.exists(), f"reports/{name}/{rel} is missing: regenerate with 'derive report {name}'"
        if p.suffix == ".pdf" and rel.parent == Path("."):
            got = subprocess.run(["pdftotext", str(p), "-"], capture_output=True, text=True).stdout
            want = subprocess.run(["pdftotext", str(ref), "-"], capture_output=True, text=True).stdout
            assert got == want, f"reports/{name}/{rel} text differs from a fresh report"
        else:
            assert p.read_bytes() == ref.read_bytes(), f"reports/{name}/{rel} differs from a fresh 'derive report'"
    return out


@pytest.mark.slow
def test_committed_hydromount_report_is_current(preset_report):
    out = _committed_is_current(preset_report("hydromount"), "hydromount")
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "massless node" in md and "inerter" in md and "order 4" in md


@pytest.mark.slow
def test_committed_paper_report_is_current(preset_report):
    """Regenerates reports/paper and compares every committed file (PDF by its text)."""
    out = _committed_is_current(preset_report("paper"), "paper")
    text = subprocess.run(["pdftotext", str(out / "report.pdf"), "-"], capture_output=True, text=True).stdout
    flat = re.sub(r"\s+", " ", text)
    for key in ("17882500", "312571.4286", "764.885", "50896.8", "82.1062", "9.3158", "5463.49",
                "\u2212312514.2083", "\u22120.07572934559", "24267.38", "4000.028"):
        assert key in flat, key


@pytest.mark.slow
def test_default_format_without_tex_writes_md_and_tex(tmp_path, monkeypatch, capsys, one_mass):
    import shutil as _sh

    from derive.cli import main

    real = _sh.which
    monkeypatch.setattr(_sh, "which", lambda name, *a, **k: None if name == "latexmk" else real(name, *a, **k))
    # the one-mass model: what is checked is the choice of formats, the same for any file, at the least cost
    assert main(["report", str(one_mass), "--out", str(tmp_path / "r")]) == 0
    err = capsys.readouterr().err
    assert "latexmk not found" in err
    assert (tmp_path / "r" / "report.md").exists() and (tmp_path / "r" / "report.tex").exists()
    assert not (tmp_path / "r" / "report.pdf").exists()
    with pytest.raises(derive.RenderError, match="latexmk is not installed"):
        write_report(derive.analyze(derive.load(one_mass)), tmp_path / "p", ("pdf",))


@pytest.mark.slow
def test_a_report_in_fewer_formats_keeps_what_it_does_not_rewrite(three_analysis, three_report, tmp_path):
    """Before: `derive report --format md` into a report folder silently deleted its report.tex and report.pdf
    (and the PDF figures they use). Now they are kept, and write_report says which."""
    out = tmp_path / "r"
    shutil.copytree(three_report[0], out)  # a report folder of md and tex, as write_report wrote it
    tex = (out / "report.tex").read_bytes()
    pdf_figures = sorted(p.name for p in (out / "figures").glob("*.pdf"))
    assert pdf_figures
    (out / "report.md").write_text("old")
    files = write_report(three_analysis, out, ("md",))
    assert (out / "report.tex").read_bytes() == tex and (out / "report.md").read_text() != "old"
    assert sorted(p.name for p in (out / "figures").glob("*.pdf")) == pdf_figures
    assert files.kept == ("report.tex", *(f"figures/{n}" for n in pdf_figures))
    assert files.kept == write_report(three_analysis, out, ("md",)).kept  # kept again, not lost on the next run
    assert write_report(three_analysis, out, ("md", "tex")).kept == ()  # everything rewritten: nothing kept
    (out / "notes.txt").write_text("mine")  # the replace rules stand: a foreign file is never replaced
    with pytest.raises(derive.OutputError, match="notes.txt"):
        write_report(three_analysis, out, ("md",))


@pytest.mark.slow
def test_the_command_says_in_one_line_what_it_kept(tmp_path, monkeypatch, capsys):
    from derive.cli import main  # the command in this process: what it prints is all that is checked

    monkeypatch.chdir(tmp_path)
    out = tmp_path / "r"
    cmd = ["report", "--out", str(out), "--format"]
    assert main(cmd + ["md,tex"]) == 0, capsys.readouterr().err
    capsys.readouterr()
    assert main(cmd + ["md"]) == 0
    res = capsys.readouterr()
    said = [ln for ln in res.err.splitlines() if "kept" in ln]
    assert len(said) == 1 and said[0].startswith("derive: kept report.tex and ") and "--format md" in said[0], res.err
    assert "(report.md, results.json)" in res.out and (out / "report.tex").is_file()
