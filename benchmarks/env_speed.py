"""Decisions per second of the full insertion env (observation included) against highway-env's image envs.

One process, one run, simulation 15 Hz, policy 5 Hz, random actions:
  - hwround: the train roundabout at the high level (8 passives), Dict observation (16x84x84 image + vector);
    episodes end and the next active joins the running traffic (``reset(options={"keep_traffic": True})``);
  - highway-env 1.12.1 ``roundabout-generic-v0``, ``vehicles_count=8``, with ``GrayscaleObservation``
    (84x84, 4 stacked) and with ``OccupancyGrid`` 84x84 (presence, on_road) over 50 x 50 m.
Targets: >= 1,000 decisions/s in one process, and >= 10x highway-env's GrayscaleObservation.

    .venv/bin/python -m benchmarks.env_speed [--seconds 20]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import highway_env  # noqa: F401  (registers the envs)
import numpy as np

from hwround.envs import RoundaboutInsertionEnv

HIGHWAY_BASE = {"vehicles_count": 8, "simulation_frequency": 15, "policy_frequency": 5}
GRAYSCALE = {
    "type": "GrayscaleObservation",
    "observation_shape": (84, 84),
    "stack_size": 4,
    "weights": [0.2989, 0.5870, 0.1140],
    "scaling": 1.75,
}
OCCUPANCY = {
    "type": "OccupancyGrid",
    "features": ["presence", "on_road"],
    "grid_size": [[-25, 25], [-25, 25]],
    "grid_step": [50 / 84, 50 / 84],
    "absolute": False,
}


def rate(env, seconds: float, keep_traffic: bool, seed: int = 0) -> float:
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    start, decisions = time.perf_counter(), 0
    while time.perf_counter() - start < seconds:
        _, _, terminated, truncated, _ = env.step(int(rng.integers(env.action_space.n)))
        decisions += 1
        if terminated or truncated:
            env.reset(options={"keep_traffic": True} if keep_traffic else None)
    return decisions / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=20.0)
    args = parser.parse_args()
    ours = rate(RoundaboutInsertionEnv(config={"task": {"scenario": "train", "level": "high"}}), args.seconds, True)
    gray = rate(
        gym.make(
            "roundabout-generic-v0", config={**HIGHWAY_BASE, "observation": GRAYSCALE}, render_mode="rgb_array"
        ).unwrapped,
        args.seconds,
        False,
    )
    grid = rate(
        gym.make("roundabout-generic-v0", config={**HIGHWAY_BASE, "observation": OCCUPANCY}).unwrapped,
        args.seconds,
        False,
    )
    print(f"hwround insertion env, train/high, 16x84x84 + vector: {ours:8.1f} decisions/s  (target >= 1000)")
    print(
        f"highway-env roundabout-generic-v0, Grayscale 84x84x4: {gray:8.1f} decisions/s  -> ratio {ours / gray:.1f}x"
        "  (target >= 10x)"
    )
    print(
        f"highway-env roundabout-generic-v0, OccupancyGrid 84x84: {grid:6.1f} decisions/s  -> ratio {ours / grid:.1f}x"
    )


if __name__ == "__main__":
    main()
