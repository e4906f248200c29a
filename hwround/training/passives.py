"""Training the passives' shared policy (``agent: passives`` in a training config): the env factory and the
evaluation a run uses instead of the active's protocol.

The learners' env is :class:`hwround.envs.passives.PassiveTrainingVecEnv` (every passive a slot); the network is
SB3's ``MlpPolicy`` with the hidden layers of ``network.heads``; the evaluation drives every slot by the policy's
most likely action for ``evaluation.episodes`` passive trips per level and reports the share of trips that
reach their route's end, crash or run out of time.
"""

from __future__ import annotations

import functools
from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np

from hwround.config.schema import DriverConfig, SimulationConfig, TrainConfig
from hwround.envs.passives import PassiveTrainingVecEnv
from hwround.traffic.drivers.learned import NumpyPolicy

#: Decisions an evaluation may take per requested trip before it gives up (a policy that never moves).
MAX_DECISIONS_PER_TRIP = 400


def passive_env_factory(cfg: TrainConfig) -> Callable[[], PassiveTrainingVecEnv]:
    """A picklable factory of one learner's env: ``task.scenario`` at the levels of ``level_mix`` (several: one
    drawn every :data:`~hwround.envs.passives.LEVEL_PERIOD` simulated seconds)."""
    task = cfg.task
    return functools.partial(
        PassiveTrainingVecEnv,
        task.scenario,
        cfg.level_mix[0] if len(cfg.level_mix) == 1 else list(cfg.level_mix),
        task.drivers,
        task.simulation,
        scenario_seed=task.scenario_seed,
    )


def evaluate_passives(
    policy: NumpyPolicy,
    scenario: str,
    levels: list[str],
    trips: int,
    drivers: DriverConfig,
    simulation: SimulationConfig,
    seed: int,
) -> dict[str, float]:
    """Shares of ``reach`` / ``crash`` / ``time_over`` over the first ``trips`` trips per level ended under the
    policy's most likely actions, averaged over ``levels``; ``collisions`` per level as well."""
    shares: list[Counter] = []
    for k, level in enumerate(levels):
        env = PassiveTrainingVecEnv(scenario, level, drivers, simulation, seed=seed + k)
        obs: Any = env.reset()
        outcomes: Counter = Counter()
        for _ in range(MAX_DECISIONS_PER_TRIP * trips // env.num_envs + 1):
            obs, _, dones, infos = env.step(np.argmax(policy.logits(obs), axis=1))
            for i in np.flatnonzero(dones):
                outcomes[infos[i]["outcome"]] += 1
            if sum(outcomes.values()) >= trips:
                break
        total = max(sum(outcomes.values()), 1)
        shares.append(Counter({key: value / total for key, value in outcomes.items()}))
    return {key: float(np.mean([s[key] for s in shares])) for key in ("reach", "crash", "time_over")}


def passive_measure(cfg: TrainConfig) -> Callable[[str], dict[str, float]]:
    """What a passive-training run's periodic evaluation measures, from a saved model's path."""
    e, task = cfg.evaluation, cfg.task

    def measure(model_path: str) -> dict[str, float]:
        policy = NumpyPolicy.load(model_path)
        return evaluate_passives(
            policy, task.scenario, list(e.levels), e.episodes, task.drivers, task.simulation, e.seed
        )

    return measure
