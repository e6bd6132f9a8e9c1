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

__all__ = ["Progress", "NO_PROGRESS"]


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
