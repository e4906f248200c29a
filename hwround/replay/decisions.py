"""The human decision test (paper, section Test on Real Data, Table 4): recorded drivers' entry decisions at the
yield line against a policy's, frame by frame.

* **Sequences** (:func:`decision_sequences`): every recorded vehicle that stops or nearly stops at a yield line
  (its lowest speed between arriving at the line and crossing it is at most ``stop_speed``). Its frames, one per
  decision period (0.2 s), run from its arrival (its front within ``arrival_distance`` of the line) until it
  crosses (its front ``commit_distance`` past the line, where the simulation counts a vehicle as entering).
* **The recorded driver's decision** at each frame: *stay* before the frame at which it starts its entry, *enter*
  from then on; its entry starts at the last frame of its lowest speed before crossing (from there it only
  speeds up into the ring).
* **The policy's decision** (:func:`replay_decisions`): the active sits at the recorded vehicle's pose and speed
  (:class:`~hwround.replay.replay.ReplayInsertionEnv`), sees the replayed traffic, and outputs a state; Permitted
  is *enter*, Not Permitted and Caution are *stay* (as the paper counts Caution).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from hwround.outputs import strict_json
from hwround.replay.replay import RecordedVehicle, ReplayInsertionEnv
from hwround.reporting import table
from hwround.scenarios import Roundabout
from hwround.task.actions import OutputState

#: Lowest speed (m/s) at the line that counts as stopping or nearly stopping (a rolling stop is under ~2 m/s).
STOP_SPEED = 1.5
#: Distance (m) of the front from the yield line at which a vehicle has arrived there.
ARRIVAL_DISTANCE = 3.0
#: Speeds within this (m/s) of the lowest count as the lowest (a standing car's recorded speed jitters).
SPEED_TOLERANCE = 0.05


@dataclass(frozen=True)
class DecisionSequence:
    """One recorded vehicle's wait at a yield line: the frames' times and the recorded driver's decisions."""

    vehicle: int  # index into the recorded vehicles
    track_id: int
    entry: int
    times: tuple[float, ...]
    human_enters: tuple[bool, ...]


def decision_sequences(
    roundabout: Roundabout,
    recorded: Sequence[RecordedVehicle],
    frame_dt: float = 0.2,
    stop_speed: float = STOP_SPEED,
    arrival_distance: float = ARRIVAL_DISTANCE,
    commit_distance: float = 0.5,
) -> list[DecisionSequence]:
    """The decision sequences of ``recorded`` (see the module's docstring). A vehicle arrives at the line when
    its front is within ``arrival_distance`` of it with no recorded vehicle of its entry between it and the line
    (a queued car waits for the one ahead, not for a gap); vehicles recorded only after their arrival or only
    until before their crossing give none."""
    out = []
    for k, rv in enumerate(recorded):
        route = roundabout.routes[rv.route]
        front = rv.s + rv.track.length / 2
        t = rv.track.t
        near = (front >= route.stop_s - arrival_distance) & (front < route.stop_s + commit_distance)
        first = near & ~_queued_behind(roundabout, recorded, k)
        arrived = np.flatnonzero(first)
        crossed = np.flatnonzero(front >= route.stop_s + commit_distance)
        if not len(arrived) or not len(crossed) or arrived[0] == 0 or crossed[0] <= arrived[0]:
            continue
        a, c = arrived[0], crossed[0]
        speed = rv.track.speed[a : c + 1]
        if speed.min() > stop_speed:
            continue
        slow = np.flatnonzero(speed <= speed.min() + SPEED_TOLERANCE)
        entry_start = t[a + slow[-1]]
        times = np.arange(t[a], t[c] + 1e-9, frame_dt)
        enters = tuple(bool(x >= entry_start - 1e-9) for x in times)
        out.append(DecisionSequence(k, rv.track.track_id, route.entry, tuple(float(x) for x in times), enters))
    return out


def _queued_behind(roundabout: Roundabout, recorded: Sequence[RecordedVehicle], k: int) -> np.ndarray:
    """At each sample of vehicle ``k``: whether another recorded vehicle of its entry is ahead of it and has not
    yet entered the ring (routes from one entry share their approach, so arc lengths compare)."""
    me = recorded[k]
    route = roundabout.routes[me.route]
    t, front = me.track.t, me.s + me.track.length / 2
    queued = np.zeros(len(t), dtype=bool)
    for j, other in enumerate(recorded):
        if j == k or roundabout.routes[other.route].entry != route.entry:
            continue
        present = (t >= other.track.start) & (t <= other.track.end)
        s = np.interp(t, other.track.t, other.s)
        rear = s - other.track.length / 2
        queued |= present & (rear > front - 1e-6) & (rear < route.merge_s)
    return queued


@dataclass
class ReplayResult:
    """A policy's decisions on the sequences at one aggressiveness."""

    policy: str
    aggressiveness: float
    reference: str = "recorded drivers"  # whose decisions the policy's are compared with
    sequences: int = 0
    frames: int = 0
    matches: int = 0
    agent_enters_human_stays: int = 0
    agent_stays_human_enters: int = 0
    per_sequence: list[dict] = field(default_factory=list)

    @property
    def match(self) -> float:
        return self.matches / self.frames if self.frames else float("nan")


def replay_decisions(
    env: ReplayInsertionEnv,
    policy_spec: str,
    sequences: Sequence[DecisionSequence],
    aggressiveness: float,
    target_speed: float | None = None,
    progress: bool = True,
    reference: str = "recorded drivers",
) -> ReplayResult:
    """Ask ``policy_spec`` for its decision at every frame of every sequence (the ego held at its recorded poses).

    The frame stack starts ``frames - 1`` decision periods before the arrival, so the first decision sees the
    traffic move; ``target_speed`` defaults to the middle of the task's range."""
    from hwround.baselines import make_policy

    task = env.task
    period = 1.0 / task.policy_frequency
    lead = task.observation.frames - 1
    result = ReplayResult(policy_spec, aggressiveness, reference)
    policy = make_policy(policy_spec, env, seed=0)  # a baseline reads env's current active, whichever it is
    for seq in tqdm(sequences, desc=f"replay {Path(policy_spec).name} at {aggressiveness:g}", disable=not progress):
        first = max(seq.times[0] - lead * period, float(env.recorded[seq.vehicle].track.t[0]))
        obs, _ = env.start(seq.vehicle, first, aggressiveness, target_speed)
        decisions: list[bool] = []
        time = first
        while len(decisions) < len(seq.times):
            action = int(np.asarray(policy.predict(obs, deterministic=True)[0]).ravel()[0])  # baselines too
            if time >= seq.times[0] - 1e-6:
                decisions.append(action == int(OutputState.PERMITTED))
            obs, _, terminated, _, _ = env.step(action)
            time += period
            if terminated:
                break
        human = seq.human_enters[: len(decisions)]
        agree = sum(a == h for a, h in zip(decisions, human))
        result.sequences += 1
        result.frames += len(decisions)
        result.matches += agree
        result.agent_enters_human_stays += sum(a and not h for a, h in zip(decisions, human))
        result.agent_stays_human_enters += sum(h and not a for a, h in zip(decisions, human))
        result.per_sequence.append(
            {
                "track_id": seq.track_id,
                "entry": seq.entry,
                "frames": len(decisions),
                "match": agree / len(decisions) if decisions else float("nan"),
                "agent_enters": decisions,
                "human_enters": list(human),
            }
        )
    return result


def markdown(results: Sequence[ReplayResult]) -> str:
    return table(
        [
            "policy",
            "aggressiveness",
            "against",
            "sequences",
            "frames",
            "match",
            "agent enters, reference stays",
            "agent stays, reference enters",
        ],
        [
            [
                r.policy,
                f"{r.aggressiveness:g}",
                r.reference,
                r.sequences,
                r.frames,
                f"{100 * r.match:.1f} %",
                r.agent_enters_human_stays,
                r.agent_stays_human_enters,
            ]
            for r in results
        ],
    )


def write_replay(results: Sequence[ReplayResult], out: Path, command: str, meta: dict) -> list[Path]:
    """``out/replay.md`` (the command and the table) and ``out/replay.json`` (every frame's two decisions)."""
    out.mkdir(parents=True, exist_ok=True)
    md = out / "replay.md"
    md.write_text(
        f"# Recorded drivers' entry decisions against the policy's\n\nMade by `{command}`.\n\n"
        f"{markdown(results)}\n\nFrames every 0.2 s from a stopping vehicle's arrival at its yield line until it "
        "crosses; Caution counts as stay (hwround.replay.decisions). The paper's Table 4 pairs the profiles "
        ">=75 %, >=50 %, >0 % with the agent at aggressiveness -1, 0.5, 1 (hwround.replay.labels).\n"
    )
    js = out / "replay.json"
    rows = [{**asdict(r), "match": r.match} for r in results]
    js.write_text(strict_json({"command": command, **meta, "results": rows}))
    return [md, js]
