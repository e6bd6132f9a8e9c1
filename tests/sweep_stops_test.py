"""Stops of a sweep on a local dask cluster (issue 20): a Ctrl-C, SIGHUP or SIGTERM that lands while the
workers start is never lost (it was: the sweep went on and exited 0), the workers never receive the terminal's
Ctrl-C themselves (each printed a traceback), and a stop never leaves a half-started cluster behind (its
queues' semaphores were reported leaked by multiprocessing's resource tracker, 4 lines on stderr); and the
resume's count of the parts it removed is what it did."""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import derive
from derive.sweep import load_designs
from derive.sweep.run import run
from derive.sweep.spec import spec_from

ROOT = Path(__file__).resolve().parents[1]
MODEL = derive.preset()

# A real LocalCluster started under children_ignore_stops, a stop sent while it starts (a timer: the start
# of two worker processes takes seconds) or once it is up, to the whole process group as a terminal does.
# It prints what the block raised, whether the cluster is whole and how many of its workers still answer,
# then closes the cluster and leaves as derive does (os._exit: no finaliser runs at exit).
CLUSTER = textwrap.dedent("""
    import logging, os, signal, sys, threading, time

    def main():
        from dask.distributed import Client, LocalCluster
        from derive.stopping import ask_to_stop, children_ignore_stops

        for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            signal.signal(s, lambda signum, _frame: ask_to_stop(signum))
        sig, when = getattr(signal, sys.argv[1]), sys.argv[2]
        # Ctrl-C and SIGHUP come from the terminal, to the whole group; SIGTERM from `kill PID`, to this one
        send = (lambda: os.kill(os.getpid(), sig)) if sig == signal.SIGTERM else (lambda: os.killpg(0, sig))
        cluster, raised = None, "nothing"
        try:
            with children_ignore_stops():
                timer = threading.Timer(0.3, send)
                if when == "starting":
                    timer.start()
                cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                                       silence_logs=logging.ERROR)
                if when == "starting":  # sent in the block however quick the start was
                    timer.join()
                    time.sleep(0.2)
                else:
                    send()
                    time.sleep(0.5)  # the workers would print their tracebacks meanwhile
        except (KeyboardInterrupt, SystemExit) as exc:
            raised = f"{type(exc).__name__}({getattr(exc, 'code', '')})"
        alive = 0
        if cluster is not None:
            with Client(cluster) as client:
                alive = len(client.run(os.getpid))
            cluster.close()
        print(raised, cluster is not None, alive, flush=True)
        os._exit(0)

    if __name__ == "__main__":
        main()
""")


def _cluster_under_a_stop(tmp_path: Path, sig: str, when: str) -> tuple[list[str], str]:
    script = tmp_path / "cluster.py"
    script.write_text(CLUSTER, encoding="utf-8")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    # a session of its own: the stop goes to the script's process group, the test's is untouched
    res = subprocess.run([sys.executable, str(script), sig, when], capture_output=True, text=True, timeout=120,
                         env=env, start_new_session=True, cwd=tmp_path)
    return res.stdout.split(), res.stderr


@pytest.mark.slow
@pytest.mark.parametrize("sig,when,raised", [("SIGINT", "starting", "KeyboardInterrupt()"),
                                             ("SIGINT", "started", "KeyboardInterrupt()"),
                                             ("SIGHUP", "starting", "SystemExit(129)"),
                                             ("SIGHUP", "started", "SystemExit(129)"),
                                             ("SIGTERM", "starting", "SystemExit(143)")])
def test_a_stop_while_the_workers_start_is_kept_and_they_never_get_it(tmp_path, sig, when, raised):
    """Before, Ctrl-C and SIGHUP were ignored in the block (only an ignored disposition survives exec, and
    the children had to start ignoring them): one sent meanwhile was lost ("nothing"). SIGTERM raised at once,
    in the middle of LocalCluster(): no cluster to close, and its semaphores were reported leaked."""
    out, err = _cluster_under_a_stop(tmp_path, sig, when)
    assert out == [raised, "True", "2"], (out, err)  # stopped after the block, the cluster whole, both workers up
    assert err.strip() == "", err  # no worker's traceback, no leaked semaphore


def _sweep_cmd(tmp_path: Path) -> list[str]:
    """The brief's sweep with --workers 2, in chunks of 1000 designs (2000 of them: the first chunk, made in
    this process for the exact check, is quick; the second goes to the cluster)."""
    text = (ROOT / "derive" / "presets" / "paper.toml").read_text()
    f = tmp_path / "p.toml"
    f.write_text(text[: text.index("[sweep]")] + '\n[sweep]\nvary = ["b=1e3:1e5:100", "c1=500:5000:20"]\n'
                 'chunk = 1000\n')
    return [sys.executable, "-m", "derive.cli", "sweep", str(f), "--columns", "decay_rate", "--format", "md",
            "--workers", "2", "--out", str(tmp_path / "s")]


def _starting(pid: int) -> bool:
    """Has process ``pid`` started multiprocessing's first process (the resource tracker, started with the
    workers' queues), i.e. is its local cluster starting?"""
    import psutil

    try:
        return any("multiprocessing" in " ".join(c.cmdline()) for c in psutil.Process(pid).children())
    except psutil.Error:  # a child ended meanwhile: look again
        return False


def _stopped_when_the_workers_start(tmp_path: Path, sig: int, group: bool) -> tuple[int, list[str], Path]:
    """The sweep stopped while its local cluster starts (it takes seconds: two processes each import dask),
    after its first part (written in this process: the exact check): the exit code, stderr's lines and the
    parts' folder."""
    out = tmp_path / "s"
    parts = out / "designs.parquet"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    p = subprocess.Popen(_sweep_cmd(tmp_path), stderr=subprocess.PIPE, text=True, start_new_session=True,
                         cwd=tmp_path, env=env)
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and p.poll() is None and not _starting(p.pid):
        time.sleep(0.01)
    try:
        os.killpg(p.pid, sig) if group else p.send_signal(sig)
    except ProcessLookupError:
        pass
    _, err = p.communicate(timeout=120)
    return p.returncode, err.strip().splitlines(), parts


def _whole_parts(parts: Path) -> int:
    import pyarrow.parquet as pq

    kept = sorted(parts.glob("part-*.parquet"))
    assert all(pq.read_metadata(f).num_rows == 1000 for f in kept), kept
    return len(kept)


@pytest.mark.slow
def test_ctrl_c_while_the_workers_start_stops_the_sweep(tmp_path):
    """The terminal's Ctrl-C (to the whole group) while the workers start: before, it was lost, the sweep went
    on and exited 0."""
    code, lines, parts = _stopped_when_the_workers_start(tmp_path, signal.SIGINT, group=True)
    assert code == 130, lines
    assert len(lines) == 1 and lines[0].startswith("derive: stopped; the finished chunks in"), lines
    assert _whole_parts(parts) == 1


@pytest.mark.slow
def test_sigterm_while_the_workers_start_prints_only_derives_lines(tmp_path):
    """Before, about one SIGTERM in two printed multiprocessing's 4 lines of "leaked semaphore objects"."""
    code, lines, parts = _stopped_when_the_workers_start(tmp_path, signal.SIGTERM, group=False)
    assert code == 143, lines
    assert lines[0] == "derive: terminated" and lines[1:] == [  # the handler's line, then the sweep's
        f"derive: stopped; the finished chunks in {parts} are kept: run the same command to resume"], lines
    assert _whole_parts(parts) == 1


# --------------------------------------------------------------------------- parts past the run's end

SPEC = spec_from({"vary": ["b=1e3:1e5:400:log"], "chunk": 100}, set(MODEL.values()), source="t")


def _same(a: dict, b: dict) -> bool:
    return list(a) == list(b) and all(np.array_equal(a[k], b[k], equal_nan=True) for k in a)


def test_a_part_past_the_runs_end_is_removed_and_not_counted_as_recomputed(tmp_path):
    """A part of the sweep's names but no chunk of this run (part-000009 in a 4-chunk run): removed, as it
    was, but counted among the "damaged or foreign parts recomputed", though nothing was made for it."""
    out = tmp_path / "s"
    run(MODEL, SPEC, out, checks=0, threads=1)
    want = load_designs(out)
    parts = out / "designs.parquet"
    shutil.copy(parts / "part-000001.parquet", parts / "part-000009.parquet")
    shutil.copy(parts / "part-000001.parquet", parts / "part-1000000.parquet")  # chunk 1e6: seven digits
    (parts / "part-000002.parquet").write_bytes(b"garbage")  # damaged: made again
    res = run(MODEL, SPEC, out, checks=0, threads=1)
    assert (res.chunks, res.resumed, res.recomputed, res.removed) == (4, 3, 1, 2)
    assert sorted(p.name for p in parts.iterdir()) == [f"part-{k:06d}.parquet" for k in range(4)]
    assert _same(load_designs(out), want)


@pytest.mark.parametrize("name", ["part-99999.parquet", "part-7.parquet", "part-0000003.parquet",
                                  "part-abc.parquet", "part-.parquet"])
def test_a_part_name_the_sweep_never_writes_is_refused_and_kept(tmp_path, name):
    """The sweep's parts are part-NNNNNN.parquet (six digits or more): any other part-*.parquet was removed
    on resume (counted as recomputed), though derive never wrote it; kept, the dataset would read it."""
    out = tmp_path / "s"
    run(MODEL, SPEC, out, checks=0, threads=1)
    parts = out / "designs.parquet"
    (parts / "part-000002.parquet").write_bytes(b"garbage")  # nothing is removed before the refusal either
    (parts / name).write_bytes(b"mine")
    before = sorted(p.name for p in parts.iterdir())
    with pytest.raises(derive.OutputError, match=f"{name}: not a part derive sweep writes") as exc:
        run(MODEL, SPEC, out, checks=0, threads=1)
    assert "\n" not in str(exc.value) and exc.value.exit_code == 5
    assert sorted(p.name for p in parts.iterdir()) == before and (parts / name).read_bytes() == b"mine"


@pytest.mark.parametrize("recomputed,removed,said", [
    (0, 1, ", 4 of 4 chunks kept from before, 1 part past the run's last chunk removed;"),
    (1, 0, ", 4 of 4 chunks kept from before, 1 damaged or foreign part recomputed;"),
    (3, 2, ", 4 of 4 chunks kept from before, 3 damaged or foreign parts recomputed, 2 parts past the run's last "
           "chunk removed;")])
def test_the_summary_says_what_was_removed_and_what_recomputed(tmp_path, capsys, monkeypatch, recomputed, removed,
                                                                said):
    """The run's counts as the command's summary words them (the sweep itself stubbed: the counts are the run's,
    tested above)."""
    from derive.sweep import pipeline
    from derive.sweep.run import RunResult

    result = RunResult(tmp_path, 400, 4, 4, 1.0, 0, recomputed, removed)
    monkeypatch.setattr(pipeline, "sweep", lambda *a, **k: pipeline.Outcome(result, {}, None))
    from derive.cli import _sweep_with, build_parser

    args = build_parser().parse_args(["sweep", "paper", "--vary", "b=1e3:1e5:400:log", "--out", str(tmp_path / "s"),
                                      "--format", ""])
    assert _sweep_with(args, painter=None) == 0  # no report: no figure process to start
    err = capsys.readouterr().err
    assert said in err and err.count("recomputed") == (recomputed > 0), err
