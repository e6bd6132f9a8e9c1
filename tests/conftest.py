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
