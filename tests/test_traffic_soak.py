"""1,020 simulated minutes over every level of train, campus and random roundabouts: no passive-passive
collision, no deadlock. The bound: every passive leaves the network within ``SimulationConfig.max_lifetime``
(300 s; free flow takes under 60 s on every shipped route)."""

import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor

import pytest

from hwround.config import SimulationConfig

SECONDS_PER_RUN = 3400.0
RUNS = [
    (name, level, seed)
    for name in ("train", "campus", "random")
    for level in ("low", "medium", "high")
    for seed in (0, 1)
]
BOUND = SimulationConfig().max_lifetime


def soak(job):
    from hwround.scenarios import make_scenario
    from hwround.traffic import TrafficSimulator

    name, level, seed = job
    sim = TrafficSimulator(make_scenario(name, seed), level, seed=seed)
    sim.run(SECONDS_PER_RUN)
    log = sim.log
    ages_alive = [sim.time - sim.spawn_time[r] for r in range(sim.n)]
    return {
        "job": job,
        "simulated": sim.time,
        "collisions": [c for c in log.collisions if c[3]],
        "deadlocks": log.deadlocks,
        "max_in_system": max([f[5] - f[3] for f in log.finished] + ages_alive),
        "finished": len(log.finished),
    }


@pytest.fixture(scope="module")
def results():
    with ProcessPoolExecutor(max_workers=2, mp_context=mp.get_context("forkserver")) as pool:
        return list(pool.map(soak, RUNS))


def test_at_least_1000_minutes(results):
    assert sum(r["simulated"] for r in results) / 60.0 >= 1000.0
    assert all(r["finished"] > 100 for r in results)


def test_no_passive_collisions(results):
    assert [(r["job"], r["collisions"][:3]) for r in results if r["collisions"]] == []


def test_no_deadlocks_every_passive_leaves_within_the_bound(results):
    assert [(r["job"], r["deadlocks"][:3]) for r in results if r["deadlocks"]] == []
    worst = max(r["max_in_system"] for r in results)
    assert worst < BOUND, f"a passive stayed {worst:.0f} s (bound {BOUND:.0f} s)"
