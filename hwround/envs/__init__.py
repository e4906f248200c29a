"""Gymnasium environments: the roundabout insertion task on every scenario (ids registered by ``import hwround``)."""

from hwround.envs.insertion import RoundaboutInsertionEnv
from hwround.envs.vec import MultiActiveVecEnv
from hwround.registration import ENV_IDS

__all__ = ["ENV_IDS", "MultiActiveVecEnv", "RoundaboutInsertionEnv"]
