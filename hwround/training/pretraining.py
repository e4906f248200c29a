"""Feature pre-training without a teacher: what the shared features learn before the policy moves.

A documented deviation from the paper, on the learner's side. From the reward alone the paper's CNN
learns too slowly which pixels tell a free gap from a closing one: every from-scratch learner settled on a
constant output state long before its features could predict the merge lag (R^2 0.01 after 200,000 frames of
D-A3C with the auxiliary loss). The same features learn it by supervised regression in minutes. So before
reinforcement learning:

1. the *untrained* agent drives the training envs: uniformly random output states, each kept for a number of
   decisions drawn in ``hold`` (what the held exploration of an untrained policy does; no baseline, no teacher);
2. the shared features phi, the auxiliary head W_aux and the critic V learn, by minibatch Adam on those decisions,

       L = 1/N sum_t || W_aux phi(s_t) - y_t ||^2  +  c_v * 1/N sum_t (V(s_t) - G_t)^2,
       G_t = r_t + gamma * G_{t+1}   (the random drive's own discounted return; G = 0 after a terminal decision)

   with y_t the simulator's auxiliary targets (:mod:`hwround.task.auxiliary`);
3. the policy head is never touched: the policy still outputs its initial, near-uniform distribution, and every
   skill it gets comes from the reward, by the algorithm the config names.

A policy without an auxiliary head (SB3's A2C and PPO; sb3_dA3C's without ``aux_coef``) gets a temporary linear
W_aux for the regression, dropped afterwards: so every algorithm can start from the same kind of features.

The held-out tenth's R^2 per target and of the value goes to the run's ``pretraining.json``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from tqdm import tqdm

from hwround.config.schema import PretrainingConfig
from hwround.task.actions import OutputState
from hwround.task.auxiliary import TARGETS
from sb3_dA3C.common.learner import chunked_features
from sb3_dA3C.common.losses import auxiliary_loss, discounted_returns


@dataclass
class Experience:
    """Decisions of the random drive: observations, the targets of their next state, and their returns."""

    image: np.ndarray  # (N, C, H, W) uint8
    vector: np.ndarray  # (N, V) float32
    targets: np.ndarray  # (N, len(TARGETS)) float32
    returns: np.ndarray  # (N,) float32
    episodes: int

    def __len__(self) -> int:
        return len(self.returns)


def collect_experience(env, cfg: PretrainingConfig, gamma: float, progress: bool = True) -> Experience:
    """Record ``cfg.decisions`` decisions of uniformly random output states, each held for a number of decisions
    drawn uniformly in ``cfg.hold``, on ``env`` (a training env with ``task.auxiliary_targets`` enabled).

    A decision is recorded with the targets of the step it leads to (as the learners pair them); an episode's
    last decision, whose active has left the road, has none and is left out.
    """
    rng = np.random.default_rng(cfg.seed)
    space = env.observation_space
    n_total = cfg.decisions
    image = np.empty((n_total, *space["image"].shape), dtype=np.uint8)
    vector = np.empty((n_total, *space["vector"].shape), dtype=np.float32)
    targets = np.empty((n_total, len(TARGETS)), dtype=np.float32)
    returns = np.empty(n_total, dtype=np.float32)
    n, episodes = 0, 0
    bar = tqdm(total=n_total, desc="decisions of the untrained agent", disable=not progress, unit="dec")
    obs, _ = env.reset(seed=cfg.seed)
    while n < n_total:
        rows, rewards = [], []
        held, left, done = 0, 0, False
        while not done:
            if left == 0:
                held = int(rng.integers(len(OutputState)))
                left = int(rng.integers(cfg.hold[0], cfg.hold[1] + 1))
            left -= 1
            next_obs, reward, terminated, truncated, info = env.step(held)
            if "auxiliary_targets" not in info and not (terminated or truncated):
                raise ValueError("pre-training needs task.auxiliary_targets.enabled: the env gave no targets")
            rows.append((obs, info.get("auxiliary_targets")))
            rewards.append(reward)
            obs, done = next_obs, terminated or truncated
        g = discounted_returns(np.asarray(rewards), gamma, 0.0)
        start = n
        for t, (o, y) in enumerate(rows):
            if y is None or n >= n_total:
                continue
            image[n], vector[n], targets[n], returns[n] = o["image"], o["vector"], y, g[t]
            n += 1
        bar.update(n - start)
        episodes += 1
        obs, _ = env.reset()
    bar.close()
    return Experience(image, vector, targets, returns, episodes)


def pretrain(policy, experience: Experience, cfg: PretrainingConfig, vf_coef: float, progress: bool = True) -> dict:
    """Fit the features, auxiliary head and critic of ``policy`` (an SB3 actor-critic policy on the active's
    observation; its own auxiliary head if it has one, else a temporary one) to ``experience``; the policy head
    is not trained. Returns the held-out tenth's R^2 before and after."""
    rng = np.random.default_rng(cfg.seed)
    order = rng.permutation(len(experience))
    held = max(1, len(experience) // 10)
    test, train = order[:held], order[held:]
    head = auxiliary_head(policy, seed=cfg.seed)
    trained = [p for name, p in policy.named_parameters() if not name.startswith("action_net.")]
    if isinstance(head, torch.nn.Module):  # a temporary head: none of the policy's parameters
        trained += list(head.parameters())
    optimizer = torch.optim.Adam(trained, lr=cfg.learning_rate)
    before = held_out_r2(policy, experience, test, head)
    policy.set_training_mode(True)
    for _ in tqdm(range(cfg.steps), desc="feature pre-training", disable=not progress, unit="step"):
        idx = train[rng.integers(0, len(train), cfg.batch_size)]
        predicted, values = _forward(policy, _obs(experience, idx), head)
        targets = torch.as_tensor(experience.targets[idx])
        returns = torch.as_tensor(experience.returns[idx])
        loss = auxiliary_loss(predicted, targets) + vf_coef * (values - returns).pow(2).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    policy.set_training_mode(False)
    return {"held_out": len(test), "r2_before": before, "r2_after": held_out_r2(policy, experience, test, head)}


def auxiliary_head(policy, seed: int = 0):
    """The policy's auxiliary head (sb3_dA3C's policies with one), else a new linear map of its features to the
    targets, seeded: the temporary W_aux of a policy that has none."""
    if hasattr(policy, "predict_auxiliary"):
        return policy.predict_auxiliary
    with torch.random.fork_rng():  # the run's own draws stay as they were
        torch.manual_seed(seed)
        return torch.nn.Linear(policy.features_dim, len(TARGETS))


def _obs(experience: Experience, idx: np.ndarray) -> dict[str, torch.Tensor]:
    return {"image": torch.as_tensor(experience.image[idx]), "vector": torch.as_tensor(experience.vector[idx])}


def _forward(policy, obs: dict, head) -> tuple[torch.Tensor, torch.Tensor]:
    """The auxiliary head's predictions and the values of an observation batch (its features extracted in the
    learners' chunks, which keep a batch's float images in cache)."""
    features = chunked_features(policy, obs)
    _, latent_vf = policy.mlp_extractor(features)
    return head(features), policy.value_net(latent_vf).flatten()


@torch.no_grad()
def held_out_r2(policy, experience: Experience, idx: np.ndarray, head=None) -> dict[str, float]:
    """R^2 = 1 - MSE / variance of each auxiliary target and of the return, on the decisions ``idx``."""
    policy.set_training_mode(False)
    head = head if head is not None else auxiliary_head(policy)
    predicted, values = [], []
    for start in range(0, len(idx), 256):
        p, v = _forward(policy, _obs(experience, idx[start : start + 256]), head)
        predicted.append(p.numpy())
        values.append(v.numpy())
    pred, value = np.concatenate(predicted), np.concatenate(values)
    r2 = {name: _r2(pred[:, k], experience.targets[idx, k]) for k, name in enumerate(TARGETS)}
    r2["value"] = _r2(value, experience.returns[idx])
    return r2


def _r2(predicted: np.ndarray, truth: np.ndarray) -> float:
    variance = float(np.var(truth))
    return float(1.0 - np.mean((predicted - truth) ** 2) / variance) if variance > 0 else float("nan")
