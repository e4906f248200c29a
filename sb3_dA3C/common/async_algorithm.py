"""The asynchronous actor-critic shared by D-A3C and A3C, with the Stable-Baselines3 interface.

``n_workers`` learners (:mod:`sb3_dA3C.common.learner`) build their own envs from a factory, copy the global
network, act, and apply their gradients to it through a shared optimizer. They run as local processes with the
global network in shared memory (:mod:`~sb3_dA3C.common.local_backend`, the default) or as Ray actors around
a parameter server (:mod:`~sb3_dA3C.common.ray_backend`, ``backend="ray"``). The main process counts steps,
feeds every learner step to the callbacks once, logs, checkpoints, and stops the learners when
``total_timesteps`` is reached. A learner that raises or dies stops ``learn()`` with an error naming it and
the cause.
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import math
import os
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.policies import ActorCriticCnnPolicy, ActorCriticPolicy, MultiInputActorCriticPolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from stable_baselines3.common.utils import safe_mean
from stable_baselines3.common.vec_env import VecEnv

from sb3_dA3C.common.backend import Backend
from sb3_dA3C.common.held import check_hold
from sb3_dA3C.common.learner import LearnerSpec, WorkerReport
from sb3_dA3C.common.local_backend import LocalBackend
from sb3_dA3C.common.model_file import inspect_model_file, load_custom_objects
from sb3_dA3C.common.policies import AUXILIARY_POLICIES, AuxiliaryHeadMixin, dict_cnn_policy
from sb3_dA3C.common.ray_backend import RayBackend, require_ray
from sb3_dA3C.common.shared_adam import SharedAdam

#: Seconds without any report before the main process checks that the learners are alive.
POLL_SECONDS = 1.0
BACKENDS = ("local", "ray")
BACKEND_KWARGS: dict[str, set[str]] = {"local": set(), "ray": {"cpus_per_learner"}}


def ensure_registered(env_id: str) -> None:
    """Import the package named by a namespaced id (``hwround/...`` imports ``hwround``) when gymnasium does
    not know the id yet, as ``gym.make("module:id")`` would; gymnasium's own error stands if that fails."""
    namespace, _, _ = env_id.rpartition("/")
    if not namespace or env_id in gym.registry:
        return
    with contextlib.suppress(ImportError):
        importlib.import_module(namespace)


def _make_from_id(env_id: str, kwargs: dict, module: str | None = None) -> gym.Env:
    if module is not None and env_id not in gym.registry:
        importlib.import_module(module)  # a fresh learner process: the module that registers the id
    return gym.make(env_id, **kwargs)


def _registering_module(env_id: str) -> str | None:
    entry_point = gym.spec(env_id).entry_point
    return entry_point.split(":")[0] if isinstance(entry_point, str) else None


def env_factory_of(env: GymEnv | str | Callable[[], gym.Env]) -> Callable[[], gym.Env]:
    """A picklable factory that builds the env in a learner process (highway-env envs cannot be pickled)."""
    if isinstance(env, VecEnv) and hasattr(env, "envs"):
        env = env.envs[0]  # a DummyVecEnv (as load() passes it): its first env's registration
    if isinstance(env, str):
        ensure_registered(env)
        gym.spec(env)  # raises for an unknown id, at construction
        return functools.partial(_make_from_id, env, {}, _registering_module(env))
    if callable(env) and not isinstance(env, gym.Env):
        return env
    spec = getattr(getattr(env, "unwrapped", env), "spec", None) or getattr(env, "spec", None)
    if spec is not None and spec.id:
        return functools.partial(_make_from_id, spec.id, dict(spec.kwargs or {}), _registering_module(spec.id))
    raise ValueError(
        "each learner builds its own env: pass an env id, a registered gymnasium env, or a picklable factory "
        f"(got {type(env).__name__} without a spec)"
    )


def _is_int(value: Any) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def _check_hyperparameters(
    n_workers: Any,
    n_steps: Any,
    learning_rate: Any,
    gamma: Any,
    gae_lambda: Any,
    ent_coef: Any,
    vf_coef: Any,
    max_grad_norm: Any,
) -> None:
    """Refuse values that would train on nonsense, naming the value and what is allowed."""
    if not _is_int(n_workers) or n_workers < 1:
        raise ValueError(f"n_workers = {n_workers!r} is not allowed; allowed: an integer >= 1")
    if n_steps is not None and (not _is_int(n_steps) or n_steps < 1):
        raise ValueError(f"n_steps = {n_steps!r} is not allowed; allowed: an integer >= 1 (or None: whole episodes)")
    if not callable(learning_rate) and (not _is_number(learning_rate) or not 0 < learning_rate < math.inf):
        raise ValueError(f"learning_rate = {learning_rate!r} is not allowed; allowed: a number > 0 or a schedule")
    checks = (
        ("gamma", gamma, lambda x: 0.0 <= x <= 1.0, "a number in [0, 1]"),
        ("gae_lambda", gae_lambda, lambda x: 0.0 <= x <= 1.0, "a number in [0, 1]"),
        ("ent_coef", ent_coef, lambda x: 0.0 <= x < math.inf, "a finite number >= 0"),
        ("vf_coef", vf_coef, lambda x: 0.0 <= x < math.inf, "a finite number >= 0"),
        ("max_grad_norm", max_grad_norm, lambda x: x > 0.0, "a number > 0 (inf: no clipping)"),
    )
    for name, value, ok, allowed in checks:
        if not _is_number(value) or not ok(float(value)):
            raise ValueError(f"{name} = {value!r} is not allowed; allowed: {allowed}")


def _check_auxiliary(aux_coef: Any, aux_targets: Any, hold: Any) -> None:
    """Refuse auxiliary and hold settings that cannot train, naming the value and what is allowed."""
    if not _is_number(aux_coef) or not 0.0 <= float(aux_coef) < math.inf:
        raise ValueError(f"aux_coef = {aux_coef!r} is not allowed; allowed: a finite number >= 0")
    if not _is_int(aux_targets) or aux_targets < 0:
        raise ValueError(f"aux_targets = {aux_targets!r} is not allowed; allowed: an integer >= 0")
    if aux_coef > 0 and aux_targets == 0:
        raise ValueError("aux_coef > 0 needs aux_targets: how many targets the env puts in its info")
    check_hold(hold)


def _auxiliary_policy(policy: str | type) -> type:
    """The policy class with an auxiliary head for a policy name (or a class that has the head already)."""
    if isinstance(policy, type) and issubclass(policy, AuxiliaryHeadMixin):
        return policy
    if isinstance(policy, str) and policy in AUXILIARY_POLICIES:
        return AUXILIARY_POLICIES[policy]
    raise ValueError(
        f"aux_targets needs one of the policy names {sorted(AUXILIARY_POLICIES)} or a class of "
        f"sb3_dA3C.common.policies, got {policy!r}"
    )


def saved_algorithm(path: str | os.PathLike) -> str | None:
    """Which sb3_dA3C algorithm saved the model file at ``path``: ``"DA3C"`` (whole-episode updates, no
    ``n_steps``), ``"A3C"``, or None for a model of another library.

    :raises FileNotFoundError: no file at ``path``.
    :raises ModelFileError: the file is no model at all (text, a truncated or damaged archive, ...).
    """
    algorithm = inspect_model_file(path).algorithm
    return algorithm if algorithm in ("DA3C", "A3C") else None


def _plain_file_mode() -> int:
    """The mode ``open(path, "w")`` gives a new file: 0666 less the umask."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


#: The largest budget ``learn()`` takes (ten billion frames: months at ~1,000 frames/s; more is a typo).
MAX_TIMESTEPS = 10**10


class AsyncActorCritic(BaseAlgorithm):
    """Asynchronous advantage actor-critic on ``n_workers`` processes (see :class:`DA3C` and :class:`A3C`).

    :param policy: ``"MlpPolicy"``, ``"CnnPolicy"`` (on a Dict observation, ``MultiInputPolicy`` with the features
        extractor an env package registered for its keys: :func:`~sb3_dA3C.register_dict_extractor`; hwround's
        insertion env registers the paper's network), ``"MultiInputPolicy"``, or a policy class.
    :param env: an env id, a registered gymnasium env, or a factory (each learner builds its own).
    :param learning_rate: learning rate, or a schedule of the remaining progress (1 -> 0).
    :param n_workers: number of asynchronous learners (processes).
    :param n_steps: steps between updates (A3C); None updates at each episode's end (D-A3C).
    :param gamma: discount factor.
    :param gae_lambda: lambda of the TD(lambda) targets and generalized advantages; 1.0 (default) is the plain
        discounted return of A3C and of the paper.
    :param ent_coef: entropy bonus weight.
    :param vf_coef: value loss weight.
    :param max_grad_norm: gradient clipping norm of each learner's update.
    :param policy_kwargs: passed to the policy on creation.
    :param seed: seed of the global network and the learners' envs.
    :param verbose: 0 silent, 1 logs to stdout.
    :param tensorboard_log: folder of tensorboard logs.
    :param device: only ``"cpu"`` (learners share CPU memory).
    :param backend: ``"local"``: learner processes on this machine, the global network in shared memory;
        ``"ray"``: learner actors and a parameter-server actor on a Ray cluster (the one joined with
        ``ray.init(address=...)`` before ``learn()``, or a local instance).
    :param backend_kwargs: for ``"ray"``: ``cpus_per_learner`` (default 1), the Ray CPUs of each learner.
    :param anchor_coef: weight of KL(pi_0 || pi) on the visited states (:mod:`sb3_dA3C.common.losses`), pi_0 a
        frozen copy of the network taken by :meth:`set_anchor` (or when ``learn()`` first runs): fine-tuning that
        refines a warm start instead of replacing it. 0 (default): no anchor. Discrete actions only.
    :param aux_coef: weight of the auxiliary loss (:mod:`sb3_dA3C.common.losses`): a linear head on the shared
        features predicts the ``aux_targets`` numbers the env puts in ``info["auxiliary_targets"]`` (for the
        observation of that step; steps without them are left out). 0 (default): none. Discrete actions only.
    :param aux_targets: how many auxiliary targets the env gives (the head's width); needed with ``aux_coef``.
        The policy is then the SB3 policy of the same name with that head (:mod:`sb3_dA3C.common.policies`).
    :param hold: (min, max): while training, a sampled action is kept for a number of decisions drawn uniformly
        in [min, max] (exploration that is consistent in time; only sampled steps enter the policy gradient).
        Acting with ``predict()`` (evaluations) decides every step. (1, 1) (default): every step samples.
    :param policy_warmup: frames (counted as ``num_timesteps``, so a resumed run goes on counting) during which
        only the critic and the auxiliary head learn; the policy keeps its initial output. 0 (default): none.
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
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
        backend_kwargs = dict(backend_kwargs or {})
        unknown = set(backend_kwargs) - BACKEND_KWARGS[backend]
        if unknown:
            raise ValueError(
                f"backend_kwargs {sorted(unknown)} unknown for backend {backend!r}; allowed: "
                f"{sorted(BACKEND_KWARGS[backend]) or 'none'}"
            )
        if backend == "ray":
            require_ray()
        _check_hyperparameters(n_workers, n_steps, learning_rate, gamma, gae_lambda, ent_coef, vf_coef, max_grad_norm)
        if not _is_number(anchor_coef) or not 0.0 <= float(anchor_coef) < math.inf:
            raise ValueError(f"anchor_coef = {anchor_coef!r} is not allowed; allowed: a finite number >= 0")
        _check_auxiliary(aux_coef, aux_targets, hold)
        if str(device) != "cpu":
            raise ValueError(f"learners share CPU memory: device must be 'cpu', got {device!r}")
        self.env_factory: Callable[[], gym.Env] | None
        try:
            self.env_factory = env_factory_of(env) if env is not None else None
        except ValueError:
            if _init_setup_model:
                raise
            self.env_factory = None  # load(): SB3 passes the env it wrapped; load() sets the factory it was given
        made = self.env_factory is not None and (
            isinstance(env, str) or (callable(env) and not isinstance(env, gym.Env))
        )
        probe: Any = self.env_factory() if made and self.env_factory is not None else env
        policy_kwargs = dict(policy_kwargs or {})
        space = getattr(probe, "observation_space", None)  # None when load() rebuilds the model
        if policy == "CnnPolicy" and isinstance(space, gym.spaces.Dict):
            # SB3's CnnPolicy refuses Dict observations: there it means the extractor an env package registered.
            policy, policy_kwargs = dict_cnn_policy(space, policy_kwargs)
        if policy == "MlpPolicy" and space is not None and len(space.shape or ()) > 1:
            raise ValueError(
                f"MlpPolicy needs a flat observation, got shape {space.shape}; use CnnPolicy or MultiInputPolicy"
            )
        if aux_targets:
            policy = _auxiliary_policy(policy)
            policy_kwargs["auxiliary_targets"] = int(aux_targets)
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
        self.backend, self.backend_kwargs = backend, backend_kwargs
        self.n_steps = n_steps if n_steps is not None else self.default_n_steps
        self.gamma, self.ent_coef, self.vf_coef, self.max_grad_norm = gamma, ent_coef, vf_coef, max_grad_norm
        self.gae_lambda = gae_lambda
        self.anchor_coef = float(anchor_coef)
        self.anchor_set = False  # whether anchor_policy holds a reference yet (saved with the model)
        self.aux_coef, self.aux_targets = float(aux_coef), int(aux_targets)
        self.hold = (int(hold[0]), int(hold[1]))
        if not _is_int(policy_warmup) or policy_warmup < 0:
            raise ValueError(f"policy_warmup = {policy_warmup!r} is not allowed; allowed: an integer >= 0 (frames)")
        self.policy_warmup = int(policy_warmup)
        for name, value in (("anchor_coef", self.anchor_coef), ("aux_coef", self.aux_coef)):
            if value > 0 and not isinstance(self.action_space, gym.spaces.Discrete):
                raise ValueError(f"{name} > 0 needs a Discrete action space, got {self.action_space}")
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
        self.anchor_policy = None
        if self.anchor_coef > 0:
            self.anchor_policy = self.policy_class(
                self.observation_space, self.action_space, self.lr_schedule, **self.policy_kwargs
            )
            self.anchor_policy.load_state_dict(self.policy.state_dict())
            self.anchor_policy.set_training_mode(False)

    def set_anchor(self) -> None:
        """Take the network as it is now as the anchor's reference pi_0 (after loading a warm start, say)."""
        if self.anchor_policy is None:
            raise ValueError("this model has anchor_coef = 0: there is no anchor to set")
        self.anchor_policy.load_state_dict(self.policy.state_dict())
        self.anchor_set = True

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        # The optimizer's moments too, so that a loaded model or a checkpoint goes on exactly where it stopped;
        # and the anchor's reference, so that a resumed run keeps pulling towards the same policy.
        names = ["policy", "policy.optimizer"]
        return ([*names, "anchor_policy"] if getattr(self, "anchor_policy", None) is not None else names), []

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "env_factory", "_backend"]

    def save(self, path, exclude=None, include=None) -> None:
        """SB3's ``save``, written to a temporary file beside ``path`` and then renamed onto it, so a crash
        mid-write never leaves a half-written file in place of the last good one (checkpoints).

        During ``learn()`` (checkpoints, ``CheckpointCallback``) the learners' updates wait, so the file holds
        one consistent state (Hogwild updates would otherwise change tensors while they are written, and the
        archive's checksums would not match). As SB3, a path without a suffix gets ``.zip``.
        """
        backend = getattr(self, "_backend", None)
        paused = backend.paused() if backend is not None else contextlib.nullcontext()
        if not isinstance(path, (str, os.PathLike)):  # an open file: SB3 writes into it
            with paused:
                super().save(path, exclude=exclude, include=include)
            return
        target = Path(path)
        if target.suffix == "":
            target = target.with_suffix(".zip")
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
        except OSError as err:
            raise OSError(f"cannot write a model to {target}: {err.strerror or err}") from err
        try:
            with os.fdopen(fd, "wb") as fh, paused:
                super().save(fh, exclude=exclude, include=include)
            os.chmod(tmp, _plain_file_mode())  # mkstemp's 0600: give the mode open() would
            os.replace(tmp, target)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise

    # ------------------------------------------------------------------------------------------ learning

    def _learner_spec(self) -> LearnerSpec:
        assert self.env_factory is not None, "learn() needs an env (set by the constructor or load(env=...))"
        return LearnerSpec(
            env_factory=self.env_factory,
            policy_class=self.policy_class,
            policy_kwargs=self.policy_kwargs,
            observation_space=self.observation_space,
            action_space=self.action_space,
            lr_schedule=self.lr_schedule,
            n_steps=self.n_steps,
            gamma=self.gamma,
            gae_lambda=self.gae_lambda,
            ent_coef=self.ent_coef,
            vf_coef=self.vf_coef,
            max_grad_norm=self.max_grad_norm,
            seed=self._session_seed(),
            anchor_coef=self.anchor_coef,
            anchor_state=None if self.anchor_policy is None else self.anchor_policy.state_dict(),
            aux_coef=self.aux_coef,
            hold=self.hold,
            policy_warmup=getattr(self, "policy_warmup", 0),
            frames_at_start=int(self.num_timesteps),
            n_workers=self.n_workers,
        )

    def _session_seed(self) -> int | None:
        """The seed the learners of this ``learn()`` call start from: the model's seed for a model that has
        taken no step, a new one derived from it and the frames done for a call that goes on (a resumed run),
        so a resumed run draws new episodes instead of replaying the traffic its first session began with."""
        if self.seed is None or self.num_timesteps == 0:
            return self.seed
        return int(np.random.SeedSequence([self.seed, int(self.num_timesteps)]).generate_state(1)[0] % 2**31)

    def _make_backend(self, progress: float) -> Backend:
        spec = self._learner_spec()
        if self.backend == "ray":
            return RayBackend(spec, self.policy, self.n_workers, POLL_SECONDS, progress=progress, **self.backend_kwargs)
        return LocalBackend(spec, self.policy, self.n_workers, POLL_SECONDS, progress=progress)

    def _progress(self, total_timesteps: int) -> float:
        """The share of the budget done, as SB3 counts it: ``total_timesteps`` includes the frames of earlier
        ``learn()`` calls when ``reset_num_timesteps`` is False, so a resumed run's schedule goes on where it
        stopped instead of starting again."""
        return min(1.0, self.num_timesteps / max(1, total_timesteps))

    def _check_learn_arguments(
        self, total_timesteps: int, checkpoint_every: int | None, checkpoint_path: str | None
    ) -> None:
        """Refuse a budget that is no positive integer (or would run for years), a checkpoint schedule without a
        path, and a model without an env, before anything starts."""
        if not _is_int(total_timesteps) or not 1 <= total_timesteps <= MAX_TIMESTEPS:
            raise ValueError(
                f"total_timesteps = {total_timesteps!r} is not allowed; allowed: an integer from 1 to "
                f"{MAX_TIMESTEPS:,} (more would run for years: a typo, not a budget)"
            )
        if checkpoint_every is not None and (checkpoint_every < 1 or not checkpoint_path):
            raise ValueError("checkpoint_every needs a positive number of updates and a checkpoint_path")
        if self.env_factory is None:
            raise ValueError("this model has no env: pass env= when loading it, or set_env() a registered env")

    def learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 100,
        tb_log_name: str = "DA3C",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
        checkpoint_every: int | None = None,
        checkpoint_path: str | None = None,
    ):
        """Train until ``total_timesteps`` env steps (of all learners and slots together) have been taken.

        :param total_timesteps: env steps to take, counted over every slot of every learner.
        :param callback: SB3 callbacks; each env step of each learner reaches ``on_step`` once.
        :param log_interval: updates between two writes of the logger (stdout, CSV, tensorboard).
        :param tb_log_name: name of the tensorboard run.
        :param reset_num_timesteps: False to go on counting (and logging) from a loaded model or a checkpoint.
        :param progress_bar: show a progress bar (tqdm and rich).
        :param checkpoint_every: save the model to ``checkpoint_path`` (a ``.zip``) each time this many more
            updates have been applied; ``load(checkpoint_path, env=...)`` then ``learn(...,
            reset_num_timesteps=False)`` resumes, losing at most the work since that checkpoint.
        :param checkpoint_path: where checkpoints go.
        """
        self._check_learn_arguments(total_timesteps, checkpoint_every, checkpoint_path)
        if reset_num_timesteps:
            self.updates = np.zeros(self.n_workers, dtype=np.int64)
            self.worker_episodes = np.zeros(self.n_workers, dtype=np.int64)
        total_timesteps, callback = self._setup_learn(
            total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar
        )
        if isinstance(self.policy.optimizer, SharedAdam):
            self.policy.optimizer.share_state()  # after load() or set_parameters(): state comes back unshared
        if self.anchor_policy is not None and not self.anchor_set:
            self.set_anchor()
        progress = self._progress(total_timesteps)
        self._current_progress_remaining = 1.0 - progress
        backend = self._make_backend(progress)
        backend.start()
        self._backend: Backend | None = (
            backend  # only once started: save() pauses a running backend, not one that failed to start
        )
        callback.on_training_start(locals(), globals())
        start_updates = self.updates.copy()
        start_episodes = self.worker_episodes.copy()
        # Per learner, from the reports: what checkpoints record (the backend's exact counts come at the end).
        seen_updates = np.zeros(self.n_workers, dtype=np.int64)
        seen_episodes = np.zeros(self.n_workers, dtype=np.int64)
        updates_seen, next_log = 0, log_interval
        next_checkpoint = checkpoint_every
        failed = True
        try:
            while self.num_timesteps < total_timesteps:
                report = backend.next_report(POLL_SECONDS)
                if report is None:
                    continue
                backend.refresh(self.policy)  # Ray: what the callbacks evaluate is at most a second old
                if not self._consume(report, callback):
                    break
                updates_seen += report.updates
                seen_updates[report.worker] += report.updates
                seen_episodes[report.worker] += sum(report.dones)
                progress = self._progress(total_timesteps)
                self._current_progress_remaining = 1.0 - progress
                backend.set_progress(progress)
                if next_checkpoint is not None and checkpoint_every is not None and updates_seen >= next_checkpoint:
                    backend.refresh(self.policy, with_optimizer=True)
                    self.updates = start_updates + seen_updates
                    self.worker_episodes = start_episodes + seen_episodes
                    self.save(checkpoint_path)
                    next_checkpoint += checkpoint_every
                if log_interval and updates_seen >= next_log:
                    self._log(start_updates.sum() + updates_seen)
                    next_log += log_interval
            failed = False
        except KeyboardInterrupt:
            print(f"learn() interrupted after {self.num_timesteps} steps: stopping the learners", file=sys.stderr)
            raise
        finally:
            try:
                self._backend = None
                updates, episodes = backend.stop(self.policy)
            except Exception:
                if not failed:
                    raise  # a clean run whose stop fails must say so; a failing one keeps its own error
            else:
                self.updates = start_updates + updates
                self.worker_episodes = start_episodes + episodes
        if log_interval:
            self._log(int(self.updates.sum()))
        callback.on_training_end()
        return self

    def _consume(self, report: WorkerReport, callback: BaseCallback) -> bool:
        """Feed a learner's steps to the callbacks one by one; False when a callback asks to stop."""
        for reward, done, info in zip(report.rewards, report.dones, report.infos):
            self.num_timesteps += 1
            if done:
                self._episode_num += 1
                ep = info.get("episode")
                if ep is not None and self.ep_info_buffer is not None:
                    self.ep_info_buffer.append(ep)
                if "is_success" in info and self.ep_success_buffer is not None:
                    self.ep_success_buffer.append(float(info["is_success"]))
            callback.update_locals({"rewards": np.array([reward]), "dones": np.array([done]), "infos": [info]})
            if not callback.on_step():
                return False
        if report.losses:
            self._last_losses = report.losses
        return True

    def _log(self, updates: int) -> None:
        """Write episode statistics, speed, losses and updates to the logger (stdout, CSV, tensorboard)."""
        elapsed = max((time.time_ns() - self.start_time) / 1e9, 1e-9)
        if self.ep_info_buffer:
            self.logger.record("rollout/ep_rew_mean", safe_mean([ep["r"] for ep in self.ep_info_buffer]))
            self.logger.record("rollout/ep_len_mean", safe_mean([ep["l"] for ep in self.ep_info_buffer]))
        if self.ep_success_buffer:
            self.logger.record("rollout/success_rate", safe_mean(self.ep_success_buffer))
        self.logger.record("time/fps", int((self.num_timesteps - self._num_timesteps_at_start) / elapsed))
        self.logger.record("time/episodes", self._episode_num)
        self.logger.record("time/time_elapsed", int(elapsed), exclude="tensorboard")
        self.logger.record("time/total_timesteps", self.num_timesteps, exclude="tensorboard")
        self.logger.record("train/updates", int(updates))
        self.logger.record("train/learning_rate", self.lr_schedule(self._current_progress_remaining))
        for key, value in getattr(self, "_last_losses", {}).items():
            self.logger.record(f"train/{key}", value)
        self.logger.dump(self.num_timesteps)

    def set_parameters(self, load_path_or_dict, exact_match: bool = True, device="auto") -> None:
        """SB3's ``set_parameters``, then the optimizer's state is shared again (loading unshares it).

        Parameters without the training state (a slim model file, :func:`~sb3_dA3C.common.model_file.
        write_slim_model`) load the policy only: the optimizer starts afresh, and an anchored model takes the
        loaded policy as its anchor when it next learns."""
        if isinstance(load_path_or_dict, dict) and "policy" in load_path_or_dict:
            if "policy.optimizer" not in load_path_or_dict:
                exact_match = False
                if getattr(self, "anchor_policy", None) is not None and "anchor_policy" not in load_path_or_dict:
                    self.anchor_set = False
        super().set_parameters(load_path_or_dict, exact_match=exact_match, device="cpu")
        self.policy.share_memory()
        if isinstance(self.policy.optimizer, SharedAdam):
            self.policy.optimizer.share_state()

    # ------------------------------------------------------------------------------------------ load

    @classmethod
    def load(
        cls,
        path,
        env=None,
        device="cpu",
        custom_objects=None,
        print_system_info=False,
        force_reset=True,
        trust: bool = False,
        **kwargs,
    ):
        """SB3's ``load``, refusing files of another algorithm: a D-A3C file loads only with :class:`DA3C`, an
        A3C file only with :class:`A3C`, an SB3 file (PPO, A2C, ...) with neither.

        Nothing in the file is unpickled with pickle's defaults (a pickle can run code): its serialized attributes
        are read by :func:`~sb3_dA3C.common.model_file.safe_objects` and handed to SB3 as ``custom_objects``. A
        file whose attributes name anything else raises :class:`~sb3_dA3C.common.model_file.UntrustedModelError`
        unless ``trust=True`` (for a file whose maker you trust)."""
        if isinstance(path, (str, os.PathLike)):
            path = Path(path)
            if not path.is_file() and path.suffix == "" and path.with_suffix(".zip").is_file():
                path = path.with_suffix(".zip")  # as SB3: a path without a suffix may mean its .zip
            if not path.is_file():
                raise FileNotFoundError(f"no model file at {path}")
            saved = inspect_model_file(path).algorithm
            family = "DA3C" if cls.default_n_steps is None else "A3C"
            if saved != family:
                ours = saved in ("DA3C", "A3C")
                what = f"a {saved} model" if ours else f"a model of another library ({saved}, not sb3_dA3C)"
                how = f"{saved}.load" if saved in ("DA3C", "A3C", "PPO", "A2C") else "the class that saved it"
                raise ValueError(f"{path} holds {what}; {cls.__name__}.load cannot load it: use {how}")
            custom_objects = load_custom_objects(path, custom_objects, trust)
            path = str(path)
        elif not trust:
            raise ValueError(
                f"{cls.__name__}.load reads a model from a path (an open file cannot be checked for code before it "
                "is unpickled); pass trust=True to read this one anyway"
            )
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
