"""One asynchronous learner: copy the global network, act, compute the loss, push gradients, repeat.

``n_steps=None`` is D-A3C (paper, D-A3C Implementation): the learner keeps the copy frozen for a whole
episode and sends its update only when the episode ends. A number is A3C (Mnih et al. 2016): an update every
``n_steps`` steps, bootstrapping from the critic mid-episode.
"""

from __future__ import annotations

import traceback
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from sb3_dA3C.common.losses import actor_critic_loss, discounted_returns


@dataclass
class WorkerReport:
    """What a learner sends after each update: its steps (for callbacks and counting) and its losses."""

    worker: int
    steps: int
    rewards: list[float]
    dones: list[bool]
    infos: list[dict[str, Any]]
    losses: dict[str, float] = field(default_factory=dict)
    error: str | None = None


def _obs_tensor(policy, obs):
    tensor, _ = policy.obs_to_tensor(obs)
    return tensor


def _cat_obs(batch: list):
    if isinstance(batch[0], dict):
        return {k: np.stack([b[k] for b in batch]) for k in batch[0]}
    return np.stack(batch)


def run_worker(
    worker: int,
    env_factory,
    policy_class,
    policy_kwargs: dict,
    global_policy,
    optimizer,
    lock,
    stop,
    progress,
    reports,
    updates,
    episodes,
    n_steps: int | None,
    gamma: float,
    ent_coef: float,
    vf_coef: float,
    max_grad_norm: float,
    lr_schedule,
    seed: int | None,
) -> None:
    """The learner's loop; every exception is reported with its traceback, never swallowed."""
    try:
        torch.set_num_threads(1)
        env = env_factory()
        local = policy_class(global_policy.observation_space, global_policy.action_space, lr_schedule, **policy_kwargs)
        local.set_training_mode(False)
        obs, _ = env.reset(seed=None if seed is None else seed + 1000 * worker)
        while not stop.is_set():
            local.load_state_dict(global_policy.state_dict())  # the frozen copy for this episode / segment
            observations, actions, rewards, dones, infos = [], [], [], [], []
            bootstrap_obs = None
            while True:
                with torch.no_grad():
                    action, _, _ = local(_obs_tensor(local, obs))
                a = action.cpu().numpy()[0]
                next_obs, reward, terminated, truncated, info = env.step(a)
                observations.append(obs)
                actions.append(a)
                rewards.append(float(reward))
                done = terminated or truncated
                dones.append(done)
                infos.append(info)
                obs = next_obs
                if done:
                    if truncated and not terminated:
                        bootstrap_obs = next_obs  # cut by a time limit: the future still has value
                    obs, _ = env.reset()
                    episodes[worker] += 1
                    break
                if n_steps is not None and len(rewards) >= n_steps:
                    bootstrap_obs = next_obs  # A3C: segment ends mid-episode
                    break
                if stop.is_set():
                    return  # training is over: an unfinished segment is not applied
            bootstrap = 0.0
            if bootstrap_obs is not None:
                with torch.no_grad():
                    bootstrap = float(local.predict_values(_obs_tensor(local, bootstrap_obs))[0, 0])
            returns = torch.as_tensor(discounted_returns(np.array(rewards), gamma, bootstrap), dtype=torch.float32)
            batch = _obs_tensor(local, _cat_obs(observations))
            act = torch.as_tensor(np.array(actions))
            # The same frozen parameters that acted: log-probs and values recomputed with gradients in one pass.
            values, log_prob, entropy = local.evaluate_actions(batch, act)
            if entropy is None:
                entropy = -log_prob
            loss, parts = actor_critic_loss(log_prob, values.flatten(), entropy, returns, vf_coef, ent_coef)
            local.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(local.parameters(), max_grad_norm)
            with lock:
                for shared, own in zip(global_policy.parameters(), local.parameters()):
                    shared.grad = None if own.grad is None else own.grad.clone()
                lr = lr_schedule(1.0 - progress.value)
                for group in optimizer.param_groups:
                    group["lr"] = lr
                optimizer.step()
                updates[worker] += 1
            reports.put(WorkerReport(worker, len(rewards), rewards, dones, infos, parts))
    except Exception:  # noqa: BLE001 - reported to the main process, which raises it
        reports.put(WorkerReport(worker, 0, [], [], [], error=traceback.format_exc()))
