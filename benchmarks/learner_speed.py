"""Env frames per second of the learners on the hwround train env, with one network for all.

In one run, on the insertion env (train, high), every learner uses the paper's network
(:class:`sb3_dA3C.InsertionExtractor`):
  - DA3C, ``n_workers=2``;  A3C, ``n_workers=2, n_steps=5``;
  - SB3 A2C with 2 envs (``n_steps=5``);  SB3 PPO with 2 envs (``n_steps=128``, 4 epochs);
  - the compute ceiling: the network's forward + backward + Adam alone at the batch sizes used, on 2 threads.
Targets (issue 4): DA3C >= 1.5x SB3 A2C's frames per second, and >= 70% of the compute ceiling.

    .venv/bin/python benchmarks/learner_speed.py [--steps 4000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from stable_baselines3 import A2C, PPO
from stable_baselines3.common.env_util import make_vec_env

from hwround.envs import ENV_IDS
from sb3_dA3C import A3C, DA3C, InsertionExtractor

ENV_ID = ENV_IDS["train"]
KWARGS = {"policy_kwargs": {"features_extractor_class": InsertionExtractor}, "seed": 0, "device": "cpu"}


def fps(model, steps: int) -> float:
    start = time.perf_counter()
    model.learn(steps)
    return model.num_timesteps / (time.perf_counter() - start)


def ceiling(batch: int, repeats: int = 30) -> float:
    """Frames per second of forward + backward + Adam on ``batch`` observations, 2 torch threads."""
    torch.set_num_threads(2)
    model = A2C("MultiInputPolicy", make_vec_env(ENV_ID, n_envs=1), **KWARGS)
    policy = model.policy
    obs = model.observation_space.sample()
    batch_obs = {k: np.stack([v] * batch) for k, v in obs.items()}
    tensor, _ = policy.obs_to_tensor(batch_obs)
    actions = torch.zeros(batch, dtype=torch.long)
    start = time.perf_counter()
    for _ in range(repeats):
        values, log_prob, entropy = policy.evaluate_actions(tensor, actions)
        loss = -(log_prob.mean()) + values.pow(2).mean() - entropy.mean()
        policy.optimizer.zero_grad()
        loss.backward()
        policy.optimizer.step()
    return batch * repeats / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=4000, help="env steps per learner")
    args = parser.parse_args()
    torch.set_num_threads(1)
    rows = {
        "DA3C (2 learners)": fps(DA3C("MultiInputPolicy", ENV_ID, n_workers=2, **KWARGS), args.steps),
        "A3C (2 learners, n_steps 5)": fps(
            A3C("MultiInputPolicy", ENV_ID, n_workers=2, n_steps=5, **KWARGS), args.steps
        ),
        "SB3 A2C (2 envs, n_steps 5)": fps(
            A2C("MultiInputPolicy", make_vec_env(ENV_ID, n_envs=2), n_steps=5, **KWARGS), args.steps
        ),
        "SB3 PPO (2 envs, n_steps 128)": fps(
            PPO("MultiInputPolicy", make_vec_env(ENV_ID, n_envs=2), n_steps=128, batch_size=64, n_epochs=4, **KWARGS),
            args.steps,
        ),
    }
    for name, value in rows.items():
        print(f"{name:32s} {value:8.1f} frames/s")
    print(f"DA3C / A2C: {rows['DA3C (2 learners)'] / rows['SB3 A2C (2 envs, n_steps 5)']:.2f}x  (target >= 1.5x)")
    for batch in (10, 100):
        print(f"compute ceiling, batch {batch:3d}: {ceiling(batch):8.1f} frames/s")


if __name__ == "__main__":
    main()
