"""1,020 simulated minutes over every level of train, campus and random roundabouts: no passive-passive
collision, no deadlock. The bound: every passive leaves the network within ``SimulationConfig.max_lifetime``
(300 s; free flow takes under 60 s on every shipped route). ``benchmarks/soak.py`` prints the same figures."""

import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor

import pytest

from hwround.config import SimulationConfig
from hwround.traffic.metrics import SOAK_JOBS, soak_run

pytestmark = pytest.mark.slow

BOUND = SimulationConfig().max_lifetime


@pytest.fixture(scope="module")
def results():
    with ProcessPoolExecutor(max_workers=2, mp_context=mp.get_context("forkserver")) as pool:
        return list(pool.map(soak_run, SOAK_JOBS))


def test_at_least_1000_minutes(results):
    assert sum(r.simulated for r in results) / 60.0 >= 1000.0
    assert all(r.finished > 100 for r in results)


def test_no_passive_collisions(results):
    assert [(r.scenario, r.level, r.seed, r.collisions[:3]) for r in results if r.collisions] == []


def test_no_deadlocks_every_passive_leaves_within_the_bound(results):
    assert [(r.scenario, r.level, r.seed, r.deadlocks[:3]) for r in results if r.deadlocks] == []
    worst = max(r.max_in_system for r in results)
    assert worst < BOUND, f"a passive stayed {worst:.0f} s (bound {BOUND:.0f} s)"
