"""``derive notebook``: an nbformat v4 notebook that re-derives the analysis live with derive's public API.

The parameters cell is tagged ``parameters`` (papermill-compatible): a cell injected after it that sets
``params`` or ``overrides`` changes every result. Execution goes through nbclient; a failing cell is named.
"""
from __future__ import annotations

import asyncio
import logging
import os
import re
import signal
import sys
import tempfile
from pathlib import Path
from queue import Empty

import nbformat
from nbformat import v4

from .. import __version__
from ..audit.paper import report_data, report_data_cached
from ..core.analysis import analyze
from ..core.cache import folder as cache_folder
from ..errors import RenderError, writing
from ..core.formatting import md_escape
from ..guard import check_notebook_file, umask
from ..core.model import PRESETS, Model, preset_path
from ..stopping import checkpoint, note_stop, stop_asked
from .cells import NOTEBOOK_DIR, load_params
from .kernel import Kernel
from .painter import reap

__all__ = ["build", "execute", "write_notebook", "load_params", "params_of", "NOTEBOOK_DIR"]

def _md(text: str):
    return v4.new_markdown_cell(text)


def _code(src: str, tags: list[str] | None = None):
    cell = v4.new_code_cell(src)
    if tags:
        cell.metadata["tags"] = tags
    return cell


# What the notebook says depends on the network, as in the report: the paper's per-mass forms only for a plain
# network of masses, springs and dampers; the force form and det K for one with inerters, nodes or levers.
_EOM_PLAIN = ("## Equations of motion\n\nForce form $M\\ddot x + B\\dot x + Cx = b_0\\dot x_0 + c_0 x_0 + F$, "
              "then per mass (the paper's (1)-(2)) with the coefficients $b_{ij}$, $c_{ij}$.")
_EOM_NETWORK = ("## Equations of motion\n\nForce form over the masses' and then the nodes' coordinates, "
                "$M\\ddot x + B\\dot x + Cx = m_0\\ddot x_0 + b_0\\dot x_0 + c_0 x_0 + F$ ($M$ holds the masses and "
                "the inerters); a network with inerters, massless nodes or levers has no per-mass form.")
_Q_PLAIN = ("## Determinants and the characteristic polynomial\n\n$Q(\\lambda) = \\det(\\lambda^2 I + \\lambda\\tilde B + "
            "\\tilde C) = \\sum_k \\Delta_k \\lambda^k$ (the paper's (5)).")
_Q_NETWORK = ("## Determinants and the characteristic polynomial\n\n$Q(\\lambda) = \\det K(\\lambda)/\\kappa = "
              "\\sum_k \\Delta_k \\lambda^k$ with $K(\\lambda) = \\lambda^2 M + \\lambda B + C$ and $\\kappa$ the "
              "leading coefficient of $\\det K$: the true order of the network.")
_DEC_PLAIN = ("## Decoupled equations\n\nEach coordinate obeys $Q(D)\\,x_i = \\sum_j \\operatorname{adj}Z(D)_{ij}\\,g_j$ "
              "(the paper's (3)-(4)); for each variant, with the numbers and the load frequencies as symbols "
              "((7), (9)).")
_DEC_NETWORK = ("## Decoupled equations\n\nEach coordinate obeys $Q(D)\\,x_i = \\sum_j \\operatorname{adj}K(D)_{ij}\\,"
                "F_j/\\kappa$ with the forces $F_j$ on each coordinate.")


def params_of(model: Model, where: Path | None = None) -> str:
    """What a notebook in the folder ``where`` calls ``model``'s parameters: a preset's name, or the parameter
    file's path relative to ``where`` (absolute without ``where``: the folder is not known)."""
    src = Path(model.source).resolve()
    for name in PRESETS:
        if src == preset_path(name).resolve():
            return name
    return str(src) if where is None else os.path.relpath(src, Path(where).resolve())


def build(model: Model, where: Path | None = None) -> nbformat.NotebookNode:
    """The notebook for ``model`` (its parameter file is referenced, not copied: change it and re-run), to be
    saved in the folder ``where``: the file is named relative to it (absolute without ``where``)."""
    is_paper = Path(model.source).resolve() == preset_path("paper").resolve()
    params = params_of(model, where)
    nb = v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.metadata["language_info"] = {"name": "python"}
    nb.metadata["derive"] = {"version": __version__, "params": params}
    cells = [
        _md(f"# {md_escape(model.title)}\n\nA live derivation with **derive** {__version__}. Change a parameter in the next cell "
            "(or inject one, papermill-style) and re-run all cells: every result below is recomputed."),
        _code(f"params = {params!r}  # a parameter file (relative to this notebook), or a preset: paper, hydromount\n"
              "overrides = {}  # e.g. {\"c0\": 30000.0}: masses or element values by name", tags=["parameters"]),
        _code("import matplotlib.pyplot as plt\nimport sympy as sp\n"
              "from IPython.display import Math, display\n\n"
              "import derive\n"
              "from derive.outputs import figures\nfrom derive.core.formatting import Latexer\n"
              "from derive.outputs.cells import load_params, show_figures\n\n"
              "model = load_params(params, overrides)  # a preset's name, or a file relative to this notebook\n"
              "a = derive.analyze(model)\n"
              "d, num = a.derivation, a.numeric\n"
              "frame = figures.frame(a)  # what the plots label: coordinates, load frequencies, ...\n"
              "L = Latexer.for_model(model)  # names as the report prints them: engine -> m_engine\n\n"
              "def show(expr, lhs=None):\n"
              "    \"\"\"An expression in derive's symbols, as the report typesets it.\"\"\"\n"
              "    display(Math((lhs + ' = ' if lhs else '') + L.tex(expr)))\n\n"
              "print(model.title)\nprint({k: float(v) for k, v in model.values().items()})"),
        _md(_EOM_PLAIN if model.is_plain else _EOM_NETWORK),
        _code("if len(model.dofs) <= 6:\n    for k in ('M', 'B', 'C'):\n        show(getattr(d.network, k), k)\n"
              "for k, expr in d.coefficients.items():\n    print(f\"{k} = {expr} = {float(num.coefficients[k]):.10g}\")"),
        _md(_Q_PLAIN if model.is_plain else _Q_NETWORK),
        _code("from derive.core.derivation import term_counts\n"
              "# terms of each Delta_k in the symbols: counted without deriving them (a network with inerters,\n"
              "# nodes or levers is derived to count, so only up to 6 coordinates)\n"
              "counts = term_counts(model) if model.is_plain or len(model.dofs) <= 6 else None\n"
              "full = counts is not None and sum(counts) <= 600  # as the report: print only readable expressions\n"
              "for k, val in enumerate(num.char.delta):\n"
              "    expr = d.char.delta[k] if full else f\"({counts[k] if counts else 'many'} terms: d.char.delta[{k}])\"\n"
              "    print(f\"Delta_{k} = {expr} = {float(val):.16g}\")\n"
              "if full:\n    show(d.char.Q(), r'Q(\\lambda)')"),
        _md(_DEC_PLAIN if model.is_plain else _DEC_NETWORK),
        _code("from derive.core.solution import steady_state\n"
              "D = sp.Symbol('D')\n"
              "for i, c in enumerate(model.coordinates if full else ()):\n"
              "    print(c, ':', [sp.factor(d.char.adj_entry(i, j, D)) for j in range(len(model.dofs))])\n"
              "for v in model.variants:\n"
              "    if a.steady[v.name] is None or not full:\n        continue\n"
              "    ss = steady_state(model, num.network, num.char, v, symbolic_frequency=True)\n"
              "    for t in ss.rhs:\n"
              "        print(v.name, t.coordinate, t.symbol, 'sin:', sp.N(sp.expand(t.sin), 10), 'cos:', sp.N(sp.expand(t.cos), 10))"),
        _md("## Roots and stability\n\nEvery test with what it proves: necessary, sufficient, or both."),
        _code("print(a.spectrum.classification)\nfor r in a.spectrum.roots:\n    print(f\"{r.real:+.10g} {r.imag:+.10g}i\")\n"
              "for c in a.stability.criteria:\n"
              "    print(f\"[{'holds' if c.holds else 'FAILS'}] {c.name} ({c.logic}):\", "
              "[None if x is None else float(x) for x in c.values])"),
        _md("## Solutions\n\nSteady states (the paper's (8), (10)), time histories and phase trajectories (Fig. 4)."),
        _code("for v in model.variants:\n"
              "    ss = a.steady[v.name]\n"
              "    if ss is None:\n        print(a.resonance[v.name])\n        continue\n"
              "    for t in ss.terms:\n"
              "        print(v.name, t.coordinate, float(t.omega), f\"sin {float(t.sin):.10e}\", f\"cos {float(t.cos):.10e}\")\n"
              "    gs = a.general_solution(v.name)\n"
              "    figures.plot_time(gs, frame, plt)\n"
              "    figures.plot_phase_plane(gs, frame, plt)\n"
              "show_figures(plt)  # plt.show(), the figures drawn side by side on every core"),
        _md("## Amplitude-frequency characteristics and transmissibility (Fig. 3)"),
        _code("fr = a.frequency_response()\nfigures.plot_afc(fr, frame, plt)\n"
              "figures.plot_transmissibility(fr, frame, plt)\nshow_figures(plt)"),
        _md("## Single-mass reduction (impedance method) and criterion (11)"),
        _code("r = a.reduction\nprint(r.as_dict())\ncur = a.reduction_curve()\n"
              "figures.plot_reduction(cur, frame, plt)\nfigures.plot_criterion(cur, frame, plt)\nshow_figures(plt)"),
    ]
    if any(v.case != "harmonic" for v in model.variants):  # shocks, records, random loads (issue 21)
        cells += [_md("## Shocks, records and random vibration\n\nThe peaks (with their times) and the rattle space "
                      "of every element for each transient variant, with its time histories and shock response "
                      "spectrum (maximax, 5 % damping); RMS and 3-sigma values and the response PSDs for each "
                      "random variant: the numbers of `results.json` and of the report."),
                  _code("from derive.outputs import load_cases, plots\n"
                        "for v in model.variants:\n"
                        "    r = a.load_cases.get(v.name)\n"
                        "    if r is None:\n        continue\n"
                        "    if v.case == 'random':\n"
                        "        for x in r.rms:\n"
                        "            print(v.name, x.coordinate, 'RMS x', x.displacement, 'x - x0', x.relative_displacement,\n"
                        "                  'x\\'\\'', x.acceleration, '3 sigma', 3 * x.acceleration)\n"
                        "        print(v.name, 'transmitted force RMS', r.force_rms)\n"
                        "        plots.plot_psd(load_cases.response_psd(a, v.name), frame, plt); plt.show()\n"
                        "        continue\n"
                        "    for p in r.peaks:\n"
                        "        print(v.name, p.coordinate, 'max |x - x0|', p.relative_displacement, 'at',\n"
                        "              p.time_relative_displacement, \"max |x''|\", p.acceleration, 'at', p.time_acceleration)\n"
                        "    print(v.name, 'transmitted force', r.force_peak, 'at', r.force_time)\n"
                        "    s = load_cases.shock(a, v.name)\n"
                        "    for names, lo, hi, ratio, peak, t in s.deformations:\n"
                        "        print(v.name, 'rattle space', names, f'{lo}-{hi}', peak, 'at', t)\n"
                        "    plots.plot_shock(s.history, frame, plt); plt.show()\n"
                        "    plots.plot_srs(s.spectrum, frame, plt); plt.show()")]
    if is_paper:
        cells += [_md("## The paper's printed numbers\n\nEach reproduced, or its error found by a search "
                      "(`derive check-paper`)."),
                  _code("from derive.audit.paper import report_data, table\n"
                        "if params == 'paper' and not overrides:\n    print(table(report_data(a)))")]
    cells += [_md("## The results document\n\nThe same JSON as `derive analyze --json`."),
              _code("print(derive.to_json(a))", tags=["results"])]
    for k, c in enumerate(cells):
        c["id"] = f"derive-{k:02d}"  # nbformat's default ids are random: fixed ones keep the file deterministic
    nb.cells = cells
    return nb


def execute(nb: nbformat.NotebookNode, timeout: int = 600, *, where: Path | None = None,
            kernel: Kernel | None = None) -> nbformat.NotebookNode:
    """Run every cell with nbclient; an error names the cell.

    The kernel (a :class:`~derive.outputs.kernel.Kernel`, started here unless the caller started it earlier,
    and ended here in any case) runs in a new, empty, private folder (removed afterwards): the kernel puts its
    working folder first on ``sys.path`` and matplotlib reads a ``matplotlibrc`` there, so a file planted beside
    the output (a ``sympy.py``) must not be where it starts. A parameter file named relative to the notebook is
    read from ``where``, the notebook's folder (told to the kernel by ``DERIVE_NOTEBOOK_DIR``; default: the
    working folder).
    """
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError

    try:
        kernel = kernel or Kernel()
        client = NotebookClient(nb, km=kernel, timeout=timeout, kernel_name="python3", record_timing=False,
                                resources={"metadata": {"path": str(kernel.cwd)}})
        loop = _StopAwareLoop()  # nbclient puts its signal handlers on the running loop: this one
        try:
            _run(client, kernel, loop, nb, CellExecutionError, str(Path(where or os.getcwd()).resolve()))
        finally:
            loop.close()
    finally:
        if kernel is not None:
            kernel.close()
    for k, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        err = next((o for o in cell.get("outputs", []) if o.get("output_type") == "error"), None)
        if err is not None:  # an error shown without raising (a figure that failed to render): still a failure
            raise RenderError(f"notebook cell [{k}] failed: {err.get('ename', 'error')}: {err.get('evalue', '')}")
        cell["outputs"] = _merged(cell.get("outputs", []))
    return nb


def _merged(outputs: list) -> list:
    """Consecutive stream outputs of one stream as one (the kernel splits them where its buffer flushed, which
    varies run to run): the executed notebook is the same bytes every time."""
    out: list = []
    for o in outputs:
        if (o.get("output_type") == "stream" and out and out[-1].get("output_type") == "stream"
                and out[-1].get("name") == o.get("name")):
            out[-1]["text"] = out[-1]["text"] + o["text"]
        else:
            out.append(o)
    return out


class _StopAwareLoop(asyncio.SelectorEventLoop):
    """nbclient puts its own SIGINT/SIGTERM handlers on the event loop (they shut the kernel down) and, when done,
    resets them to the default, dropping derive's. This loop records the stop for :func:`checkpoint` too, and
    gives derive's handlers back afterwards."""

    def __init__(self):
        super().__init__()
        self._before: dict[int, object] = {}

    def add_signal_handler(self, sig, callback, *args):
        self._before.setdefault(sig, signal.getsignal(sig))

        def both(*a):
            note_stop(sig)
            callback(*a)

        super().add_signal_handler(sig, both, *args)

    def remove_signal_handler(self, sig):
        done = super().remove_signal_handler(sig)
        before = self._before.pop(sig, None)
        if before is not None:
            signal.signal(sig, before)
        return done


def _run(client, kernel: Kernel, loop, nb: nbformat.NotebookNode, CellExecutionError, where: str) -> None:
    quiet = logging.getLogger("traitlets")  # nbclient's and jupyter_client's log: a stop makes it print tracebacks
    level = quiet.level
    try:
        loop.run_until_complete(_drive(client, kernel, where))
    except BaseException as exc:
        # Ctrl-C or SIGTERM reaches us through nbclient's event loop and comes out as whatever it was doing
        # (AssertionError, DeadKernelError, CancelledError): stop as asked. The caller ends the kernel.
        if stop_asked() is not None:
            quiet.setLevel(logging.CRITICAL)
            words = {signal.SIGTERM: "terminated", signal.SIGHUP: "hung up"}.get(stop_asked())
            if words and not isinstance(exc, (KeyboardInterrupt, SystemExit)):  # derive's handler did not run
                print(f"derive: {words}", file=sys.stderr)
            checkpoint()
        if not isinstance(exc, Exception):
            raise
        _failed(exc, nb, CellExecutionError)
    finally:
        if client.kc is not None:
            client.kc.stop_channels()
        quiet.setLevel(level)


async def _drive(client, kernel: Kernel, where: str) -> None:
    """Connect to the kernel, wait until it answers, tell it the notebook's folder, run the cells."""
    kc = client.kc = kernel.client()
    kc.start_channels(shell=True, iopub=True, stdin=False, hb=False, control=False)
    await _ready(kc, kernel, client.startup_timeout)
    # the notebook's folder, for load_params (the folder may not be known yet when the kernel starts):
    # a silent request (no execution count, no history, no output), binding no name
    msg_id = kc.execute(f"__import__('os').environ[{NOTEBOOK_DIR!r}] = {where!r}", silent=True, store_history=False)
    reply = await client.async_wait_for_reply(msg_id)
    if reply is None or reply["content"].get("status") != "ok":
        raise RuntimeError(f"the kernel could not be told the notebook's folder: {reply and reply['content']}")
    await client.async_execute()


async def _ready(kc, kernel: Kernel, timeout: float) -> None:
    """Wait for the kernel's kernel_info reply on the shell channel and for a first message on the IOPub one
    (its welcome, or the status of that request): the cells' outputs are not lost to a late subscription."""
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout
    msg_id, replied, heard = kc.kernel_info(), False, False
    while not (replied and heard):
        if not kernel.alive():
            raise RuntimeError("the kernel died before replying to kernel_info")
        if loop.time() > deadline:
            raise RuntimeError(f"the kernel did not respond in {timeout:g} s")
        if not replied:
            try:
                msg = await kc.get_shell_msg(timeout=0.05)
            except Empty:
                continue
            replied = msg["parent_header"].get("msg_id") == msg_id
        else:
            try:
                await kc.get_iopub_msg(timeout=0.2)
                heard = True
            except Empty:  # subscribed too late for the reply's status: ask again
                msg_id, replied = kc.kernel_info(), False


#: a terminal colour sequence (ESC [ ... m)
_ANSI = re.compile(r"\x1b\[[0-9;]*m")


def _failed(exc: Exception, nb: nbformat.NotebookNode, CellExecutionError) -> None:
    """Raise a RenderError naming the cell that failed, or what went wrong with the kernel."""
    if isinstance(exc, CellExecutionError):
        idx = next((k for k, c in enumerate(nb.cells) if c.cell_type == "code" and any(
            o.get("output_type") == "error" for o in c.get("outputs", []))), None)
        text = _ANSI.sub("", str(exc)).strip()  # the kernel colours its traceback for a terminal
        first = text.splitlines()[-1] if text else type(exc).__name__
        raise RenderError(f"notebook cell [{idx}] failed: {first}") from None
    # the kernel could not start, a timeout
    raise RenderError(f"notebook execution failed: {type(exc).__name__}: {exc}") from None


def _prefetch(nb: nbformat.NotebookNode, where: Path) -> int | None:
    """Fork a process that computes, into derive's disk cache (:mod:`derive.core.cache`), what the kernel will
    look up there: the paper check of the paper's notebook (a second or more in a cold cache). It runs on a
    core the kernel leaves idle while it starts and derives; the kernel finds the entry (or, if it gets there
    first, computes it itself: the same value). Returns the pid, or None (nothing to compute, or no fork)."""
    params = nb.metadata.get("derive", {}).get("params")
    if params != "paper" or not hasattr(os, "fork"):  # the only cell whose result is kept (see build)
        return None
    if cache_folder() is None:
        return None
    model = load_params(params, {}, here=where)  # the kernel's own model
    if report_data_cached(model):  # no process, no analysis beside the kernel's start
        return None
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid:
        return pid
    try:  # the child: derive's handlers (and any stop) are the parent's; this one just ends
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            signal.signal(sig, signal.SIG_DFL)
        report_data(analyze(model))  # the kernel's own call
    except BaseException:  # nothing to report: the kernel computes what is missing
        pass
    finally:
        os._exit(0)


def _reap(pid: int | None, kill: bool = False) -> None:
    """Wait for the :func:`_prefetch` process (done long before the kernel is: waited, not killed, so that it
    never leaves a half-written entry behind); with ``kill`` (an error or a stop) end it first."""
    reap(pid, kill=kill)


def write_notebook(model: Model, out: Path, *, run: bool = False, kernel: Kernel | None = None) -> Path:
    """Build (and with ``run`` execute) the notebook and write it atomically.

    ``out`` must end in ``.ipynb`` and may replace only a notebook derive wrote (see :mod:`derive.guard`).
    ``kernel``: one the caller started earlier for ``run`` (see :mod:`derive.outputs.kernel`), ended here.
    """
    out = Path(out)
    try:
        check_notebook_file(out, params=model.source)
        nb = build(model, out.parent)
        if run:
            helper = _prefetch(nb, out.parent)  # before nbclient starts its threads: a fork copies only this one
            try:
                execute(nb, where=out.parent, kernel=kernel)
            except BaseException:
                _reap(helper, kill=True)
                raise
            _reap(helper)
    finally:
        if kernel is not None:
            kernel.close()
    tmp = None
    with writing(out, "the notebook"):
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
            # a new file of our own (O_EXCL), never one planted under a predictable name
            fd, name = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent)
            tmp = Path(name)
            os.fchmod(fd, 0o666 & ~umask())
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                nbformat.write(nb, fh)
            checkpoint()  # a Ctrl-C or SIGTERM whose exception was dropped still stops us before we publish
            check_notebook_file(out, params=model.source)  # again: something may have been put there meanwhile
            tmp.replace(out)
        except BaseException:
            if tmp is not None:
                tmp.unlink(missing_ok=True)
            raise
    return out
