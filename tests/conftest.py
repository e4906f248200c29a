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


#: Single tests of the other files that train through learner processes or run a whole command end to end.
TEST_TIERS = {
    "test_hwround_train_trains_the_passives_and_the_result_drives": ("processes",),
    "test_a_curriculum_trains_end_to_end_and_resumes_without_training_again": ("processes",),
    "test_ctrl_c_stops_learn_with_one_message": ("processes",),
    "test_demo_writes_a_picture_and_prints_figures": ("slow",),
}
#: Fixtures that train a run with learner processes: every test that uses one is in the ``processes`` tier.
TRAINING_FIXTURES = {"killed_run"}


def pytest_collection_modifyitems(config, items):
    for item in items:
        markers = TIERS.get(item.path.name, ()) + TEST_TIERS.get(getattr(item, "originalname", item.name), ())
        if TRAINING_FIXTURES & set(getattr(item, "fixturenames", ())):
            markers += ("processes",)
        for marker in markers:
            item.add_marker(marker)


@pytest.fixture(scope="session")
def train():
    return make_scenario("train")


@pytest.fixture(scope="session")
def campus():
    return make_scenario("campus")
