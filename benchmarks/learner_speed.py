"""Env frames per second of the learners on the hwround train env, with one network for all, in one run.

On the insertion env (train, high), every learner trains the paper's network
(:class:`hwround.task.network.InsertionExtractor` through ``"MultiInputPolicy"``):
  - DA3C, ``n_workers=2``;  A3C, ``n_workers=2, n_steps=5``;
  - SB3 A2C with 2 envs (``n_steps=5``);  SB3 PPO with 2 envs (``n_steps=128``, batch 64, 4 epochs);
  - the compute ceiling of each: the network's forward + backward (+ optimizer step) alone, at the batch sizes
    that algorithm uses, on the same 2 cores (two 1-thread processes for the asynchronous learners, one
    2-thread process for SB3's, as each runs; for the asynchronous learners, images in channels-last memory and
    their own gradient pass, ``sb3_dA3C.common.learner.evaluate_discrete``, whose features extractor runs in
    chunks of ``FEATURE_CHUNK`` observations, as they run them). For D-A3C the update batch is the mean episode
    length of its run.

Frames per second are counted from each run's first env step to its end, so process and env start-up is
left out for every algorithm alike. Targets: DA3C >= 1.5x SB3 A2C's frames per second, and
>= 70% of its compute ceiling.

    .venv/bin/python -m benchmarks.learner_speed [--steps 6000] [--learners da3c a2c ...]
        [--out benchmarks/results/learner_speed.md]
"""

from __future__ import annotations

import argparse
import functools
import multiprocessing as mp
import platform
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import A2C, PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env

from benchmarks.report import write_report
from hwround.envs import ENV_IDS, MultiActiveVecEnv
from hwround.task.network import InsertionExtractor
from sb3_dA3C import A3C, DA3C
from sb3_dA3C.common.learner import evaluate_discrete

ENV_ID = ENV_IDS["train"]
POLICY_KWARGS = {"features_extractor_class": InsertionExtractor}
COMMON = {"policy_kwargs": POLICY_KWARGS, "seed": 0, "device": "cpu"}
#: Actives of one roundabout that each D-A3C learner drives in the ``da3c_actives`` row.
ACTIVES = 3


class Clock(BaseCallback):
    """Times a run from its first env step to its end, and keeps the episode lengths it saw."""

    def __init__(self) -> None:
        super().__init__()
        self.first: float | None = None
        self.first_steps = 0
        self.lengths: list[int] = []

    def _on_step(self) -> bool:
        if self.first is None:
            self.first, self.first_steps = time.perf_counter(), self.model.num_timesteps
        for info in self.locals.get("infos", []):
            if "episode" in info:
                self.lengths.append(int(info["episode"]["l"]))
        return True

    def fps(self) -> float:
        return (self.model.num_timesteps - self.first_steps) / (time.perf_counter() - self.first)


def measure(model, steps: int) -> tuple[float, list[int]]:
    clock = Clock()
    # No logging: SB3's log_interval counts iterations, ours updates; a huge interval silences both.
    model.learn(steps, callback=clock, log_interval=10**9)
    return clock.fps(), clock.lengths


def _policy():
    env = make_vec_env(ENV_ID, n_envs=1)
    model = A2C("MultiInputPolicy", env, **COMMON)
    obs = env.reset()
    return model.policy, {k: v[0] for k, v in obs.items()}


def _batch(obs: dict, n: int) -> dict:
    return {k: np.repeat(v[None], n, axis=0) for k, v in obs.items()}


def _compute(plan: list[tuple[str, int, int]], seconds: float, as_learners: bool = False) -> float:
    """Frames per second of a plan of (kind, batch, frames it serves): 'act' = forward, 'train' = fwd + bwd + Adam.
    ``as_learners``: as sb3_dA3C's learners run it (images and convolutions in channels-last memory, their
    gradient pass); else as SB3's algorithms do (``evaluate_actions``)."""
    policy, obs = _policy()
    policy.set_training_mode(False)
    tensors = {batch: policy.obs_to_tensor(_batch(obs, batch))[0] for _, batch, _ in plan}
    if as_learners:
        policy.to(memory_format=torch.channels_last)
        for batch in tensors.values():
            batch["image"] = batch["image"].contiguous(memory_format=torch.channels_last)
    optimizer = torch.optim.Adam(policy.parameters(), lr=1e-4)
    frames, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for kind, batch, served in plan:
            if kind == "act":
                with torch.no_grad():
                    policy.get_distribution(tensors[batch]).get_actions()
            else:
                actions = torch.zeros(batch, dtype=torch.long)
                if as_learners:
                    values, log_prob, entropy, _, _ = evaluate_discrete(policy, tensors[batch], actions)
                else:
                    values, log_prob, entropy = policy.evaluate_actions(tensors[batch], actions)
                loss = -log_prob.mean() + 0.5 * values.pow(2).mean() - 0.01 * entropy.mean()
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
            frames += served
    return frames / (time.perf_counter() - start)


def _compute_in_process(args) -> float:
    plan, seconds, threads, as_learners = args
    torch.set_num_threads(threads)
    return _compute(plan, seconds, as_learners)


def ceiling(
    plan: list[tuple[str, int, int]], processes: int, threads: int, seconds: float, as_learners: bool = False
) -> float:
    """The plan's frames per second on ``processes`` concurrent processes of ``threads`` threads each, summed
    (``as_learners``: as sb3_dA3C's learners run it)."""
    with mp.get_context("forkserver").Pool(processes) as pool:
        jobs = [(plan, seconds, threads, as_learners)] * processes
        return float(sum(pool.map(_compute_in_process, jobs)))


def _da3c_run(env, steps: int, seconds: float) -> tuple[float, float, int]:
    """D-A3C's frames/s on ``env`` (an env id or a factory) and its compute ceiling; also its mean episode, which
    is the ceiling's update batch."""
    torch.set_num_threads(1)  # the main process of the asynchronous algorithms only relays reports
    fps, lengths = measure(DA3C("MultiInputPolicy", env, n_workers=2, **COMMON), steps)
    episode = max(1, int(round(np.mean(lengths)))) if lengths else 200
    plan = [("act", 1, 1)] * episode + [("train", episode, 0)]
    return fps, ceiling(plan, 2, 1, seconds, True), episode


def _da3c(steps: int, seconds: float, cores: int) -> tuple[str, float, float, int]:
    return "DA3C (2 learners)", *_da3c_run(ENV_ID, steps, seconds)


def _one_roundabout(actives: int) -> MultiActiveVecEnv:
    # ENV_ID's env (its scenario and defaults), with ``actives`` actives in it.
    return MultiActiveVecEnv(gym.make(ENV_ID, config={"task": {"actives": actives}}).unwrapped)


def _da3c_actives(steps: int, seconds: float, cores: int) -> tuple[str, float, float, None]:
    fps, ceil, _ = _da3c_run(functools.partial(_one_roundabout, ACTIVES), steps, seconds)
    return f"DA3C (2 learners x {ACTIVES} actives of one roundabout)", fps, ceil, None


def _a3c(steps: int, seconds: float, cores: int) -> tuple[str, float, float, None]:
    torch.set_num_threads(1)
    fps, _ = measure(A3C("MultiInputPolicy", ENV_ID, n_workers=2, n_steps=5, **COMMON), steps)
    plan = [("act", 1, 1)] * 5 + [("train", 5, 0)]
    return "A3C (2 learners, n_steps 5)", fps, ceiling(plan, 2, 1, seconds, True), None


def _a2c_run(env, steps: int, seconds: float, cores: int) -> tuple[float, float]:
    """SB3 A2C's frames/s on ``env`` (a VecEnv of 2 slots) and its compute ceiling."""
    torch.set_num_threads(cores)  # SB3's algorithms run in one process: give it every core
    fps, _ = measure(A2C("MultiInputPolicy", env, n_steps=5, **COMMON), steps)
    plan = [("act", 2, 2)] * 5 + [("train", 10, 0)]
    return fps, ceiling(plan, 1, cores, seconds)


def _a2c(steps: int, seconds: float, cores: int) -> tuple[str, float, float, None]:
    return "SB3 A2C (2 envs, n_steps 5)", *_a2c_run(make_vec_env(ENV_ID, n_envs=2), steps, seconds, cores), None


def _a2c_actives(steps: int, seconds: float, cores: int) -> tuple[str, float, float, None]:
    fps, ceil = _a2c_run(_one_roundabout(2), steps, seconds, cores)
    return "SB3 A2C (2 actives of one roundabout, n_steps 5)", fps, ceil, None


def _ppo(steps: int, seconds: float, cores: int) -> tuple[str, float, float, None]:
    torch.set_num_threads(cores)
    env = make_vec_env(ENV_ID, n_envs=2)
    fps, _ = measure(PPO("MultiInputPolicy", env, n_steps=128, batch_size=64, n_epochs=4, **COMMON), steps)
    plan = [("act", 2, 2)] * 128 + [("train", 64, 0)] * 16
    return "SB3 PPO (2 envs, n_steps 128, 4 epochs)", fps, ceiling(plan, 1, cores, seconds), None


#: Each learner's row of the table: (name, frames/s, compute ceiling, D-A3C's mean episode or None).
LEARNERS = {
    "da3c": _da3c,
    "a3c": _a3c,
    "a2c": _a2c,
    "ppo": _ppo,
    "da3c_actives": _da3c_actives,
    "a2c_actives": _a2c_actives,
}
#: The rows measured when ``--learners`` is not given (the multi-active rows only on request).
DEFAULT_LEARNERS = ["da3c", "a3c", "a2c", "ppo"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=6000, help="env steps of each run (all workers together)")
    parser.add_argument("--ceiling-seconds", type=float, default=8.0, help="seconds of each ceiling measurement")
    parser.add_argument(
        "--learners",
        nargs="+",
        choices=list(LEARNERS),
        default=DEFAULT_LEARNERS,
        help="rows to measure (default: " + " ".join(DEFAULT_LEARNERS) + ")",
    )
    parser.add_argument("--out", type=Path, default=None, help="also write the table (markdown) here")
    args = parser.parse_args()
    cores = mp.cpu_count()

    measured = {key: LEARNERS[key](args.steps, args.ceiling_seconds, cores) for key in args.learners}
    episode = next((e for *_, e in measured.values() if e is not None), None)
    command = ".venv/bin/python -m benchmarks.learner_speed --steps " + str(args.steps)
    if args.learners != DEFAULT_LEARNERS:
        command += " --learners " + " ".join(args.learners)
    lines = [
        f"# Learner speed on {ENV_ID} (high traffic), {cores} cores, torch {torch.__version__}, "
        f"Python {platform.python_version()}",
        "",
        f"Command: `{command}`" + (f"; D-A3C's mean episode: {episode} decisions." if episode else "."),
        "",
        "| learner | frames/s | compute ceiling (frames/s) | share of ceiling |",
        "|---|---:|---:|---:|",
        *(f"| {name} | {fps:.1f} | {ceil:.1f} | {fps / ceil:.0%} |" for name, fps, ceil, _ in measured.values()),
    ]
    if "da3c" in measured and "a2c" in measured:
        _, da3c, da3c_ceiling, _ = measured["da3c"]
        lines += [
            "",
            f"DA3C / SB3 A2C: **{da3c / measured['a2c'][1]:.2f}x** (target >= 1.5x); DA3C / its ceiling: "
            f"**{da3c / da3c_ceiling:.0%}** (target >= 70%).",
        ]
    for a2c_key in ("a2c", "a2c_actives"):
        if "da3c_actives" in measured and a2c_key in measured:
            (multi, multi_fps, *_), (a2c_name, a2c_fps, *_) = measured["da3c_actives"], measured[a2c_key]
            lines += ["", f"{multi} / {a2c_name}: **{multi_fps / a2c_fps:.2f}x**."]
    write_report(lines, args.out)


if __name__ == "__main__":
    main()
