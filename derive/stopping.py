"""Stopping: Ctrl-C and SIGTERM end derive cleanly, wherever they land, and never between two renames.

Python runs a signal's handler in the main thread between two bytecodes, and that may be inside a finaliser
or a weakref callback (matplotlib and SymPy have many): an exception raised there is printed as "Exception
ignored in ..." and dropped, and the program goes on as if nothing had been asked. So the CLI's handlers
also *record* the stop (:func:`ask_to_stop`), and whatever publishes a result calls :func:`checkpoint`
first. Where a stop must not cut a step in two (moving a report in place, forking a drawer and noting its
pid) the step runs under :func:`deferred`. Masking the signal instead (``pthread_sigmask``) would not do:
it holds back one thread, and numpy's BLAS threads would take the signal for the process.
"""
from __future__ import annotations

import contextlib
import os
import signal
import threading
from multiprocessing import resource_tracker

__all__ = ["ask_to_stop", "note_stop", "stop_asked", "checkpoint", "deferred", "children_ignore_stops"]

_STOPPED_BY: int | None = None  # the signal that asked this process to stop, once one has
_STOPS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def _exception(signum: int) -> BaseException:
    return KeyboardInterrupt() if signum == signal.SIGINT else SystemExit(128 + signum)


def ask_to_stop(signum: int) -> None:
    """Stop this process for ``signum``: raise now, and again at every :func:`checkpoint` (the CLI's handlers)."""
    global _STOPPED_BY
    _STOPPED_BY = signum
    raise _exception(signum)


def note_stop(signum: int) -> None:
    """Record that ``signum`` asked this process to stop, without raising (a handler someone else installed,
    e.g. nbclient's on the event loop, runs meanwhile); :func:`checkpoint` raises it."""
    global _STOPPED_BY
    _STOPPED_BY = signum


def stop_asked() -> int | None:
    """The signal that asked this process to stop, or None."""
    return _STOPPED_BY


def checkpoint() -> None:
    """Raise the stop that was asked for, if any: called before anything is published.

    >>> checkpoint()   # nothing asked: nothing happens
    """
    if _STOPPED_BY is not None:
        raise _exception(_STOPPED_BY)


@contextlib.contextmanager
def deferred():
    """Run the block whole: Ctrl-C and SIGTERM that arrive meanwhile are handled right after it, as they
    would have been (the handlers in place before, the default action, or nothing when ignored).

    Only the main thread can change handlers; elsewhere the block runs as it is.

    >>> before = signal.signal(signal.SIGINT, signal.default_int_handler)  # Python's own Ctrl-C handler
    >>> seen = []
    >>> try:
    ...     with deferred():
    ...         signal.raise_signal(signal.SIGINT)
    ...         seen.append("the block, whole")
    ... except KeyboardInterrupt:
    ...     seen.append("then Ctrl-C")
    >>> seen
    ['the block, whole', 'then Ctrl-C']
    >>> _ = signal.signal(signal.SIGINT, before)
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got: list[int] = []
    before = {}
    for s in _STOPS:
        if signal.getsignal(s) is not None:  # None: a handler not set from Python, which we could not restore
            before[s] = signal.signal(s, lambda signum, _frame: got.append(signum))
    try:
        yield
    finally:
        for s, handler in before.items():
            signal.signal(s, handler)
        for s in dict.fromkeys(got):
            handler = before[s]
            if callable(handler):
                handler(s, None)
            elif handler == signal.SIG_DFL:
                os.kill(os.getpid(), s)


@contextlib.contextmanager
def children_ignore_stops():
    """Start processes in the block that never receive Ctrl-C or SIGHUP, which a terminal sends to the whole
    process group (a dask cluster's workers each printed a traceback): this process stops them itself. A stop
    that arrives meanwhile is not lost: it is handled right after the block (:func:`deferred`), and SIGTERM
    too, so that a cluster is never left half-started (its queues' semaphores were reported leaked).

    The children must refuse the signals from their first instruction on, before they could install anything,
    and an ignored disposition (the only one that survives exec) would have this process drop them too. So the
    block runs with both *blocked* in the calling thread instead: the threads it starts (dask's event loop,
    which spawns the workers) and every process they start inherit that mask, and a blocked signal stays
    pending in them, never delivered. This process keeps its handlers: a signal that reaches another of its
    threads, or the pending one when the mask is restored, goes to :func:`deferred`'s recorder.

    Only the main thread can do this (and where there is no ``pthread_sigmask``, the block is only deferred).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    with deferred():
        if not hasattr(signal, "pthread_sigmask"):  # not POSIX
            yield
            return
        stops = {signal.SIGINT, signal.SIGHUP}
        before = signal.pthread_sigmask(signal.SIG_BLOCK, stops)
        try:
            # multiprocessing's resource tracker, started by the first semaphore, unblocks SIGINT in the thread
            # that starts it (dask's event loop: its workers got Ctrl-C again): started here, then both blocked
            # again. It ignores SIGINT itself, and SIGHUP stays blocked in it (a hang-up killed it: "process
            # died unexpectedly", then a traceback per semaphore)
            resource_tracker.ensure_running()
            signal.pthread_sigmask(signal.SIG_BLOCK, stops)
            yield
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, before)  # a pending stop runs the recorder here
