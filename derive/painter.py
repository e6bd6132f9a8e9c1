"""The figure process: forked before the caller loads SymPy, it imports matplotlib meanwhile, then draws.

``derive report`` spends a third of a second importing SymPy and a third importing matplotlib, and most
of its time drawing; :class:`Painter` overlaps the two imports and draws with every core while the
report's text is built. It sends only plain data (:mod:`derive.curves`, :class:`~derive.plots.Frame`).
"""
from __future__ import annotations

import gc
import os
import sys
from pathlib import Path

from .errors import RenderError
from .plots import Frame, _finish, _kind, _mpl, draw

__all__ = ["Painter"]

_JOB: tuple | None = None  # (data, frame, folder, formats) for the pool's forked workers


def _draw_named(name: str) -> str:
    data, frame, folder, formats = _JOB
    return draw(name, data[name], frame, folder, formats)


_COST = {"afc": 9, "phase_response": 9, "transmissibility": 7, "phase": 6, "reduction": 6, "time": 4,
         "criterion": 4, "schematic": 1}  # relative drawing times, measured on the paper's figures


def _order(names) -> list[str]:
    """The slowest figures first, so that the workers finish together (longest-processing-time order)."""
    return sorted(names, key=lambda k: -_COST.get(_kind(k), 5))


def _draw_all(job: tuple, workers: int) -> list[str]:
    global _JOB
    data, frame, folder, formats = job
    Path(folder).mkdir(parents=True, exist_ok=True)
    _JOB = job  # set before the pool forks its workers: they read it
    try:
        pool = None
        if workers > 1 and len(data) > 2:
            import multiprocessing as mp

            try:
                pool = mp.get_context("fork").Pool(min(workers, len(data)))
            except OSError:  # no POSIX semaphores here (a container without /dev/shm): one drawer
                pass
        if pool is None:
            return [_draw_named(k) for k in data]
        with pool:
            return pool.map(_draw_named, _order(data), chunksize=1)
    finally:
        _JOB = None


def _warm_up() -> None:
    """Import matplotlib and its SVG/PDF writers and load the fonts once, here, for every drawer forked later."""
    import io

    plt = _mpl()
    fig, ax = plt.subplots(figsize=(2, 2))
    ax.loglog([1.0, 10.0], [1.0, 10.0], label="ω")
    ax.legend()
    _finish(fig)
    for fmt in ("svg", "pdf"):
        fig.savefig(io.BytesIO(), format=fmt)
    plt.close(fig)


def _serve(conn, other_end, workers: int) -> None:
    """The drawing process: import matplotlib while the parent derives, draw one job, report, exit."""
    import signal

    other_end.close()  # the parent's end, inherited by the fork: closed, so that the parent's close() is our EOF
    # Ctrl-C is the parent's to handle (it then terminates this process); a pool whose workers are interrupted
    # midway can deadlock. terminate() raises SystemExit here and in the drawers (they inherit both): leaving
    # the pool's block terminates and joins them, so nothing draws into a folder the parent has removed.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(1))
    try:
        _warm_up()
        gc.freeze()  # matplotlib's modules: never garbage, and not to be scanned (or copied) by the drawers
        job = conn.recv()
        if job is not None:
            conn.send(("ok", _draw_all(job, workers)))
    except EOFError:  # the parent went away (or closed without a job)
        pass
    except BaseException as exc:  # reported to the parent, which raises it
        msg = str(exc) if isinstance(exc, RenderError) else f"{type(exc).__name__}: {exc}"
        try:
            conn.send(("error", msg))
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

    def start(self) -> "Painter":
        import multiprocessing as mp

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

    def paint(self, data: dict[str, object], frame: Frame, folder: Path, formats: tuple[str, ...]) -> None:
        """Draw ``data`` (figure name -> data twin) into ``folder``; in the child when started."""
        job = (dict(data), frame, str(folder), tuple(formats))
        if self._conn is None:
            self._done = _draw_all(job, 1)
        else:
            # ~1 MB through a 64 kB pipe: sent from a thread, so that the caller need not wait for the child
            # to finish importing matplotlib and read it
            import threading

            self._sender = threading.Thread(target=self._send, args=(job,), name="derive-painter-send", daemon=True)
            self._sender.start()

    def _send(self, job: tuple) -> None:
        try:
            self._conn.send(job)
        except (OSError, AttributeError):  # closed meanwhile (an error in the caller): nothing to draw
            pass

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
            raise RenderError(value)
        return list(value)

    def close(self, kill: bool = False) -> None:
        """End the child: it exits when its pipe closes, at once with ``kill``; safe to call twice."""
        if kill and self._proc is not None:
            self._proc.terminate()  # first: a sender blocked on a full pipe is released by the child's end
        if self._sender is not None:
            self._sender.join()
            self._sender = None
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        if self._proc is not None:
            self._proc.join(timeout=60)
            if self._proc.is_alive():
                self._proc.terminate()
                self._proc.join()
            self._proc = None

    def __enter__(self) -> "Painter":
        return self

    def __exit__(self, exc_type, *_) -> None:
        self.close(kill=exc_type is not None)  # after an error nobody waits for the figures
