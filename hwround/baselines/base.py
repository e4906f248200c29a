"""What every baseline is: a policy with the ``predict`` of an SB3 model that reads the env it was given."""

from __future__ import annotations

from typing import Any

import numpy as np

from hwround.task.actions import OutputState

P, NP = int(OutputState.PERMITTED), int(OutputState.NOT_PERMITTED)


class BaselinePolicy:
    """Base: ``predict(obs, state, episode_start, deterministic) -> (actions, state)`` like an SB3 model."""

    uses_observation = True
    name = "baseline"

    def __init__(self, env=None, seed: int = 0) -> None:
        # The env a baseline reads (the insertion env or a replay of it, duck-typed); None for those that read none.
        self.env: Any = env.unwrapped if env is not None else None
        self.rng = np.random.default_rng(seed)

    def act(self, active: int = 0) -> int:  # pragma: no cover - every baseline overrides it
        """The output state for the env's active number ``active``."""
        raise NotImplementedError

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        action = self.act()
        vector = observation.get("vector") if isinstance(observation, dict) else None
        batched = vector is not None and np.ndim(vector) == 2
        return (np.array([action]) if batched else np.array(action)), state
