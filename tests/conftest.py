from __future__ import annotations

from pathlib import Path

import pytest

import derive

DATA = Path(__file__).parent / "data"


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
