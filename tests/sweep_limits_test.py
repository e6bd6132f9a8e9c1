"""derive sweep's limits (issue 20): every failure is one line with its exit code, every wait has a deadline,
nothing is allocated for the designs before it is needed, and stops keep whole parts."""
from __future__ import annotations

import contextlib
import errno
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

import derive
from derive.cli import main
from derive.sweep import load_designs
from derive.sweep.run import Chunks, permuted, run
from derive.sweep.spec import spec_from

MODEL = derive.preset()
ROOT = Path(__file__).resolve().parents[1]


def _one_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("derive: error: ") and "\n" not in err, err
    return err


# --------------------------------------------------------------------------- scheduler addresses

@pytest.mark.parametrize("address", ["", "tcp://", "tcp://host:notaport", "foo:99999", " ", "tcp://a b:1",
                                     "http://[::1", "inproc://x", "ucx://127.0.0.1:1", ":::", "tcp://127.0.0.1:0"])
def test_a_malformed_scheduler_address_is_one_line_exit_2(tmp_path, capsys, address):
    """9 of 9 such addresses exited 70 (ValueError, TypeError from dask) or, empty, ran locally."""
    out = tmp_path / "s"
    assert main(["sweep", "paper", "--vary", "b=1e3:1e5:3", "--scheduler", address, "--out", str(out)]) == 2
    assert "--scheduler: " in _one_line(capsys)
    assert not out.exists()


@pytest.fixture
def silent_server():
    """A local TCP server that accepts every connection and never says a word."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(16)
    held, stop = [], threading.Event()

    def serve():
        srv.settimeout(0.2)
        while not stop.is_set():
            try:
                held.append(srv.accept()[0])
            except OSError:
                continue

    t = threading.Thread(target=serve, daemon=True)
    t.start()
    yield srv.getsockname()[1]
    stop.set()
    t.join()
    for c in held:
        c.close()
    srv.close()


@pytest.mark.slow
def test_a_scheduler_that_accepts_and_stays_silent_times_out_in_one_line(tmp_path, capsys, silent_server,
                                                                        short_connect):
    """It hung for ever (over 900 s) despite the 5 s timeout: dask's bounds the TCP connection only."""
    t = time.monotonic()
    code = main(["sweep", "paper", "--vary", "b=1e3:1e5:3", "--scheduler", f"tcp://127.0.0.1:{silent_server}",
                 "--out", str(tmp_path / "s"), "--format", "md"])
    took = time.monotonic() - t
    assert code == 2 and "gave no dask answer within 3 s" in _one_line(capsys)
    assert short_connect <= took < 25, took
    assert not (tmp_path / "s").exists()  # connected first: nothing written before


@pytest.mark.slow
def test_a_huge_sweep_allocates_nothing_before_connecting(tmp_path, short_connect):
    """1e12 designs with --scheduler: the chunk list was built before connecting (8 GB in 16 s)."""
    spec = spec_from(None, set(MODEL.values()), source="t", vary=["b=1e3:1e5:10000", "c1=500:5000:10000", "c0=1e4:3e4:10000"],
                     has_scheduler=True)
    assert spec.size == 10**12
    tracemalloc.start()
    t = time.monotonic()
    try:
        with pytest.raises(derive.ParameterError, match="no dask scheduler answers there"):
            run(MODEL, spec, tmp_path / "s", scheduler="tcp://127.0.0.1:9")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 50 * 2**20, peak
    assert time.monotonic() - t < 20
    chunks = Chunks(spec.size, 100_000, tmp_path)  # the chunks are arithmetic, never a list
    assert chunks.count == 10**7 and chunks.bounds(chunks.count - 1) == (10**12 - 100_000, 10**12)


@pytest.mark.slow
def test_a_scheduler_whose_workers_are_all_lost_is_one_line_not_a_hang(tmp_path, monkeypatch):
    """Issue 20: after connecting, collecting the chunks had no deadline: a scheduler whose only worker was
    killed (SIGKILL) mid-run left derive sweep waiting for ever (over 150 s in the probe). Now a remote
    cluster without a worker for WORKERLESS_SECONDS is exit 2 in one line, the finished parts kept."""
    from dask.distributed import LocalCluster

    import derive.sweep.run as sweep_run

    monkeypatch.setattr(sweep_run, "POLL_SECONDS", 0.5)
    monkeypatch.setattr(sweep_run, "WORKERLESS_SECONDS", 1.0)
    cluster = LocalCluster(n_workers=0, processes=False, protocol="tcp", host="127.0.0.1",
                           dashboard_address=None)  # a scheduler without a worker
    box: dict = {}

    def go() -> None:
        try:
            run(MODEL, spec_from({"vary": ["b=1e3:1e5:300"], "chunk": 100}, set(MODEL.values()), source="t"),
                tmp_path / "s", scheduler=cluster.scheduler_address, checks=0)
        except BaseException as exc:
            box["error"] = exc

    try:
        t = threading.Thread(target=go, daemon=True)
        t.start()
        t.join(60)
        assert not t.is_alive(), "the sweep still waits for a worker"
    finally:
        cluster.close()
    exc = box.get("error")
    assert isinstance(exc, derive.ParameterError) and exc.exit_code == 2, exc
    assert "no dask worker for 1 s" in str(exc) and "\n" not in str(exc)


@pytest.mark.slow
def test_workers_beside_another_cluster_print_only_derives_line(tmp_path):
    """With port 8787 taken (another sweep with --workers, any dask dashboard), the local cluster's scheduler
    printed dask's 4-line "UserWarning: Port 8787 is already in use" on stderr."""
    held = socket.socket()
    held.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    with contextlib.suppress(OSError):  # taken already: all the better
        held.bind(("", 8787))
        held.listen()
    try:
        res = subprocess.run([sys.executable, "-m", "derive.cli", "sweep", "paper", "--vary", "b=1e3:1e5:3",
                              "--workers", "1", "--out", str(tmp_path / "s"), "--format", "md"],
                             capture_output=True, text=True, timeout=300)
    finally:
        held.close()
    assert res.returncode == 0, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and res.stderr.startswith("derive: 3 designs"), res.stderr


# --------------------------------------------------------------------------- the disk

@pytest.mark.slow
def test_a_full_disk_during_a_sweep_is_exit_5_in_one_line(tmp_path, capsys, monkeypatch):
    """A write refused by the disk (ENOSPC) exited 70; the half-written part must not stay."""
    import pyarrow.parquet as pq

    from derive.core.model import preset_path

    text = preset_path("paper").read_text(encoding="utf-8")
    f = tmp_path / "p.toml"
    f.write_text(text[: text.index("[sweep]")] + '[sweep]\nvary = ["b=1e3:1e5:500", "c1=500:5000:5"]\nchunk = 1000\n',
                 encoding="utf-8")

    real, calls = pq.write_table, []

    def full(table, where, **kw):
        calls.append(where)
        if len(calls) > 1:  # the first part fits, the second does not
            Path(where).write_bytes(b"PAR1 half")
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(table, where, **kw)

    monkeypatch.setattr(pq, "write_table", full)
    out = tmp_path / "s"
    code = main(["sweep", str(f), "--out", str(out), "--format", "md"])
    assert code == 5 and "No space left on device" in _one_line(capsys)
    parts = out / "designs.parquet"
    assert [p.name for p in parts.iterdir()] == ["part-000000.parquet"]  # whole parts only, no .tmp
    monkeypatch.setattr(pq, "write_table", real)
    assert main(["sweep", str(f), "--out", str(out), "--format", "md"]) == 0  # and the same command resumes
    assert len(load_designs(out)["design"]) == 2500


def _can_mount() -> bool:
    return hasattr(os, "geteuid") and os.geteuid() == 0 and shutil.which("mount") is not None


@pytest.mark.slow
@pytest.mark.skipif(not _can_mount(), reason="needs root to mount a tmpfs")
def test_a_real_full_disk_is_exit_5(tmp_path):
    tiny = tmp_path / "tiny"
    tiny.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=200k", "tmpfs", str(tiny)]).returncode:
        pytest.skip("mount refused")
    try:
        res = subprocess.run([sys.executable, "-m", "derive.cli", "sweep", "paper", "--vary", "b=1e3:1e5:300",
                              "--vary", "c1=500:5000:100", "--out", str(tiny / "s"), "--format", "md"],
                             capture_output=True, text=True, timeout=300)
        assert res.returncode == 5 and "No space left on device" in res.stderr, res.stderr
        assert len(res.stderr.strip().splitlines()) == 1, res.stderr
        assert not list((tiny / "s" / "designs.parquet").glob("*.tmp"))
    finally:
        subprocess.run(["umount", str(tiny)])


@pytest.mark.slow
@pytest.mark.skipif(not _can_mount(), reason="needs root to mount a tmpfs")
def test_a_read_only_disk_is_exit_5_and_changes_nothing(tmp_path, capsys):
    """A read-only disk (issue 20: exit 70 before): a new sweep, and a resume that must write a part, are one
    line with exit 5; the sweep already there is left as it was."""
    disk = tmp_path / "ro"
    disk.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=20m", "tmpfs", str(disk)]).returncode:
        pytest.skip("mount refused")
    try:
        args = ["sweep", "paper", "--vary", "b=1e3:1e5:30", "--vary", "c1=500:5000:20", "--format", "md"]
        assert main([*args, "--out", str(disk / "old")]) == 0
        capsys.readouterr()
        (disk / "old" / "designs.parquet" / "part-000000.parquet").unlink()
        before = sorted((p.relative_to(disk), p.stat().st_size) for p in disk.rglob("*"))
        assert subprocess.run(["mount", "-o", "remount,ro", str(disk)]).returncode == 0
        for out in ("new", "old"):
            assert main([*args, "--out", str(disk / out)]) == 5
            assert "Read-only file system" in _one_line(capsys)
        assert main([*args, "--out", str(disk / "old"), "--force"]) == 5
        assert "Read-only file system" in _one_line(capsys)
        assert sorted((p.relative_to(disk), p.stat().st_size) for p in disk.rglob("*")) == before
    finally:
        subprocess.run(["umount", str(disk)])


@pytest.mark.slow
def test_the_compiled_loops_run_without_any_cache_location(tmp_path):
    """A read-only install with an unusable HOME: numba's cache=True raised on import ("no locator
    available"), and every sweep from 200,000 designs exited 70. Here: the module beside a *file* named
    __pycache__ (no cache folder can be made there) and HOME a file."""
    pkg = tmp_path / "ro"
    pkg.mkdir()
    shutil.copy(ROOT / "derive" / "sweep" / "kernels.py", pkg / "kernels_copy.py")
    (pkg / "__pycache__").write_text("not a folder")
    home = tmp_path / "home"
    home.write_text("not a folder")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(HOME=str(home), PYTHONPATH=str(pkg), XDG_CACHE_HOME=str(home / "x"))
    code = ("import numpy as np, kernels_copy as k\n"
            "a = np.array([[2.0, 3.0, 1.0]]); out = np.empty((1, 2), complex); ok = np.zeros(1, bool)\n"
            "k.roots(a, out, ok); print(k.CACHE, sorted(np.round(out[0].real, 9).tolist()))\n")
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "False [-2.0, -1.0]"  # lambda^2 + 3 lambda + 2 = (lambda + 1)(lambda + 2)


# --------------------------------------------------------------------------- LHS

@pytest.mark.parametrize("n", [1, 2, 3, 5, 64, 1000, 4097, 123_457])
def test_the_lhs_permutation_is_a_bijection_of_its_indices(n):
    for key in ((0, 0), (7, 3)):
        p = permuted(np.arange(n), n, key)
        assert np.array_equal(np.sort(p), np.arange(n))


def test_an_lhs_sample_hits_every_stratum_once_across_chunks(tmp_path):
    """Each axis's n strata once each, whatever the chunks (the permutation is evaluated per index)."""
    spec = spec_from({"vary": ["b=1e3:2e3", "c1=500:600"], "chunk": 100}, set(MODEL.values()), source="t",
                     method="lhs", samples=1000)
    run(MODEL, spec, tmp_path / "s", checks=0, threads=1)
    cols = load_designs(tmp_path / "s")
    assert len(list((tmp_path / "s" / "designs.parquet").iterdir())) == 10  # ten chunks, one hypercube
    for name, lo, hi in (("b", 1e3, 2e3), ("c1", 500.0, 600.0)):
        strata = np.floor((cols[name] - lo) / (hi - lo) * 1000).astype(int)
        assert np.array_equal(np.sort(strata), np.arange(1000)), name
    from derive.sweep.run import designs

    whole = designs(spec, MODEL, 0, 1000)
    parts = [designs(spec, MODEL, lo, lo + 250) for lo in range(0, 1000, 250)]
    strata = np.floor((np.concatenate([p["b"] for p in parts]) - 1e3) / 1e3 * 1000).astype(int)
    assert np.array_equal(np.sort(strata), np.arange(1000))  # still a Latin hypercube when cut anywhere
    assert whole["b"].shape == (1000,)


# --------------------------------------------------------------------------- stops

@pytest.mark.slow
def test_ctrl_c_with_workers_prints_no_dask_traceback(tmp_path):
    """A terminal's Ctrl-C reaches the whole process group: each dask worker printed its traceback (16-81
    lines); now one line, exit 130, whole parts kept, and the same command resumes."""
    import pyarrow.parquet as pq

    out = tmp_path / "s"
    cmd = [sys.executable, "-m", "derive.cli", "sweep", "--vary", "b=1e3:1e5:1500:log", "--vary",
           "c1=500:5000:1000", "--out", str(out), "--format", "md", "--workers", "2"]
    p = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.time() + 200
    while time.time() < deadline and len(list((out / "designs.parquet").glob("part-*.parquet"))) < 2:
        time.sleep(0.1)
    os.killpg(p.pid, signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130 and "Traceback" not in err, err
    assert len(err.strip().splitlines()) <= 2, err
    kept = sorted((out / "designs.parquet").glob("part-*.parquet"))
    assert all(pq.read_metadata(f).num_rows == 100_000 for f in kept) and len(kept) < 15
