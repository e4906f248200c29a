"""The asynchronous actor-critic shared by D-A3C and A3C, with the Stable-Baselines3 interface.

The global policy lives in shared memory; ``n_workers`` learner processes (``forkserver``, one torch thread
each) build their own envs from a factory, copy the global network, act, and apply their gradients through a
:class:`SharedAdam`. The main process counts steps, feeds every learner step to the callbacks once, logs, and
stops the learners when ``total_timesteps`` is reached. A learner that raises or dies stops ``learn()`` with
an error naming it and the cause.
"""

from __future__ import annotations

import functools
import queue
import time
from collections.abc import Callable
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import torch.multiprocessing as mp
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.policies import ActorCriticCnnPolicy, ActorCriticPolicy, MultiInputActorCriticPolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from stable_baselines3.common.vec_env import VecEnv

from sb3_dA3C.common.shared_adam import SharedAdam
from sb3_dA3C.common.worker import WorkerReport, run_worker
from sb3_dA3C.extractors import InsertionExtractor

#: Seconds without any report before the main process checks that the learners are alive.
POLL_SECONDS = 1.0


def _make_from_id(env_id: str, kwargs: dict) -> gym.Env:
    return gym.make(env_id, **kwargs)


def env_factory_of(env: GymEnv | str | Callable[[], gym.Env]) -> Callable[[], gym.Env]:
    """A picklable factory that builds the env in a learner process (highway-env envs cannot be pickled)."""
    if isinstance(env, VecEnv) and hasattr(env, "envs"):
        env = env.envs[0]  # a DummyVecEnv (as load() passes it): its first env's registration
    if isinstance(env, str):
        gym.spec(env)  # raises for an unknown id, at construction
        return functools.partial(_make_from_id, env, {})
    if callable(env) and not isinstance(env, gym.Env):
        return env
    spec = getattr(getattr(env, "unwrapped", env), "spec", None) or getattr(env, "spec", None)
    if spec is not None and spec.id:
        return functools.partial(_make_from_id, spec.id, dict(spec.kwargs or {}))
    raise ValueError(
        "each learner builds its own env: pass an env id, a registered gymnasium env, or a picklable factory "
        f"(got {type(env).__name__} without a spec)"
    )


class AsyncActorCritic(BaseAlgorithm):
    """Asynchronous advantage actor-critic on ``n_workers`` processes (see :class:`DA3C` and :class:`A3C`).

    :param policy: ``"MlpPolicy"``, ``"CnnPolicy"`` (on a Dict of ``image`` and ``vector``, the paper's network
        :class:`~sb3_dA3C.InsertionExtractor`), ``"MultiInputPolicy"``, or a policy class.
    :param env: an env id, a registered gymnasium env, or a factory (each learner builds its own).
    :param learning_rate: learning rate, or a schedule of the remaining progress (1 -> 0).
    :param n_workers: number of asynchronous learners (processes).
    :param n_steps: steps between updates (A3C); None updates at each episode's end (D-A3C).
    :param gamma: discount factor.
    :param ent_coef: entropy bonus weight.
    :param vf_coef: value loss weight.
    :param max_grad_norm: gradient clipping norm of each learner's update.
    :param policy_kwargs: passed to the policy on creation.
    :param seed: seed of the global network and the learners' envs.
    :param verbose: 0 silent, 1 logs to stdout.
    :param tensorboard_log: folder of tensorboard logs.
    :param device: only ``"cpu"`` (learners share CPU memory).
    """

    policy_aliases: ClassVar[dict[str, type]] = {
        "MlpPolicy": ActorCriticPolicy,
        "CnnPolicy": ActorCriticCnnPolicy,
        "MultiInputPolicy": MultiInputActorCriticPolicy,
    }
    default_n_steps: int | None = None

    def __init__(
        self,
        policy: str | type,
        env: GymEnv | str | Callable[[], gym.Env] | None,
        learning_rate: float | Schedule = 7e-4,
        n_workers: int = 2,
        n_steps: int | None = None,
        gamma: float = 0.99,
        ent_coef: float = 0.01,
        vf_coef: float = 0.5,
        max_grad_norm: float = 40.0,
        policy_kwargs: dict[str, Any] | None = None,
        seed: int | None = None,
        verbose: int = 0,
        tensorboard_log: str | None = None,
        device: str = "cpu",
        _init_setup_model: bool = True,
    ) -> None:
        if n_workers < 1:
            raise ValueError(f"n_workers must be >= 1, got {n_workers}")
        if n_steps is not None and n_steps < 1:
            raise ValueError(f"n_steps must be >= 1 (or None for whole episodes), got {n_steps}")
        if str(device) != "cpu":
            raise ValueError(f"learners share CPU memory: device must be 'cpu', got {device!r}")
        self.env_factory = env_factory_of(env) if env is not None else None
        probe = self.env_factory() if isinstance(env, str) or (callable(env) and not isinstance(env, gym.Env)) else env
        policy_kwargs = dict(policy_kwargs or {})
        space = getattr(probe, "observation_space", None)  # None when load() rebuilds the model
        if policy == "CnnPolicy" and isinstance(space, gym.spaces.Dict):
            # SB3's CnnPolicy refuses Dict observations; on (image, vector) it means the paper's network.
            if set(space.spaces) != {"image", "vector"}:
                raise ValueError(
                    "CnnPolicy on a Dict observation needs the keys 'image' and 'vector'; "
                    "use MultiInputPolicy for other Dict spaces"
                )
            policy = "MultiInputPolicy"
            policy_kwargs.setdefault("features_extractor_class", InsertionExtractor)
        if policy == "MlpPolicy" and space is not None and len(space.shape or ()) > 1:
            raise ValueError(
                f"MlpPolicy needs a flat observation, got shape {space.shape}; use CnnPolicy or MultiInputPolicy"
            )
        super().__init__(
            policy,
            probe,
            learning_rate,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            device="cpu",
            seed=seed,
            tensorboard_log=tensorboard_log,
            support_multi_env=True,
            supported_action_spaces=(gym.spaces.Discrete, gym.spaces.Box),
        )
        self.n_workers = n_workers
        self.n_steps = n_steps if n_steps is not None else self.default_n_steps
        self.gamma, self.ent_coef, self.vf_coef, self.max_grad_norm = gamma, ent_coef, vf_coef, max_grad_norm
        self.updates = np.zeros(n_workers, dtype=np.int64)  # optimizer steps applied, per learner
        self.worker_episodes = np.zeros(n_workers, dtype=np.int64)  # episodes finished, per learner
        if _init_setup_model:
            self._setup_model()

    # ------------------------------------------------------------------------------------------ setup

    def _setup_model(self) -> None:
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        self.policy = self.policy_class(
            self.observation_space, self.action_space, self.lr_schedule, **self.policy_kwargs
        )
        self.policy.share_memory()
        self.policy.optimizer = SharedAdam(self.policy.parameters(), lr=self.lr_schedule(1.0))

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "env_factory"]

    # ------------------------------------------------------------------------------------------ learning

    def learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 10,
        tb_log_name: str = "DA3C",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
        checkpoint_every: int | None = None,
        checkpoint_path: str | None = None,
    ):
        """Train until ``total_timesteps`` env steps (of all learners together) have been taken.

        With ``checkpoint_every=N`` the model is saved to ``checkpoint_path`` (a ``.zip``) each time N more
        updates have been applied; ``load(checkpoint_path, env=...)`` then ``learn(..., reset_num_timesteps=False)``
        resumes, losing at most the work since that checkpoint.
        """
        if checkpoint_every is not None and (checkpoint_every < 1 or not checkpoint_path):
            raise ValueError("checkpoint_every needs a positive number of updates and a checkpoint_path")
        if self.env_factory is None:
            raise ValueError("this model has no env: pass env= when loading it, or set_env() a registered env")
        total_timesteps, callback = self._setup_learn(
            total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar
        )
        if isinstance(self.policy.optimizer, SharedAdam):
            self.policy.optimizer.share_state()  # after load(): state dicts come back unshared
        ctx = mp.get_context("forkserver")
        stop, lock, reports = ctx.Event(), ctx.Lock(), ctx.Queue()
        progress = ctx.Value("d", 0.0)
        updates = ctx.Array("l", self.n_workers)
        episodes = ctx.Array("l", self.n_workers)
        workers = [
            ctx.Process(
                target=run_worker,
                name=f"learner-{k}",
                daemon=True,
                args=(
                    k,
                    self.env_factory,
                    self.policy_class,
                    self.policy_kwargs,
                    self.policy,
                    self.policy.optimizer,
                    lock,
                    stop,
                    progress,
                    reports,
                    updates,
                    episodes,
                    self.n_steps,
                    self.gamma,
                    self.ent_coef,
                    self.vf_coef,
                    self.max_grad_norm,
                    self.lr_schedule,
                    self.seed,
                ),
            )
            for k in range(self.n_workers)
        ]
        for w in workers:
            w.start()
        callback.on_training_start(locals(), globals())
        start_steps = self.num_timesteps
        last_log = time.time()
        next_checkpoint = checkpoint_every
        try:
            while self.num_timesteps < total_timesteps:
                try:
                    report: WorkerReport = reports.get(timeout=POLL_SECONDS)
                except queue.Empty:
                    self._check_alive(workers)
                    continue
                if report.error is not None:
                    raise RuntimeError(f"learner {report.worker} failed:\n{report.error}")
                if not self._consume(report, callback):
                    break
                progress.value = min(1.0, (self.num_timesteps - start_steps) / max(1, total_timesteps - start_steps))
                self._current_progress_remaining = 1.0 - progress.value
                if next_checkpoint is not None and sum(updates[:]) >= next_checkpoint:
                    self.save(checkpoint_path)
                    next_checkpoint += checkpoint_every
                if log_interval and time.time() - last_log > 2.0 * log_interval / 10:
                    self._log(report, updates)
                    last_log = time.time()
        finally:
            stop.set()
            for w in workers:
                w.join(timeout=10)
                if w.is_alive():
                    w.terminate()
            self.updates = np.array(updates[:], dtype=np.int64)
            self.worker_episodes = np.array(episodes[:], dtype=np.int64)
        callback.on_training_end()
        return self

    def _check_alive(self, workers) -> None:
        for k, w in enumerate(workers):
            if not w.is_alive():
                raise RuntimeError(f"learner {k} ({w.name}) died with exit code {w.exitcode}")

    def _consume(self, report: WorkerReport, callback: BaseCallback) -> bool:
        """Feed a learner's steps to the callbacks one by one; False when a callback asks to stop."""
        for reward, done, info in zip(report.rewards, report.dones, report.infos):
            self.num_timesteps += 1
            if done:
                self._episode_num += 1
                ep = info.get("episode")
                self.ep_info_buffer.append(ep if ep is not None else {"r": np.nan, "l": np.nan})
                if "is_success" in info:
                    self.ep_success_buffer.append(float(info["is_success"]))
            callback.update_locals({"rewards": np.array([reward]), "dones": np.array([done]), "infos": [info]})
            if not callback.on_step():
                return False
        self._last_losses = report.losses
        return True

    def _log(self, report: WorkerReport, updates) -> None:
        elapsed = max((time.time_ns() - self.start_time) / 1e9, 1e-9)
        self.logger.record("time/fps", int((self.num_timesteps - self._num_timesteps_at_start) / elapsed))
        self.logger.record("time/total_timesteps", self.num_timesteps)
        self.logger.record("train/updates", int(sum(updates[:])))
        for key, value in getattr(self, "_last_losses", {}).items():
            self.logger.record(f"train/{key}", value)
        if self.ep_success_buffer:
            self.logger.record("rollout/success_rate", float(np.mean(self.ep_success_buffer)))
        self.logger.dump(self.num_timesteps)

    # ------------------------------------------------------------------------------------------ load

    @classmethod
    def load(
        cls, path, env=None, device="cpu", custom_objects=None, print_system_info=False, force_reset=True, **kwargs
    ):
        factory = env_factory_of(env) if env is not None else None
        instance = factory() if factory is not None and not isinstance(env, gym.Env) else env
        model = super().load(
            path,
            env=instance,
            device="cpu",
            custom_objects=custom_objects,
            print_system_info=print_system_info,
            force_reset=force_reset,
            **kwargs,
        )
        model.env_factory = factory
        model.policy.share_memory()
        if isinstance(model.policy.optimizer, SharedAdam):
            model.policy.optimizer.share_state()
        return model
