"""The envs learners train in: the insertion task at a mix of traffic levels."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from hwround.envs.insertion import RoundaboutInsertionEnv


class LevelMix(gym.Wrapper):
    """Draws the traffic level every ``switch_every`` episodes from ``levels`` (seeded by the first seeded reset),
    so one learner sees every level; between switches the traffic runs on (continuous traffic)."""

    def __init__(self, env: gym.Env, levels: Sequence[str], switch_every: int) -> None:
        super().__init__(env)
        if not levels:
            raise ValueError("LevelMix needs at least one traffic level")
        self.levels, self.switch_every = tuple(levels), switch_every
        self.rng = np.random.default_rng(0)
        self.episodes = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        if self.episodes % self.switch_every == 0 and len(self.levels) > 1:
            level = self.levels[int(self.rng.integers(len(self.levels)))]
            options = {**(options or {}), "config": {"task": {"level": level}}}
        self.episodes += 1
        return self.env.reset(seed=seed, options=options)


#: Episodes between two level draws: amortizes the warm-up a new level's traffic needs.
SWITCH_EVERY = 20


def make_training_env(task: Mapping[str, Any], levels: Sequence[str]) -> gym.Env:
    """The insertion env for ``task`` (a TaskConfig mapping) at a mix of ``levels`` (picklable via partial)."""
    env = RoundaboutInsertionEnv(config={"task": {**task, "level": levels[0]}})
    return LevelMix(env, levels, SWITCH_EVERY) if len(levels) > 1 else env
