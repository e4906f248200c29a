"""Env steps DA3C and A3C need to reach a mean return >= 475 on CartPole-v1 (the procedure of the tests).

2 learners, ``learning_rate=1e-3``, a deterministic 10-episode evaluation after every ``--chunk`` steps, up to
``--budget`` steps; for each seed, the local backend for DA3C and A3C, and the Ray backend for DA3C.

    .venv/bin/python -m benchmarks.cartpole_budget [--seeds 0 1 2 3 4 5] [--out benchmarks/results/cartpole_budget.md]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch
from stable_baselines3.common.evaluation import evaluate_policy

from benchmarks.report import write_report
from sb3_dA3C import A3C, DA3C

TARGET = 475.0


def steps_to_target(algo, seed: int, backend: str, chunk: int, budget: int) -> tuple[int | None, float, float]:
    """(steps at the first evaluation >= TARGET or None, best mean return, wall seconds)."""
    torch.manual_seed(seed)
    model = algo("MlpPolicy", "CartPole-v1", n_workers=2, seed=seed, learning_rate=1e-3, backend=backend)
    best, start = 0.0, time.perf_counter()
    while model.num_timesteps < budget:
        model.learn(chunk, reset_num_timesteps=False, log_interval=0)
        mean, _ = evaluate_policy(model, model.get_env(), n_eval_episodes=10, deterministic=True)
        best = max(best, mean)
        if mean >= TARGET:
            return model.num_timesteps, best, time.perf_counter() - start
    return None, best, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4, 5])
    parser.add_argument("--chunk", type=int, default=5_000, help="steps between evaluations")
    parser.add_argument("--budget", type=int, default=100_000, help="most steps per run")
    parser.add_argument("--out", type=Path, default=None, help="also write the table (markdown) here")
    args = parser.parse_args()
    lines = [
        f"# CartPole-v1: env steps to a mean return >= {TARGET:g} (evaluation every {args.chunk} steps)",
        "",
        f"Command: `.venv/bin/python -m benchmarks.cartpole_budget --seeds {' '.join(map(str, args.seeds))}`",
        "",
        "| algorithm | backend | seed | steps to >= 475 | best mean return | wall s |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for algo, backend in ((DA3C, "local"), (A3C, "local"), (DA3C, "ray")):
        for seed in args.seeds:
            steps, best, wall = steps_to_target(algo, seed, backend, args.chunk, args.budget)
            reached = f"{steps:,}" if steps is not None else f"not within {args.budget:,}"
            lines.append(f"| {algo.__name__} | {backend} | {seed} | {reached} | {best:.1f} | {wall:.0f} |")
            print(lines[-1], flush=True)
    write_report(lines, args.out)


if __name__ == "__main__":
    main()
