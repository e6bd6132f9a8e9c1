from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import pytest

import derive

DATA = Path(__file__).parent / "data"


def pytest_configure(config):
    """One disk cache of derive's (:mod:`derive.core.cache`) for the whole session, never the user's: a new
    folder made by the controlling process, so that the xdist workers (which inherit its environment) and the
    ``derive`` processes the tests start share what one of them computed (the paper check, a design map).
    ``DERIVE_CACHE=off`` is kept: the suite without a cache. The tests of the cache itself use their own."""
    if hasattr(config, "workerinput"):  # an xdist worker: the controller's folder is in its environment
        return
    if os.environ.get("DERIVE_CACHE", "x").strip().lower() in ("0", "off", "no", "false", ""):
        return
    config._derive_cache = (os.environ.get("DERIVE_CACHE"), tempfile.mkdtemp(prefix="derive-test-cache-"))
    os.environ["DERIVE_CACHE"] = config._derive_cache[1]


def pytest_unconfigure(config):
    saved = getattr(config, "_derive_cache", None)
    if saved is None:
        return
    before, made = saved
    if before is None:
        os.environ.pop("DERIVE_CACHE", None)
    else:
        os.environ["DERIVE_CACHE"] = before
    shutil.rmtree(made, ignore_errors=True)


@pytest.fixture(scope="session")
def paper():
    return derive.preset("paper")


@pytest.fixture(scope="session")
def paper_analysis(paper):
    return derive.analyze(paper)


@pytest.fixture(scope="session")
def three_mass():
    return derive.load(DATA / "three_mass.toml")


@pytest.fixture(scope="session")
def three_analysis(three_mass):
    return derive.analyze(three_mass)


@pytest.fixture(scope="session")
def three_report(three_analysis, tmp_path_factory):
    """``(folder, files)``: the three-mass report in Markdown and LaTeX (with its figures), written once per
    worker by ``write_report``. Tests read it (or copy it) and never write into it."""
    from derive.outputs.report import write_report

    out = tmp_path_factory.mktemp("three_report") / "r"
    return out, write_report(three_analysis, out, ("md", "tex"))


@pytest.fixture(scope="session")
def preset_report(tmp_path_factory):
    """``preset_report(name)``: the folder of ``derive report NAME --format md,tex,pdf`` for a preset (paper,
    hydromount), built once per worker in this process with its LaTeX log kept (``corpus_check.build``: the
    log in ``_latex/``, ``_build.json`` beside). The tests of the committed reports, the corpus, the PDF's
    text and the figures' fonts read the same build (each was a derive run and a LaTeX run of its own); they
    never write into it."""
    import corpus_check

    from derive.core.model import preset_path

    built: dict[str, Path] = {}

    def get(name: str) -> Path:
        if name not in built:
            folder = tmp_path_factory.mktemp(f"preset_{name}") / name
            info = corpus_check.build(preset_path(name), folder, in_process=True)
            assert info["rc"] == 0, info
            built[name] = folder
        return built[name]

    return get


@pytest.fixture
def group_ended():
    """``group_ended(pgid)``: has every process of that process group ended within a few seconds?"""
    return _ended


@pytest.fixture
def process_ended():
    """``process_ended(pid)``: has that one process ended within a few seconds?"""
    return lambda pid, seconds=5.0: _ended(pid, seconds, group=False)


def _ended(pid: int, seconds: float = 5.0, group: bool = True) -> bool:
    import os
    import time

    probe = os.killpg if group else os.kill
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        try:
            probe(pid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.1)
    return False


@pytest.fixture
def short_connect(monkeypatch):
    """:func:`derive.sweep.run.connect` with a 3 s deadline (dask's own TCP timeout then 1 s) instead of
    ``CONNECT_SECONDS`` (15 s): the tests of a silent or absent scheduler check the one-line error and that
    it comes within a bound, not the length of the default, which they would otherwise sit out (15 s, 5 s)."""
    import derive.sweep.run as sweep_run

    real = sweep_run.connect
    monkeypatch.setattr(sweep_run, "connect", lambda scheduler, seconds=3.0: real(scheduler, seconds))
    return 3.0


ONE_MASS = """title = "One mass"
[masses]
m = 1.0
[[elements]]
name = "k"
kind = "spring"
between = ["base", "m"]
value = 4.0
[[elements]]
name = "c"
kind = "damper"
between = ["base", "m"]
value = 0.5
[[variants]]
name = "forced"
loads = [ { kind = "force", on = "m", amplitude = 1.0, omega = 3.0 } ]
"""


@pytest.fixture
def one_mass(tmp_path):
    """A parameter file ``tmp_path/one.toml``: one damped mass, the cheapest model whose report and notebook
    still draw every kind of figure (for tests of where files go, not of what the analysis says)."""
    path = tmp_path / "one.toml"
    path.write_text(ONE_MASS, encoding="utf-8")
    return path
