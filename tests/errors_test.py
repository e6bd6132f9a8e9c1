"""Bad input: one clear line naming the file, the key and the rule; a non-zero exit; never a traceback."""
from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import derive
from derive.cli import main
from derive.core.model import preset_path

PAPER = preset_path("paper").read_text(encoding="utf-8")

GOOD = """title = "t"
[masses]
m1 = 1.0
m2 = 2.0
[[elements]]
name = "k"
kind = "spring"
between = ["base", "m1"]
value = 100.0
[[elements]]
name = "d"
kind = "damper"
between = ["m1", "m2"]
value = 3.0
[[elements]]
name = "k2"
kind = "spring"
between = ["m1", "m2"]
value = 50.0
[[variants]]
name = "v"
loads = [ { kind = "force", on = "m2", amplitude = 1.0, omega = 3.0 } ]
[impedance]
output = "m2"
omega = 3.0
"""

CASES = [  # (description, text transform, exit code, fragments the message must contain)
    ("toml syntax", lambda t: t.replace('title = "t"', 'title = "t'), 2, ["TOML syntax error", "line 1"]),
    ("no masses", lambda t: t.replace("[masses]\nm1 = 1.0\nm2 = 2.0\n", ""), 2, ["masses", "missing"]),
    ("empty masses", lambda t: t.replace("m1 = 1.0\nm2 = 2.0\n", "").replace('"m1"', '"base"'), 2, ["masses", "empty"]),
    ("zero mass", lambda t: t.replace("m1 = 1.0", "m1 = 0.0"), 2, ["masses.m1", "> 0"]),
    ("negative mass", lambda t: t.replace("m1 = 1.0", "m1 = -1.0"), 2, ["masses.m1", "> 0"]),
    ("nan", lambda t: t.replace("value = 100.0", "value = nan"), 2, ["elements[0].value", "finite"]),
    ("inf", lambda t: t.replace("value = 100.0", "value = inf"), 2, ["elements[0].value", "finite"]),
    ("string number", lambda t: t.replace("value = 100.0", 'value = "100"'), 2, ["elements[0].value", "not a string"]),
    ("boolean", lambda t: t.replace("m1 = 1.0", "m1 = true"), 2, ["masses.m1", "boolean"]),
    ("unknown key", lambda t: t.replace("value = 100.0", "vaule = 100.0"), 2, ["elements[0].vaule", "did you mean 'value'"]),
    ("unknown top key", lambda t: t + "\n[impedence]\n", 2, ["impedence", "did you mean 'impedance'"]),
    ("element kind", lambda t: t.replace('kind = "spring"', 'kind = "sprung"', 1), 2, ["elements[0].kind", "unknown element kind"]),
    ("unknown node", lambda t: t.replace('["base", "m1"]', '["base", "m3"]'), 2, ["elements[0].between[1]", "unknown node"]),
    ("self loop", lambda t: t.replace('["base", "m1"]', '["m1", "m1"]'), 2, ["elements[0].between", "itself"]),
    ("duplicate name", lambda t: t.replace('name = "d"', 'name = "k"'), 2, ["elements[1].name", "duplicate"]),
    ("element named like a mass", lambda t: t.replace('name = "d"', 'name = "m1"'), 2, ["elements[1].name", "duplicate"]),
    ("mass called base", lambda t: t.replace("m2 = 2.0", "base = 2.0"), 2, ["masses.base", "reserved"]),
    ("negative spring", lambda t: t.replace("value = 100.0", "value = -100.0"), 2, ["elements[0].value", ">= 0"]),
    ("unconnected mass", lambda t: t.replace("m2 = 2.0", "m2 = 2.0\nm3 = 1.0"), 2, ["masses.m3", "connected to nothing"]),
    ("no path to base", lambda t: t.replace('["base", "m1"]', '["m2", "m1"]'), 3, ["no path", "rigid-body"]),
    ("load on unknown mass", lambda t: t.replace('on = "m2"', 'on = "m9"'), 2, ["variants[0].loads[0].on", "unknown mass"]),
    ("omega zero", lambda t: t.replace("omega = 3.0 }", "omega = 0.0 }"), 2, ["variants[0].loads[0].omega", "> 0"]),
    ("load kind", lambda t: t.replace('kind = "force"', 'kind = "torque"'), 2, ["variants[0].loads[0].kind", "unknown load kind"]),
    ("shape", lambda t: t.replace("omega = 3.0 }", 'omega = 3.0, shape = "tan" }'), 2, ["loads[0].shape", "unknown shape"]),
    ("impedance output", lambda t: t.replace('output = "m2"', 'output = "m5"'), 2, ["impedance.output", "unknown mass"]),
    ("huge", lambda t: t.replace("value = 100.0", "value = 1e300"), 2, ["elements[0].value", "outside"]),
    ("tiny", lambda t: t.replace("value = 100.0", "value = 1e-300"), 2, ["elements[0].value", "outside"]),
    ("array for a number", lambda t: t.replace("m1 = 1.0", "m1 = [1.0]"), 2, ["masses.m1", "not an array"]),
]


def _run(args, capsys):
    code = main(args)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


@pytest.mark.parametrize("desc,edit,code,fragments", CASES, ids=[c[0] for c in CASES])
def test_bad_parameter_files(tmp_path, capsys, desc, edit, code, fragments):
    f = tmp_path / "bad.toml"
    f.write_text(edit(GOOD), encoding="utf-8")
    got, out, err = _run(["analyze", str(f)], capsys)
    assert got == code, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err
    assert str(f) in lines[0]
    for frag in fragments:
        assert frag in lines[0], (frag, lines[0])
    assert out == ""


def test_good_file_is_good(tmp_path, capsys):
    f = tmp_path / "good.toml"
    f.write_text(GOOD, encoding="utf-8")
    assert _run(["analyze", str(f)], capsys)[0] == 0


@pytest.mark.parametrize("kind", ["missing", "directory", "binary", "latin1", "large"])
def test_unreadable_files(tmp_path, capsys, kind):
    f = tmp_path / "p.toml"
    if kind == "directory":
        f.mkdir()
    elif kind == "binary":
        f.write_bytes(b"\x00\x01\x02title")
    elif kind == "latin1":
        f.write_bytes('title = "Schwingungsdämpfer"\n'.encode("latin-1"))
    elif kind == "large":
        f.write_text("# " + "x" * 1_100_000 + "\n")
    code, out, err = _run(["analyze", str(f)], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and str(f) in err
    assert {"missing": "not found", "directory": "directory", "binary": "binary", "latin1": "UTF-8",
            "large": "1 MB"}[kind] in err


@pytest.mark.parametrize("cmd,name", [("report", "r"), ("notebook", "n.ipynb")])
def test_an_output_under_a_file_is_an_output_error(tmp_path, capsys, cmd, name):
    (tmp_path / "notes.txt").write_text("mine")
    out = tmp_path / "notes.txt" / "sub" / name
    code, _, err = _run([cmd, "--out", str(out)] + (["--format", "md"] if cmd == "report" else []), capsys)
    assert code == 5 and len(err.strip().splitlines()) == 1, err
    assert f"{out}: cannot write the {cmd}: {tmp_path / 'notes.txt'} is not a folder" in err
    assert sorted(x.name for x in tmp_path.iterdir()) == ["notes.txt"]


def test_all_damping_zero_is_analysed_as_marginal(tmp_path, capsys):
    f = tmp_path / "undamped.toml"
    f.write_text(GOOD.replace('kind = "damper"', 'kind = "spring"'), encoding="utf-8")
    code, out, err = _run(["analyze", str(f), "--json"], capsys)
    assert code == 0, err
    import json

    doc = json.loads(out)
    assert doc["stability"]["marginal"] is True and doc["stability"]["hurwitz"] is False
    assert all(r[0] == 0.0 for r in doc["characteristic"]["roots"])


INJECT = "__import__('os').system('touch PWNED')"


@pytest.mark.parametrize("field", ["title", "mass name", "element name", "kind", "between", "variant", "load kind",
                                   "on", "shape", "symbol", "output", "number"])
@pytest.mark.slow
def test_nothing_in_a_file_is_evaluated(tmp_path, capsys, monkeypatch, field):
    monkeypatch.chdir(tmp_path)
    text = {
        "title": GOOD.replace('title = "t"', f'title = "{INJECT}"'),
        "mass name": GOOD.replace("m2 = 2.0", f'"{INJECT}" = 2.0'),
        "element name": GOOD.replace('name = "d"', f'name = "{INJECT}"'),
        "kind": GOOD.replace('kind = "damper"', f'kind = "{INJECT}"'),
        "between": GOOD.replace('["m1", "m2"]', f'["m1", "{INJECT}"]', 1),
        "variant": GOOD.replace('name = "v"', f'name = "{INJECT[:40]}"'),
        "load kind": GOOD.replace('kind = "force"', f'kind = "{INJECT}"'),
        "on": GOOD.replace('on = "m2"', f'on = "{INJECT}"'),
        "shape": GOOD.replace("omega = 3.0 }", f'omega = 3.0, shape = "{INJECT}" }}'),
        "symbol": GOOD.replace("omega = 3.0 }", f'omega = 3.0, symbol = "{INJECT[:20]}" }}'),
        "output": GOOD.replace('output = "m2"', f'output = "{INJECT}"'),
        "number": GOOD.replace("value = 100.0", f'value = "{INJECT}"'),
    }[field]
    f = tmp_path / "evil.toml"
    f.write_text(text, encoding="utf-8")
    code, out, err = _run(["analyze", str(f)], capsys)
    if code == 0:
        code, out, err = _run(["report", str(f), "--format", "md", "--out", str(tmp_path / "r")], capsys)
    assert code in (0, 2), err
    assert "Traceback" not in err
    assert not (tmp_path / "PWNED").exists() and not Path("PWNED").exists()


def test_source_never_calls_eval_or_sympify_on_user_text():
    src = "\n".join(p.read_text() for p in (Path(derive.__file__).parent).glob("*.py"))
    for bad in ("eval(", "exec(", "sympify(s", "parse_expr", "sp.sympify(text"):
        assert bad not in src.replace("literal_eval(", ""), bad


@pytest.mark.parametrize("cmd", [[], ["analyze"], ["report"], ["notebook"], ["check-paper"]])
def test_every_command_has_help(capsys, cmd):
    with pytest.raises(SystemExit) as exc:
        main(cmd + ["--help"])
    assert exc.value.code == 0
    assert "exit codes" in capsys.readouterr().out


@pytest.mark.slow
def test_report_bytes_are_deterministic(tmp_path, three_analysis, three_report):
    from derive.outputs.report import write_report

    a, b = three_report[0], tmp_path / "b"  # the shared one, written earlier, and one written now
    write_report(three_analysis, b, ("md", "tex"))
    files = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    assert files and all((a / f).read_bytes() == (b / f).read_bytes() for f in files)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_mutations_of_the_paper_preset_never_crash(data):
    text = PAPER
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(text) - 1))
        op = data.draw(st.sampled_from(["delete", "insert", "replace"]))
        ch = data.draw(st.sampled_from(list("0123456789.-e\"[]{}=,\n #abcxyz_")))
        text = text[:i] + (ch if op != "delete" else "") + text[i + (op != "insert"):]
    try:
        a = derive.analyze(derive.loads(text, source="mutated.toml"))
        derive.to_json(a)
    except derive.DeriveError as exc:
        assert str(exc) and "\n" not in str(exc)


@pytest.mark.parametrize("sig,code", [("SIGINT", 130), ("SIGTERM", 143), ("SIGHUP", 129)])
@pytest.mark.parametrize("delay", [0.3, 0.75])
def test_a_stopped_report_leaves_nothing_behind(tmp_path, sig, code, delay, group_ended):
    """Ctrl-C, SIGTERM or SIGHUP (before: a .derive-* folder left every time) at any stage: the exit code says so,
    no half-built folder, no figure process left."""
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "r"
    p = subprocess.Popen([sys.executable, "-m", "derive.cli", "report", "--format", "md,tex", "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(delay)
    os.killpg(p.pid, getattr(signal, sig)) if sig == "SIGINT" else p.send_signal(getattr(signal, sig))  # Ctrl-C: all
    _, err = p.communicate(timeout=60)
    assert p.returncode in (0, code), err
    if p.returncode == 0:  # it was faster than the signal: then the report is whole
        assert (out / "report.md").exists() and len(list((out / "figures").iterdir())) == 20
    else:
        assert {"SIGINT": "interrupted", "SIGTERM": "terminated", "SIGHUP": "hung up"}[sig] in err
        assert not out.exists()
    assert not [x for x in tmp_path.iterdir() if x.name.startswith(".derive-")]
    assert group_ended(p.pid), "a process of the report is still running"  # the figure process, its drawers


@pytest.mark.slow
def test_a_stop_whose_exception_was_dropped_still_stops_the_report(tmp_path):
    """A SIGTERM handled inside a finaliser: Python prints its SystemExit and drops it; derive stops anyway."""
    import subprocess
    import sys

    out = tmp_path / "r"
    code = f"""if True:
        import os, signal, sys, time
        from derive import cli
        from derive.outputs import report
        real = report.context
        class Finaliser:
            def __del__(self):
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.05)  # the handler runs here: its exception is dropped
        def context(*a, **k):
            Finaliser()
            return real(*a, **k)
        report.context = context
        from derive import guard  # the report is moved into place by guard.replace_folder
        real_checkpoint = guard.checkpoint
        def checkpoint():
            try:
                real_checkpoint()
            except BaseException:
                print("stopped by the checkpoint", flush=True)  # not by the dropped exception
                raise
        guard.checkpoint = checkpoint
        sys.argv = ["derive", "report", "--format", "md", "--out", {str(out)!r}]
        cli.run()
    """
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 143 and "stopped by the checkpoint" in res.stdout, res.stderr
    assert res.stderr == "derive: terminated\n"  # the dropped exception is not shown as a traceback
    assert not out.exists() and not list(tmp_path.iterdir())


@pytest.mark.slow
@pytest.mark.parametrize("signum,exc", [("SIGINT", KeyboardInterrupt), ("SIGTERM", SystemExit)])
def test_nothing_is_published_once_a_stop_was_asked(paper_analysis, tmp_path, monkeypatch, signum, exc):
    import signal

    from derive import stopping
    from derive.outputs import notebook, report

    monkeypatch.setattr(stopping, "_STOPPED_BY", getattr(signal, signum))
    with pytest.raises(exc):
        report.write_report(paper_analysis, tmp_path / "r", ("md",))
    with pytest.raises(exc):
        notebook.write_notebook(paper_analysis.model, tmp_path / "n.ipynb")
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("sig,code,word", [("SIGTERM", 143, ""), ("SIGINT", 130, "interrupted")])
def test_a_stop_that_another_library_turned_into_an_error_is_still_a_stop(monkeypatch, capsys, sig, code, word):
    """A SIGTERM landing inside ``import numpy`` comes back as numpy's ImportError ("PyCapsule_Import could not
    import module datetime"): it was reported as an internal error, exit 70, in a CI run under load."""
    import signal

    import derive.cli as cli
    import derive.stopping as stopping

    def analyze(_args):
        stopping.note_stop(getattr(signal, sig))
        raise ImportError("PyCapsule_Import could not import module \"datetime\"")

    monkeypatch.setattr(cli, "_analyze", analyze)
    monkeypatch.setattr(stopping, "_STOPPED_BY", None)
    assert cli.main(["analyze"]) == code
    err = capsys.readouterr().err
    assert "internal error" not in err and word in err
