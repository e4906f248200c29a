"""Several actives in one roundabout as the slots of an SB3 ``VecEnv`` (the paper's multi-agent training).

Each active is one slot with its own observation, reward and episode. When an active's episode ends, the slot
returns its last observation in ``info["terminal_observation"]`` (SB3's convention) and a new active starts at
the same entry in the running traffic, so the other actives carry on undisturbed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from hwround.envs.insertion import RoundaboutInsertionEnv


class OneWorldVecEnv(VecEnv):
    """Slots that all live in one world (one roundabout): attributes and methods are the world's, asked once.

    Subclasses set :attr:`world` (the object the slots share) and ``_seed`` (the seed of the next reset).
    """

    world: Any
    _seed: int | None

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        self._seed = seed
        return [seed] * self.num_envs

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self.world, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.world, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        result = getattr(self.world, method_name)(*method_args, **method_kwargs)
        return [result] * len(self._indices(indices))

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False] * len(self._indices(indices))

    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)


class MultiActiveVecEnv(OneWorldVecEnv):
    """Present the ``task.actives`` actives of one :class:`RoundaboutInsertionEnv` as VecEnv slots.

    :param env: an insertion env (``config={"task": {"actives": k}}``) or its config dict.
    """

    def __init__(self, env: RoundaboutInsertionEnv | dict) -> None:
        self.env = env if isinstance(env, RoundaboutInsertionEnv) else RoundaboutInsertionEnv(config=env)
        self.world = self.env
        n = self.env.task.actives
        super().__init__(n, self.env.observation_space, self.env.action_space)
        self._actions = np.zeros(n, dtype=np.int64)
        self._seed: int | None = None

    def reset(self) -> dict[str, np.ndarray]:
        self.env.reset(seed=self._seed)
        self._seed = None
        return self._stack([self.env.observation(a) for a in self.env.actives])

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self.num_envs)

    def step_wait(self):
        env = self.env
        terms = env.step_actives(self._actions)
        obs, rewards, dones, infos = [], np.zeros(self.num_envs, dtype=np.float32), np.zeros(self.num_envs, bool), []
        for k, (active, t) in enumerate(zip(env.actives, terms)):
            rewards[k] = t["reward"]
            info = env.info_for(active, t)
            current = env.observation(active)
            if active.outcome is not None:
                dones[k] = True
                info["terminal_observation"] = current
                info["TimeLimit.truncated"] = False  # a time-over is terminal (the paper's task)
                info["episode"] = {"r": active.episode_return, "l": active.decisions, "t": env.sim.time}
                env.respawn(k)
                current = env.observation(env.actives[k])
            obs.append(current)
            infos.append(info)
        return self._stack(obs), rewards, dones, infos

    @staticmethod
    def _stack(observations: list[dict]) -> dict[str, np.ndarray]:
        return {key: np.stack([o[key] for o in observations]) for key in observations[0]}

    def close(self) -> None:
        self.env.close()
