"""Delayed A3C (paper, section D-A3C Implementation).

Each of ``n_workers`` asynchronous learners copies the global network at the start of its episode, acts with
that frozen copy for the whole episode, and only when the episode ends computes the actor-critic loss over
all of it (discounted returns, bootstrapping from V(s_T) only when the episode was truncated) and applies its
gradient to the global network through the shared optimizer: one update per finished episode per learner.
Fewer parameter exchanges than A3C, and each learner explores with one consistent policy per episode.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from sb3_dA3C.common.async_algorithm import AsyncActorCritic


class DA3C(AsyncActorCritic):
    """Delayed A3C: asynchronous learners that update the global network once per episode.

    Parameters as :class:`~sb3_dA3C.common.async_algorithm.AsyncActorCritic`, without ``n_steps``.
    """

    default_n_steps = None

    def __init__(
        self,
        policy: str | type,
        env: GymEnv | str | Callable[[], gym.Env] | None,
        learning_rate: float | Schedule = 7e-4,
        n_workers: int = 2,
        gamma: float = 0.99,
        gae_lambda: float = 1.0,
        ent_coef: float = 0.01,
        vf_coef: float = 0.5,
        max_grad_norm: float = 40.0,
        policy_kwargs: dict[str, Any] | None = None,
        seed: int | None = None,
        verbose: int = 0,
        tensorboard_log: str | None = None,
        device: str = "cpu",
        backend: str = "local",
        backend_kwargs: dict[str, Any] | None = None,
        anchor_coef: float = 0.0,
        aux_coef: float = 0.0,
        aux_targets: int = 0,
        hold: tuple[int, int] = (1, 1),
        policy_warmup: int = 0,
        _init_setup_model: bool = True,
    ) -> None:
        super().__init__(
            policy,
            env,
            learning_rate,
            n_workers=n_workers,
            n_steps=None,
            gamma=gamma,
            gae_lambda=gae_lambda,
            ent_coef=ent_coef,
            vf_coef=vf_coef,
            max_grad_norm=max_grad_norm,
            policy_kwargs=policy_kwargs,
            seed=seed,
            verbose=verbose,
            tensorboard_log=tensorboard_log,
            device=device,
            backend=backend,
            backend_kwargs=backend_kwargs,
            anchor_coef=anchor_coef,
            aux_coef=aux_coef,
            aux_targets=aux_targets,
            hold=hold,
            policy_warmup=policy_warmup,
            _init_setup_model=_init_setup_model,
        )
