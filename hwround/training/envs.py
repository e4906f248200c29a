"""The envs learners train in: the insertion task at a mix of traffic levels."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from hwround.envs.insertion import RoundaboutInsertionEnv


class TaskMix(gym.Wrapper):
    """Every ``switch_every`` episodes, draws the traffic level from ``levels``, the scenario from ``scenarios``
    (none: the env's own) and, for a procedural scenario, the roundabout from ``scenario_seeds`` of them (seeded by
    the first seeded reset), so one learner sees every level and many roundabouts; between switches the traffic
    runs on (continuous traffic)."""

    def __init__(
        self,
        env: gym.Env,
        levels: Sequence[str],
        switch_every: int,
        scenario_seeds: int = 1,
        scenarios: Sequence[str] = (),
    ) -> None:
        super().__init__(env)
        if not levels:
            raise ValueError("TaskMix needs at least one traffic level")
        self.levels, self.switch_every, self.scenario_seeds = tuple(levels), switch_every, scenario_seeds
        self.scenarios = tuple(scenarios)
        self.rng = np.random.default_rng(0)
        self.episodes = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        if self.episodes % self.switch_every == 0:
            task: dict[str, Any] = {"level": self.levels[int(self.rng.integers(len(self.levels)))]}
            if len(self.scenarios) > 1:
                task["scenario"] = self.scenarios[int(self.rng.integers(len(self.scenarios)))]
            if self.scenario_seeds > 1:
                task["scenario_seed"] = int(self.rng.integers(self.scenario_seeds))
            options = {**(options or {}), "config": {"task": task}}
        self.episodes += 1
        return self.env.reset(seed=seed, options=options)


#: Episodes between two level draws: amortizes the warm-up a new level's traffic needs.
SWITCH_EVERY = 20


def make_training_env(
    task: Mapping[str, Any], levels: Sequence[str], scenario_seeds: int = 1, scenario_mix: Sequence[str] = ()
) -> gym.Env:
    """The insertion env for ``task`` (a TaskConfig mapping) at a mix of ``levels``, of ``task``'s scenario and
    ``scenario_mix`` and, for a procedural scenario, of ``scenario_seeds`` roundabouts (picklable via partial)."""
    env = RoundaboutInsertionEnv(config={"task": {**task, "level": levels[0]}})
    if len(levels) > 1 or scenario_seeds > 1 or scenario_mix:
        scenarios = (task["scenario"], *scenario_mix) if scenario_mix else ()
        return TaskMix(env, levels, SWITCH_EVERY, scenario_seeds, scenarios=scenarios)
    return env
