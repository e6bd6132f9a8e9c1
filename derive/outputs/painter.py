"""The figure process: forked before the caller loads SymPy, it imports matplotlib meanwhile, then draws.

``derive report`` spends a third of a second importing SymPy and a third importing matplotlib, and most
of its time drawing; :class:`Painter` overlaps the two imports and draws with every core while the
report's text is built. It sends only plain data (:mod:`derive.core.curves`, :class:`~derive.outputs.plots.Frame`).
"""
from __future__ import annotations

import fcntl
import gc
import io
import multiprocessing as mp
import os
import pickle
import queue
import signal
import stat
import sys
import threading
from pathlib import Path

from ..errors import STORAGE, DeriveError, RenderError
from .plots import Frame, Part, _finish, _kind, _mpl, _warm_mathtext, draw
from ..stopping import deferred

__all__ = ["Painter", "own_file_offsets", "reap", "FDS"]

_COST = {"afc": 9, "phase_response": 9, "transmissibility": 7, "phase": 7, "reduction": 9, "time": 6, "criterion": 6,
         "schematic": 2, "stiffness": 6, "schemes": 6, "sweep_map": 20, "tolerance": 4}  # relative drawing times, measured on the paper's figures

_DRAWERS: set[int] = set()  # the pids of this process's drawers, while they run (for _stop_drawers)


def _cost(name: str, twin=None) -> float:
    """The relative drawing time of figure ``name`` (its kind's, measured on the paper's figures, times its
    panels against the paper's)."""
    base = _COST.get(_kind(name), 5)
    if twin is None:
        return base
    data, items = (twin.data, twin.items) if isinstance(twin, Part) else (twin, None)
    kind = _kind(name)
    if kind in ("afc", "phase_response") and hasattr(data, "channels"):
        return base * max(1.0, (len(items) if items is not None else len(data.channels)) / 3)
    if kind in ("time", "phase") and hasattr(data, "x"):
        return base * max(1.0, (len(items) if items is not None else len(data.x)) / 2)
    if kind == "transmissibility" and hasattr(data, "channels"):
        return base * max(1.0, len(data.channels) / 6)
    return base


def _shares(names, n: int, data: dict | None = None) -> list[list[str]]:
    """``names`` split among at most ``n`` drawers: the slowest first, each to the least loaded one (LPT);
    ``data`` (the data twins) weighs each figure by its panels.

    >>> _shares(["schematic", "afc", "time_v1", "criterion"], 2)
    [['afc', 'schematic'], ['time_v1', 'criterion']]
    """
    cost = {k: _cost(k, None if data is None else data.get(k)) for k in names}
    shares: list[list[str]] = [[] for _ in range(n)]
    load = [0] * n
    for k in sorted(names, key=lambda k: -cost[k]):
        i = load.index(min(load))
        shares[i].append(k)
        load[i] += cost[k]
    return [s for s in shares if s]


def _message(exc: BaseException) -> str | tuple:
    """``exc`` as plain data for the pipe: a file system's refusal keeps its errno and file (exit 5, not 4)."""
    if isinstance(exc, OSError) and not isinstance(exc, DeriveError) and exc.errno in STORAGE:
        return (exc.errno, exc.strerror, exc.filename)
    return str(exc) if isinstance(exc, RenderError) else f"{type(exc).__name__}: {exc}"


def _failure(message: str | tuple) -> Exception:
    """The exception a drawer's :func:`_message` stands for, raised again in the caller."""
    return OSError(*message) if isinstance(message, tuple) else RenderError(message)


#: the folder listing a process's open files (Linux): :func:`own_file_offsets` needs it
FDS = "/proc/self/fd"


def own_file_offsets() -> None:
    """Give the (forked) caller's read-only files file offsets of their own.

    A forked process shares its parent's open files, and so their offsets: matplotlib's fonts read their
    glyphs through a seek and a read on a file opened once (the mathtext fonts' are kept from figure to
    figure), and a notebook's drawer seeking in DejaVuSans.ttf while the kernel read from it made the kernel
    load a glyph from the wrong place ("FT_Load_Glyph failed: invalid outline", one cell in three); a
    report's drawers share the figure process's fonts the same way. Each such file is
    opened again (the same file, checked by its inode) and put in place of the shared one, at its offset."""
    for name in os.listdir(FDS):
        try:
            fd = int(name)
            if fcntl.fcntl(fd, fcntl.F_GETFL) & os.O_ACCMODE != os.O_RDONLY:
                continue
            st = os.fstat(fd)
            if not stat.S_ISREG(st.st_mode):
                continue
            path = os.readlink(os.path.join(FDS, name))
            new = os.open(path, os.O_RDONLY | os.O_CLOEXEC)
        except (OSError, ValueError):  # gone, or the listing's own descriptor
            continue
        try:
            again = os.fstat(new)
            if (again.st_dev, again.st_ino) == (st.st_dev, st.st_ino):
                os.lseek(new, os.lseek(fd, 0, os.SEEK_CUR), os.SEEK_SET)
                os.dup2(new, fd, inheritable=os.get_inheritable(fd))
        finally:
            os.close(new)


def _drawer(job: tuple, share: list[str], w: int) -> None:
    """A forked drawer: draw ``share``, write ("ok", names) or ("error", message) to fd ``w``, and exit."""

    try:
        # nothing of its own to clean up (the folder is the caller's): SIGTERM ends it on the spot; Ctrl-C is
        # the caller's to handle (it then stops the drawers)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        signal.signal(signal.SIGHUP, signal.SIG_DFL)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        if os.path.isdir(FDS):
            own_file_offsets()  # the drawers read the fonts they share concurrently
        data, frame, folder, formats = job
        try:
            out = ("ok", [draw(k, data[k], frame, folder, formats) for k in share])
        except BaseException as exc:
            out = ("error", _message(exc))
        sys.stderr.flush()
        with open(w, "wb") as f:
            f.write(pickle.dumps(out))
    finally:
        os._exit(0)  # never back into the caller's code (a forked copy of it)


def _collect(pid: int, r: int) -> tuple[str, object]:

    with open(r, "rb") as f:
        payload = f.read()  # until EOF: the drawer has written its files and its result, and is exiting
    _DRAWERS.discard(pid)  # so no longer one to wait for before the folder may go
    _, status = os.waitpid(pid, 0)
    if payload:
        return pickle.loads(payload)  # from our own forked copy
    how = f"signal {os.WTERMSIG(status)}" if os.WIFSIGNALED(status) else f"exit code {os.waitstatus_to_exitcode(status)}"
    return "error", f"a figure drawer ended without a result ({how})"


def _stop_drawers() -> None:
    """Kill this process's drawers and wait until they are gone: after it, nothing of ours writes a file."""

    pids = list(_DRAWERS)
    for pid in pids:
        reap(pid, kill=True, wait=False)
    for pid in pids:
        reap(pid)
        _DRAWERS.discard(pid)


def reap(pid: int | None, kill: bool = False, wait: bool = True) -> None:
    """Wait for the child ``pid`` (None: nothing); with ``kill``, SIGKILL it first; ``wait=False``: only that."""
    if pid is None:
        return
    if kill:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    if wait:
        try:
            os.waitpid(pid, 0)
        except ChildProcessError:
            pass


def _draw_all(job: tuple, workers: int, more=None) -> list[str]:
    """Draw every figure of ``job``, by up to ``workers`` forked drawers; the names drawn, in ``job``'s order.

    ``more`` (optional) returns the next part of the job once the drawers are started, ``None`` when there is
    none: a figure whose data twin the caller computes later (a design map) gets its own drawer when it
    arrives, so that the first drawers need not wait for it (see :meth:`Painter.paint`).

    The drawers are plain forks with a pipe each, not a multiprocessing pool: no task queue to deadlock, no
    worker that a pool replaces behind our back, no POSIX semaphores (containers without /dev/shm), and
    every pid is known the moment it exists, so a SIGTERM can always kill them all (:func:`_end_now`).
    """
    data, frame, folder, formats = job
    Path(folder).mkdir(parents=True, exist_ok=True)
    forks = hasattr(os, "fork")
    shares = _shares(data, min(workers, len(data)), data) if workers > 1 and len(data) > 2 and forks else []
    if len(shares) < 2 and more is None:
        return [draw(k, data[k], frame, folder, formats) for k in data]
    if not forks:  # each part here, as it comes
        names = [draw(k, data[k], frame, folder, formats) for k in data]
        while (part := more()) is not None:
            names += _draw_all(part, 1)
        return names
    if len(shares) < 2:  # one drawer now, the later parts their own
        shares = [list(data)] if data else []
    order = list(data)
    started: list[tuple[int, int]] = []
    try:
        def launch(part: tuple, share: list[str]) -> None:
            r, w = os.pipe()
            with deferred():  # a SIGTERM between the fork and the record of the pid would miss the drawer
                pid = os.fork()
                if pid == 0:
                    os.close(r)
                    _drawer(part, share, w)
                _DRAWERS.add(pid)
            os.close(w)  # now the drawer holds the only write end: its exit is our EOF
            started.append((pid, r))

        for share in shares:
            launch(job, share)
        while more is not None:
            part = more()
            if part is None:
                break
            order += [k for k in part[0] if k not in order]
            if part[0]:
                launch(part, list(part[0]))
        results = []
        while started:
            results.append(_collect(*started.pop(0)))  # _collect closes the fd, whatever happens
    finally:
        for _, r in started:  # an error (or a signal) before every result was in: stop the rest
            os.close(r)
        _stop_drawers()
    failed = [value for status, value in results if status != "ok"]
    if failed:
        raise _failure(failed[0])
    drawn = {k for _, names in results for k in names}
    return [k for k in order if k in drawn]


def _merged(first: tuple, conn) -> tuple[tuple, bool]:
    """``first`` (a job part: data, frame, folder, formats, more) with the parts already waiting in ``conn``
    merged into it (one set of drawers shares them best); and whether more parts are to come."""
    data, frame, folder, formats, more = first
    data = dict(data)
    while more and conn.poll(0):
        part = conn.recv()
        data.update(part[0])
        more = part[4]
    return (data, frame, folder, formats), more


def _end_now(*_) -> None:
    """SIGTERM in the figure process: kill its drawers, wait for them, and exit at once.

    Not by raising SystemExit: a signal that lands in a finaliser or weakref callback (matplotlib's transforms
    have them) has its exception printed and dropped, and the process would go on drawing (a stopped report
    hung so in CI). The parent waits for this process before it removes the report's folder.
    """
    _stop_drawers()
    os._exit(1)


def _warm_up() -> None:
    """Import matplotlib, its SVG/PDF writers and fontTools, load the fonts and parse the common
    mathtext (log tick labels, axis labels) once, here, for every drawer forked later."""

    plt = _mpl()
    _warm_mathtext()
    fig, (ax, lin) = plt.subplots(2, 1, figsize=(3, 3))
    w = [1.0, 10.0, 100.0, 1000.0]
    ax.loglog(w, [1 / x for x in w], label=r"$|x_{1}|$")
    ax.set_xlabel(r"angular frequency $\omega$ (rad/s)")
    ax.set_ylabel(r"$2\sqrt{c(\omega)\, m}$")
    ax.legend().get_texts()[0].set_parse_math(True)
    lin.plot([-1.0, 1.0], [-150.0, 150.0])
    _finish(fig)
    for fmt in ("svg", "pdf"):
        fig.savefig(io.BytesIO(), format=fmt)
    plt.close(fig)


def _serve(conn, other_end, workers: int) -> None:
    """The drawing process: import matplotlib while the parent derives, draw one job, report, exit."""

    other_end.close()  # the parent's end, inherited by the fork: closed, so that the parent's close() is our EOF
    # Ctrl-C is the parent's to handle: it then terminates this process, which stops its drawers (_end_now)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _end_now)
    signal.signal(signal.SIGHUP, _end_now)
    try:
        _warm_up()
        gc.freeze()  # matplotlib's modules: never garbage, and not to be scanned (or copied) by the drawers
        job = conn.recv()
        if job is not None:
            job, more = _merged(job, conn)
            state = {"more": more}

            def later():  # the next part of the job, as the caller sends it (None: the job is complete)
                if not state["more"]:
                    return None
                part = conn.recv()
                state["more"] = part[4]
                return part[:4]

            conn.send(("ok", _draw_all(job, workers, later if more else None)))
    except EOFError:  # the parent went away (or closed without a job)
        pass
    except BaseException as exc:  # reported to the parent, which raises it
        try:
            conn.send(("error", _message(exc)))
        except OSError:
            pass
    finally:
        conn.close()


class Painter:
    """Draws a report's figures in a separate process, started before the caller's heavy work.

    ``start()`` forks at once: the child imports matplotlib (a third of a second) while the caller imports
    SymPy and derives. ``paint(...)`` hands it the figure data; the child forks up to ``workers`` drawers
    (default: the cores, at most 4). ``wait()`` returns the names drawn and raises :class:`RenderError` for
    a failed figure. Without ``fork`` (or with ``workers=1`` and no ``start()``), ``paint`` draws in-process.
    Use it as a context manager so that the child never outlives an error.

    >>> with Painter(workers=1) as p:   # no start(): draws in this process
    ...     p.paint({}, Frame(("x1",), (), 1.0, "m1"), Path("."), ())
    ...     p.wait()
    []
    """

    def __init__(self, workers: int | None = None):
        self.workers = workers if workers is not None else min(4, os.cpu_count() or 1)
        self._conn = self._proc = self._sender = None
        self._done: list[str] | None = None
        self._queue: queue.SimpleQueue | None = None

    def start(self) -> "Painter":

        if self._proc is None and "fork" in mp.get_all_start_methods():
            ctx = mp.get_context("fork")
            parent, child = ctx.Pipe()
            self._proc = ctx.Process(target=_serve, args=(child, parent, self.workers), name="derive-painter")
            gc.freeze()  # the child's collector leaves what it inherits alone (scanning it would copy its pages)
            try:
                self._proc.start()
            finally:
                gc.unfreeze()  # while this process collects as before
            child.close()
            self._conn = parent
        return self

    def paint(self, data: dict[str, object], frame: Frame, folder: Path, formats: tuple[str, ...], *,
              more: bool = False) -> None:
        """Draw ``data`` (figure name -> data twin) into ``folder``; in the child when started.

        With ``more`` this is a first part: the child starts drawing it at once, and the caller sends the rest
        (the same ``frame``, ``folder`` and ``formats``) by further calls, the last one without ``more``
        (a twin that takes long to compute, such as a design map, then does not hold up the others).
        """
        job = (dict(data), frame, str(folder), tuple(formats), bool(more))
        if self._conn is None:
            self._done = (self._done or []) + _draw_all(job[:4], 1)
            return
        if self._sender is None:
            # ~1 MB through a 64 kB pipe: sent from a thread, so that the caller need not wait for the child
            # to finish importing matplotlib and read it; one thread for every part, in order
            self._queue = queue.SimpleQueue()
            self._sender = threading.Thread(target=self._send, args=(self._queue,), name="derive-painter-send",
                                            daemon=True)
            self._sender.start()
        self._queue.put(job)
        if not more:
            self._queue.put(None)  # the sender's end

    def _send(self, jobs: queue.SimpleQueue) -> None:
        while True:
            job = jobs.get()
            if job is None:
                return
            try:
                self._conn.send(job)
            except (OSError, AttributeError):  # closed meanwhile (an error in the caller): nothing to draw
                return

    def wait(self) -> list[str]:
        """The names drawn, once every file is written."""
        if self._conn is None:
            return list(self._done or [])
        try:
            status, value = self._conn.recv()
        except EOFError:
            raise RenderError("the figure process ended without drawing (killed?)") from None
        finally:
            self.close()
        if status != "ok":
            raise _failure(value)
        return list(value)

    def close(self, kill: bool = False) -> None:
        """End the child: it exits when its pipe closes, at once with ``kill``; safe to call twice."""
        if kill and self._proc is not None:
            self._proc.terminate()  # first: a sender blocked on a full pipe is released by the child's end
        if self._sender is not None:
            self._queue.put(None)  # a job left unfinished (an error before its last part): the sender ends
            self._sender.join()
            self._sender = None
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        if self._proc is not None:
            self._proc.join(timeout=60)
            if self._proc.is_alive():
                self._proc.kill()
                self._proc.join()
            self._proc = None

    def __enter__(self) -> "Painter":
        return self

    def __exit__(self, exc_type, *_) -> None:
        self.close(kill=exc_type is not None)  # after an error nobody waits for the figures
