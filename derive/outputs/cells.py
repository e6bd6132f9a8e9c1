"""What the cells of derive's notebooks call besides derive's API: the model of the parameters cell
(:func:`load_params`) and ``plt.show()`` with the figures drawn on every core (:func:`show_figures`).

The kernel imports this module, not :mod:`derive.outputs.notebook` (nbformat and its JSON schemas, which a
kernel has no use for: a tenth of a second of its start).
"""
from __future__ import annotations

import builtins
import gc
import io
import json
import os
import pickle
import select
import signal
import sys
import time
import warnings
from pathlib import Path

from ..core.model import PRESETS, Model, load, preset, with_values
from ..errors import ParameterError
from .painter import FDS, own_file_offsets, reap

__all__ = ["load_params", "show_figures", "NOTEBOOK_DIR", "INLINE"]

#: the environment variable that tells :func:`load_params` the notebook's folder (set by :func:`execute`, whose
#: kernel runs elsewhere); without it the kernel's working folder, which Jupyter makes the notebook's
NOTEBOOK_DIR = "DERIVE_NOTEBOOK_DIR"



def load_params(params, overrides=None, *, here: str | os.PathLike | None = None) -> Model:
    """The model of a notebook's ``parameters`` cell (papermill may set both, as text).

    ``params`` is a preset's name (``paper``, ``hydromount``; a file of that name in the notebook's folder wins) or
    a parameter file, relative to the notebook's folder ``here`` (default: the ``DERIVE_NOTEBOOK_DIR`` environment
    variable, else the working folder, which Jupyter makes the notebook's); ``overrides`` a dict of masses or
    element values by name, or its JSON text."""
    here = Path(here or os.environ.get(NOTEBOOK_DIR) or os.getcwd())
    name = str(params)
    path = Path(name).expanduser()
    # lexically: the notebook's folder may not exist yet (--execute runs before the notebook is written), and
    # the OS does not walk '..' out of a folder that is not there
    path = path if path.is_absolute() else Path(os.path.normpath(here / path))
    if name in PRESETS and not path.exists():
        model = preset(name)
    elif path.exists():
        model = load(path)
    else:
        raise ParameterError("params", "", f"{name!r} is neither a file in {here} nor a preset ({', '.join(PRESETS)}); "
                                           "a relative path is read from the notebook's folder (papermill started "
                                           "elsewhere: add --cwd FOLDER_OF_THE_NOTEBOOK)")
    if isinstance(overrides, str):  # papermill -p passes values as text
        try:
            overrides = json.loads(overrides)
        except ValueError as exc:
            raise ParameterError("overrides", "", f"not JSON ({exc}): write e.g. '{{\"c0\": 30000}}'") from None
    return with_values(model, {} if overrides is None else overrides)



#: the backend whose figures :func:`show_figures` draws side by side (the kernel's default: PNGs in the notebook)
INLINE = "module://matplotlib_inline.backend_inline"


def show_figures(plt) -> None:
    """``plt.show()``: every open figure shown in the notebook, in order, then closed; with the inline backend
    of a Jupyter kernel, the figures are drawn side by side, one share on each core (forked processes).

    Each share is drawn by the backend's own ``show``, only with the figures of the share open, and its
    display messages are sent in order by the kernel: the same PNGs and the same messages as ``plt.show()``.
    A share whose process printed, warned, failed or died is drawn again here, as ``plt.show()`` would.
    Outside such a kernel (a script, another backend, no fork) this is ``plt.show()``.
    """
    get_ipython = getattr(builtins, "get_ipython", None)  # what IPython puts there: no import of IPython here
    shell = get_ipython() if get_ipython is not None else None
    gcf = getattr(plt, "_pylab_helpers", None)
    gcf = getattr(gcf, "Gcf", None)
    nums = list(gcf.figs) if gcf is not None else []
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    if (shell is None or getattr(shell, "display_pub", None) is None or plt.get_backend() != INLINE
            or not hasattr(os, "fork") or not os.path.isdir(FDS) or len(nums) < 2 or cores < 2):
        plt.show()
        return
    per = -(-len(nums) // min(cores, len(nums)))
    shares = [nums[k:k + per] for k in range(0, len(nums), per)]
    figs = gcf.figs
    drawers: list[tuple[int, int] | None] = [None]
    try:
        for share in shares[1:]:  # the first share is drawn here meanwhile
            drawers.append(_fork_drawer(plt, gcf, shell, share))
        for share, drawer in zip(shares, drawers):
            shown = _collect_drawer(drawer)
            if shown is None:  # drawn here: the backend sends the messages itself
                _show_only(plt, gcf, figs, share)
            else:
                for data, metadata, kw in shown:
                    shell.display_pub.publish(data=data, metadata=metadata, **kw)
    finally:
        for drawer in drawers:
            _end_drawer(drawer)
        gcf.figs = figs
    plt.close("all")  # as the inline backend's show does after it


def _show_only(plt, gcf, figs, share) -> None:
    """The backend's show with only the figures numbered ``share`` open (none closed)."""
    gcf.figs = type(figs)((n, figs[n]) for n in share if n in figs)
    try:
        plt.show(close=False)
    finally:
        gcf.figs = figs


def _fork_drawer(plt, gcf, shell, share) -> tuple[int, int] | None:
    """Fork a process that draws ``share`` through the backend's show and writes the display messages it would
    have sent (or None: something else happened) to a pipe. Returns (pid, read end), or None (no fork)."""
    r, w = os.pipe()
    try:
        pid = os.fork()
    except OSError:
        os.close(r)
        os.close(w)
        return None
    if pid:
        os.close(w)
        return pid, r
    try:  # the child: a copy of the kernel; its own threads (zmq's, the output's) are not here, so it prints nothing
        os.close(r)
        signal.signal(signal.SIGINT, signal.SIG_DFL)  # an interrupt of the kernel's group ends it
        gc.disable()  # a short life: no collection walking (and so copying) the kernel's whole heap
        own_file_offsets()
        out = None
        sys.stdout = sys.stderr = text = io.StringIO()
        shown: list = []
        failed: list = []
        shell.display_pub.publish = lambda data, metadata=None, **kw: shown.append((data, metadata, kw))
        shell.showtraceback = lambda *a, **k: failed.append(a)
        shell._showtraceback = lambda *a, **k: failed.append(a)
        with warnings.catch_warnings(record=True) as warned:
            try:
                _show_only(plt, gcf, gcf.figs, share)
                out = shown if not (failed or warned or text.getvalue()) else None
            except BaseException:
                out = None
        with open(w, "wb") as f:
            f.write(pickle.dumps(out))
    finally:
        os._exit(0)


#: how long a drawer may take before its share is drawn by the kernel instead (a forked copy of a process with
#: threads could block on a lock another thread held at the fork: never wait on it for ever)
DRAWER_SECONDS = 300.0


def _collect_drawer(drawer, seconds: float | None = None) -> list | None:
    """The display messages of a drawer (None: none forked, or its share is to be drawn here: it failed, or
    sent nothing within ``seconds``, default :data:`DRAWER_SECONDS`)."""
    if drawer is None:
        return None
    pid, r = drawer
    deadline = time.monotonic() + (DRAWER_SECONDS if seconds is None else seconds)
    chunks = []
    while True:
        left = deadline - time.monotonic()
        if left <= 0 or not select.select([r], [], [], left)[0]:
            return None  # _end_drawer kills it
        chunk = os.read(r, 1 << 20)
        if not chunk:
            break
        chunks.append(chunk)
    payload = b"".join(chunks)
    try:
        return pickle.loads(payload) if payload else None
    except Exception:
        return None


def _end_drawer(drawer) -> None:
    if drawer is None:
        return
    pid, r = drawer
    try:
        os.close(r)
    except OSError:
        pass
    reap(pid, kill=True)  # done by now, unless something stopped us while it drew
