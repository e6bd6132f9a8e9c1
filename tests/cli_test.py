"""The command line without friction (issue 19, item 4): --debug anywhere, one --format parser, messages said
once, check-paper for a reader, a full disk is an output error, a line break in a file name stays text."""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from derive import cli
from derive.errors import ParameterError

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "derive" / "presets" / "paper.toml"


def _derive(*args, cwd=None, env=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "derive.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, cwd=cwd, env={**os.environ, **(env or {})})


def _one_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.mark.slow
def test_debug_is_accepted_after_the_command_too(tmp_path, capsys):
    """Before: `derive analyze FILE --debug` was refused ("unrecognized arguments: --debug", exit 2), though the
    message of an internal error says "rerun with --debug"."""
    ok = _derive("analyze", "--debug", cwd=tmp_path)
    assert ok.returncode == 0 and "unrecognized" not in ok.stderr, ok.stderr
    missing = tmp_path / "missing.toml"
    after = _derive("analyze", missing, "--debug", cwd=tmp_path)
    assert "Traceback" in after.stderr and "ParameterError" in after.stderr and "unrecognized" not in after.stderr
    # the other places of --debug in this process (the command's own exit is checked above): the error raised,
    # so the interpreter prints its traceback; without --debug one line, exit 2
    with pytest.raises(ParameterError):
        cli.main(["--debug", "analyze", str(missing)])
    with pytest.raises(ParameterError):
        cli.main(["analyze", str(missing), "--debug"])
    capsys.readouterr()
    assert cli.main(["analyze", str(missing)]) == 2
    assert "Traceback" not in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize("command", [["report"], ["sweep", "--vary", "b=1e3:1e5:3"]])
def test_an_unknown_format_is_bad_input_in_every_command(tmp_path, command, monkeypatch, capsys):
    """Before: `report --format html` exited 5 (an output error), `sweep --format html` 2: two parsers."""
    monkeypatch.chdir(tmp_path)  # the command in this process: its exit code and its message are what is checked
    assert cli.main([*command, "--format", "md,html", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert _one_line(err) == "derive: error: --format: unknown format 'html' (allowed: md, tex, pdf)"
    assert not (tmp_path / "out").exists()


def test_the_library_refuses_an_unknown_format_as_bad_input(tmp_path, three_analysis):
    from derive.outputs.report import write_report

    with pytest.raises(ParameterError, match="--format: unknown format 'html'"):
        write_report(three_analysis, tmp_path / "r", ("md", "html"))


def test_a_message_says_its_prefix_once(monkeypatch, capsys):
    """A rule that names its option again under an error naming it already: said once (was "--vary: --vary:")."""
    def failing(_args):
        raise ParameterError("--vary", "", "--vary: 'b=1': write NAME=LO:HI[:N][:log]")

    monkeypatch.setattr(cli, "_analyze", failing)
    assert cli.main(["analyze"]) == 2
    assert capsys.readouterr().err == "derive: error: --vary: 'b=1': write NAME=LO:HI[:N][:log]\n"


INTERNAL_KEY = re.compile(r"\b(coef|eq6|force|delta|index|rhs|x):[^\s,]*")


@pytest.mark.slow
def test_check_paper_prints_words_wrapped_to_the_terminal(monkeypatch, capsys):
    """Before: lines up to 401 characters and machine keys (``rhs:I:x1:eta:sin:2``) on a terminal."""
    monkeypatch.setenv("COLUMNS", "72")  # the command in this process: what it prints is what is checked
    assert cli.main(["check-paper"]) == 0, capsys.readouterr().err
    text = capsys.readouterr().out
    assert not INTERNAL_KEY.search(text), INTERNAL_KEY.search(text)
    head, _, rest = text.partition("That arrangement as a parameter file")
    toml, _, tail = rest.partition("\n\n[")  # the parameter file (code to save) is printed as it is
    for line in (head + tail).splitlines():
        assert len(line) <= 72, line
    assert "coefficient b₁₂: printed 62000.0, derived 62500" in " ".join(head.split())
    assert "variant I, x₁: amplitude of sin μ t" in " ".join(head.split())
    import tomllib

    body = toml.split("\n\n", 1)[1]
    assert tomllib.loads(body)["variants"]  # still a parameter file after its long lines were split
    assert cli.main(["check-paper", "--json"]) == 0
    as_json = json.loads(capsys.readouterr().out)
    assert any(i["quantity"] == "rhs:I:x1:eta:sin:2" for i in as_json["items"])  # the JSON keeps its keys


FAKE_LATEXMK = """#!/bin/sh
# a LaTeX run on a full disk: TeX names no errno, only what it could not do
for last; do :; done
name=${last%.tex}
echo "! I can't write on file \\`$name.pdf'." > "$name.log"
echo "latexmk: ! pdfTeX error: pdflatex: fwrite() failed"
exit 12
"""


def _fake_latexmk(tmp_path: Path) -> dict:
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for tool in ("latexmk", "pdflatex"):  # derive runs the engine itself (latexmk is still required)
        exe = bin_dir / tool
        exe.write_text(FAKE_LATEXMK)
        exe.chmod(0o755)
    return {"PATH": f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}"}


@pytest.mark.slow
def test_a_full_disk_during_the_pdf_is_an_output_error(tmp_path):
    """Before: a LaTeX run cut by a full disk exited 4 ("LaTeX failed on report.tex: !pdfTeX error: pdflatex:
    fwrite() failed"), in 6 of 13 runs on a small disk; it is the output location: exit 5, one line."""
    out = tmp_path / "r"
    res = _derive("report", "--format", "md,pdf", "--out", out, cwd=tmp_path, env=_fake_latexmk(tmp_path))
    assert res.returncode == 5, res.stderr
    assert _one_line(res.stderr).startswith(f"derive: error: {out}: cannot write the report: No space left on device")
    assert not out.exists() and [p.name for p in tmp_path.iterdir()] == ["bin"]  # nothing half-written


def test_a_latex_failure_on_an_almost_full_disk_is_the_disks(tmp_path, monkeypatch):
    """A run cut short by the disk also fails in other words (a cut .aux read back: "Unicode character")."""
    import errno

    from derive.outputs import render

    (tmp_path / "d.tex").write_text("\\documentclass{article}\\begin{document}x\\end{document}\n")
    logged = ["! LaTeX Error: Unicode character ^^@ (U+0000)"]
    assert not render._disk_full(tmp_path, logged)

    class Full:
        f_bavail, f_frsize = 3, 4096

    monkeypatch.setattr(render.os, "statvfs", lambda _p: Full)
    assert render._disk_full(tmp_path, logged)
    monkeypatch.setattr(render.subprocess, "Popen", _failing_popen)
    with pytest.raises(OSError) as exc:
        render.compile_pdf(tmp_path, "d")
    assert exc.value.errno == errno.ENOSPC


class _failing_popen:
    returncode = 1
    pid = -1

    def __init__(self, *a, **k):
        pass

    def communicate(self, timeout=None):
        return "! LaTeX Error: Unicode character ^^@ (U+0000)\n", None


def test_a_line_break_in_the_file_name_stays_text(tmp_path):
    """Before: a parameter file named "my<newline><newline>mount.toml" ended a paragraph inside \\texttt{...}:
    "LaTeX failed on report.tex: ! Paragraph ended before \\text@command was complete" (exit 4)."""
    import derive
    from derive.outputs.report import render

    f = tmp_path / "my\n\nmount.toml"
    f.write_text(PAPER.read_text(encoding="utf-8"), encoding="utf-8")
    a = derive.analyze(derive.load(f))
    tex, md = render(a, "tex"), render(a, "md")
    for text in (tex, md):
        assert "my\\u000a\\u000amount.toml" in text.replace("\\textbackslash{}", "\\").replace("\\allowbreak{}", "")
        assert "my\n" not in text
    assert "\\\\u000a" not in md  # the Markdown escape of a backslash inside a code span is none


@pytest.mark.slow
def test_a_line_break_in_the_file_name_typesets(tmp_path):
    import shutil

    if shutil.which("latexmk") is None:
        pytest.skip("TeX Live not installed")
    f = tmp_path / "my\n\nmount.toml"
    f.write_text(PAPER.read_text(encoding="utf-8"), encoding="utf-8")
    res = _derive("report", f, "--format", "pdf", "--out", tmp_path / "r", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "r" / "report.pdf").is_file()


LINK = re.compile(r"\]\(([^)\s]+)\)")


def test_the_docs_stand_alone():
    """The README and docs/ link only to files of the repository (a user's clone has no ../shared)."""
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    assert {p.name for p in pages} >= {"README.md", "hydromount.md", "stability.md"}
    for page in pages:
        text = page.read_text(encoding="utf-8")
        assert "../shared" not in text and "HYDROMOUNT.md" not in text and "MODEL.md" not in text, page
        for target in LINK.findall(text):
            if target.startswith(("http://", "https://", "#")):
                continue
            path = (page.parent / target.split("#")[0]).resolve()
            assert path.is_relative_to(ROOT) and path.exists(), (page.name, target)
    readme = pages[0].read_text(encoding="utf-8")
    assert "docs/hydromount.md" in readme and "docs/stability.md" in readme and '-m "not slow"' in readme


@pytest.mark.parametrize("args, words", [
    (["check-paper", "--json", "--markdown"], "argument --markdown: not allowed with argument --json"),
    (["analyze", "--bogus"], "unrecognized arguments: --bogus"),
    (["sweep", "--workers", "two"], "argument --workers: invalid int value: 'two'"),
])
def test_a_command_line_derive_cannot_read_is_refused_in_one_line(tmp_path, args, words):
    """Before: `check-paper --json --markdown` printed the JSON and ignored --markdown (exit 0); argparse's
    refusals printed the whole usage before the error."""
    res = _derive(*args, cwd=tmp_path)
    assert res.returncode == 2 and res.stdout == ""
    line = _one_line(res.stderr)
    assert line.startswith(f"derive: error: {words}") and "--help" in line, line


def test_the_readme_walkthrough_model_is_read_and_says_what_the_readme_says():
    """The README's "Your first own model": its file is accepted and gives the numbers the text quotes."""
    import derive

    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    section = readme.split("## Your first own model", 1)[1].split("\n## ", 1)[0]
    toml = section.split("```toml\n", 1)[1].split("```", 1)[0]
    a = derive.analyze(derive.loads(toml, source="genset.toml", name="genset"))
    hz = sorted(abs(complex(r)) / (2 * 3.141592653589793) for r in a.spectrum.roots if r.imag > 0)  # natural
    assert [round(f, 1) for f in hz] == [7.9, 37.0]
    engine = next(t for t in a.steady["floor"].terms if t.coordinate == "x1")
    assert round(1e3 * float((engine.sin ** 2 + engine.cos ** 2) ** 0.5), 2) == 0.26  # mm, for 1 mm of floor
    assert "--minimize peak_transmissibility" in section and "best.toml" in section


@pytest.mark.slow
def test_the_cli_items_as_a_user_meets_them_in_a_terminal(tmp_path):
    """Issue 19 asks for each CLI item as a separate process (the in-process tests above check the details):
    --debug after the command, an unknown format in report and sweep, check-paper in words within $COLUMNS."""
    res = _derive("analyze", tmp_path / "missing.toml", "--debug")
    assert res.returncode != 0 and "Traceback" in res.stderr  # --debug after the command shows the traceback
    for command in (["report"], ["sweep", "--vary", "b=1e3:1e5:3"]):
        res = _derive(*command, "--format", "md,html", "--out", tmp_path / "out", cwd=tmp_path)
        assert res.returncode == 2, res.stderr
        assert _one_line(res.stderr) == "derive: error: --format: unknown format 'html' (allowed: md, tex, pdf)"
    res = _derive("check-paper", env={"COLUMNS": "72"})
    assert res.returncode == 0, res.stderr
    head = res.stdout.partition("That arrangement as a parameter file")[0]
    assert not INTERNAL_KEY.search(head) and max(map(len, head.splitlines())) <= 72
    assert "variant I, x₁: amplitude of sin μ t" in " ".join(head.split())
