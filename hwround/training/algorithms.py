"""The algorithm registry of ``hwround train``: every algorithm trains the same network on the same envs.

``da3c`` and ``a3c`` come from :mod:`sb3_dA3C` (asynchronous learners, one process each); ``a2c`` and ``ppo``
from Stable-Baselines3 (``learners`` envs stepped together in the main process). The network is
:class:`sb3_dA3C.InsertionExtractor` (the paper's CNN and vector) with the heads of :class:`NetworkConfig`:
by default none, i.e. linear policy and value heads on the shared features, as A3C's network.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

from stable_baselines3 import A2C, PPO
from stable_baselines3.common.vec_env import DummyVecEnv

from hwround.config.schema import TrainConfig
from hwround.config.validation import to_mapping
from hwround.task.auxiliary import TARGETS as AUXILIARY_TARGETS
from hwround.training.envs import make_training_env
from sb3_dA3C import A3C, DA3C, InsertionExtractor
from sb3_dA3C.common.held import CountFrames, HeldActions

#: Algorithm name -> its class.
ALGORITHMS: dict[str, type] = {"da3c": DA3C, "a3c": A3C, "a2c": A2C, "ppo": PPO}
#: The SB3 policy of each kind of agent: the active's dict observation (image + vector), the passives' vector.
POLICIES = {"active": "MultiInputPolicy", "passives": "MlpPolicy"}
#: n_steps when the config leaves it unset: whole episodes (D-A3C), A3C's paper, SB3's A2C default, PPO.
DEFAULT_N_STEPS = {"da3c": None, "a3c": 5, "a2c": 5, "ppo": 128}


def policy_kwargs(cfg: TrainConfig) -> dict[str, Any]:
    net = cfg.network
    if cfg.agent == "passives":
        return {"net_arch": list(net.heads)}  # an MLP on the passives' vector observation
    return {
        "features_extractor_class": InsertionExtractor,
        "features_extractor_kwargs": {"features_dim": net.features_dim, "cnn_features": net.cnn_features},
        "net_arch": list(net.heads),
    }


def env_factory(cfg: TrainConfig) -> Callable:
    """A picklable factory of one learner's env (for ``agent: passives``, a VecEnv of one roundabout's passives)."""
    if cfg.agent == "passives":
        from hwround.training.passives import passive_env_factory

        return passive_env_factory(cfg)
    return functools.partial(make_training_env, to_mapping(cfg.task), cfg.level_mix, cfg.scenario_seeds)


def learning_rate(cfg: TrainConfig) -> float | Callable[[float], float]:
    lr = cfg.algorithm.learning_rate
    return functools.partial(_linear, lr) if cfg.algorithm.linear_decay else lr


def _linear(start: float, progress_remaining: float) -> float:
    return start * progress_remaining


def build_model(cfg: TrainConfig, tensorboard_log: str | None = None):
    """A new model for ``cfg``."""
    a = cfg.algorithm
    n_steps = a.n_steps if a.n_steps is not None else DEFAULT_N_STEPS[a.name]
    common = dict(
        learning_rate=learning_rate(cfg),
        gamma=a.gamma,
        ent_coef=a.ent_coef,
        vf_coef=a.vf_coef,
        max_grad_norm=a.max_grad_norm,
        policy_kwargs=policy_kwargs(cfg),
        seed=cfg.seed,
        tensorboard_log=tensorboard_log,
        verbose=0,
        device="cpu",
    )
    policy = POLICIES[cfg.agent]
    if a.name in ("da3c", "a3c"):
        extra = {
            "gae_lambda": a.gae_lambda,
            "anchor_coef": a.anchor_coef,
            "aux_coef": a.aux_coef,
            "aux_targets": len(AUXILIARY_TARGETS) if a.aux_coef > 0 else 0,
            "hold": tuple(a.hold),
            "policy_warmup": a.policy_warmup,
        }
        if a.name == "a3c":
            extra["n_steps"] = n_steps
        return ALGORITHMS[a.name](policy, env_factory(cfg), n_workers=a.learners, **common, **extra)
    venv = _sb3_env(cfg)
    venv.seed(cfg.seed)
    if a.name == "a2c":
        return A2C(policy, venv, n_steps=n_steps, gae_lambda=a.gae_lambda, **common)
    return PPO(
        policy,
        venv,
        n_steps=n_steps,
        batch_size=a.batch_size,
        n_epochs=a.n_epochs,
        gae_lambda=a.gae_lambda,
        clip_range=a.clip_range,
        **common,
    )


def load_for_resume(cfg: TrainConfig, path: str):
    """The model of a checkpoint, ready to learn on (its env rebuilt from ``cfg``)."""
    cls = ALGORITHMS[cfg.algorithm.name]
    if cfg.algorithm.name in ("da3c", "a3c"):
        return cls.load(path, env=env_factory(cfg))
    return cls.load(path, env=_sb3_env(cfg), device="cpu")


def _sb3_env(cfg: TrainConfig):
    """SB3's env: ``learners`` insertion envs stepped together (each with held output states if
    ``algorithm.hold`` asks), or the passives' VecEnv of one roundabout."""
    if cfg.agent == "passives":
        return env_factory(cfg)()
    factory = env_factory(cfg)
    if _sb3_holds(cfg):
        factory = functools.partial(_held, factory, tuple(cfg.algorithm.hold))
    return DummyVecEnv([factory] * cfg.algorithm.learners)


def _sb3_holds(cfg: TrainConfig) -> bool:
    return cfg.algorithm.name not in ("da3c", "a3c") and tuple(cfg.algorithm.hold) != (1, 1)


def _held(factory: Callable, hold: tuple[int, int]):
    return HeldActions(factory(), hold)


def frame_callbacks(cfg: TrainConfig) -> list:
    """The callbacks that go first in ``learn()``: for SB3's algorithms with held output states, the one that
    makes ``num_timesteps`` count frames (one transition spans several; sb3_dA3C.common.held)."""
    return [CountFrames()] if _sb3_holds(cfg) else []
