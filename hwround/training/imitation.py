"""A warm start for the learners: the network imitates a privileged baseline before reinforcement learning.

A documented deviation from the paper, which trains from scratch. Why: from scratch, every run on the fixed
benchmark converged to a *constant* policy (always Caution under the paper's reward, always
Permitted without r_indecision): one decision lasts 0.2 s, so one sampled Not Permitted before a gap changes
almost nothing, and exploration that is independent per decision rarely holds back long enough to learn that
holding back pays. Yet the observation does hold what is needed: the same network, trained by supervision on
critical-gap acceptance's decisions, predicts them from the bird's-eye view with ~0.9 accuracy within two
epochs. So a run may start from a network that already reads the traffic the way a baseline does, and then
learn the paper's reward with the algorithm it names (which may keep, improve or forget what it was shown:
the learning curve's first point is the imitation's own evaluation).

Two losses, on the decisions of ``teacher`` driving the training envs (Ross & Bagnell's behaviour cloning;
the value part is the Monte-Carlo regression of A3C's critic on the teacher's own returns):

    L = - 1/N sum_t w[a_t] log pi(a_t | s_t)   +   c_v * 1/N sum_t (V(s_t) - G_t)^2,
    G_t = r_t + gamma * G_{t+1}   (G = 0 after a terminal decision; time-over is terminal),

with ``w`` the inverse frequency of each output state among the recorded decisions (balanced classes, so
the rarer Not Permitted is not drowned by Permitted).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from tqdm import tqdm

from hwround.config.schema import ImitationConfig
from hwround.task.actions import OutputState


@dataclass
class Demonstrations:
    """Recorded decisions of a teacher: observations, its output states and its discounted returns."""

    image: np.ndarray  # (N, C, H, W) uint8
    vector: np.ndarray  # (N, V) float32
    action: np.ndarray  # (N,) int64
    returns: np.ndarray  # (N,) float32
    episodes: int

    def __len__(self) -> int:
        return len(self.action)

    def __add__(self, other: Demonstrations) -> Demonstrations:
        return Demonstrations(
            np.concatenate([self.image, other.image]),
            np.concatenate([self.vector, other.vector]),
            np.concatenate([self.action, other.action]),
            np.concatenate([self.returns, other.returns]),
            self.episodes + other.episodes,
        )

    def class_weights(self) -> np.ndarray:
        """Inverse frequency per output state, normalised to a mean of 1 over the recorded decisions."""
        counts = np.bincount(self.action, minlength=len(OutputState)).astype(float)
        weights = np.where(counts > 0, len(self.action) / np.maximum(counts, 1.0) / len(OutputState), 0.0)
        return weights


def discounted_returns(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """``G_t = r_t + gamma G_{t+1}`` over one episode that ended in a terminal state (``G_T = 0``)."""
    out = np.empty(len(rewards), dtype=np.float64)
    g = 0.0
    for t in range(len(rewards) - 1, -1, -1):
        g = rewards[t] + gamma * g
        out[t] = g
    return out


def collect_demonstrations(
    env,
    cfg: ImitationConfig,
    gamma: float,
    progress: bool = True,
    decisions: int | None = None,
    actor=None,
    seed: int | None = None,
) -> Demonstrations:
    """Record ``decisions`` (default ``cfg.decisions``) of ``cfg.teacher``'s decisions on ``env`` (a training
    env: its resets draw the levels).

    ``actor`` None: the teacher drives (behaviour cloning). Otherwise ``actor.predict`` drives and the teacher
    only labels the states it reaches (DAgger: the states the student's own mistakes lead to). Recorded: every
    decision before the active has entered (where reading the traffic matters), every Not Permitted, and a
    ``cfg.other_share`` sample of the rest (Permitted inside the ring, mostly).
    """
    from hwround.baselines import make_policy

    base = env.unwrapped
    decisions = cfg.decisions if decisions is None else decisions
    seed = cfg.seed if seed is None else seed
    rng = np.random.default_rng(seed)
    assert cfg.teacher is not None, "an imitation names its teacher (checked with the config)"
    teacher = make_policy(cfg.teacher, base, seed=seed)
    space = env.observation_space
    image = np.empty((decisions, *space["image"].shape), dtype=np.uint8)
    vector = np.empty((decisions, *space["vector"].shape), dtype=np.float32)
    action = np.empty(decisions, dtype=np.int64)
    returns = np.empty(decisions, dtype=np.float32)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # one decision at a time: extra threads only fight the learners for the cores
    try:
        n, episodes = 0, 0
        who = cfg.teacher if actor is None else f"the network, labelled by {cfg.teacher}"
        bar = tqdm(total=decisions, desc=f"decisions of {who}", disable=not progress, unit="dec")
        obs, _ = env.reset(seed=seed)
        while n < decisions:
            kept: list[int] = []
            rewards: list[float] = []
            rows: list = []
            done = False
            while not done:
                a = teacher.act()
                keep = (
                    not base.has_entered(base.actives[0])
                    or a == int(OutputState.NOT_PERMITTED)
                    or rng.random() < cfg.other_share
                )
                if keep and n + len(kept) < decisions:
                    kept.append(len(rewards))
                    rows.append((obs["image"], obs["vector"], a))
                taken = (
                    a if actor is None else int(np.asarray(actor.predict(obs, deterministic=True)[0]).reshape(-1)[0])
                )
                obs, reward, terminated, truncated, _ = env.step(taken)
                rewards.append(reward)
                done = terminated or truncated
            g = discounted_returns(np.asarray(rewards), gamma)
            for t, (img, vec, a) in zip(kept, rows):
                image[n], vector[n], action[n], returns[n] = img, vec, a, g[t]
                n += 1
            bar.update(len(kept))
            episodes += 1
            obs, _ = env.reset()
        bar.close()
    finally:
        torch.set_num_threads(threads)
    return Demonstrations(image, vector, action, returns, episodes)


def clone(policy, demos: Demonstrations, cfg: ImitationConfig, vf_coef: float, progress: bool = True) -> list[dict]:
    """Fit ``policy`` (an SB3 ActorCriticPolicy) to ``demos``; returns per-epoch metrics on a held-out tenth."""
    rng = np.random.default_rng(cfg.seed)
    order = rng.permutation(len(demos))
    held = max(1, len(demos) // 10)
    test, train = order[:held], order[held:]
    weights = torch.as_tensor(demos.class_weights(), dtype=torch.float32)
    optimizer = torch.optim.Adam(policy.parameters(), lr=cfg.learning_rate)
    history = []
    for epoch in range(cfg.epochs):
        policy.set_training_mode(True)
        rng.shuffle(train)
        batches = range(0, len(train), cfg.batch_size)
        for start in tqdm(batches, desc=f"imitation epoch {epoch + 1}/{cfg.epochs}", disable=not progress):
            idx = train[start : start + cfg.batch_size]
            obs, act, ret = _batch(demos, idx)
            logits, values = _forward(policy, obs)
            log_prob = torch.log_softmax(logits, dim=1).gather(1, act[:, None]).squeeze(1)
            policy_loss = -(weights[act] * log_prob).mean()
            value_loss = torch.nn.functional.mse_loss(values.flatten(), ret)
            loss = policy_loss + vf_coef * value_loss
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
        history.append({"epoch": epoch + 1, **_held_out_metrics(policy, demos, test)})
    policy.set_training_mode(False)
    return history


def _forward(policy, obs: dict) -> tuple[torch.Tensor, torch.Tensor]:
    """Action logits and values of an SB3 ActorCriticPolicy (computed here rather than through
    ``evaluate_actions``, which keeps the last distribution, and its autograd graph, on the policy)."""
    latent_pi, latent_vf = policy.mlp_extractor(policy.extract_features(obs))
    return policy.action_net(latent_pi), policy.value_net(latent_vf)


def _batch(demos: Demonstrations, idx: np.ndarray) -> tuple[dict, torch.Tensor, torch.Tensor]:
    obs = {"image": torch.as_tensor(demos.image[idx]), "vector": torch.as_tensor(demos.vector[idx])}
    return obs, torch.as_tensor(demos.action[idx]), torch.as_tensor(demos.returns[idx])


@torch.no_grad()
def _held_out_metrics(policy, demos: Demonstrations, idx: np.ndarray) -> dict[str, float]:
    policy.set_training_mode(False)
    predicted, values = [], []
    for start in range(0, len(idx), 256):
        obs, _, _ = _batch(demos, idx[start : start + 256])
        logits, value = _forward(policy, obs)
        predicted.append(logits.argmax(dim=1).numpy())
        values.append(value.flatten().numpy())
    pred, value_of = np.concatenate(predicted), np.concatenate(values)
    truth = demos.action[idx]
    np_state = int(OutputState.NOT_PERMITTED)
    return {
        "accuracy": float(np.mean(pred == truth)),
        "np_recall": float(np.mean(pred[truth == np_state] == np_state)) if (truth == np_state).any() else np.nan,
        "np_precision": float(np.mean(truth[pred == np_state] == np_state)) if (pred == np_state).any() else np.nan,
        "value_rmse": float(np.sqrt(np.mean((value_of - demos.returns[idx]) ** 2))),
    }
