"""What each term of the paper's reward adds up to per episode, for a policy acting greedily or by sampling.

Why it exists: after an imitation warm start, D-A3C with the paper's reward drifted to always-Permitted
(``studies/imitation_warm_start/README.md#training_warm_start``). r_indecision charges every change from Permitted
to Not Permitted or Caution; a learner samples its actions, so a policy that is unsure between Permitted and Not
Permitted pays it at every flip, which the greedy policy that is evaluated does not. This script measures that cost.

    .venv/bin/python -m benchmarks.reward_terms --policy models/train_warm_start.zip --episodes 100
    .venv/bin/python -m benchmarks.reward_terms --policy random --hold 1 8 --name reward_terms_hold_random

Writes ``<out>/<name>.md`` and ``.json`` (kept in ``studies/imitation_warm_start/``): per mode (greedy, sampled,
and with ``--hold MIN MAX`` sampled with each sample kept for a number of decisions drawn uniformly in [MIN, MAX],
as the learners' held exploration does), the mean of each reward term per episode and the outcome shares, on the
protocol's medium traffic of ``train`` (seeds 500...).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from hwround.outputs import stamp_markdown, stamp_record

TERMS = ("r_danger", "r_terminal", "r_indecision", "r_speed")


def measure(
    spec: str, episodes: int, deterministic: bool, level: str, seed: int, hold: tuple[int, int] = (1, 1)
) -> dict:
    import torch

    torch.set_num_threads(1)
    torch.manual_seed(seed)  # a sampling policy's draws: the same figures again
    from hwround.baselines import make_policy
    from hwround.envs.insertion import RoundaboutInsertionEnv

    env = RoundaboutInsertionEnv(config={"task": {"level": level}})
    policy = make_policy(spec, env, seed=seed)
    mode = "greedy" if deterministic else "sampled" if hold == (1, 1) else f"sampled, held {list(hold)}"
    rng = np.random.default_rng(seed)
    totals = dict.fromkeys(TERMS, 0.0)
    outcomes: list[str] = []
    for k in tqdm(range(episodes), desc=f"{mode} {spec}", unit="ep"):
        obs, info = env.reset(seed=seed + k, options={"keep_traffic": k > 0})
        done, left, action = False, 0, 0
        while not done:
            if left == 0:  # a new sample, kept for the next `left` decisions
                action = int(np.asarray(policy.predict(obs, deterministic=deterministic)[0]).reshape(-1)[0])
                left = int(rng.integers(hold[0], hold[1] + 1))
            left -= 1
            obs, _, terminated, truncated, info = env.step(action)
            for term in TERMS:
                totals[term] += info[term]
            done = terminated or truncated
        outcomes.append(info["outcome"])
    env.close()
    return {
        "mode": mode,
        **{term: totals[term] / episodes for term in TERMS},
        **{o: outcomes.count(o) / episodes for o in ("reach", "crash", "time_over")},
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--policy", required=True, help="a model .zip (or a baseline spec)")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--level", default="medium")
    parser.add_argument("--seed", type=int, default=500)
    parser.add_argument("--out", type=Path, default=Path("out/benchmarks"))
    parser.add_argument("--name", default="reward_terms")
    parser.add_argument(
        "--hold", type=int, nargs=2, metavar=("MIN", "MAX"), help="also sample with held exploration in [MIN, MAX]"
    )
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes {args.episodes} is not allowed; allowed: an integer >= 1")
    if args.hold is not None and not 1 <= args.hold[0] <= args.hold[1]:
        parser.error(f"--hold {args.hold[0]} {args.hold[1]} is not allowed; allowed: 1 <= MIN <= MAX")
    rows = [measure(args.policy, args.episodes, det, args.level, args.seed) for det in (True, False)]
    if args.hold is not None:
        rows.append(measure(args.policy, args.episodes, False, args.level, args.seed, tuple(args.hold)))
    command = "python -m benchmarks.reward_terms " + " ".join(sys.argv[1:] if argv is None else argv)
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
    (args.out / f"{args.name}.md").write_text(stamp_markdown("\n".join(lines) + "\n"))
    record = {"command": command, "policy": args.policy, "episodes": args.episodes, "level": args.level, "rows": rows}
    (args.out / f"{args.name}.json").write_text(json.dumps(stamp_record(record), indent=1) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
