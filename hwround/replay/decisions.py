"""The human decision test (paper, section Test on Real Data, Table 4): recorded drivers' entry decisions at the
yield line against a policy's, frame by frame.

* **Sequences** (:func:`find_sequences`): the recorded vehicles that stop or nearly stop at the head of their
  entry's queue near their yield line. A vehicle's wait starts at its *stop*: the first sample at which no vehicle
  of its recording is ahead of it on its approach, its front is within ``stop_distance`` of the line, and its
  speed is at most ``stop_speed``. Its frames, one per decision period (0.2 s), run from the stop until its front
  crosses the line (``commit_distance`` past it, where the simulation counts a vehicle as entering). Drivers
  stop a few metres before the line (~5 m in INTERACTION's roundabouts), so the wait is measured from there.
* **The recorded driver's decision** at each frame: *stay* from the stop until the go instant, *enter* from then
  on; the go instant is the last frame of its lowest speed before crossing (from there it only speeds up).
* **Left out, and counted** (:class:`Census`): vehicles first seen already at or past their line (their stop, if
  any, was not recorded), vehicles that roll through (never slow enough at the head of the queue), vehicles the
  recording ends on before they cross.
* **The policy's decision** (:func:`replay_decisions`): the active sits at the recorded vehicle's pose and speed
  (:class:`~hwround.replay.replay.ReplayInsertionEnv`), sees the replayed traffic of the same recording, and
  outputs a state; Permitted is *enter*, Not Permitted and Caution are *stay* (as the paper counts Caution).
  The scores (:mod:`hwround.replay.agreement`) are ones a constant cannot win: balanced accuracy, kappa, MCC with
  intervals by the bootstrap over vehicles, the go-time error and the premature enter rate.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

# A stop at the line (speed at most STOP_SPEED, front within STOP_DISTANCE of it): one definition with the clock's.
from hwround.baselines.policies import FREE_HORIZON, STOP_DISTANCE, STOP_SPEED, UNEXPLAINED_WAIT
from hwround.outputs import atomic_write_text, made_by, strict_json
from hwround.replay import agreement
from hwround.replay.agreement import Confusion
from hwround.replay.replay import RecordedVehicle, ReplayInsertionEnv
from hwround.reporting import table
from hwround.scenarios import Roundabout
from hwround.task.actions import OutputState

#: Distance (m) of the front past the yield line at which a vehicle has crossed it (the simulation's commit).
COMMIT_DISTANCE = 0.5
#: An approach recorded from this far (m, front before the line) on is covered (the census counts them).
COVERED_DISTANCE = 20.0
#: Speeds within this (m/s) of the lowest count as the lowest (a standing car's recorded speed jitters).
SPEED_TOLERANCE = 0.05
#: Why a recorded vehicle gives no sequence (the census's columns).
FIRST_SEEN_AT_LINE = "first seen at or past its line"
ROLLS_THROUGH = "rolls through"
NOT_SEEN_CROSSING = "not seen crossing"
WAITS_FOR_UNRECORDED = "waits for no recorded vehicle"


@dataclass(frozen=True)
class DecisionSequence:
    """One recorded vehicle's wait at a yield line: the frames' times and the recorded driver's decisions."""

    vehicle: int  # index into the recorded vehicles
    track_id: int
    entry: int
    times: tuple[float, ...]
    human_enters: tuple[bool, ...]
    recording: str = ""  # the track file: with track_id, the vehicle's name

    @property
    def key(self) -> tuple[str, int]:
        return self.recording, self.track_id


def find_sequences(
    roundabout: Roundabout,
    recorded: Sequence[RecordedVehicle],
    frame_dt: float = 0.2,
    stop_speed: float = STOP_SPEED,
    stop_distance: float = STOP_DISTANCE,
    commit_distance: float = COMMIT_DISTANCE,
) -> tuple[list[DecisionSequence], dict[int, str]]:
    """The decision sequences of ``recorded`` (see the module's docstring), and why each other vehicle that
    approaches a line gives none (index into ``recorded`` -> one of the reasons above). Vehicles whose front is
    past their line all the time they are recorded, circulating or leaving, give neither."""
    sequences, left_out = [], {}
    for k, rv in enumerate(recorded):
        route = roundabout.routes[rv.route]
        front = rv.s + rv.track.length / 2
        to_line = route.stop_s - front  # > 0 before the line
        if to_line[0] <= -commit_distance:
            continue  # never on its approach while recorded: not a candidate
        if to_line[0] <= stop_distance:
            left_out[k] = FIRST_SEEN_AT_LINE
            continue
        crossed = np.flatnonzero(to_line <= -commit_distance)
        if not len(crossed):
            left_out[k] = NOT_SEEN_CROSSING
            continue
        c = int(crossed[0])
        speed = rv.track.speed
        head = ~_queued_behind(roundabout, recorded, k)
        stopped = np.flatnonzero((head & (to_line <= stop_distance) & (speed <= stop_speed))[:c])
        if not len(stopped):
            left_out[k] = ROLLS_THROUGH
            continue
        a = int(stopped[0])
        t = rv.track.t
        slowest = speed[a : c + 1]
        go = t[a + np.flatnonzero(slowest <= slowest.min() + SPEED_TOLERANCE)[-1]]
        times = np.arange(t[a], t[c] + 1e-9, frame_dt)
        enters = tuple(bool(x >= go - 1e-9) for x in times)
        seq = DecisionSequence(k, rv.track.track_id, route.entry, tuple(map(float, times)), enters, rv.track.recording)
        sequences.append(seq)
    return sequences, left_out


def decision_sequences(
    roundabout: Roundabout,
    recorded: Sequence[RecordedVehicle],
    frame_dt: float = 0.2,
    stop_speed: float = STOP_SPEED,
    stop_distance: float = STOP_DISTANCE,
    commit_distance: float = COMMIT_DISTANCE,
) -> list[DecisionSequence]:
    """The decision sequences of ``recorded`` (:func:`find_sequences` without the reasons)."""
    return find_sequences(roundabout, recorded, frame_dt, stop_speed, stop_distance, commit_distance)[0]


@dataclass(frozen=True)
class Census:
    """What one recording (or all, ``recording == "all"``) holds for the test, before any policy runs."""

    recording: str
    vehicles: int  # recorded vehicles (cars and trucks)
    on_routes: int  # of them, put on a route of the roundabout
    covered: int  # of those, recorded from COVERED_DISTANCE or more before their line
    sequences: int  # stopping head-of-queue vehicles
    first_seen_at_line: int
    rolls_through: int
    not_seen_crossing: int
    waits_for_unrecorded: int  # stopping head-of-queue vehicles whose wait no recorded vehicle explains
    stay_frames: int
    enter_frames: int


def census(
    roundabout: Roundabout,
    tracks_per_recording: dict[str, int],
    recorded: Sequence[RecordedVehicle],
    sequences: Sequence[DecisionSequence],
    left_out: dict[int, str],
) -> list[Census]:
    """One :class:`Census` per recording (``tracks_per_recording``: recording -> vehicles read), then the total."""
    rows = []
    for name, vehicles in tracks_per_recording.items():
        mine = [k for k, rv in enumerate(recorded) if rv.track.recording == name]
        covered = sum(
            roundabout.routes[recorded[k].route].stop_s - recorded[k].s[0] - recorded[k].track.length / 2
            >= COVERED_DISTANCE
            for k in mine
        )
        seqs = [s for s in sequences if s.recording == name]
        reasons = [left_out[k] for k in mine if k in left_out]
        enter = sum(sum(s.human_enters) for s in seqs)
        rows.append(
            Census(
                name,
                vehicles,
                len(mine),
                int(covered),
                len(seqs),
                reasons.count(FIRST_SEEN_AT_LINE),
                reasons.count(ROLLS_THROUGH),
                reasons.count(NOT_SEEN_CROSSING),
                reasons.count(WAITS_FOR_UNRECORDED),
                sum(len(s.times) for s in seqs) - enter,
                enter,
            )
        )
    total = [sum(getattr(r, f) for r in rows) for f in list(Census.__dataclass_fields__)[1:]]
    return [*rows, Census("all", *total)]


def census_markdown(rows: Sequence[Census]) -> str:
    head = ["recording", "vehicles", "on routes", f"covered >= {COVERED_DISTANCE:g} m", "stopping at the head"]
    head += [FIRST_SEEN_AT_LINE, ROLLS_THROUGH, NOT_SEEN_CROSSING, WAITS_FOR_UNRECORDED, "stay frames", "enter frames"]
    return table(
        head, [[Path(r.recording).name if r.recording != "all" else "all", *list(asdict(r).values())[1:]] for r in rows]
    )


def _queued_behind(roundabout: Roundabout, recorded: Sequence[RecordedVehicle], k: int) -> np.ndarray:
    """At each sample of vehicle ``k``: whether another vehicle of its recording and its entry is ahead of it and
    has not yet entered the ring (routes from one entry share their approach, so arc lengths compare)."""
    me = recorded[k]
    route = roundabout.routes[me.route]
    t, front = me.track.t, me.s + me.track.length / 2
    queued = np.zeros(len(t), dtype=bool)
    for j, other in enumerate(recorded):
        if j == k or other.track.recording != me.track.recording:
            continue
        if roundabout.routes[other.route].entry != route.entry:
            continue
        present = (t >= other.track.start) & (t <= other.track.end)
        s = np.interp(t, other.track.t, other.s)
        rear = s - other.track.length / 2
        queued |= present & (rear > front - 1e-6) & (rear < route.merge_s)
    return queued


@dataclass
class ReplayResult:
    """A policy's decisions on the sequences at one aggressiveness; :meth:`scores` are the test's statistics."""

    policy: str
    aggressiveness: float
    reference: str = "recorded drivers"  # whose decisions the policy's are compared with
    sequences: int = 0
    frames: int = 0
    matches: int = 0
    agent_enters_human_stays: int = 0
    agent_stays_human_enters: int = 0
    #: One row per sequence: its vehicle's name, and per frame the time, both decisions, the merge lag and the gap
    #: offered (s, :func:`merge_lag_now`).
    per_sequence: list[dict] = field(default_factory=list)

    @property
    def match(self) -> float:
        return self.matches / self.frames if self.frames else float("nan")

    def add(self, row: dict) -> None:
        """Count one sequence's row (see :func:`replay_decisions`)."""
        decided, human = row["agent_enters"], row["human_enters"]
        self.sequences += 1
        self.frames += len(decided)
        self.matches += sum(a == h for a, h in zip(decided, human))
        self.agent_enters_human_stays += sum(a and not h for a, h in zip(decided, human))
        self.agent_stays_human_enters += sum(h and not a for a, h in zip(decided, human))
        self.per_sequence.append(row)

    @classmethod
    def merged(cls, parts: Sequence[ReplayResult], policy: str) -> ReplayResult:
        """One result of several parts' sequences (a policy fitted per held-out recording, scored as one)."""
        out = cls(policy, parts[0].aggressiveness, parts[0].reference)
        for part in parts:
            for row in part.per_sequence:
                out.add(row)
        return out

    def clusters(self) -> list[Confusion]:
        """The confusion of each sequence (one vehicle's wait: the bootstrap's cluster)."""
        return [Confusion.of(r["agent_enters"], r["human_enters"]) for r in self.per_sequence]

    def scores(self) -> dict:
        """Balanced accuracy with its bootstrap interval, kappa, MCC, the per-sequence mean match, the go-time
        error and the premature enter rates (the policy's and the reference's) (:mod:`~hwround.replay.agreement`)."""
        clusters = self.clusters()
        total = sum(clusters, Confusion(0, 0, 0, 0))
        low, high = agreement.bootstrap_interval(clusters, lambda c: c.balanced_accuracy)
        rows = self.per_sequence
        go = agreement.go_time_error([(r["times"], r["agent_enters"], r["human_enters"]) for r in rows])
        lags = [x for r in rows for x in r["lags"]]
        return {
            "match": total.accuracy,
            "balanced_accuracy": total.balanced_accuracy,
            "balanced_accuracy_interval": [low, high],
            "kappa": total.kappa,
            "mcc": total.mcc,
            "sequence_mean_match": float(np.mean([r["match"] for r in rows])) if rows else float("nan"),
            "go_time_median_abs_error": go.median_abs,
            "go_time_within": go.within,
            "go_never": go.never,
            "premature": agreement.premature_rate([x for r in rows for x in r["agent_enters"]], lags),
            "reference_premature": agreement.premature_rate([x for r in rows for x in r["human_enters"]], lags),
        }


def merge_lag_now(env: ReplayInsertionEnv) -> tuple[float, float]:
    """The ego's merge lag now (s until the next circulating vehicle reaches its merge point; 0 while one is
    inside its conflict zone; inf: none coming), and the gap offered (the same for the next vehicle not yet inside
    the zone)."""
    lag, inside = env.merge_lag(env.actives[0])
    offered, _ = env.merge_lag(env.actives[0], after_inside=True)
    return (0.0 if inside else lag), offered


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

    The frame stack starts ``frames - 1`` decision periods before the stop, so the first decision sees the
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
        lags: list[float] = []
        gaps: list[float] = []
        arrivals: list[float] = []
        clearings: list[float] = []
        time = first
        while len(decisions) < len(seq.times):
            action = int(np.asarray(policy.predict(obs, deterministic=True)[0]).ravel()[0])  # baselines too
            if time >= seq.times[0] - 1e-6:
                decisions.append(action == int(OutputState.PERMITTED))
                lag, gap = merge_lag_now(env)
                lags.append(lag)
                gaps.append(gap)
                arrival, clearing = env.conflict_timing(env.actives[0])
                arrivals.append(arrival)
                clearings.append(clearing)
            obs, _, terminated, _, _ = env.step(action)
            time += period
            if terminated:
                break
        human = list(seq.human_enters[: len(decisions)])
        agree = sum(a == h for a, h in zip(decisions, human))
        result.add(
            {
                "vehicle": seq.vehicle,
                "recording": seq.recording,
                "track_id": seq.track_id,
                "entry": seq.entry,
                "frames": len(decisions),
                "match": agree / len(decisions) if decisions else float("nan"),
                "times": list(seq.times[: len(decisions)]),
                "agent_enters": decisions,
                "human_enters": human,
                "lags": lags,
                "gaps": gaps,
                "arrivals": arrivals,
                "clearings": clearings,
            }
        )
    return result


def unexplained_waits(
    env: ReplayInsertionEnv,
    sequences: Sequence[DecisionSequence],
    wait: float = UNEXPLAINED_WAIT,
    horizon: float = FREE_HORIZON,
    progress: bool = False,
) -> list[int]:
    """The indices of ``sequences`` whose driver stays ``wait`` seconds or more (in all) while no recorded vehicle
    is in the entry's conflict zone or due there within ``horizon`` seconds (:meth:`conflict_timing
    <hwround.traffic.TrafficSimulator.conflict_timing>`, at the recorded poses): waits for something the
    recording does not hold (a pedestrian, a cyclist). ``wait`` 0 keeps every sequence."""
    if wait <= 0 or not sequences:
        return []
    period = 1.0 / env.task.policy_frequency
    rows = replay_decisions(env, "wait", sequences, 0.5, progress=progress).per_sequence
    out = []
    for k, row in enumerate(rows):
        free = sum(
            not enter and clearing == 0.0 and arrival >= horizon
            for enter, arrival, clearing in zip(row["human_enters"], row["arrivals"], row["clearings"])
        )
        if free * period >= wait - 1e-9:
            out.append(k)
    return out


def _interval(low: float, high: float) -> str:
    return f"[{low:.2f}, {high:.2f}]"


def markdown(results: Sequence[ReplayResult]) -> str:
    """The test's table: one row per (reference, policy, aggressiveness)."""
    head = ["policy", "aggressiveness", "against", "sequences", "frames", "match", "balanced accuracy [95 % CI]"]
    head += ["kappa", "MCC", "sequence mean match", "go-time median error (s)", "go within 1 s", "never go"]
    head += ["premature enter", "reference's premature enter"]
    rows = []
    for r in results:
        sc = r.scores()
        rows.append(
            [
                r.policy,
                f"{r.aggressiveness:g}",
                r.reference,
                r.sequences,
                r.frames,
                f"{100 * r.match:.1f} %",
                f"{sc['balanced_accuracy']:.3f} {_interval(*sc['balanced_accuracy_interval'])}",
                f"{sc['kappa']:.3f}",
                f"{sc['mcc']:.3f}",
                f"{sc['sequence_mean_match']:.3f}",
                f"{sc['go_time_median_abs_error']:.1f}",
                f"{sc['go_time_within']:.2f}",
                sc["go_never"],
                f"{sc['premature']:.3f}",
                f"{sc['reference_premature']:.3f}",
            ]
        )
    return table(head, rows)


def write_replay(
    results: Sequence[ReplayResult], out: Path, command: str, meta: dict, counts: Sequence[Census] = ()
) -> list[Path]:
    """``out/replay.md`` (the command, the census, the table) and ``out/replay.json`` (every frame's decisions and
    lag, every result's scores, the census)."""
    out.mkdir(parents=True, exist_ok=True)
    md = out / "replay.md"
    census_text = (
        f"What the recordings hold (before any policy runs):\n\n{census_markdown(counts)}\n\n" if counts else ""
    )
    pairs = meta.get("labeller_agreement") or []
    if pairs:
        rows = [[" / ".join(r["labellers"]), r["frames"], f"{r['agreement']:.3f}", f"{r['kappa']:.3f}"] for r in pairs]
        census_text += f"Agreement between labellers:\n\n{table(['labellers', 'frames', 'agree', 'kappa'], rows)}\n\n"
    atomic_write_text(
        md,
        f"# Recorded drivers' entry decisions against the policy's\n\n{made_by(command)}.\n\n{census_text}"
        f"{markdown(results)}\n\nFrames every 0.2 s from a head-of-queue vehicle's stop within "
        f"{meta.get('stop_distance', STOP_DISTANCE):g} m of its yield line until it crosses; Caution counts as stay "
        "(hwround.replay.decisions). Balanced accuracy, kappa and MCC are over all frames, enter as the positive "
        "class; a constant policy scores 0.5, 0, 0. The interval resamples whole vehicles (1,000 bootstrap "
        f"samples). Premature enter: of the frames at which a circulating vehicle reaches the merge point within "
        f"{agreement.PREMATURE_LAG:g} s, the share said enter (hwround.replay.agreement). The paper's Table 4 pairs "
        "the profiles >=75 %, >=50 %, >0 % with the agent at aggressiveness -1, 0.5, 1 (hwround.replay.labels).\n",
    )
    js = out / "replay.json"
    records = [{**asdict(r), "match": r.match, "scores": r.scores()} for r in results]
    data = {"command": command, **meta, "census": [asdict(c) for c in counts], "results": records}
    # Every frame of every row: one line keeps it a third the size.
    atomic_write_text(js, strict_json(data, indent=None))
    return [md, js]


def reference_baselines(
    env: ReplayInsertionEnv,
    sequences: Sequence[DecisionSequence],
    aggressiveness: float,
    progress: bool = True,
) -> tuple[list[ReplayResult], dict]:
    """The test's baselines against the recorded drivers, and what was fitted for them:

    * ``permitted``, ``caution``, ``wait`` (constants) and ``random:<p>`` (enter at the frames' base rate p);
    * the clock (``clock:<s>``): enter after the median wait of the recorded drivers;
    * gap acceptance (``gap:<s>``) with its critical gap fitted by maximum likelihood
      (:func:`~hwround.replay.agreement.fit_critical_gap`) from the drivers' accepted and rejected gaps;
    * gap acceptance with clearance (``clearance:<gap>,<clearance>``): the next crossing vehicle's arrival at
      the zone and the time those inside need to leave it, both thresholds fitted on the drivers' frames
      (:func:`~hwround.replay.agreement.fit_gap_and_clearance`).

    The clock and the gap are fitted per recording on the *other* recordings and scored on it (with one
    recording, on that one: the row's name says which); their rows pool every recording's sequences."""
    run = lambda spec, seqs: replay_decisions(env, spec, seqs, aggressiveness, progress=progress)
    wait = run("wait", sequences)
    results = [run("permitted", sequences), run("caution", sequences), wait]
    frames = [e for s in sequences for e in s.human_enters]
    base_rate = float(np.mean(frames)) if frames else 0.0
    results.append(run(f"random:{base_rate:.3f}", sequences))
    frames_of = {row["vehicle"]: row for row in wait.per_sequence}  # the ego is held: any policy's lags and gaps
    recordings = sorted({s.recording for s in sequences})
    clock_parts, gap_parts, clearance_parts, fits = [], [], [], {}
    for name in recordings:
        held_out = [s for s in sequences if s.recording == name]
        fitted_on = [s for s in sequences if s.recording != name] or held_out
        wait_s = agreement.median_wait([(s.times, s.human_enters) for s in fitted_on])
        pairs = []
        for seq in fitted_on:
            row = frames_of[seq.vehicle]
            blocked = [lag == 0.0 for lag in row["lags"]]
            pairs.append(agreement.accepted_and_rejected(row["gaps"], row["human_enters"], blocked))
        gap = agreement.fit_critical_gap([p for p in pairs if p is not None])
        timing = [
            frame
            for seq in fitted_on
            for frame in zip(
                frames_of[seq.vehicle]["arrivals"],
                frames_of[seq.vehicle]["clearings"],
                frames_of[seq.vehicle]["human_enters"],
            )
        ]
        clear = agreement.fit_gap_and_clearance(timing)
        fits[name] = {
            "clock_wait": wait_s,
            "gap": asdict(gap),
            "clearance": asdict(clear),
            "fitted_on": sorted({s.recording for s in fitted_on}),
        }
        clock_parts.append(run(f"clock:{wait_s:.2f}", held_out))
        gap_parts.append(run(f"gap:{gap.mean:.2f}", held_out))
        clearance_parts.append(run(f"clearance:{clear.gap:g},{clear.clearance:g}", held_out))
    where = "the other recordings" if len(recordings) > 1 else "the same recording"
    results.append(ReplayResult.merged(clock_parts, f"clock (median wait of {where})"))
    results.append(ReplayResult.merged(gap_parts, f"gap (critical gap fitted on {where})"))
    results.append(ReplayResult.merged(clearance_parts, f"clearance (gap and clearance fitted on {where})"))
    return results, {"base_rate": base_rate, "fits": fits}
