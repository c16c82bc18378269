"""Shared fixtures: gaits synthesized once per test session."""
import pytest

from walkover.synthesis.synthesize import synthesize
from walkover.theory.params import Params


def pytest_collection_modifyitems(items):
    """The tests marked `long` first: started last, one of them would keep one worker busy while the others idle."""
    items.sort(key=lambda item: item.get_closest_marker("long") is None)


@pytest.fixture(scope="session")
def gait_j1():
    return synthesize(Params(), 45.0, "J1")


@pytest.fixture(scope="session")
def gait_j2():
    return synthesize(Params(), 45.0, "J2")


@pytest.fixture(scope="session")
def gait_uphill():
    return synthesize(Params(slope_deg=2.0), 45.0, "J1")


@pytest.fixture(scope="session")
def gait_lc():
    return synthesize(Params(lc=0.4), 45.0, "J1")


@pytest.fixture(scope="session")
def gait_paper():
    return synthesize(Params(), 45.0, "J2", relabel="paper")
