import pytest

from hwround.scenarios import make_scenario

#: The tiers of the suite: each file's markers (registered in pyproject.toml). ``make test`` runs every tier;
#: ``make test-fast`` leaves these out for the edit loop.
TIERS = {
    "test_benchmark_starts.py": ("slow",),
    "test_traffic_soak.py": ("slow",),
    "test_convergence.py": ("slow",),
    "test_ray_backend.py": ("ray", "processes"),
    "test_installed_wheel.py": ("wheel",),
    "test_da3c.py": ("processes",),
    "test_train.py": ("processes",),
    "test_imitation.py": ("processes",),
    "test_comparison.py": ("processes",),
    "test_lanelet.py": ("maps",),
}


def pytest_collection_modifyitems(config, items):
    for item in items:
        for marker in TIERS.get(item.path.name, ()):
            item.add_marker(marker)


@pytest.fixture(scope="session")
def train():
    return make_scenario("train")


@pytest.fixture(scope="session")
def campus():
    return make_scenario("campus")
