"""One asynchronous learner: copy the global network, act, compute the loss, push the gradient, repeat.

``n_steps=None`` is D-A3C (paper, D-A3C Implementation): a learner keeps its copy frozen for a whole episode
and sends its update only when the episode ends. A number is A3C (Mnih et al. 2016, Algorithm S3): an update
every ``n_steps`` steps, bootstrapping from the critic mid-episode.

The env a learner builds may be a ``VecEnv`` of several slots (hwround's ``MultiActiveVecEnv``: several actives
in one roundabout). Each slot is then its own learner (paper, Multi-agent A3C): its own frozen copy, taken
when its own episode starts, and its own update when its episode ends. A plain gymnasium env is one slot.

The loop talks to the global network only through an :class:`Exchange`, so the same code runs in local
processes (shared memory) and in Ray actors (a parameter server).
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol, cast

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.vec_env import VecEnv

from sb3_dA3C.common.losses import actor_critic_loss, categorical_kl, discounted_returns, lambda_returns


@dataclass
class WorkerReport:
    """What a learner sends after each update: the slot-steps since its last report, and the update's losses.

    ``rewards``, ``dones`` and ``infos`` hold one entry per slot-step (every step of every slot, once), so the
    main process counts steps and feeds each one to the callbacks.
    """

    worker: int
    updates: int
    rewards: list[float]
    dones: list[bool]
    infos: list[dict[str, Any]]
    losses: dict[str, float] = field(default_factory=dict)
    error: str | None = None


@dataclass(frozen=True)
class LearnerSpec:
    """Everything a learner needs to build its env and its copies of the network (picklable)."""

    env_factory: Callable[[], gym.Env | VecEnv]
    policy_class: type[BasePolicy]
    policy_kwargs: dict[str, Any]
    observation_space: gym.Space
    action_space: gym.Space
    lr_schedule: Callable[[float], float]
    n_steps: int | None
    gamma: float
    ent_coef: float
    vf_coef: float
    max_grad_norm: float
    seed: int | None
    gae_lambda: float = 1.0
    anchor_coef: float = 0.0
    anchor_state: dict[str, torch.Tensor] | None = None  # the reference policy's parameters (None: no anchor)
    aux_coef: float = 0.0
    aux_key: str = "auxiliary_targets"
    hold: tuple[int, int] = (1, 1)  # decisions a sampled action is kept for: drawn uniformly in [min, max]
    # Frames (all learners together) during which only the critic (and the auxiliary head) learn: the policy
    # keeps its initial, near-uniform output. ``frames_at_start`` is where this learn() starts counting.
    policy_warmup: int = 0
    frames_at_start: int = 0
    n_workers: int = 1

    def policy_learns(self, steps: int) -> bool:
        """Whether the policy-gradient and entropy terms apply after this learner took ``steps`` steps (the
        other learners are assumed to step as fast)."""
        return self.frames_at_start + self.n_workers * steps >= self.policy_warmup

    def make_policy(self) -> BasePolicy:
        return self.policy_class(self.observation_space, self.action_space, self.lr_schedule, **self.policy_kwargs)

    def make_anchor(self) -> BasePolicy | None:
        """The frozen reference policy of the anchor term, or None without one."""
        if self.anchor_state is None or self.anchor_coef == 0.0:
            return None
        # torch's stubs lack Module.to(memory_format=...), which torch has.
        anchor = self.make_policy().to(memory_format=torch.channels_last)  # type: ignore[call-overload]
        anchor.load_state_dict(self.anchor_state)
        anchor.set_training_mode(False)
        for p in anchor.parameters():
            p.requires_grad_(False)
        return anchor


class Exchange(Protocol):
    """How a learner reaches the global network (shared memory, or a Ray parameter server)."""

    def pull(self, local: BasePolicy) -> None:
        """Copy the global parameters into ``local``."""

    def push(self, worker: int, grads: list[torch.Tensor | None], episodes: int) -> None:
        """Apply ``grads`` to the global network with the shared optimizer; count ``episodes`` finished."""

    def stopped(self) -> bool:
        """Whether training is over (the learner then returns, dropping its unfinished segments)."""

    def report(self, report: WorkerReport) -> None:
        """Send a report to the main process."""


class SingleEnvSlots:
    """A gymnasium env as one slot, VecEnv-style: auto-reset, ``terminal_observation``, ``TimeLimit.truncated``
    and Monitor's ``episode`` statistics in the info of an episode's last step.

    SB3's ``DummyVecEnv`` + ``Monitor`` do the same, but copy every observation and deep-copy every info: on the
    insertion env that is a third of an env step, and a learner steps one env at a time.
    """

    num_envs = 1

    def __init__(self, env: gym.Env) -> None:
        self.env = env
        self._seed: int | None = None
        self._return, self._length, self._start = 0.0, 0, time.time()

    def seed(self, seed: int | None) -> None:
        self._seed = seed

    def reset(self) -> Any:
        obs, _ = self.env.reset(seed=self._seed)
        self._seed = None
        self._return, self._length = 0.0, 0
        return _batch_of_one(obs)

    def step(self, actions: np.ndarray) -> tuple[Any, np.ndarray, np.ndarray, list[dict]]:
        obs, reward, terminated, truncated, info = self.env.step(actions[0])
        self._return += float(reward)
        self._length += 1
        done = terminated or truncated
        if done:
            info = dict(info)
            info["terminal_observation"] = obs
            info["TimeLimit.truncated"] = truncated and not terminated
            info.setdefault("episode", {"r": self._return, "l": self._length, "t": time.time() - self._start})
            obs = self.reset()
        else:
            obs = _batch_of_one(obs)
        return obs, np.array([reward], dtype=np.float32), np.array([done]), [info]


def as_slots(env: gym.Env | VecEnv) -> VecEnv | SingleEnvSlots:
    """A learner's env as slots: a VecEnv (several actives) as it is, a gymnasium env as one slot."""
    return env if isinstance(env, VecEnv) else SingleEnvSlots(env)


def _batch_of_one(obs: Any) -> Any:
    # Views with a leading axis of 1, no copy.
    if isinstance(obs, dict):
        return {key: np.asarray(value)[None] for key, value in obs.items()}
    return np.asarray(obs)[None]


# Images (an observation of 3 axes, C x H x W) go through the network in channels-last memory (N, C, H, W
# tensors whose memory is N, H, W, C), as the learner's copies of the network hold their convolutions' weights:
# on CPU, oneDNN's convolutions run the batched gradient pass about 1.7x as fast so (D-A3C's frames/s: +13-16 %,
# docs/measured.md), with the same numbers to float precision. An image batch is
# stacked into that layout directly (one copy, as np.stack makes anyway), and torch keeps numpy's strides.
IMAGE_AXES = 3


# The gradient pass runs the features extractor over an episode in chunks of this many observations, then the
# heads and the loss over the whole episode at once (one backward, the same gradient to float precision). An
# episode's images in one batch (~100 x 16 x 84 x 84) become a float tensor of ~45 MB, whose conversion and
# first convolution run out of cache and take most of the pass; chunks of 12-32 observations took the pass from
# ~1.5 to ~0.9 ms a frame, timed alone on one core (docs/measured.md).
FEATURE_CHUNK = 16


def _image_batch(images: list[np.ndarray]) -> np.ndarray:
    """Images (C, H, W each) stacked as an (N, C, H, W) array whose memory is channels-last (N, H, W, C)."""
    channels, height, width = images[0].shape
    out = np.empty((len(images), height, width, channels), dtype=images[0].dtype)  # np.stack keeps their order
    for k, image in enumerate(images):
        out[k] = image.transpose(1, 2, 0)
    return out.transpose(0, 3, 1, 2)


def _stack_field(values: list) -> np.ndarray:
    first = np.asarray(values[0])
    if first.ndim == IMAGE_AXES:
        return _image_batch([np.asarray(v) for v in values])
    return np.stack(values)


def _to_tensor(obs: Any, batched: bool = False) -> Any:
    """An observation (or a batch, ``batched``) as tensors: SB3's ``obs_to_tensor`` deep-copies it and checks its
    space at every call, which costs a learner more than its fully connected layers. A batch shares its memory;
    a single image is copied once into channels-last memory (the others are views with a leading axis of 1)."""
    if isinstance(obs, dict):
        return {key: _to_tensor(value, batched) for key, value in obs.items()}
    array = np.asarray(obs)
    if not batched:
        array = _image_batch([array]) if array.ndim == IMAGE_AXES else array[None]
    return torch.as_tensor(array)


def _slot_obs(obs: Any, k: int) -> Any:
    if isinstance(obs, dict):
        return {key: value[k] for key, value in obs.items()}
    return obs[k]


def _stack(batch: list) -> Any:
    if isinstance(batch[0], dict):
        return {key: _stack_field([b[key] for b in batch]) for key in batch[0]}
    return _stack_field(batch)


class Slot:
    """One learner of the paper's multi-agent scheme: a frozen copy of the network and its current segment.

    With ``hold`` = (min, max) above (1, 1), exploration is consistent in time: a sampled action is kept for a
    number of decisions drawn uniformly in [min, max] (a semi-MDP option whose length does not depend on the
    network), and only the decisions where it was sampled enter the policy-gradient and entropy terms.
    """

    def __init__(
        self,
        policy: BasePolicy,
        anchor: BasePolicy | None = None,
        hold: tuple[int, int] = (1, 1),
        rng: np.random.Generator | None = None,
    ) -> None:
        # Convolutions' weights in channels-last memory, as the image batches (see IMAGE_AXES).
        self.policy = policy.to(memory_format=torch.channels_last)  # type: ignore[call-overload]  # (see above)
        self.anchor = anchor
        self.policy.set_training_mode(False)
        # The fast path below reads an ActorCriticPolicy's parts; other policies sample through SB3's API.
        self.discrete = isinstance(policy.action_space, gym.spaces.Discrete) and isinstance(policy, ActorCriticPolicy)
        self.hold = (int(hold[0]), int(hold[1]))
        self.rng = rng if rng is not None else np.random.default_rng()
        self._held: np.ndarray | None = None
        self._hold_left = 0
        self.last_sampled = True  # whether act()'s last action was sampled (False: held from before)
        self.observations: list[Any] = []
        self.actions: list[np.ndarray] = []
        self.rewards: list[float] = []
        self.sampled: list[bool] = []  # whether the action of each step was sampled there (not held)
        self.targets: list[np.ndarray | None] = []  # auxiliary targets of each step (None: none given)

    def act(self, obs: Any) -> np.ndarray:
        """The frozen copy's (sampled, or held) action for one observation, as the policy outputs it."""
        self.last_sampled = self._hold_left == 0
        if not self.last_sampled:
            self._hold_left -= 1
            assert self._held is not None, "a held action was sampled before"
            return self._held
        policy = self.policy
        with torch.no_grad():
            tensor = _to_tensor(obs)
            if self.discrete:
                # What CategoricalDistribution samples, without building the distribution object each step.
                action = torch.multinomial(torch.softmax(_logits(policy, tensor), dim=-1), 1).numpy()[0, 0]
            else:
                action = policy.get_distribution(tensor).get_actions().numpy()[0]
        if self.hold != (1, 1):
            self._held = action
            self._hold_left = int(self.rng.integers(self.hold[0], self.hold[1] + 1)) - 1
        return action

    def end_episode(self) -> None:
        """The next episode samples its first action afresh."""
        self._hold_left = 0

    def record(
        self, obs: Any, action: np.ndarray, reward: float, sampled: bool = True, target: np.ndarray | None = None
    ) -> None:
        self.observations.append(obs)
        self.actions.append(action)
        self.rewards.append(float(reward))
        self.sampled.append(sampled)
        self.targets.append(target)

    def gradient(
        self, bootstrap_obs: Any | None, spec: LearnerSpec, policy_learns: bool = True
    ) -> tuple[list[torch.Tensor | None], dict]:
        """The actor-critic gradient of the segment (see :mod:`sb3_dA3C.common.losses`), then clear it.

        R_T is V(``bootstrap_obs``) when the segment was cut (time limit, or A3C's n_steps), 0 when it
        terminated. Log-probs and values are recomputed with gradients by the same frozen parameters that
        acted, in one pass over the segment (:func:`evaluate_discrete` for Discrete actions).
        """
        policy = self.policy
        bootstrap = 0.0
        if bootstrap_obs is not None:
            with torch.no_grad():
                tensor = _to_tensor(bootstrap_obs)
                bootstrap = float(policy.predict_values(tensor)[0, 0])
        batch = _to_tensor(_stack(self.observations), batched=True)
        actions = torch.as_tensor(np.array(self.actions))
        anchor_kl = None
        aux = None
        if not self.discrete:
            values, log_prob, entropy = policy.evaluate_actions(batch, actions)
        else:
            values, log_prob, entropy, all_log_probs, features = evaluate_discrete(policy, batch, actions)
            if self.anchor is not None:
                with torch.no_grad():
                    # the fast path: the anchor is a copy of the policy, an ActorCriticPolicy too
                    reference = torch.log_softmax(_logits(cast(ActorCriticPolicy, self.anchor), batch), dim=-1)
                anchor_kl = categorical_kl(reference, all_log_probs)
            aux = self._auxiliary(policy, features) if spec.aux_coef else None
        rewards = np.array(self.rewards)
        if spec.gae_lambda == 1.0:
            returns = discounted_returns(rewards, spec.gamma, bootstrap)
        else:
            critic = values.detach().flatten().numpy().astype(np.float64)
            returns = lambda_returns(rewards, critic, spec.gamma, spec.gae_lambda, bootstrap)
        returns_t = torch.as_tensor(returns, dtype=torch.float32)
        if entropy is None:  # distributions without a closed-form entropy
            entropy = -log_prob
        sampled = None if all(self.sampled) else torch.as_tensor(self.sampled, dtype=torch.float32)
        loss, parts = actor_critic_loss(
            log_prob,
            values.flatten(),
            entropy,
            returns_t,
            spec.vf_coef,
            spec.ent_coef,
            anchor_kl,
            spec.anchor_coef,
            sampled=sampled,
            aux=aux,
            aux_coef=spec.aux_coef,
            policy_coef=1.0 if policy_learns else 0.0,
        )
        policy.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), spec.max_grad_norm)
        # In the global network's (contiguous) memory format, whatever the local copy's.
        grads = [
            None if p.grad is None else p.grad.detach().clone(memory_format=torch.contiguous_format)
            for p in policy.parameters()
        ]
        self.observations, self.actions, self.rewards, self.sampled, self.targets = [], [], [], [], []
        return grads, parts

    def _auxiliary(self, policy: Any, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor] | None:
        """(predictions, targets) of the auxiliary head (``policy``: a policy with ``predict_auxiliary``) on the
        steps that have targets; None without any."""
        given = [(t, target) for t, target in enumerate(self.targets) if target is not None]
        if not given:
            return None
        steps = [t for t, _ in given]
        targets = torch.as_tensor(np.stack([target for _, target in given]), dtype=torch.float32)
        return policy.predict_auxiliary(features[steps]), targets

    def __len__(self) -> int:
        return len(self.rewards)


def _logits(policy: ActorCriticPolicy, obs: Any) -> torch.Tensor:
    """The action head's logits of a Discrete ActorCriticPolicy (what acting and the anchor's reference need)."""
    features = chunked_features(policy, obs, policy.pi_features_extractor)
    return policy.action_net(policy.mlp_extractor.forward_actor(features))


def _chunk(obs: Any, start: int, stop: int) -> Any:
    if isinstance(obs, dict):
        return {key: value[start:stop] for key, value in obs.items()}
    return obs[start:stop]


def _cat(parts: list) -> Any:
    # extract_features returns one tensor, or (pi, vf) features when the extractors are not shared.
    if isinstance(parts[0], tuple):
        return tuple(torch.cat(group) for group in zip(*parts))
    return torch.cat(parts)


def chunked_features(
    policy: ActorCriticPolicy,
    obs: Any,
    features_extractor: BaseFeaturesExtractor | None = None,
    chunk: int | None = None,
) -> Any:
    """``policy.extract_features(obs, features_extractor)`` of a batch, computed ``chunk`` observations at a time
    (default: FEATURE_CHUNK)."""
    chunk = chunk or FEATURE_CHUNK
    size = len(next(iter(obs.values())) if isinstance(obs, dict) else obs)
    if size <= chunk:  # acting's batch of one, A3C's segments: no slices, no copy by torch.cat
        return policy.extract_features(obs, features_extractor)
    parts = [policy.extract_features(_chunk(obs, k, k + chunk), features_extractor) for k in range(0, size, chunk)]
    return _cat(parts)


def evaluate_discrete(
    policy: ActorCriticPolicy, obs: Any, actions: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, Any]:
    """``evaluate_actions`` of a Discrete ActorCriticPolicy (values, log pi(a_t | s_t), entropy), plus the
    log-probabilities of every action, which the anchor's KL needs, and the shared features, which the
    auxiliary head reads, from one pass through the network (its features extractor in chunks,
    :func:`chunked_features`). A learner's gradient pass, and what ``benchmarks/learner_speed.py`` times."""
    features = chunked_features(policy, obs)
    if policy.share_features_extractor:
        latent_pi, latent_vf = policy.mlp_extractor(features)
    else:
        pi_features, vf_features = features
        latent_pi = policy.mlp_extractor.forward_actor(pi_features)
        latent_vf = policy.mlp_extractor.forward_critic(vf_features)
    all_log_probs = torch.log_softmax(policy.action_net(latent_pi), dim=-1)
    log_prob = all_log_probs.gather(1, actions.long().reshape(-1, 1)).squeeze(1)
    entropy = -(all_log_probs.exp() * all_log_probs).sum(dim=-1)
    return policy.value_net(latent_vf), log_prob, entropy, all_log_probs, features


def _env_action(action: np.ndarray, space: gym.Space) -> np.ndarray:
    # As SB3's collect_rollouts: the env gets the action clipped to its box; the loss uses the raw sample.
    if isinstance(space, gym.spaces.Box):
        return np.clip(action, space.low, space.high)
    return action


def run_learner(worker: int, spec: LearnerSpec, exchange: Exchange) -> None:
    """The learner's loop until ``exchange.stopped()``; every exception is reported with its traceback."""
    try:
        torch.set_num_threads(1)
        # The actions are the policy's own samples: checking the distribution's arguments at every step
        # costs more than the network's fully connected layers.
        torch.distributions.Distribution.set_default_validate_args(False)
        env = as_slots(spec.env_factory())
        if spec.seed is not None:
            env.seed(spec.seed + 1000 * worker)
        obs = env.reset()
        anchor = spec.make_anchor()  # frozen: one copy serves every slot
        rng = np.random.default_rng(None if spec.seed is None else spec.seed + 1000 * worker)
        slots = [Slot(spec.make_policy(), anchor, spec.hold, rng) for _ in range(env.num_envs)]
        for slot in slots:
            exchange.pull(slot.policy)  # each slot's frozen copy for its first episode / segment
        rewards: list[float] = []
        dones: list[bool] = []
        infos: list[dict] = []
        steps = 0
        while not exchange.stopped():
            slot_obs = [_slot_obs(obs, k) for k in range(len(slots))]
            actions = np.stack([slot.act(o) for slot, o in zip(slots, slot_obs)])
            next_obs, step_rewards, step_dones, step_infos = env.step(_env_action(actions, spec.action_space))
            updates = 0
            losses: dict[str, float] = {}  # the last update's parts
            steps += len(slots)
            for k, slot in enumerate(slots):
                target = step_infos[k].get(spec.aux_key) if spec.aux_coef else None
                slot.record(slot_obs[k], actions[k], step_rewards[k], slot.last_sampled, target)
                if step_dones[k]:
                    slot.end_episode()
                rewards.append(float(step_rewards[k]))
                dones.append(bool(step_dones[k]))
                infos.append(step_infos[k])
                if step_dones[k]:
                    truncated = step_infos[k].get("TimeLimit.truncated", False)
                    # Cut by a time limit: the future still has value, so bootstrap from V(s_T).
                    bootstrap_obs = step_infos[k]["terminal_observation"] if truncated else None
                elif spec.n_steps is not None and len(slot) >= spec.n_steps:
                    bootstrap_obs = _slot_obs(next_obs, k)  # A3C: the segment ends mid-episode
                else:
                    continue
                grads, losses = slot.gradient(bootstrap_obs, spec, spec.policy_learns(steps))
                exchange.push(worker, grads, int(step_dones[k]))
                exchange.pull(slot.policy)  # the next episode's (or segment's) frozen copy
                updates += 1
            if updates:
                exchange.report(WorkerReport(worker, updates, rewards, dones, infos, losses))
                rewards, dones, infos = [], [], []
            obs = next_obs
    except Exception:
        exchange.report(WorkerReport(worker, 0, [], [], [], error=traceback.format_exc()))
