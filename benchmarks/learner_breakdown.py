"""Where D-A3C's time goes on the insertion env: one learner against two, real traffic against a free stand-in.

Frames per second of DA3C (the paper's network, as ``learner_speed.py``), from each run's first step:
  - one learner on the traffic of seed 0, and on that of seed 1000 (what the second of two learners gets);
  - two learners (seeds 0 and 1000);
  - one and two learners on a stand-in env with the insertion env's spaces whose step costs nothing
    (fixed observations, 120-step episodes): the learner machinery alone.

    .venv/bin/python -m benchmarks.learner_breakdown [--steps 3000] [--out benchmarks/results/learner_breakdown.md]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from benchmarks.learner_speed import COMMON, ENV_ID, measure
from benchmarks.report import write_report
from sb3_dA3C import DA3C

#: Length of the stand-in's episodes (about a D-A3C episode on the train env).
STAND_IN_EPISODE = 120


class StandIn(gym.Env):
    """The insertion env's spaces, a step that costs nothing: a few fixed observations in turn."""

    observation_space = gym.spaces.Dict(
        {
            "image": gym.spaces.Box(0, 255, (16, 84, 84), np.uint8),
            "vector": gym.spaces.Box(-10.0, 10.0, (6,), np.float32),
        }
    )
    action_space = gym.spaces.Discrete(3)

    def __init__(self) -> None:
        rng = np.random.default_rng(0)
        self.observations = [
            {
                "image": (rng.random((16, 84, 84)) < 0.1).astype(np.uint8) * 255,
                "vector": rng.random(6).astype(np.float32),
            }
            for _ in range(8)
        ]
        self.t = 0

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self.observations[0], {}

    def step(self, action):
        self.t += 1
        return self.observations[self.t % 8], 0.0, self.t >= STAND_IN_EPISODE, False, {}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=3000, help="env steps per learner in each run")
    parser.add_argument("--out", type=Path, default=None, help="also write the table (markdown) here")
    args = parser.parse_args()
    torch.set_num_threads(1)
    runs = [
        ("insertion env, seed 0", ENV_ID, 1, 0),
        ("insertion env, seed 1000", ENV_ID, 1, 1000),
        ("insertion env, seeds 0 and 1000", ENV_ID, 2, 0),
        ("stand-in env", StandIn, 1, 0),
        ("stand-in env", StandIn, 2, 0),
    ]
    lines = [
        "# Where D-A3C's time goes (train env, high traffic)",
        "",
        f"Command: `.venv/bin/python -m benchmarks.learner_breakdown --steps {args.steps}`",
        "",
        "| env | learners | frames/s | ms a frame per learner |",
        "|---|---:|---:|---:|",
    ]
    for name, env, n_workers, seed in runs:
        fps, _ = measure(
            DA3C("MultiInputPolicy", env, n_workers=n_workers, **{**COMMON, "seed": seed}), args.steps * n_workers
        )
        lines.append(f"| {name} | {n_workers} | {fps:.1f} | {n_workers / fps * 1e3:.2f} |")
        print(lines[-1], flush=True)
    write_report(lines, args.out)


if __name__ == "__main__":
    main()
