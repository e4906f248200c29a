"""What each term of the paper's reward adds up to per episode, for a policy acting greedily or by sampling.

Why it exists: after an imitation warm start, D-A3C with the paper's reward drifted to always-Permitted
(``results/training_warm_start.md``). r_indecision charges every change from Permitted to Not Permitted or
Caution; a learner samples its actions, so a policy that is unsure between Permitted and Not Permitted pays it at
every flip, which the greedy policy that is evaluated does not. This script measures that cost.

    .venv/bin/python benchmarks/reward_terms.py --policy models/train_warm_start.zip --episodes 100

Writes ``results/reward_terms.md`` (``--out``, ``--name``): per mode (greedy, sampled), the mean of each reward
term per episode and the outcome shares, on the protocol's medium traffic of ``train`` (seeds 500...).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

TERMS = ("r_danger", "r_terminal", "r_indecision", "r_speed")


def measure(spec: str, episodes: int, deterministic: bool, level: str, seed: int) -> dict:
    import torch

    torch.set_num_threads(1)
    from hwround.baselines import make_policy
    from hwround.envs.insertion import RoundaboutInsertionEnv

    env = RoundaboutInsertionEnv(config={"task": {"level": level}})
    policy = make_policy(spec, env, seed=seed)
    totals = dict.fromkeys(TERMS, 0.0)
    outcomes: list[str] = []
    for k in tqdm(range(episodes), desc=f"{'greedy' if deterministic else 'sampled'} {spec}", unit="ep"):
        obs, info = env.reset(seed=seed + k, options={"keep_traffic": k > 0})
        done = False
        while not done:
            action, _ = policy.predict(obs, deterministic=deterministic)
            obs, _, terminated, truncated, info = env.step(int(np.asarray(action).reshape(-1)[0]))
            for term in TERMS:
                totals[term] += info[term]
            done = terminated or truncated
        outcomes.append(info["outcome"])
    env.close()
    return {
        "mode": "greedy" if deterministic else "sampled",
        **{term: totals[term] / episodes for term in TERMS},
        **{o: outcomes.count(o) / episodes for o in ("reach", "crash", "time_over")},
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--policy", required=True, help="a model .zip (or a baseline spec)")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--level", default="medium")
    parser.add_argument("--seed", type=int, default=500)
    parser.add_argument("--out", type=Path, default=Path("results"))
    parser.add_argument("--name", default="reward_terms")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes {args.episodes} is not allowed; allowed: an integer >= 1")
    rows = [measure(args.policy, args.episodes, det, args.level, args.seed) for det in (True, False)]
    command = "python benchmarks/reward_terms.py " + " ".join(sys.argv[1:] if argv is None else argv)
    lines = [
        "# The paper's reward, term by term, per episode",
        "",
        f"`{command}`: {args.episodes} episodes of `train` at {args.level} traffic (seeds {args.seed}...), the same "
        "episodes for both modes; the mean sum of each term per episode, and the outcome shares.",
        "",
        "| mode | r_danger | r_terminal | r_indecision | r_speed | reach | crash | time-over |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['mode']} | {r['r_danger']:.3f} | {r['r_terminal']:.3f} | {r['r_indecision']:.3f} | "
            f"{r['r_speed']:.3f} | {r['reach']:.2f} | {r['crash']:.2f} | {r['time_over']:.2f} |"
        )
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / f"{args.name}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
