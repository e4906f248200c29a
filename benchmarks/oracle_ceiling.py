"""The benchmark's ceiling, episode by episode: the oracle (perfect foresight on env snapshots) on the protocol's
own episodes, what it costs, and why it fails where it fails.

For each episode: the outcome, the oracle's rollouts and their simulated decisions, its wall time, the plan it
committed to. For each failure, the episode is played again from its first decision's snapshot with more
available time (``--long-limit``): a reach there means the available time, not the traffic, made it impossible;
a failure there too means no wait-then-go entry reaches at all.

    .venv/bin/python -m benchmarks.oracle_ceiling --scenario train --episodes 200 \\
        --out out/studies/ceiling/oracle_ceiling_train.md
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from benchmarks.report import command_line, write_report
from hwround.baselines import make_policy
from hwround.config import load_scenario_config
from hwround.evaluation.protocol import CHUNK, EpisodeWatcher, run_chunk
from hwround.outputs import made_by
from hwround.reporting import table


@dataclass
class OracleEpisodeCost:
    level: str
    episode: int
    outcome: str
    rollouts: int
    rollout_decisions: int
    wall_s: float
    plan: str | None
    available_s: float
    #: A failure replayed from its start with ``long_limit`` s available: its outcome there (None: not a failure).
    with_long_limit: str | None = None


class CostWatcher(EpisodeWatcher):
    """Times each episode, keeps its starting snapshot, and replays failures with a longer time limit."""

    def __init__(self, long_limit: float) -> None:
        self.long_limit = long_limit
        self.costs: list[OracleEpisodeCost] = []

    def episode_start(self, env, policy) -> None:
        self.start, self.t0 = env.snapshot(), time.perf_counter()

    def episode_end(self, env, policy, record) -> None:
        plan = policy.last_episode
        cost = OracleEpisodeCost(
            record.level,
            record.episode,
            record.outcome,
            plan.rollouts,
            plan.rollout_decisions,
            time.perf_counter() - self.t0,
            plan.committed_plan,
            env.time_limit,
        )
        if record.outcome != "reach":
            cost.with_long_limit = self._replay_longer()
        self.costs.append(cost)

    def _replay_longer(self) -> str:
        """The same episode from its first decision, with ``long_limit`` s available (an oracle of its own)."""
        env = self.start
        env.configure({"task": {"time_limit": self.long_limit}})
        oracle = make_policy("oracle", env)
        done = False
        while not done:
            _, _, done, _, info = env.step(oracle.act())
        return info["outcome"]


def _run(job_and_limit: tuple) -> list[OracleEpisodeCost]:
    job, long_limit = job_and_limit
    watcher = CostWatcher(long_limit)
    run_chunk(job, watcher)
    return watcher.costs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="train")
    parser.add_argument("--episodes", type=int, default=200, help="episodes per level (the protocol's first ones)")
    parser.add_argument("--levels", nargs="+")
    parser.add_argument("--seed", type=int, default=0, help="the protocol's seed (hwround evaluate --seed)")
    parser.add_argument("--long-limit", type=float, default=150.0, help="available time (s) of the failures' replay")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()

    levels = args.levels or list(load_scenario_config(args.scenario).levels)
    task = {"scenario": args.scenario}
    jobs = [
        (("oracle", task, level, li, c, min(CHUNK, args.episodes - c * CHUNK), args.seed, None), args.long_limit)
        for li, level in enumerate(levels)
        for c in range(-(-args.episodes // CHUNK))
    ]
    with mp.get_context("forkserver").Pool(args.workers) as pool:
        costs = [c for chunk in pool.imap(_run, jobs) for c in chunk]

    rows = []
    for level in levels:
        cs = [c for c in costs if c.level == level]
        outcomes = np.array([c.outcome for c in cs])
        failed = [c for c in cs if c.outcome != "reach"]
        rows.append(
            [
                level,
                len(cs),
                f"{(outcomes == 'reach').mean():.3f}",
                int((outcomes == "crash").sum()),
                int((outcomes == "time_over").sum()),
                sum(c.with_long_limit == "reach" for c in failed),
                sum(c.with_long_limit != "reach" for c in failed),
                f"{np.mean([c.wall_s for c in cs]):.2f}",
                f"{np.mean([c.rollouts for c in cs]):.1f} (max {max(c.rollouts for c in cs)})",
                f"{np.mean([c.plan == 'creep' for c in cs if c.plan]):.3f}",
                f"{cs[0].available_s:g}",
            ]
        )
    lines = [
        f"# The oracle's ceiling on {args.scenario}, episode by episode",
        "",
        made_by(command_line("oracle_ceiling.py", args)) + ".",
        "",
        "The oracle is privileged and non-causal (it plans on exact snapshots of the env): it enters at the first "
        "moment from which going (or creeping, then going) reaches, so no wait-then-go policy does better on these "
        "episodes. A failure is replayed from its first decision with "
        f"{args.long_limit:g} s available: *time-bound* if it then reaches (the available time, not the traffic, "
        "ruled it out), *impossible* if not.",
        "",
        table(
            [
                "level",
                "episodes",
                "reach",
                "crashes",
                "time-overs",
                "failures time-bound",
                "failures impossible",
                "wall s / episode",
                "rollouts / episode",
                "share committed by creeping",
                "available s",
            ],
            rows,
        ),
    ]
    write_report(lines, args.out)


if __name__ == "__main__":
    main()
