"""The algorithm registry of ``hwround train``: every algorithm trains the same network on the same envs.

``da3c`` and ``a3c`` come from :mod:`sb3_dA3C` (asynchronous learners, one process each); ``a2c`` and ``ppo``
from Stable-Baselines3 (``learners`` envs stepped together in the main process). The network is
:class:`hwround.task.network.InsertionExtractor` (the paper's CNN and vector) with the heads of :class:`NetworkConfig`:
by default none, i.e. linear policy and value heads on the shared features, as A3C's network.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from stable_baselines3 import A2C, PPO
from stable_baselines3.common.vec_env import DummyVecEnv

from hwround.config.registry import Registry
from hwround.config.schema import AlgorithmConfig, TrainConfig
from hwround.config.validation import to_mapping
from hwround.task.auxiliary import TARGETS as AUXILIARY_TARGETS
from hwround.task.network import InsertionExtractor
from hwround.training.envs import make_training_env
from sb3_dA3C import A3C, DA3C
from sb3_dA3C.common.held import CountFrames, HeldActions


@dataclass(frozen=True)
class Algorithm:
    """One algorithm ``hwround train`` can run (``algorithm.name``), registered in :data:`ALGORITHMS`.

    :param cls: its class (an SB3 ``OnPolicyAlgorithm`` or an sb3_dA3C learner).
    :param label: its name in reports and plots.
    :param colour: its colour in the comparison's plots (the paper's: D-A3C green, A3C red, A2C blue).
    :param learner_processes: True: sb3_dA3C's asynchronous learners, one process each, built from an env
        factory (hold, anchor, auxiliary head and policy warm-up in the learner); False: an SB3 algorithm on
        ``learners`` envs stepped together in the main process (hold through the env wrapper).
    :param n_steps: steps between updates when the config leaves ``algorithm.n_steps`` unset (None: whole
        episodes).
    :param options: ``(algorithm config, n_steps) -> keyword arguments`` its constructor takes beyond the
        common ones (learning rate, gamma, coefficients, network, seed).
    """

    cls: type[Any]
    label: str
    colour: str
    learner_processes: bool
    n_steps: int | None
    options: Callable[[AlgorithmConfig, int | None], dict[str, Any]]


#: The algorithms by name, in the order reports list them (:func:`register_algorithm`).
ALGORITHMS: Registry[Algorithm] = Registry("algorithm", "algorithm.name")


def register_algorithm(name: str, algorithm: Algorithm) -> None:
    """Make ``algorithm.name: name`` in a training config train with ``algorithm``."""
    ALGORITHMS.register(name, algorithm)


def _learner_options(a: AlgorithmConfig, n_steps: int | None) -> dict[str, Any]:
    """What sb3_dA3C's learners take: GAE, the anchor, the auxiliary head, held output states, the warm-up."""
    return {
        "gae_lambda": a.gae_lambda,
        "anchor_coef": a.anchor_coef,
        "aux_coef": a.aux_coef,
        "aux_targets": len(AUXILIARY_TARGETS) if a.aux_coef > 0 else 0,
        "hold": tuple(a.hold),
        "policy_warmup": a.policy_warmup,
    }


def _a3c_options(a: AlgorithmConfig, n_steps: int | None) -> dict[str, Any]:
    return {**_learner_options(a, n_steps), "n_steps": n_steps}


def _a2c_options(a: AlgorithmConfig, n_steps: int | None) -> dict[str, Any]:
    return {"n_steps": n_steps, "gae_lambda": a.gae_lambda}


def _ppo_options(a: AlgorithmConfig, n_steps: int | None) -> dict[str, Any]:
    return {
        "n_steps": n_steps,
        "batch_size": a.batch_size,
        "n_epochs": a.n_epochs,
        "gae_lambda": a.gae_lambda,
        "clip_range": a.clip_range,
    }


# n_steps: whole episodes (D-A3C), A3C's paper, SB3's A2C default, PPO's.
register_algorithm("da3c", Algorithm(DA3C, "D-A3C", "tab:green", True, None, _learner_options))
register_algorithm("a3c", Algorithm(A3C, "A3C", "tab:red", True, 5, _a3c_options))
register_algorithm("a2c", Algorithm(A2C, "A2C (SB3)", "tab:blue", False, 5, _a2c_options))
register_algorithm("ppo", Algorithm(PPO, "PPO (SB3)", "tab:purple", False, 128, _ppo_options))

#: The SB3 policy of each kind of agent: the active's dict observation (image + vector), the passives' vector.
POLICIES = {"active": "MultiInputPolicy", "passives": "MlpPolicy"}


def algorithm_problem(a: AlgorithmConfig) -> tuple[str, object, str] | None:
    """The first setting of ``a`` its algorithm cannot use, as (key, value, what is allowed), or None."""
    if a.name not in ALGORITHMS:
        return "name", a.name, ALGORITHMS.allowed()
    algorithm = ALGORITHMS[a.name]
    if algorithm.n_steps is None and a.n_steps is not None:  # it updates on whole episodes (D-A3C)
        return "n_steps", a.n_steps, f"null for {a.name} (whole episodes)"
    if algorithm.learner_processes:
        return None
    ours = ", ".join(n for n, alg in ALGORITHMS.items() if alg.learner_processes)
    for key in ("policy_warmup", "anchor_coef", "aux_coef"):
        if getattr(a, key) > 0:
            return key, getattr(a, key), f"0 for {a.name} (sb3_dA3C's learners have it: {ours})"
    return None


def n_steps_of(a: AlgorithmConfig) -> int | None:
    """Steps between updates: the config's, or the algorithm's default."""
    return a.n_steps if a.n_steps is not None else ALGORITHMS[a.name].n_steps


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
    return functools.partial(
        make_training_env, to_mapping(cfg.task), cfg.level_mix, cfg.scenario_seeds, cfg.scenario_mix
    )


def learning_rate(cfg: TrainConfig) -> float | Callable[[float], float]:
    """The learning rate, or with ``linear_decay`` SB3's own linear schedule to 0 over the budget (a class SB3
    model files may hold: a function would be code the restricted unpickler refuses to read back)."""
    from stable_baselines3.common.utils import LinearSchedule

    lr = cfg.algorithm.learning_rate
    return LinearSchedule(lr, 0.0, 1.0) if cfg.algorithm.linear_decay else lr


def build_model(cfg: TrainConfig, tensorboard_log: str | None = None):
    """A new model for ``cfg``."""
    a = cfg.algorithm
    problem = algorithm_problem(a)
    if problem is not None:
        key, value, allowed = problem
        raise ValueError(f"algorithm.{key} = {value!r} is not allowed; allowed: {allowed}")
    algorithm = ALGORITHMS[a.name]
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
        **algorithm.options(a, n_steps_of(a)),
    )
    policy = POLICIES[cfg.agent]
    if algorithm.learner_processes:
        return algorithm.cls(policy, env_factory(cfg), n_workers=a.learners, **common)
    venv = _sb3_env(cfg)
    venv.seed(cfg.seed)
    return algorithm.cls(policy, venv, **common)


def load_for_resume(cfg: TrainConfig, path: str):
    """The model of a checkpoint, ready to learn on (its env rebuilt from ``cfg``); read without running code, as
    every model file (:mod:`sb3_dA3C.common.model_file`), unless ``$HWROUND_TRUST_MODELS`` says otherwise."""
    from hwround.config.shipped import trusted_models
    from sb3_dA3C.common.model_file import load_custom_objects

    algorithm = ALGORITHMS[cfg.algorithm.name]
    if algorithm.learner_processes:
        return algorithm.cls.load(path, env=env_factory(cfg), trust=trusted_models())
    objects = load_custom_objects(path, trust=trusted_models())
    return algorithm.cls.load(path, env=_sb3_env(cfg), device="cpu", custom_objects=objects)


def _sb3_env(cfg: TrainConfig):
    """SB3's env: ``learners`` insertion envs stepped together (each with held output states if
    ``algorithm.hold`` asks), or the passives' VecEnv of one roundabout."""
    if cfg.agent == "passives":
        return env_factory(cfg)()
    factory = env_factory(cfg)
    if _sb3_holds(cfg):
        low, high = cfg.algorithm.hold
        factory = functools.partial(_held, factory, (low, high))
    return DummyVecEnv([factory] * cfg.algorithm.learners)


def _sb3_holds(cfg: TrainConfig) -> bool:
    return not ALGORITHMS[cfg.algorithm.name].learner_processes and tuple(cfg.algorithm.hold) != (1, 1)


def _held(factory: Callable, hold: tuple[int, int]):
    return HeldActions(factory(), hold)


def frame_callbacks(cfg: TrainConfig) -> list:
    """The callbacks that go first in ``learn()``: for SB3's algorithms with held output states, the one that
    makes ``num_timesteps`` count frames (one transition spans several; sb3_dA3C.common.held)."""
    return [CountFrames()] if _sb3_holds(cfg) else []
