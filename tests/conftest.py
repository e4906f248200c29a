import numpy as np
import pytest

from hwround.scenarios import make_scenario


@pytest.fixture(scope="session")
def train():
    return make_scenario("train")


@pytest.fixture(scope="session")
def campus():
    return make_scenario("campus")


def quiet(env):
    """No passives, no arrivals: the env's active alone, or with hand-placed vehicles (a helper the env tests
    share: ``from conftest import quiet``)."""
    sim = env.sim
    sim.arrival_rates[:] = 0.0
    sim.next_arrival[:] = np.inf
    sim.pending[:] = False
    for vid in [int(v) for v, ext in zip(sim.vehicles.id[: sim.n], sim.vehicles.external[: sim.n]) if not ext]:
        sim.remove_vehicle(vid)
