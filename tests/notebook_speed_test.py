"""The notebook's faster execution (issue 23 item 1) changes nothing it shows: derive's own kernel (started
first, Unix sockets, modules loaded as it starts, killed at the end) against nbclient's standard start of
Jupyter's ``python3`` kernel; ``show_figures`` (figures drawn side by side by forked processes) against
``plt.show()``; the paper check computed beside the kernel only when the cache lacks it."""
from __future__ import annotations

import json
import os

import nbformat
import pytest

import derive
from derive.outputs.kernel import Kernel
from derive.outputs.notebook import _merged, build, execute

SETUP = ("import matplotlib.pyplot as plt\nimport derive\nfrom derive.outputs import figures\n"
         "from derive.outputs.cells import show_figures\n"
         "a = derive.analyze(derive.loads({text!r}))\nframe = figures.frame(a)\nfr = a.frequency_response()\n"
         "cur = a.reduction_curve()\nprint(a.model.title)")
DRAW = ("figures.plot_afc(fr, frame, plt)\nfigures.plot_transmissibility(fr, frame, plt)\n"
        "figures.plot_reduction(cur, frame, plt)\n")


def _notebook(one_mass, *cells: str) -> nbformat.NotebookNode:
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    text = one_mass.read_text(encoding="utf-8")
    nb.cells = [nbformat.v4.new_code_cell(SETUP.format(text=text))] + [nbformat.v4.new_code_cell(c) for c in cells]
    return nb


def _figures(cell) -> list[tuple]:
    return [(o["output_type"], json.dumps(o.get("data"), sort_keys=True), json.dumps(o.get("metadata"), sort_keys=True))
            for o in cell.outputs if o["output_type"] != "stream"]


@pytest.mark.slow
def test_derives_kernel_gives_what_nbclients_standard_start_gives(one_mass, tmp_path):
    """The same notebook through nbclient's own kernel start (jupyter_client, the python3 kernel spec, TCP) and
    through derive's: the same outputs, execution counts and language_info, byte for byte."""
    from nbclient import NotebookClient

    nb = _notebook(one_mass, DRAW + "plt.show()", "print(1 + 1)\n2 ** 10")
    theirs = nbformat.from_dict(json.loads(json.dumps(nb)))
    NotebookClient(theirs, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    ours = execute(nb)
    assert [c.execution_count for c in theirs.cells] == [c.execution_count for c in ours.cells] == [1, 2, 3]
    assert ours.metadata["language_info"] == theirs.metadata["language_info"]
    for a, b in zip(theirs.cells, ours.cells):  # nbclient's stream outputs merged as derive merges them
        assert _merged(list(a.outputs)) == list(b.outputs)
    assert len(_figures(ours.cells[1])) == 3


@pytest.mark.slow
def test_show_figures_shows_what_plt_show_shows_drawn_by_forked_processes(one_mass):
    """``show_figures(plt)`` against ``plt.show()`` in one kernel: the same display messages in the same order,
    the figures then closed; and the kernel itself drew only the first share (the others came from its
    drawers: no share fell back to the kernel)."""
    count = ("import derive.outputs.cells as _cells\n_drawn = []\n_own = _cells._show_only\n"
             "def _counted(plt, gcf, figs, share):\n    _drawn.append(list(share))\n    return _own(plt, gcf, figs, share)\n"
             "_cells._show_only = _counted")
    nb = execute(_notebook(one_mass, DRAW + "plt.show()", count, DRAW + "show_figures(plt)",
                           "print((plt.get_fignums(), _drawn, len(__import__('os').sched_getaffinity(0))))"))
    shown, parallel = _figures(nb.cells[1]), _figures(nb.cells[3])
    assert len(shown) == 3 and shown == parallel
    fignums, drawn, cores = eval(nb.cells[4].outputs[0]["text"])
    assert fignums == []
    if cores >= 2:
        assert len(drawn) == 1 and len(drawn[0]) < 3  # one share here, the rest drawn by forked processes
    else:
        assert drawn == []  # one core: plt.show() itself


@pytest.mark.slow
def test_a_share_that_warns_is_drawn_again_by_the_kernel(one_mass):
    """A figure whose drawing warns in a drawer: drawn again by the kernel, so the notebook shows the warnings
    and the figures exactly as with ``plt.show()``."""
    loud = ("import warnings\nfrom matplotlib.text import Text\nwarnings.simplefilter('always')\n"
            "class Loud(Text):\n    def draw(self, renderer):\n        warnings.warn('drawn with a warning')\n"
            "        return super().draw(renderer)")
    odd = ("fig, ax = plt.subplots(figsize=(2, 1))\nax.add_artist(Loud(0.5, 0.5, 'x'))\n"
           "fig2, ax2 = plt.subplots(figsize=(2, 1))\nax2.add_artist(Loud(0.5, 0.5, 'y'))\n")
    nb = execute(_notebook(one_mass, loud, odd + "plt.show()", odd + "show_figures(plt)"))
    plain, parallel = nb.cells[2].outputs, nb.cells[3].outputs
    assert [o["output_type"] for o in plain] == [o["output_type"] for o in parallel]
    assert _figures(nb.cells[2]) == _figures(nb.cells[3]) and len(_figures(nb.cells[3])) == 2
    warned = [o["text"] for o in parallel if o["output_type"] == "stream"]
    assert warned and "drawn with a warning" in "".join(warned)
    assert warned == [o["text"] for o in plain if o["output_type"] == "stream"]


def test_show_figures_outside_a_kernel_is_plt_show():
    """No IPython shell (a script): ``plt.show()`` itself, whatever figures are open."""
    from derive.outputs.cells import show_figures

    calls = []

    class Plt:  # what show_figures asks of pyplot
        def show(self, **kw):
            calls.append(kw)

        def get_backend(self):
            return "module://matplotlib_inline.backend_inline"

    show_figures(Plt())
    assert calls == [{}]


@pytest.mark.slow
def test_the_kernel_leaves_nothing_and_a_dead_kernel_is_an_error_not_a_wait(tmp_path):
    """Unix sockets in a private folder (mode 0700, removed with the kernel); a kernel that died before it
    answered is a one-line error at once (before: jupyter_client waited out its 60 s startup timeout)."""
    import signal
    import stat
    import time

    k = Kernel()
    info = json.loads(k.connection_file.read_text())
    assert info["transport"] == "ipc" and stat.S_IMODE(k.root.stat().st_mode) == 0o700
    assert stat.S_IMODE(k.connection_file.stat().st_mode) == 0o600
    os.killpg(k.process.pid, signal.SIGKILL)
    k.process.wait()
    t = time.monotonic()
    with pytest.raises(derive.RenderError, match=r"^notebook execution failed: RuntimeError: the kernel died"):
        execute(nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("1")]), kernel=k)
    assert time.monotonic() - t < 30  # not the startup timeout (60 s): checked against the process, not waited
    assert not k.root.exists()


@pytest.mark.slow
def test_the_paper_check_is_computed_beside_the_kernel_only_when_missing(tmp_path, monkeypatch, paper):
    """The helper process computes the paper check into an empty cache; with the entry there, none is forked.
    The entry is compared with the check computed here without the cache (report_data would read the entry)."""
    from derive.audit.paper import _report_data, _report_key, report_data_cached
    from derive.core.cache import lookup
    from derive.outputs.notebook import _prefetch, _reap

    monkeypatch.setenv("DERIVE_CACHE", str(tmp_path / "cache"))
    nb = build(paper, tmp_path)
    assert not report_data_cached(paper)
    pid = _prefetch(nb, tmp_path)
    assert pid is not None
    _reap(pid)
    assert report_data_cached(paper)
    assert lookup(*_report_key(paper, False)) == _report_data(derive.analyze(paper), False)  # what the kernel finds
    assert _prefetch(nb, tmp_path) is None


@pytest.mark.parametrize("own", [False, True])
def test_a_drawer_moves_no_file_offset_of_the_kernel(tmp_path, own):
    """A forked process shares its parent's file offsets (the hazard: matplotlib's font files, read by seek and
    read; a drawer's reads made the kernel load glyphs from the wrong place). After ``own_file_offsets`` the
    child's seek leaves the parent's offset where it was, and the child starts from the same offset."""
    from derive.outputs.painter import own_file_offsets

    f = tmp_path / "font.ttf"
    f.write_bytes(bytes(range(256)) * 16)
    with open(f, "rb", buffering=0) as fh:
        fh.seek(100)
        pid = os.fork()
        if pid == 0:  # the drawer
            code = 1
            try:
                if own:
                    own_file_offsets()
                start = os.lseek(fh.fileno(), 0, os.SEEK_CUR)
                fh.seek(0, os.SEEK_END)
                code = 0 if start == 100 else 2
            finally:
                os._exit(code)
        _, status = os.waitpid(pid, 0)
        assert os.waitstatus_to_exitcode(status) == 0
        assert os.lseek(fh.fileno(), 0, os.SEEK_CUR) == (100 if own else 4096)  # shared: moved by the child


def test_a_drawer_that_sends_nothing_in_time_is_drawn_by_the_kernel():
    """A forked drawer that hangs (a lock another thread of the kernel held at the fork): after the deadline its
    share falls back to the kernel (None) instead of the notebook waiting for ever; a drawer that answers is read."""
    import pickle
    import time

    from derive.outputs.cells import _collect_drawer, _end_drawer

    def fork(body):
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:
            try:
                os.close(r)
                body(w)
            finally:
                os._exit(0)
        os.close(w)
        return pid, r

    hung = fork(lambda w: time.sleep(60))
    t = time.monotonic()
    assert _collect_drawer(hung, seconds=0.5) is None
    assert time.monotonic() - t < 30
    _end_drawer(hung)  # killed and reaped
    with pytest.raises(ChildProcessError):
        os.waitpid(hung[0], os.WNOHANG)
    answered = fork(lambda w: os.write(w, pickle.dumps([({"text/plain": "x"}, {}, {})])))
    assert _collect_drawer(answered, seconds=30) == [({"text/plain": "x"}, {}, {})]
    _end_drawer(answered)
