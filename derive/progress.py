"""Progress on stderr: a stage that takes longer than a moment is named while it runs, on a terminal only.

>>> import io
>>> out = io.StringIO()
>>> p = Progress(out, after=0.0, enabled=True)
>>> with p.stage("roots"):
...     import time; time.sleep(0.05)
>>> out.getvalue().startswith("derive: roots ...")
True
>>> with Progress(io.StringIO()).stage("silent when not a terminal"):
...     pass
"""
from __future__ import annotations

import contextlib
import sys
import threading
import time

__all__ = ["Progress", "NO_PROGRESS", "rate_printer"]


class Progress:
    """Names each stage on ``stream`` once it has run ``after`` seconds (and its time when it ends)."""

    def __init__(self, stream=None, *, after: float = 2.0, enabled: bool | None = None):
        self.stream = sys.stderr if stream is None else stream
        isatty = getattr(self.stream, "isatty", lambda: False)
        self.enabled = bool(isatty()) if enabled is None else enabled
        self.after = after

    @contextlib.contextmanager
    def stage(self, name: str):
        if not self.enabled:
            yield
            return
        shown = threading.Event()
        t0 = time.perf_counter()

        def show() -> None:
            shown.set()
            print(f"derive: {name} ...", file=self.stream, flush=True)

        timer = threading.Timer(self.after, show)
        timer.daemon = True
        timer.start()
        try:
            yield
        finally:
            timer.cancel()
            if shown.is_set():
                print(f"derive: {name}: {time.perf_counter() - t0:.1f} s", file=self.stream, flush=True)


NO_PROGRESS = Progress(enabled=False)


def rate_printer(stream=None, *, after: float = 1.0, enabled: bool | None = None):
    """A ``progress(done, total, seconds)`` callback that draws a bar with the rate and the time left on a
    terminal, once the work has run ``after`` seconds, at most 4 times a second.

    >>> import io
    >>> out = io.StringIO()
    >>> show = rate_printer(out, after=0.0, enabled=True)
    >>> show(50, 100, 1.0); show(100, 100, 2.0)
    >>> "100/100" in out.getvalue() and "designs/s" in out.getvalue()
    True
    """
    stream = sys.stderr if stream is None else stream
    on = bool(getattr(stream, "isatty", lambda: False)()) if enabled is None else enabled
    last = [-1.0]

    def show(done: int, total: int, seconds: float) -> None:
        if not on or seconds < after or (seconds - last[0] < 0.25 and done < total):
            return
        last[0] = seconds
        rate = done / max(seconds, 1e-9)
        left = (total - done) / rate if rate > 0 else float("inf")
        bar = "#" * int(30 * done / max(total, 1))
        end = "\n" if done >= total else ""
        print(f"\rderive: [{bar:<30}] {done}/{total} designs, {rate:.3g} designs/s, {left:.0f} s left ",
              end=end, file=stream, flush=True)

    return show
