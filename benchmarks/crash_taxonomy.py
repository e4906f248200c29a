"""Why a policy crashes and times out, episode by episode, on the protocol's own episodes.

    .venv/bin/python -m benchmarks.crash_taxonomy --policy models/train_da3c_scratch.zip --scenario train \\
        --episodes 3000 --out out/studies/ceiling/crash_taxonomy_train.md

A watcher follows the active at every simulation step of every episode (the episodes, seeds and outcomes are the
protocol's: ``hwround evaluate`` with the same policy, scenario, episodes and seed gives the same outcomes) and
keeps, for each crash, the step before the collision and who the active collided with; for each time-over, where
the active was. Each failure gets one class (:func:`crash_class`, :func:`time_over_class`), first match wins:

Crashes
  * ``rear-ended its leader before the line`` / ``past the line``: the partner was the vehicle ahead of the active
    on its own lane (a queue before the line; past it, the vehicle it merged behind or follows in the ring);
  * ``hit while stopped past the line``: the active stood (< 0.5 m/s) with its front past its yield line;
  * ``stuck, then forced``: it crossed its line after more than half of the available time;
  * ``a passive's fault``: the partner was a circulating vehicle that was >= ``--fault-lag`` s from the merge point
    when the active crossed its line (a gap any critical-gap rule accepts), so it closed on an active already in;
  * ``entered ahead of a closing circulating vehicle``: the partner crossed the active's entry zone and was closer
    than that;
  * ``other``.

Time-overs
  * ``never reached its line, behind a queue``: a vehicle was ahead of it on its approach at the end;
  * ``waited at the line``: it stood before its line at the end (within 10 m) with nothing ahead;
  * ``entered, standing at the end`` / ``moving at the end``: it crossed its line but did not reach its route's
    end in time, and stood (< 0.5 m/s) or moved at the last step.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from benchmarks.report import command_line, write_report
from hwround.config import load_scenario_config
from hwround.evaluation.protocol import CHUNK, EpisodeWatcher, run_chunk
from hwround.outputs import made_by
from hwround.reporting import table

CRASH_CLASSES = (
    "rear-ended its leader before the line",
    "rear-ended its leader past the line",
    "hit while stopped past the line",
    "stuck, then forced",
    "a passive's fault",
    "entered ahead of a closing circulating vehicle",
    "other",
)
TIME_OVER_CLASSES = (
    "never reached its line, behind a queue",
    "waited at the line",
    "entered, standing at the end",
    "entered, moving at the end",
    "other",
)
#: A circulating vehicle this far (s) from the merge point when the active crossed its line: its fault, not the
#: active's (HCM's critical headway at high aggressiveness is about 3 s).
FAULT_LAG = 3.0
#: Standing (m/s).
STOPPED = 0.5


@dataclass
class StepState:
    """The active and the vehicle ahead of it at one simulation step."""

    time: float
    speed: float
    to_line: float  # m from the front to the yield line (negative past it)
    leader_id: int  # -1: none


@dataclass
class Failure:
    level: str
    episode: int
    outcome: str
    kind: str
    crossed_at: float | None  # s after the start at which the front crossed the line
    lag_at_crossing: float | None  # s until the next circulating vehicle reached the merge point, then


def crash_class(
    before: StepState, partner: int, crossed_at: float | None, lag: float | None, partner_crosses: bool, limit: float
) -> str:
    """The class of a crash (see the module's docstring) from the step before it and what was kept of it."""
    if partner >= 0 and partner == before.leader_id:
        return CRASH_CLASSES[0] if before.to_line > 0 else CRASH_CLASSES[1]
    if before.speed < STOPPED and before.to_line < 0:
        return CRASH_CLASSES[2]
    if crossed_at is not None and crossed_at > 0.5 * limit:
        return CRASH_CLASSES[3]
    if partner_crosses and lag is not None and lag >= FAULT_LAG:
        return CRASH_CLASSES[4]
    if partner_crosses:
        return CRASH_CLASSES[5]
    return CRASH_CLASSES[6]


def time_over_class(last: StepState, queued: bool) -> str:
    """The class of a time-over from the active's last step."""
    if last.to_line > 0 and queued:
        return TIME_OVER_CLASSES[0]
    if 0 < last.to_line <= 10.0 and last.speed < STOPPED:
        return TIME_OVER_CLASSES[1]
    if last.to_line <= 0:
        return TIME_OVER_CLASSES[2] if last.speed < STOPPED else TIME_OVER_CLASSES[3]
    return TIME_OVER_CLASSES[4]


class FailureWatcher(EpisodeWatcher):
    """Follows the active at every simulation step (a step hook) and classes each failed episode."""

    def __init__(self) -> None:
        self.failures: list[Failure] = []
        self.outcomes: Counter = Counter()

    def episode_start(self, env, policy) -> None:
        self.active = env.actives[0]
        self.current: StepState | None = None
        self.crossed_at: float | None = None
        self.lag: float | None = None
        self.crash: str | None = None
        self.collisions_seen = len(env.sim.log.collisions)
        if self._hook not in env.step_hooks:
            env.step_hooks.append(self._hook)

    def _hook(self, env) -> None:
        sim, active = env.sim, self.active
        if not sim.has_vehicle(active.vehicle_id):
            return
        if self.crash is None and len(sim.log.collisions) > self.collisions_seen:
            self._class_crash(env)
        self.collisions_seen = len(sim.log.collisions)
        leader, _ = env.active_leader(active)
        state = StepState(
            sim.time - active.start_time,
            sim.speed_of(active.vehicle_id),
            env.distance_to_stop_line(active),
            int(sim.live().id[leader]) if leader >= 0 else -1,
        )
        if self.crossed_at is None and state.to_line <= 0:
            lag, inside = env.merge_lag(active)
            self.crossed_at, self.lag = state.time, 0.0 if inside else lag
        self.current = state

    def _class_crash(self, env) -> None:
        """At the step of the active's first collision: its partner, as it was then, against the step before."""
        me, sim = self.active.vehicle_id, env.sim
        hits = [c for c in sim.log.collisions[self.collisions_seen :] if me in (c[1], c[2])]
        if not hits or self.current is None:
            return
        partner = hits[0][2] if hits[0][1] == me else hits[0][1]
        crosses = False
        if sim.has_vehicle(partner):
            t, route = sim.table, int(sim.live().route[sim.row_of(partner)])
            entry = self.active.entry
            crosses = bool(np.isfinite(t.span_start[route, entry]) and not t.span_entering[route, entry])
        self.crash = crash_class(self.current, partner, self.crossed_at, self.lag, crosses, env.time_limit)

    def episode_end(self, env, policy, record) -> None:
        self.outcomes[record.level, record.outcome] += 1
        if record.outcome == "reach":
            return
        if record.outcome == "crash":
            kind = self.crash or CRASH_CLASSES[-1]
        else:
            last = self.current
            queued = last is not None and last.leader_id >= 0 and last.to_line > 0
            kind = time_over_class(last, queued) if last is not None else TIME_OVER_CLASSES[-1]
        self.failures.append(Failure(record.level, record.episode, record.outcome, kind, self.crossed_at, self.lag))


def _run(job: tuple) -> tuple[list[Failure], Counter]:
    watcher = FailureWatcher()
    run_chunk(job, watcher)
    return watcher.failures, watcher.outcomes


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", default="models/train_da3c_scratch.zip")
    parser.add_argument("--scenario", default="train")
    parser.add_argument("--episodes", type=int, default=3000, help="episodes per level (the protocol's first ones)")
    parser.add_argument("--levels", nargs="+")
    parser.add_argument("--seed", type=int, default=0, help="the protocol's seed (hwround evaluate --seed)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args(argv)

    levels = args.levels or list(load_scenario_config(args.scenario).levels)
    task = {"scenario": args.scenario}
    jobs = [
        (args.policy, task, level, li, c, min(CHUNK, args.episodes - c * CHUNK), args.seed, None)
        for li, level in enumerate(levels)
        for c in range(-(-args.episodes // CHUNK))
    ]
    failures, outcomes = [], Counter()
    with mp.get_context("forkserver").Pool(args.workers) as pool:
        for found, counted in pool.imap(_run, jobs):
            failures += found
            outcomes += counted
    title = f"# Crash and time-over taxonomy: {args.policy} on {args.scenario}"
    write_report(
        [title, "", f"{made_by(command_line('crash_taxonomy.py', args))}.", "", markdown(failures, outcomes, levels)],
        args.out,
    )


def markdown(failures: list[Failure], outcomes: Counter, levels: list[str]) -> str:
    """Per level and in all: episodes, crashes and time-overs, and each class's count."""
    out = []
    for outcome, title, classes in (
        ("crash", "Crashes", CRASH_CLASSES),
        ("time_over", "Time-overs", TIME_OVER_CLASSES),
    ):
        rows = []
        for level in [*levels, "all"]:
            mine = [f for f in failures if f.outcome == outcome and level in (f.level, "all")]
            episodes = sum(n for (lv, _), n in outcomes.items() if level in (lv, "all"))
            counts = Counter(f.kind for f in mine)
            rows.append([level, episodes, len(mine), *(counts.get(k, 0) for k in classes)])
        out.append(f"{title} by class:\n\n" + table(["level", "episodes", outcome, *classes], rows))
        timing = []
        for kind in classes:
            mine = [f for f in failures if f.outcome == outcome and f.kind == kind]
            crossed = [f.crossed_at for f in mine if f.crossed_at is not None]
            lags = [f.lag_at_crossing for f in mine if f.lag_at_crossing is not None and np.isfinite(f.lag_at_crossing)]
            if mine:
                timing.append([kind, len(mine), len(crossed), _median(crossed), _median(lags)])
        head = ["class", outcome, "crossed its line", "median s from start to line", "median lag at the line (s)"]
        out.append(f"{title}: when the active crossed its line, and the merge lag then:\n\n" + table(head, timing))
    return "\n\n".join(out) + "\n"


def _median(values: list[float]) -> str:
    return f"{np.median(values):.1f}" if values else "—"


if __name__ == "__main__":
    main()
