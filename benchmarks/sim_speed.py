"""Simulated seconds per wall-clock second: hwround's traffic simulator against highway-env.

One process, one run, both at simulation 15 Hz with a 5 Hz policy (3 simulation steps per decision):
  - hwround: the train roundabout at the high level (8 passives), rule-based drivers;
  - highway-env 1.12.1: ``roundabout-generic-v0`` with ``vehicles_count=8`` and its default Kinematics
    observation, the ego car given the IDLE action.
Target: hwround >= 20x highway-env. With ``--passives MODEL``, also the same roundabout with 8 learned
passives (one batched forward pass of the shared policy per decision; the project's target for them:
>= 10x highway-env).

    .venv/bin/python -m benchmarks.sim_speed [--seconds 20] [--passives models/passives_learned.zip]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import highway_env  # noqa: F401  (registers the envs)

from hwround.cli.options import add_traffic_options, learned_drivers
from hwround.config.schema import DriverConfig
from hwround.scenarios import make_scenario
from hwround.traffic import TrafficSimulator

SIMULATION_HZ = 15
POLICY_HZ = 5


def hwround_rate(seconds: float, drivers: DriverConfig | None = None) -> tuple[float, float]:
    sim = TrafficSimulator(make_scenario("train"), "high", drivers, seed=0)
    sim.run(60.0)  # fill the roundabout first: measure a loaded network
    assert sim.n_passive == sim.level.max_vehicles or sim.n_passive > 0
    steps_per_decision = SIMULATION_HZ // POLICY_HZ
    start, simulated, vehicles = time.perf_counter(), 0.0, 0
    while time.perf_counter() - start < seconds:
        for _ in range(steps_per_decision):
            sim.step()
        simulated += steps_per_decision * sim.dt
        vehicles += sim.n_passive
    wall = time.perf_counter() - start
    return simulated / wall, vehicles / max(1, round(simulated * POLICY_HZ))


def highway_env_rate(seconds: float) -> float:
    env = gym.make(
        "roundabout-generic-v0",
        config={"vehicles_count": 8, "simulation_frequency": SIMULATION_HZ, "policy_frequency": POLICY_HZ},
    )
    env.reset(seed=0)
    idle = 1
    start, simulated = time.perf_counter(), 0.0
    while time.perf_counter() - start < seconds:
        _, _, terminated, truncated, _ = env.step(idle)
        simulated += 1.0 / POLICY_HZ
        if terminated or truncated:
            env.reset()
    wall = time.perf_counter() - start
    env.close()
    return simulated / wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=20.0, help="wall-clock seconds per simulator")
    add_traffic_options(parser, "a learned-driver model: measure its traffic too")
    args = parser.parse_args()
    ours, mean_vehicles = hwround_rate(args.seconds)
    theirs = highway_env_rate(args.seconds)
    print(f"hwround train/high (mean {mean_vehicles:.1f} passives): {ours:8.1f} simulated s / wall s")
    print(f"highway-env roundabout-generic-v0 (8 vehicles):        {theirs:8.1f} simulated s / wall s")
    print(f"ratio: {ours / theirs:.1f}x  (target >= 20x)")
    drivers = learned_drivers(args)
    if drivers is not None:
        learned, mean_learned = hwround_rate(args.seconds, drivers)
        print(f"hwround train/high, learned passives (mean {mean_learned:.1f}): {learned:8.1f} simulated s / wall s")
        print(
            f"learned / highway-env: {learned / theirs:.1f}x (target >= 10x); "
            f"learned / rule-based: {learned / ours:.2f}x"
        )


if __name__ == "__main__":
    main()
