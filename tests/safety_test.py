"""Safety: derive replaces only what it wrote, follows no links, and runs no code planted beside its outputs.

Each test reproduces a defect found by a user or a probe (issue 13): with the code before the fix, each fails.
"""
from __future__ import annotations

import json
import os
import shutil
import stat
from pathlib import Path

import pytest

import derive
from derive.cli import main
from derive.guard import foreign_entries
from derive.outputs.report import write_report

PRESET = Path(derive.core.model.preset_path("paper"))


def _tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() and not p.is_symlink() else b"<dir/link>")
            for p in sorted(folder.rglob("*"))}


@pytest.fixture(scope="module")
def made(paper_analysis, tmp_path_factory):
    """One report derive wrote (Markdown only), copied by :func:`report` for each test."""
    out = tmp_path_factory.mktemp("made") / "r"
    write_report(paper_analysis, out, ("md",))
    return out


@pytest.fixture
def report(made, tmp_path):
    out = tmp_path / "r"
    shutil.copytree(made, out, symlinks=True)
    return out


@pytest.fixture
def project(tmp_path, monkeypatch):
    """A user's folder: a repository with dotfiles and the parameter file, as the working folder."""
    d = tmp_path / "proj"
    (d / ".git").mkdir(parents=True)
    (d / ".git" / "HEAD").write_text("ref: refs/heads/main\n")
    (d / ".bashrc").write_text("alias ll='ls -l'\n")
    shutil.copy(PRESET, d / "my.toml")
    monkeypatch.chdir(d)
    return d


@pytest.mark.parametrize("out", ["{cwd}", ".", "..", "{tmp}"])
def test_force_never_replaces_the_working_folder_or_one_above(project, out, capsys):
    before = _tree(project)
    out = out.format(cwd=project, tmp=project.parent)
    assert main(["report", "my.toml", "--out", out, "--force", "--format", "md"]) == 5
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"derive: error: {out}: refusing to replace this folder: it ") and "\n" not in err
    assert _tree(project) == before


def test_force_never_replaces_a_repository_or_dotfiles(project, tmp_path, capsys):
    repo = tmp_path / "repo"
    (repo / ".git").mkdir(parents=True)
    (repo / ".env").write_text("TOKEN=1")
    before = _tree(repo)
    assert main(["report", "my.toml", "--out", str(repo), "--force", "--format", "md"]) == 5
    err = capsys.readouterr().err
    assert ".env, .git/, which derive did not write" in err
    assert _tree(repo) == before


def test_force_never_replaces_the_home_folder(project, tmp_path, monkeypatch, capsys):
    home = tmp_path / "home"
    home.mkdir()
    monkeypatch.setenv("HOME", str(home))
    assert main(["report", "my.toml", "--out", str(home), "--force", "--format", "md"]) == 5
    assert "it is the home folder" in capsys.readouterr().err
    assert home.is_dir() and not any(home.iterdir())


def test_force_never_replaces_the_parameter_files_folder(tmp_path, monkeypatch, capsys):
    params = tmp_path / "study"
    params.mkdir()
    shutil.copy(PRESET, params / "p.toml")
    monkeypatch.chdir(tmp_path)
    assert main(["report", str(params / "p.toml"), "--out", str(params), "--force", "--format", "md"]) == 5
    assert "it holds the parameter file p.toml" in capsys.readouterr().err
    assert (params / "p.toml").read_bytes() == PRESET.read_bytes()


@pytest.mark.slow
def test_a_file_put_into_a_report_is_kept_even_with_force(paper_analysis, report, tmp_path):
    out = report
    (out / "notes.txt").write_text("my notes")
    for force in (False, True):
        with pytest.raises(derive.OutputError, match="it holds notes.txt, which derive did not write"):
            write_report(paper_analysis, out, ("md",), force=force)
    assert (out / "notes.txt").read_text() == "my notes" and (out / "report.md").is_file()


@pytest.mark.slow
def test_a_file_put_into_the_report_while_it_is_built_is_not_deleted(paper_analysis, report, tmp_path, monkeypatch):
    import derive.outputs.report as rep

    out = report
    real = rep._build

    def build_and_meanwhile_the_user_saves(*a, **k):
        real(*a, **k)
        (out / "draft.docx").write_text("unsaved work")

    monkeypatch.setattr(rep, "_build", build_and_meanwhile_the_user_saves)
    with pytest.raises(derive.OutputError, match="draft.docx"):
        write_report(paper_analysis, out, ("md",), force=True)
    assert (out / "draft.docx").read_text() == "unsaved work" and (out / "report.md").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


@pytest.mark.slow
def test_force_replaces_derives_own_outputs_without_the_marker(paper_analysis, report, tmp_path):
    out = report
    (out / ".derive-report").unlink()
    with pytest.raises(derive.OutputError, match="--force"):
        write_report(paper_analysis, out, ("md",))
    write_report(paper_analysis, out, ("md",), title="again", force=True)
    assert "# again" in (out / "report.md").read_text()


def test_links_in_a_report_are_never_followed_nor_kept(paper_analysis, report, tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("password")
    out = report
    (out / "secret.ipynb").symlink_to(secret)
    (out / "figures" / "afc.png").symlink_to(secret)
    assert foreign_entries(out) == ["figures/afc.png (a link)", "secret.ipynb (a link)"]
    with pytest.raises(derive.OutputError, match="a link"):
        write_report(paper_analysis, out, ("md",), force=True)
    assert secret.read_text() == "password" and (out / "secret.ipynb").is_symlink()


def test_a_linked_out_is_refused_and_leaves_nothing(paper_analysis, report, tmp_path):
    real = tmp_path / "r"
    link = tmp_path / "link"
    link.symlink_to(real)
    with pytest.raises(derive.OutputError, match="is a symbolic link"):
        write_report(paper_analysis, link, ("md",), force=True)
    assert link.is_symlink() and sorted(p.name for p in tmp_path.iterdir()) == ["link", "r"]


@pytest.mark.slow
def test_the_notebook_derive_wrote_is_kept_beside_a_regenerated_report(paper, paper_analysis, report):
    from derive.outputs.notebook import write_notebook

    out = report
    write_notebook(paper, out / "paper.ipynb")
    before = (out / "paper.ipynb").read_bytes()
    write_report(paper_analysis, out, ("md",))
    assert (out / "paper.ipynb").read_bytes() == before


def test_a_foreign_notebook_in_a_report_is_refused(paper_analysis, report, tmp_path):
    out = report
    (out / "analysis.ipynb").write_text(json.dumps({"cells": [], "metadata": {}, "nbformat": 4, "nbformat_minor": 5}))
    with pytest.raises(derive.OutputError, match="analysis.ipynb, which derive did not write"):
        write_report(paper_analysis, out, ("md",), force=True)


@pytest.mark.parametrize("name,rule", [("thesis.tex", "must end in .ipynb"), ("mine.ipynb", "not a notebook derive wrote"),
                                       ("link.ipynb", "is a symbolic link")])
def test_the_notebook_replaces_only_a_notebook_derive_wrote(tmp_path, name, rule, capsys):
    target = tmp_path / "precious.txt"
    target.write_text("precious")
    out = tmp_path / name
    if name == "link.ipynb":
        out.symlink_to(target)
    else:
        out.write_text("precious")
    assert main(["notebook", "--out", str(out)]) == 5
    err = capsys.readouterr().err.strip()
    assert err == f"derive: error: {out}: " + err.split(f"{out}: ", 1)[1] and rule in err
    assert out.read_text() == "precious" and target.read_text() == "precious"
    fresh = tmp_path / "fresh.ipynb"
    assert main(["notebook", "--out", str(fresh)]) == 0 and main(["notebook", "--out", str(fresh)]) == 0


def test_the_notebook_writes_through_no_planted_temporary_file(tmp_path, monkeypatch):
    """Before: the notebook was written to the predictable ``.NAME.tmp``, following a link planted there."""
    target = tmp_path / "victim.txt"
    target.write_text("victim")
    (tmp_path / ".n.ipynb.tmp").symlink_to(target)
    assert main(["notebook", "--out", str(tmp_path / "n.ipynb")]) == 0
    assert target.read_text() == "victim" and (tmp_path / ".n.ipynb.tmp").is_symlink()
    assert sorted(p.name for p in tmp_path.iterdir()) == [".n.ipynb.tmp", "n.ipynb", "victim.txt"]


@pytest.mark.slow
def test_a_module_planted_beside_the_notebook_is_not_run(tmp_path, monkeypatch, one_mass):
    """Before: the kernel started in the output folder, so its ``sympy.py`` was imported (and ran). The
    notebook is the one-mass model's (the kernel imports and draws the same): the paper's runs elsewhere."""
    out = tmp_path / "reports" / "one"
    out.mkdir(parents=True)
    flag = tmp_path / "PWNED"
    for mod in ("sympy", "numpy", "derive", "matplotlib"):
        (out / f"{mod}.py").write_text(f"open({str(flag)!r}, 'a').write('{mod}\\n')\n")
    (out / "matplotlibrc").write_text("backend: module://sympy\n")
    monkeypatch.chdir(tmp_path)
    assert main(["notebook", "one.toml", "--execute", "--out", "reports/one/one.ipynb"]) == 0
    assert not flag.exists(), flag.read_text()
    assert (out / "one.ipynb").is_file()


@pytest.mark.slow
def test_report_folder_and_files_follow_the_umask(paper_analysis, tmp_path):
    old = os.umask(0o027)
    try:
        write_report(paper_analysis, tmp_path / "r", ("md",))
    finally:
        os.umask(old)
    mode = stat.S_IMODE((tmp_path / "r").stat().st_mode)
    assert mode == 0o750, oct(mode)
    assert stat.S_IMODE((tmp_path / "r" / "report.md").stat().st_mode) == 0o640


HTML_NAMES = """
title = "<script>alert('t')</script> [x](javascript:alert(2))"
[masses]
"<img src=x onerror=alert(1)>" = 0.5
"a|b" = 20.0
[[elements]]
name = "[x](javascript:alert(3))"
kind = "damper"
between = ["base", "<img src=x onerror=alert(1)>"]
value = 1.0e3
[[elements]]
name = "k|1"
kind = "spring"
between = ["<img src=x onerror=alert(1)>", "a|b"]
value = 3.0e4
[[elements]]
name = "k0"
kind = "spring"
between = ["base", "a|b"]
value = 2.0e5
"""


def test_no_live_html_or_broken_tables_from_names(tmp_path):
    """Before: names inside $...$ went into report.md raw (a live <img onerror>), '|' split table cells, and the
    title went raw into the notebook's first Markdown cell (a live <script> after nbconvert)."""
    import re

    from derive.outputs.notebook import build
    from derive.outputs.report import render

    model = derive.loads(HTML_NAMES, source="html.toml")
    md = render(derive.analyze(model), "md")
    live_link = re.compile(r"(?<!\\)\]\(javascript:")  # an escaped \] starts no link
    assert "<img" not in md and "<script" not in md and not live_link.search(md)
    for table in re.findall(r"(?:^\|.*\|\n)+", md, flags=re.M):
        rows = table.splitlines()
        cells = {len(re.findall(r"(?<!\\)\|", r)) for r in rows}
        assert len(cells) == 1, rows  # every row of a table has as many cell borders as its header
    nb = build(model)
    first = nb.cells[0].source
    assert "<script" not in first and "&lt;script&gt;" in first and not live_link.search(first)


@pytest.mark.parametrize("ch", ["\u200b", "\u202e", "\u2028", "\u0085", "\ufeff", "\n", "\u2029"])
@pytest.mark.parametrize("where", ["title", "mass"])
def test_invisible_and_bidirectional_characters_are_refused_when_read(tmp_path, ch, where, capsys):
    """Before: U+200B, U+202E, U+2028, U+0085 passed validation; U+FEFF in a name crashed matplotlib."""
    text = PRESET.read_text(encoding="utf-8")
    esc = f"\\u{ord(ch):04X}"  # as TOML writes it (a raw newline would be a TOML syntax error)
    text = (text.replace('title = "', 'title = "x' + esc, 1) if where == "title"
            else text.replace("m1 = ", f'"m{esc}1" = ', 1))
    f = tmp_path / "p.toml"
    f.write_text(text, encoding="utf-8")
    assert main(["analyze", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert f"U+{ord(ch):04X}" in err and err.count("\n") == 0 and err.startswith(f"derive: error: {f}: ")


@pytest.mark.parametrize("title,rule", [("a\nb", "U+000A"), ("x" * 201, "at most 200"), ("\u202eevil", "U+202E")])
def test_the_title_option_follows_the_files_rules(tmp_path, title, rule, capsys):
    """Before: --title skipped validation (newlines restructured the Markdown, 100,000 characters went in)."""
    assert main(["report", "--title", title, "--out", str(tmp_path / "r"), "--format", "md"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("derive: error: --title: ") and rule in err and "\n" not in err
    assert not (tmp_path / "r").exists()


RUSSIAN = """
title = "Гидроопора двигателя трактора — Ελληνικά, café"
[masses]
"жидкость" = 0.08
"двигатель" = 70.0
[[elements]]
name = "β"
kind = "damper"
between = ["base", "жидкость"]
value = 2.0e4
[[elements]]
name = "c0"
kind = "spring"
between = ["base", "двигатель"]
value = 5.0e5
[[elements]]
name = "c1"
kind = "spring"
between = ["жидкость", "двигатель"]
value = 1.0e5
[[variants]]
name = "нагрузка"
loads = [ { kind = "force", on = "двигатель", amplitude = 10.0, omega = 15.7, symbol = "η" } ]
"""


@pytest.mark.slow
def test_cyrillic_and_greek_reach_every_output(tmp_path):
    """Before: a Russian title failed the whole report after all the work (LaTeX: Unicode character Г)."""
    import subprocess

    from derive.outputs.notebook import build

    model = derive.loads(RUSSIAN, source=str(tmp_path / "гидроопора.toml"))
    a = derive.analyze(model)
    tex = shutil.which("latexmk") and shutil.which("lualatex") and shutil.which("pdftotext")
    if not tex and not os.environ.get("CI"):
        pytest.skip("TeX Live with LuaLaTeX not installed")
    write_report(a, tmp_path / "r", ("md", "tex", "pdf"))
    md = (tmp_path / "r" / "report.md").read_text(encoding="utf-8")
    assert md.startswith("# Гидроопора двигателя трактора — Ελληνικά, café")
    pdf = subprocess.run(["pdftotext", str(tmp_path / "r" / "report.pdf"), "-"], capture_output=True,
                         text=True).stdout
    for word in ("Гидроопора двигателя трактора", "Ελληνικά", "café", "жидкость", "двигатель", "нагрузка"):
        assert word in pdf, word
    assert "Гидроопора" in build(model).cells[0].source


@pytest.mark.parametrize("ch", ["中", "😀", "\u0e01"])
def test_characters_no_font_covers_are_refused_when_read(ch, capsys, tmp_path):
    f = tmp_path / "p.toml"
    f.write_text(RUSSIAN.replace("нагрузка", "нагрузка" + ch), encoding="utf-8")
    assert main(["analyze", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert f"variants[0].name: U+{ord(ch):04X}" in err and "Latin, Greek and Cyrillic" in err and "\n" not in err


@pytest.mark.slow
@pytest.mark.parametrize("target", ["report.md", "results.json", ".derive-report", "notebook", "figure"])
def test_a_full_disk_is_one_line_and_exit_5(tmp_path, monkeypatch, capsys, target):
    """Before: a full disk gave exit 4 (report) or 70 "internal error" (notebook); the README promises 5."""
    import errno

    import nbformat

    def full(*_a, **_k):
        raise OSError(errno.ENOSPC, "No space left on device")  # as a write reports it: no file name

    if target == "notebook":
        monkeypatch.setattr(nbformat, "write", full)
        code = main(["notebook", "--out", str(tmp_path / "n.ipynb")])
    elif target == "figure":  # inside a forked figure drawer: before, exit 4 "figure afc: OSError: ..."
        import derive.outputs.plots

        real_save = derive.outputs.plots._save

        def save(fig, folder, name, formats):
            return full() if name == "afc" else real_save(fig, folder, name, formats)

        monkeypatch.setattr(derive.outputs.plots, "_save", save)
        code = main(["report", "--out", str(tmp_path / "r"), "--format", "md"])
    else:
        real = Path.write_text

        def write_text(self, *a, **k):
            return full() if self.name == target else real(self, *a, **k)

        monkeypatch.setattr(Path, "write_text", write_text)
        code = main(["report", "--out", str(tmp_path / "r"), "--format", "md"])
    err = capsys.readouterr().err.strip()
    assert code == 5 and "No space left on device" in err and "\n" not in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # nothing half-written, no temporary left


@pytest.mark.slow
def test_an_error_output_in_the_notebook_is_a_failure(paper):
    """Before: an error shown as an output without raising (a figure that failed) still exited 0."""
    import nbformat

    from derive.outputs.notebook import build, execute

    nb = build(paper)
    nb.cells = nb.cells[:2] + [nbformat.v4.new_code_cell(
        "from IPython.display import display\n"
        "from IPython.core.interactiveshell import InteractiveShell\n"
        "InteractiveShell.instance().showtraceback((ValueError, ValueError('bad label $$'), None))")]
    with pytest.raises(derive.RenderError, match=r"cell \[2\] failed: ValueError: bad label"):
        execute(nb)


def test_stream_outputs_are_merged():
    from derive.outputs.notebook import _merged

    outs = [{"output_type": "stream", "name": "stdout", "text": "a"}, {"output_type": "stream", "name": "stdout",
            "text": "b\n"}, {"output_type": "stream", "name": "stderr", "text": "w"}, {"output_type": "display_data"},
            {"output_type": "stream", "name": "stdout", "text": "c"}]
    assert [(o.get("name"), o.get("text")) for o in _merged(outs)] == [("stdout", "ab\n"), ("stderr", "w"),
                                                                       (None, None), ("stdout", "c")]


def test_an_element_count_that_would_break_the_pdf_is_refused_when_read(capsys, tmp_path):
    """Before: 2000 parallel elements (a valid 164 kB file) failed in LaTeX ("Dimension too large")."""
    from derive.core.model import MAX_ELEMENTS

    lines = ["[masses]", "m1 = 1.0"]
    for k in range(MAX_ELEMENTS + 1):
        lines += ["[[elements]]", f'name = "e{k}"', 'kind = "spring"', 'between = ["base", "m1"]', "value = 10.0"]
    f = tmp_path / "many.toml"
    f.write_text("\n".join(lines))
    assert main(["analyze", str(f)]) == 2
    assert f"elements: {MAX_ELEMENTS + 1} elements; derive handles at most {MAX_ELEMENTS}" in capsys.readouterr().err
    f.write_text("\n".join(lines[: -5]))  # one fewer: read, analysed
    assert main(["analyze", str(f), "--json"]) == 0


def test_dollars_in_names_are_literal_in_notebook_figures():
    """Before: drawn with a notebook's rcParams (mathtext on), m$$1 broke the figures and k$^{x}$ was typeset."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.text import Text

    from derive.outputs import figures

    text = (PRESET.read_text(encoding="utf-8").replace('m1 = ', '"m$$1" = ', 1).replace('"m1"', '"m$$1"')
            .replace('name = "b1"', 'name = "k$^{x}$"'))
    a = derive.analyze(derive.loads(text))
    frame = figures.frame(a)
    with matplotlib.rc_context({"text.parse_math": True}):
        for fig in (figures.plot_schematic(figures.schematic_data(a.model), plt),
                    figures.plot_transmissibility(a.frequency_response(), frame, plt),
                    figures.plot_afc(a.frequency_response(), frame, plt)):
            fig.canvas.draw()  # before: ValueError from the mathtext parser
            dollars = [t for t in fig.findobj(Text) if "m$$1" in t.get_text() or "k$^{x}$" in t.get_text()]
            assert dollars and all(not t.get_parse_math() for t in dollars)
            plt.close(fig)


@pytest.mark.slow
def test_an_unusable_home_leaves_no_matplotlib_folder(tmp_path, one_mass):
    """Before: with HOME unusable, every run left a /tmp/matplotlib-* folder (and a warning on stderr). The
    report is the one-mass model's: its figures load matplotlib the same way, at half the paper's cost."""
    import subprocess
    import sys

    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    env = {**os.environ, "HOME": "/dev/null/home", "TMPDIR": str(tmpdir)}
    env.pop("MPLCONFIGDIR", None)
    env.pop("XDG_CONFIG_HOME", None)
    env.pop("DERIVE_CACHE", None)  # derive's own cache under that HOME too, as a user meets it (see conftest)
    for run in range(2):
        res = subprocess.run([sys.executable, "-m", "derive.cli", "report", str(one_mass), "--out",
                              str(tmp_path / "r"), "--format", "md"], capture_output=True, text=True, env=env)
        assert res.returncode == 0, res.stderr
        assert "temporary cache directory" not in res.stderr, res.stderr
        # one folder of derive's, reused (the font cache is built once), not one more per run
        assert [p.name for p in tmpdir.iterdir()] == [f"derive-matplotlib-{os.getuid()}"]
    assert "matplotlib" not in res.stderr.lower(), res.stderr  # the second run: no font cache to build
    assert (tmp_path / "r" / "report.md").is_file()
    assert any((tmp_path / "r" / "figures").iterdir())  # matplotlib was used: figures were drawn


def _kernel_of(pid: int) -> int | None:
    """The pid of the Jupyter kernel (``ipykernel``) that process ``pid`` started, or None (jupyter_client
    starts it in a session of its own, so it is found by its parent; Linux: /proc)."""
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
            fields = stat[stat.rindex(")") + 2:].split()
            if int(fields[1]) == pid and b"ipykernel" in (d / "cmdline").read_bytes():
                return int(d.name)
        except (OSError, ValueError, IndexError):
            continue
    return None


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
@pytest.mark.parametrize("sig,code,words", [("SIGTERM", 143, "terminated"), ("SIGINT", 130, "interrupted")])
def test_a_stopped_notebook_execution_is_clean(tmp_path, sig, code, words, group_ended, process_ended):
    """Before: exit 4 'notebook execution failed: AssertionError' with a zmq traceback (nbclient's own signal
    handlers replaced derive's, and the kernel wrote its tracebacks to our stderr)."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "n.ipynb"
    p = subprocess.Popen([sys.executable, "-m", "derive.cli", "notebook", "--out", str(out), "--execute"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    # stopped once the kernel runs (before: a fixed 4 s sleep, most of the test's time)
    deadline, kernel = time.monotonic() + 60, None
    while time.monotonic() < deadline and p.poll() is None and kernel is None:
        kernel = _kernel_of(p.pid)
        time.sleep(0.05)
    assert kernel is not None, "no kernel started"
    while time.monotonic() < deadline and p.poll() is None and not _has_loaded(kernel, "ft2font"):
        time.sleep(0.05)  # until the cells run: the third imports matplotlib (its ft2font extension)
    time.sleep(0.2)
    p.send_signal(getattr(signal, sig))
    _, err = p.communicate(timeout=60)
    assert p.returncode == code and err.strip() == f"derive: {words}", err
    assert sorted(x.name for x in tmp_path.iterdir()) == []
    assert group_ended(p.pid), "a process of derive's is still running"
    assert process_ended(kernel), "the kernel is still running"


def _has_loaded(pid: int, library: str) -> bool:
    """Whether process ``pid`` has mapped a shared library whose path contains ``library`` (Linux: /proc)."""
    try:
        return library in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


def test_an_unusable_cache_folder_alone_also_gets_a_private_matplotlib_folder(tmp_path, monkeypatch):
    """Before: a usable HOME but an unusable XDG_CACHE_HOME left matplotlib's font cache nowhere to go: it
    printed 'mkdir -p failed for path /proc/nope/matplotlib' on every sweep and report."""
    from derive.cli import _matplotlib_config

    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.delenv("XDG_CONFIG_HOME", raising=False)
    monkeypatch.delenv("MPLCONFIGDIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", "/proc/nope")
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setattr("tempfile.tempdir", None)
    own = _matplotlib_config()
    assert own is None and os.environ["MPLCONFIGDIR"] == str(tmp_path / f"derive-matplotlib-{os.getuid()}")
    monkeypatch.delenv("MPLCONFIGDIR")
    monkeypatch.delenv("XDG_CACHE_HOME")  # both usable: matplotlib's own folders
    assert _matplotlib_config() is None and "MPLCONFIGDIR" not in os.environ
