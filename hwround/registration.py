"""The gymnasium ids of the insertion task, registered on ``import hwround`` (as ``import highway_env`` does).

Registration names the entry point as a string, so it imports nothing heavy: the env module loads on the first
``gym.make``.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

#: Registered ids, one per shipped scenario.
ENV_IDS = {
    "train": "hwround/RoundaboutInsertion-train-v0",
    "campus": "hwround/RoundaboutInsertion-campus-v0",
    "random": "hwround/RoundaboutInsertion-random-v0",
}

ENTRY_POINT = "hwround.envs.insertion:RoundaboutInsertionEnv"


def register_envs() -> None:
    """Register every id of :data:`ENV_IDS` (idempotent). Each id's scenario is a default that a
    ``config={"task": {...}}`` given to ``gym.make`` is merged over, not replaced by."""
    for scenario, env_id in ENV_IDS.items():
        if env_id not in registry:
            # No PassiveEnvChecker: after a first reset() that raised (bad options), it fails every later first
            # step() with "cannot unpack non-iterable NoneType" (gymnasium 1.x). The test suite runs
            # gymnasium's and SB3's check_env on every id instead.
            register(id=env_id, entry_point=ENTRY_POINT, kwargs={"scenario": scenario}, disable_env_checker=True)
