"""Gymnasium environments: the roundabout insertion task on every scenario."""

from gymnasium.envs.registration import register, registry

from hwround.envs.insertion import RoundaboutInsertionEnv
from hwround.envs.vec import MultiActiveVecEnv

#: Registered ids, one per shipped scenario.
ENV_IDS = {
    "train": "hwround/RoundaboutInsertion-train-v0",
    "campus": "hwround/RoundaboutInsertion-campus-v0",
    "random": "hwround/RoundaboutInsertion-random-v0",
}

for _scenario, _id in ENV_IDS.items():
    if _id not in registry:
        register(
            id=_id,
            entry_point="hwround.envs.insertion:RoundaboutInsertionEnv",
            kwargs={"config": {"task": {"scenario": _scenario}}},
        )

__all__ = ["ENV_IDS", "MultiActiveVecEnv", "RoundaboutInsertionEnv"]
