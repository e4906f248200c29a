"""What a training run watches while it learns: the protocol's evaluation, the output states it uses, and how
much its policy moves on a fixed set of observations (a collapse shows in both before the success rate drops).
"""

from __future__ import annotations

import csv
import math
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback

from hwround.evaluation import evaluate
from hwround.outputs import atomic_copy
from hwround.task.actions import OutputState

STATE_NAMES = {int(s): s.name.lower() for s in OutputState}


class OutputStateShares(BaseCallback):
    """Logs, every ``every`` frames, the share of each output state the learners chose since the last log
    (``rollout/share_permitted``, ``share_not_permitted``, ``share_caution``)."""

    def __init__(self, every: int) -> None:
        super().__init__()
        self.every = every
        self.counts: Counter = Counter()
        self.next = every

    def _on_step(self) -> bool:
        for info in self.locals.get("infos", []):
            state = info.get("output_state")
            if state is not None:
                self.counts[int(state)] += 1
        if self.num_timesteps >= self.next:
            total = max(sum(self.counts.values()), 1)
            for state, name in STATE_NAMES.items():
                self.logger.record(f"rollout/share_{name}", self.counts[state] / total)
            self.counts.clear()
            self.next += self.every
        return True


def policy_probabilities(policy, observations: dict[str, np.ndarray]) -> np.ndarray:
    """The policy's output-state probabilities (n, 3) on a batch of raw observations (SB3 scales the images)."""
    with torch.no_grad():
        obs = {k: torch.as_tensor(v) for k, v in observations.items()}
        # A copy: a view would share the tensor's memory, which the learners' start was seen to overwrite.
        return policy.get_distribution(obs).distribution.probs.numpy().copy()


class ProtocolEvaluation(BaseCallback):
    """Every ``every`` frames: the evaluation protocol's own episodes (deterministic policy, held-out seed) on
    ``levels``, a row in ``evals.csv``, the best model kept as ``best.zip``; and the policy's drift on the
    probe observations (mean KL to the previous evaluation's probabilities, share of each greedy state).

    :param run_dir: the run's folder.
    :param scenario, task: what is evaluated (the training task's scenario and overrides).
    :param every, episodes, levels, seed: when, how many episodes per level, which levels, the protocol seed.
    :param probes: a fixed batch of observations (dict of arrays) to measure the policy's drift on.
    :param clock: the run's wall clock in seconds (earlier sessions and the warm start included); None: seconds
        since training started.
    :param measure: what an evaluation measures, from the saved model's path: ``reach``, ``crash`` and
        ``time_over`` shares; None: the protocol on ``scenario`` (the active's task).
    """

    FIELDS: ClassVar[list[str]] = [
        "frames",
        "wall_s",
        "reach",
        "crash",
        "time_over",
        "probe_kl",
        "probe_greedy_permitted",
        "probe_greedy_not_permitted",
        "probe_greedy_caution",
    ]

    def __init__(
        self,
        run_dir: Path,
        scenario: str,
        task: dict[str, Any],
        every: int,
        episodes: int,
        levels: list[str],
        seed: int,
        probes: dict[str, np.ndarray] | None,
        clock: Callable[[], float] | None = None,
        best_reach: float = -math.inf,
        next_at: int | None = None,
        evaluate_first: bool = False,
        measure: Callable[[str], dict[str, float]] | None = None,
    ) -> None:
        super().__init__()
        self.evaluate_first = evaluate_first
        self.measure = measure or self._protocol
        self.run_dir, self.scenario, self.task = run_dir, scenario, task
        self.every, self.episodes, self.levels, self.seed = every, episodes, levels, seed
        self.probes = probes
        self.clock = clock
        self.best_reach = best_reach
        self.next_at = next_at
        self.last_probs: np.ndarray | None = None
        self.path = run_dir / "evals.csv"

    def _init_callback(self) -> None:
        # Before the learners start (learn() starts them between init_callback and on_training_start): the
        # first evaluation must see the network the run starts from, not one a fast learner already updated.
        self.t0 = time.time()
        if self.next_at is None:
            self.next_at = self.num_timesteps + self.every
        if self.evaluate_first:  # the network the run starts from (an imitation's warm start)
            self.evaluate_first = False
            self.evaluate_now()

    def wall(self) -> float:
        return self.clock() if self.clock is not None else time.time() - self.t0

    def _on_step(self) -> bool:
        assert self.next_at is not None, "set by _init_callback"
        if self.num_timesteps >= self.next_at:
            self.evaluate_now()
            self.next_at += self.every
        return True

    def evaluate_now(self) -> dict[str, float]:
        """Evaluate the current policy, log and record it, keep it if it is the best so far."""
        snapshot = self.run_dir / "evaluated.zip"
        self.model.save(snapshot)
        shares = self.measure(str(snapshot))
        row = {
            "frames": self.num_timesteps,
            "wall_s": round(self.wall(), 1),
            "reach": shares["reach"],
            "crash": shares["crash"],
            "time_over": shares["time_over"],
        }
        row.update(self._probe())
        self._write(row)
        for key in ("reach", "crash", "time_over", "probe_kl"):
            self.logger.record(f"eval/{key}", row[key])
        for name in ("permitted", "not_permitted", "caution"):
            self.logger.record(f"eval/probe_greedy_{name}", row[f"probe_greedy_{name}"])
        if row["reach"] > self.best_reach:
            self.best_reach = row["reach"]
            atomic_copy(snapshot, self.run_dir / "best.zip")  # the best so far is kept whole through a kill
        snapshot.unlink()
        return row

    def _protocol(self, model_path: str) -> dict[str, float]:
        """The protocol's mean over ``levels`` (deterministic policy, the held-out seed)."""
        summaries, _ = evaluate(
            [model_path],
            self.scenario,
            self.episodes,
            levels=self.levels,
            workers=1,
            seed=self.seed,
            progress=False,
            task=self.task,
        )
        mean = next(s for s in summaries if s.level == "mean")
        return {"reach": mean.reaches, "crash": mean.crashes, "time_over": mean.time_overs}

    def _probe(self) -> dict[str, float]:
        if self.probes is None:
            return {"probe_kl": float("nan"), **{f"probe_greedy_{n}": float("nan") for n in STATE_NAMES.values()}}
        probs = policy_probabilities(self.model.policy, self.probes)
        kl = float("nan")
        if self.last_probs is not None:
            kl = float(np.mean(np.sum(probs * (np.log(probs + 1e-12) - np.log(self.last_probs + 1e-12)), axis=1)))
        self.last_probs = probs
        greedy = np.bincount(probs.argmax(axis=1), minlength=3) / len(probs)
        return {"probe_kl": kl, **{f"probe_greedy_{STATE_NAMES[k]}": float(greedy[k]) for k in range(3)}}

    def _write(self, row: dict[str, float]) -> None:
        new = not self.path.exists()
        with self.path.open("a", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=self.FIELDS)
            if new:
                writer.writeheader()
            writer.writerow(row)


class EpisodeLog(BaseCallback):
    """One row per finished training episode in ``episodes.csv``: the frame and wall time it ended at, its
    outcome, and how many decisions chose each output state (the raw data of a learning curve against episodes
    or wall clock, for every algorithm alike: SB3's own log keeps only a moving average of its last 100).

    A resumed run goes on from its checkpoint: rows of episodes that ended after it are dropped first, so the
    file never counts an episode twice.

    :param path: the CSV file (appended to).
    :param clock: the run's wall clock in seconds (earlier sessions included); None: seconds since the start.
    """

    FIELDS: ClassVar[list[str]] = ["episode", "frames", "wall_s", "outcome", "aggressiveness", *STATE_NAMES.values()]

    def __init__(self, path: Path, clock: Callable[[], float] | None = None) -> None:
        super().__init__()
        self.path, self.clock = Path(path), clock
        self.episodes = 0

    def _on_training_start(self) -> None:
        self.t0 = time.time()
        rows = self._kept_rows(self.num_timesteps)
        self.episodes = len(rows)
        with self.path.open("w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=self.FIELDS)
            writer.writeheader()
            writer.writerows(rows)

    def _kept_rows(self, frames: int) -> list[dict[str, str]]:
        if not self.path.exists():
            return []
        with self.path.open() as fh:
            return [row for row in csv.DictReader(fh) if int(row["frames"]) <= frames]

    def _on_step(self) -> bool:
        rows = []
        for done, info in zip(self.locals.get("dones", []), self.locals.get("infos", [])):
            if not done or info.get("outcome") is None:
                continue
            self.episodes += 1
            counts = info.get("state_counts") or (0, 0, 0)
            wall = self.clock() if self.clock is not None else time.time() - self.t0
            rows.append(
                {
                    "episode": self.episodes,
                    "frames": self.num_timesteps,
                    "wall_s": round(wall, 2),
                    "outcome": info["outcome"],
                    "aggressiveness": round(float(info.get("aggressiveness", float("nan"))), 4),
                    **{STATE_NAMES[k]: int(counts[k]) for k in range(3)},
                }
            )
        if rows:
            with self.path.open("a", newline="") as fh:
                csv.DictWriter(fh, fieldnames=self.FIELDS).writerows(rows)
        return True
