import pytest

from hwround.scenarios import make_scenario


@pytest.fixture(scope="session")
def train():
    return make_scenario("train")


@pytest.fixture(scope="session")
def campus():
    return make_scenario("campus")
