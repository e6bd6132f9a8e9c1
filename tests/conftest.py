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


@pytest.fixture
def group_ended():
    """``group_ended(pgid)``: has every process of that process group ended within a few seconds?"""
    return _group_ended


def _group_ended(pgid: int, seconds: float = 5.0) -> bool:
    import os
    import time

    end = time.monotonic() + seconds
    while time.monotonic() < end:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.1)
    return False
