"""Held exploration for any algorithm (SB3's A2C and PPO included), as an env wrapper: a semi-MDP.

sb3_dA3C's learners hold a sampled action inside the learner (``hold=(min, max)``): every step stays a
transition, and only the steps where the action was sampled enter the policy-gradient and entropy terms. SB3's
algorithms have no such mask, so here the hold lives in the env instead: :class:`HeldActions` runs each action
the agent takes for ``k ~ U{min, ..., max}`` env steps (or until the episode ends) and returns one transition
for all of them, an *option* in the semi-MDP sense,

    (s_t, a_t, R_t = r_t + r_{t+1} + ... + r_{t+k-1}, s_{t+k}).

So the agent decides (and its policy gradient counts) only where an action is sampled, as in sb3_dA3C's
learners. Two differences, both small at ``gamma`` = 0.99 and k <= 8: the rewards inside an option are summed
undiscounted (so an episode's return is the env's own), and the bootstrap of the option uses ``gamma`` rather
than ``gamma^k``. Training only: an evaluation uses the bare env and decides every step.

SB3 counts one timestep per transition; :class:`CountFrames` (a callback, first in the list) adds the env
steps an option spans beyond the first, so that ``num_timesteps``, the budget of ``learn()`` and every
callback count env steps (frames), as sb3_dA3C's learners do and as equal budgets need.
"""

from __future__ import annotations

import numbers
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

#: The info key of a held transition: how many env steps it spans.
FRAMES_KEY = "frames"


def check_hold(hold: Any) -> tuple[int, int]:
    """``hold`` as two ints, or a ValueError naming the value and what is allowed (every learner's check)."""
    ok = isinstance(hold, (tuple, list)) and len(hold) == 2
    ok = ok and all(isinstance(h, numbers.Integral) and not isinstance(h, bool) for h in hold)
    if not ok or not 1 <= hold[0] <= hold[1]:
        raise ValueError(f"hold = {hold!r} is not allowed; allowed: (min, max) integers with 1 <= min <= max")
    return int(hold[0]), int(hold[1])


class HeldActions(gym.Wrapper):
    """Each action is kept for a number of env steps drawn uniformly in ``hold``; one transition per action.

    :param env: the env (any action space).
    :param hold: (min, max) env steps an action is kept for; (1, 1) is the bare env.
    :param seed: seed of the draws (a seeded ``reset`` reseeds them).
    """

    def __init__(self, env: gym.Env, hold: tuple[int, int], seed: int | None = None) -> None:
        super().__init__(env)
        self.hold = check_hold(hold)
        self.rng = np.random.default_rng(seed)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        return self.env.reset(seed=seed, options=options)

    def step(self, action):
        steps = int(self.rng.integers(self.hold[0], self.hold[1] + 1))
        total, spanned = 0.0, 0
        while True:
            obs, reward, terminated, truncated, info = self.env.step(action)
            total, spanned = total + float(reward), spanned + 1
            if terminated or truncated or spanned == steps:
                return obs, total, terminated, truncated, {**info, FRAMES_KEY: spanned}


class CountFrames(BaseCallback):
    """Makes SB3's ``num_timesteps`` count env steps when the envs are :class:`HeldActions`: after each
    transition it adds the steps each env's option spanned beyond the one SB3 counted. Put it first in the
    callback list so that the callbacks after it see frames."""

    def _on_step(self) -> bool:
        infos = self.locals.get("infos", [])
        self.model.num_timesteps += sum(int(info.get(FRAMES_KEY, 1)) - 1 for info in infos)
        return True
