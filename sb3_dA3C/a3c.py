"""A3C (Mnih et al. 2016, "Asynchronous Methods for Deep Reinforcement Learning", Algorithm S3).

The same machinery as D-A3C, exchanging with the global network every ``n_steps`` steps: each learner copies
the global network, acts ``n_steps`` steps (or to the episode's end), computes
R_t = r_t + gamma R_{t+1} from R = V(s_{t+n}) (0 at a terminal state), and applies the gradient of
-log pi(a_t|s_t) (R_t - V(s_t)) + vf_coef (R_t - V(s_t))^2 - ent_coef H(pi(.|s_t)).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from sb3_dA3C.common.async_algorithm import AsyncActorCritic


class A3C(AsyncActorCritic):
    """A3C: asynchronous learners that update the global network every ``n_steps`` steps (default 5)."""

    default_n_steps = 5

    def __init__(
        self,
        policy: str | type,
        env: GymEnv | str | Callable[[], gym.Env] | None,
        learning_rate: float | Schedule = 7e-4,
        n_workers: int = 2,
        n_steps: int = 5,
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
            n_steps=n_steps,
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
