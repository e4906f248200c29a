"""The paper's evaluation protocol (Experiments): reaches, crashes and time-overs per traffic level.

Episodes run in fixed-size *chunks* of continuous traffic: a chunk starts from an empty roundabout warmed up
with its own seed, and each next episode inserts a new active into the running traffic (its own seed draws
the active's entry, exit, start, target speed and aggressiveness). Chunks, not workers, are the unit of
randomness, so the same seeds give the same table whatever the number of worker processes.
"""

from __future__ import annotations

import csv
import hashlib
import json
import multiprocessing as mp
import os
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from hwround.config.shipped import find_model, resolve_model
from hwround.config.validation import config_differences
from hwround.outputs import atomic_file, atomic_write_text, json_safe, provenance, provenance_line, strict_json
from hwround.reporting import table

#: Episodes per chunk of continuous traffic (a protocol constant: changing it changes the table).
CHUNK = 50
#: Most chunks a worker runs side by side (``evaluate(batch=...)``; on these CPUs a batch of 8 observations already
#: costs ~0.4 of 8 single forward passes, and larger ones save little more).
MAX_BATCH = 64
#: Most episodes per traffic level one evaluation runs (the paper's 3,000 x 33; ~2 days on 2 cores): a typo of
#: a few zeros fails at once instead of filling memory with chunks.
MAX_EPISODES = 100_000


@dataclass(frozen=True)
class EpisodeRecord:
    policy: str
    level: str
    chunk: int
    episode: int
    outcome: str
    mean_speed: float
    mean_passives: float
    stop_line_time: float
    episode_return: float
    decisions: int
    aggressiveness: float
    permitted: int  # decisions in each output state
    not_permitted: int
    caution: int


def chunk_seed(seed: int, level_index: int, chunk: int) -> int:
    """The seed of one chunk: its episodes' seeds follow it (``chunk_seed + k``)."""
    return int(np.random.SeedSequence([seed, level_index, chunk]).generate_state(1)[0])


class EpisodeWatcher:
    """Called around each episode of :func:`run_chunk` (benchmarks watch the protocol's own episodes this way)."""

    def episode_start(self, env, policy) -> None:
        """After the episode's reset, before its first decision."""

    def episode_end(self, env, policy, record: EpisodeRecord) -> None:
        """After its last decision, with what the protocol records of it."""


def run_chunk(job: tuple, watcher: EpisodeWatcher | None = None) -> list[EpisodeRecord]:
    """Run one chunk: ``(policy_spec, task_overrides, level, level_index, chunk, n_episodes, seed, aggressiveness)``.

    ``aggressiveness`` None draws the active's aggressiveness per episode (U[0, 1]); a number fixes it.
    ``watcher`` sees every episode (the records are the same with or without it).
    """
    return run_chunks([job], watcher)[0]


class _ChunkRun:
    """One chunk's env, policy and episode in progress (a :func:`run_chunks` lane)."""

    def __init__(self, job: tuple, model=None) -> None:
        from hwround.baselines import make_policy
        from hwround.envs.insertion import RoundaboutInsertionEnv

        self.job = job
        spec, task, level, _, chunk, self.n_episodes, seed, aggressiveness = job
        self.env = RoundaboutInsertionEnv(config={"task": {**task, "level": level}})
        self.base = chunk_seed(seed, job[3], chunk)
        self.policy = model if model is not None else make_policy(spec, self.env, seed=self.base)
        self.env.set_observation_enabled(getattr(self.policy, "uses_observation", True))
        self.options = {} if aggressiveness is None else {"aggressiveness": aggressiveness}
        self.records: list[EpisodeRecord] = []
        self.k = 0
        self.obs: dict[str, np.ndarray] = {}  # the observation of the episode under way

    @property
    def finished(self) -> bool:
        return self.k == self.n_episodes

    def start_episode(self, watcher: EpisodeWatcher | None) -> None:
        self.obs, _ = self.env.reset(seed=self.base + self.k, options={"keep_traffic": self.k > 0, **self.options})
        if watcher is not None:
            watcher.episode_start(self.env, self.policy)

    def step(self, action, watcher: EpisodeWatcher | None) -> None:
        """Take ``action``; at the episode's end, record it and start the next one (or close the env)."""
        self.obs, _, terminated, truncated, info = self.env.step(int(np.asarray(action).reshape(-1)[0]))
        if not (terminated or truncated):
            return
        active = self.env.actives[0]
        stop = info["stop_line_time"]
        spec, _, level, _, chunk = self.job[:5]
        record = EpisodeRecord(
            spec,
            level,
            chunk,
            chunk * CHUNK + self.k,
            info["outcome"],
            info["mean_speed"],
            info["mean_passives"],
            float("nan") if stop is None else stop,
            active.episode_return,
            active.decisions,
            active.aggressiveness,
            *active.state_counts,
        )
        self.records.append(record)
        if watcher is not None:
            watcher.episode_end(self.env, self.policy, record)
        self.k += 1
        if self.finished:
            self.env.close()
        else:
            self.start_episode(watcher)


def run_chunks(jobs: list[tuple], watcher: EpisodeWatcher | None = None) -> list[list[EpisodeRecord]]:
    """Run the chunks ``jobs`` (of one policy, see :func:`run_chunk`) side by side, one env each; their records.

    For a saved model, every decision step asks it once for all the chunks still running (one batched forward
    pass: the CNN costs less per observation in a batch). A batch's forward pass equals the one-observation pass
    to ~1e-6, so an output state can differ only at a near-tie of two logits: the same jobs in the same groups
    give the same records. A baseline (it reads its own env) decides for each chunk in turn.
    """
    import torch

    torch.set_num_threads(1)
    if len({job[0] for job in jobs}) != 1:
        raise ValueError(f"run_chunks takes chunks of one policy; got {sorted({job[0] for job in jobs})}")
    spec = jobs[0][0]
    lanes = [_ChunkRun(jobs[0])]
    model = lanes[0].policy if spec.endswith(".zip") else None
    lanes += [_ChunkRun(job, model) for job in jobs[1:]]
    for lane in lanes:
        if not lane.finished:
            lane.start_episode(watcher)
    while running := [lane for lane in lanes if not lane.finished]:
        if model is not None and len(running) > 1:
            obs = {key: np.stack([lane.obs[key] for lane in running]) for key in running[0].obs}
            actions, _ = model.predict(obs, deterministic=True)
        else:
            actions = [lane.policy.predict(lane.obs, deterministic=True)[0] for lane in running]
        for lane, action in zip(running, actions):
            lane.step(action, watcher)
    return [lane.records for lane in lanes]


def _referenced_files(value) -> list[str]:
    """Model files (``.zip``) named anywhere in a policy list or task override."""
    if isinstance(value, dict):
        return [f for v in value.values() for f in _referenced_files(v)]
    if isinstance(value, (list, tuple)):
        return [f for v in value for f in _referenced_files(v)]
    found = find_model(value) if isinstance(value, str) and value.endswith(".zip") else None
    return [] if found is None else [str(found)]


def _parses(line: str) -> bool:
    try:
        json.loads(line)
    except json.JSONDecodeError:
        return False
    return True


def _sha256(path: str) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


class ChunkLog:
    """The finished chunks of one evaluation, appended to a JSON-lines file as they finish, so that a run
    killed part-way resumes where it stopped and gives the table an uninterrupted run gives (chunks are the
    unit of randomness).

    The first line identifies the evaluation: its arguments and the SHA-256 of every model file they name (not
    the code: resume with the code that started the run). A file that identifies another evaluation is refused,
    not overwritten.

    :param path: the JSON-lines file (made with the first finished chunk).
    :param key: what identifies the evaluation (JSON-serialisable).
    """

    def __init__(self, path: Path, key: dict) -> None:
        self.path = Path(path)
        self.key = json.loads(json.dumps(key))  # as it reads back
        self.done: dict[tuple[str, str, int], list[EpisodeRecord]] = {}
        lines = self.path.read_text().splitlines() if self.path.exists() else []
        if lines and not _parses(lines[0]):
            lines = []  # killed while writing its first line: nothing to resume
        # A header without chunks (an evaluation that failed before its first chunk) holds nothing to lose.
        self._started = len(lines) > 1
        if not self._started:
            return
        header = json.loads(lines[0]).get("evaluation")
        if header != self.key:
            differ = config_differences(header or {}, self.key)
            raise ValueError(
                f"{self.path} holds the finished chunks of another evaluation (differs in: {', '.join(differ)}); "
                "run that evaluation's command again to finish it, or delete the file to start this one afresh"
            )
        kept = lines[:1]
        for line in lines[1:]:
            try:
                entry = json.loads(line)
            except json.JSONDecodeError:  # the last line of a run killed while writing it
                self.path.write_text("\n".join(kept) + "\n")  # dropped, so that new lines follow whole ones
                break
            self.done[tuple(entry["job"])] = [_record(r) for r in entry["records"]]
            kept.append(line)

    @staticmethod
    def job_id(job: tuple) -> tuple[str, str, int]:
        """``(policy, level, chunk)`` of a :func:`run_chunk` job."""
        return (job[0], job[2], job[4])

    def append(self, job: tuple, records: list[EpisodeRecord]) -> None:
        """Record a finished chunk (flushed to disk at once)."""
        if not self._started:  # the header goes with the first chunk: a failed start leaves no file behind
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.path.write_text(json.dumps({"evaluation": self.key}) + "\n")
            self._started = True
        entry = {"job": list(self.job_id(job)), "records": [asdict(r) for r in records]}
        with self.path.open("a") as fh:
            fh.write(json.dumps(json_safe(entry), allow_nan=False) + "\n")
            fh.flush()
            os.fsync(fh.fileno())


def _record(fields: dict) -> EpisodeRecord:
    """An :class:`EpisodeRecord` read back from strict JSON (where the NaN of a never-crossed line is null)."""
    stop = fields["stop_line_time"]
    return EpisodeRecord(**{**fields, "stop_line_time": float("nan") if stop is None else stop})


def _run_identified(group: tuple[tuple, ...]) -> list[tuple[tuple, list[EpisodeRecord]]]:
    if len(group) == 1:
        return [(group[0], run_chunk(group[0]))]
    return list(zip(group, run_chunks(list(group))))


def _groups(jobs, batch: int):
    """Consecutive jobs of one policy in groups of at most ``batch`` (the chunks a worker runs side by side).
    A group is one worker's job: an evaluation of fewer than ``batch x workers`` chunks leaves workers idle."""
    group: list[tuple] = []
    for job in jobs:
        if group and (len(group) == batch or group[0][0] != job[0]):
            yield tuple(group)
            group = []
        group.append(job)
    if group:
        yield tuple(group)


@dataclass(frozen=True)
class LevelSummary:
    policy: str
    level: str
    episodes: int
    reaches: float
    crashes: float
    time_overs: float
    mean_speed: float
    mean_stop_line_time: float
    mean_passives: float
    share_permitted: float  # of all decisions: the agreement with always-Permitted, -Not Permitted, -Caution
    share_not_permitted: float
    share_caution: float


def _shares(records: list[EpisodeRecord]) -> tuple[float, float, float]:
    counts = np.array([[r.permitted, r.not_permitted, r.caution] for r in records], dtype=float).sum(axis=0)
    total = max(counts.sum(), 1.0)
    permitted, not_permitted, caution = (float(c / total) for c in counts)
    return permitted, not_permitted, caution


def summarize(records: list[EpisodeRecord], levels: list[str]) -> list[LevelSummary]:
    """Rates per (policy, level), then each policy's mean over levels (the paper's Table 1 figure)."""
    out = []
    for policy in dict.fromkeys(r.policy for r in records):
        rows = []
        for level in levels:
            rs = [r for r in records if r.policy == policy and r.level == level]
            if not rs:
                continue
            outcomes = np.array([r.outcome for r in rs])
            stop = np.array([r.stop_line_time for r in rs], dtype=float)
            rows.append(
                LevelSummary(
                    policy,
                    level,
                    len(rs),
                    float((outcomes == "reach").mean()),
                    float((outcomes == "crash").mean()),
                    float((outcomes == "time_over").mean()),
                    float(np.mean([r.mean_speed for r in rs])),
                    float(np.nanmean(stop)) if np.isfinite(stop).any() else float("nan"),
                    float(np.mean([r.mean_passives for r in rs])),
                    *_shares(rs),
                )
            )
        out += rows
        out.append(
            LevelSummary(
                policy,
                "mean",
                sum(r.episodes for r in rows),
                *(
                    float(np.mean([getattr(r, f) for r in rows]))
                    for f in (
                        "reaches",
                        "crashes",
                        "time_overs",
                        "mean_speed",
                        "mean_stop_line_time",
                        "mean_passives",
                        "share_permitted",
                        "share_not_permitted",
                        "share_caution",
                    )
                ),
            )
        )
    return out


def check_policies(policies: list[str], task: dict, level: str) -> None:
    """Fail on a bad policy spec, or a model file that is no model or was trained on another observation space
    than ``task``'s, naming it (before any worker starts)."""
    from hwround.baselines import make_policy
    from hwround.envs.insertion import RoundaboutInsertionEnv
    from sb3_dA3C.common.model_file import check_observation_space, inspect_model_file

    models = [spec for spec in policies if spec.endswith(".zip")]
    for spec in policies:
        if spec not in models:
            make_policy(spec)
    if models:
        env = RoundaboutInsertionEnv(config={"task": {**task, "level": level}})
        for spec in models:
            saved = inspect_model_file(str(resolve_model(spec)))  # a path, or a shipped model's name
            check_observation_space(saved, env.observation_space, "the insertion task")
        env.close()


def evaluate(
    policies: list[str],
    scenario: str = "train",
    episodes: int = 3000,
    levels: list[str] | None = None,
    workers: int = 2,
    seed: int = 0,
    aggressiveness: float | None = None,
    progress: bool = True,
    task: dict | None = None,
    checkpoint: str | Path | None = None,
    batch: int = 1,
) -> tuple[list[LevelSummary], list[EpisodeRecord]]:
    """Evaluate each policy for ``episodes`` episodes per traffic level of ``scenario``.

    ``task`` overrides :class:`~hwround.config.schema.TaskConfig` keys (a mapping, merged over the defaults):
    a variant of the task, e.g. noise on, or another time limit. ``checkpoint``: a JSON-lines file that keeps
    the finished chunks (:class:`ChunkLog`); a run that finds it resumes from it. The caller deletes it once
    the results are written. ``batch``: chunks a worker runs side by side, a saved model deciding for all of
    them in one forward pass (:func:`run_chunks`: faster; equal to ``batch`` 1 except at a near-tie of two
    logits, so a table names its batch).
    """
    from hwround.config import load_scenario_config

    scenario_cfg = load_scenario_config(scenario)
    levels = list(levels or scenario_cfg.levels)
    for level in levels:
        if level not in scenario_cfg.levels:
            raise ValueError(f"level {level!r} is not one of {list(scenario_cfg.levels)}")
    if not 1 <= episodes <= MAX_EPISODES or workers < 1:
        raise ValueError(
            f"episodes = {episodes}, workers = {workers} is not allowed; allowed: 1 <= episodes <= {MAX_EPISODES:,} "
            "per level, workers >= 1"
        )
    if not 1 <= batch <= MAX_BATCH:
        raise ValueError(f"batch = {batch} is not allowed; allowed: 1 <= batch <= {MAX_BATCH} chunks side by side")
    task = {**(task or {}), "scenario": scenario}
    check_policies(policies, task, levels[0])  # a bad spec or model fails here, before any worker starts
    n_chunks = -(-episodes // CHUNK)

    def jobs():  # made as they are consumed: their number grows with the episodes asked for
        for spec in policies:
            for li, level in enumerate(levels):
                for chunk in range(n_chunks):
                    yield (spec, task, level, li, chunk, min(CHUNK, episodes - chunk * CHUNK), seed, aggressiveness)

    log = None
    if checkpoint is not None:
        key = {
            "policies": list(policies),
            "scenario": scenario,
            "episodes": episodes,
            "levels": levels,
            "seed": seed,
            "aggressiveness": aggressiveness,
            "task": task,
            "files": {f: _sha256(f) for f in _referenced_files([policies, task])},
            **({"batch": batch} if batch > 1 else {}),  # batch 1 keeps the key of the evaluations before it
        }
        log = ChunkLog(Path(checkpoint), key)
    done = {} if log is None else log.done
    records = [r for job in jobs() if ChunkLog.job_id(job) in done for r in done[ChunkLog.job_id(job)]]
    todo = (job for job in jobs() if ChunkLog.job_id(job) not in done)
    total = len(policies) * len(levels) * n_chunks
    finished = sum(1 for job in jobs() if ChunkLog.job_id(job) in done)
    bar = tqdm(total=total, initial=finished, desc=f"evaluate {scenario}", unit="chunk", disable=not progress)
    groups = _groups(todo, batch)
    results: Iterable[list[tuple[tuple, list[EpisodeRecord]]]]
    if workers == 1:
        results = map(_run_identified, groups)
    else:
        pool = mp.get_context("forkserver").Pool(workers, initializer=exit_with_main, initargs=(os.getpid(),))
        results = pool.imap_unordered(_run_identified, groups)
    try:
        for finished_group in results:
            for job, chunk_records in finished_group:
                records += chunk_records
                if log is not None:
                    log.append(job, chunk_records)
                bar.update()
    finally:
        if workers > 1:
            pool.terminate()
            pool.join()
    bar.close()
    records.sort(key=lambda r: (policies.index(r.policy), levels.index(r.level), r.episode))
    return summarize(records, levels), records


#: Seconds between a worker's checks that the process that started it is still there.
MAIN_CHECK_SECONDS = 1.0


def exit_with_main(main_pid: int) -> None:
    """A worker pool's initializer: the worker exits once process ``main_pid`` is gone. Forkserver children
    outlive a main process killed by SIGTERM or SIGKILL, and would go on evaluating their chunks for nobody."""
    import threading
    import time

    def watch() -> None:
        while True:
            time.sleep(MAIN_CHECK_SECONDS)
            try:
                os.kill(main_pid, 0)
            except (ProcessLookupError, PermissionError):  # gone (or its number taken by someone else's)
                os._exit(1)

    threading.Thread(target=watch, name="exit-with-main", daemon=True).start()


def is_oracle(policy: str) -> bool:
    """Whether ``policy`` is the oracle (``oracle``, ``oracle:<n>``): the ceiling other rows are read against."""
    return policy.partition(":")[0] == "oracle"


def oracle_shares(summaries: list[LevelSummary]) -> list[float] | None:
    """Each row's reach as a share of the oracle's at the same level (None when no oracle row is present)."""
    ceiling = {s.level: s.reaches for s in summaries if is_oracle(s.policy)}
    if not ceiling:
        return None
    return [s.reaches / ceiling[s.level] if ceiling.get(s.level) else float("nan") for s in summaries]


def markdown(summaries: list[LevelSummary]) -> str:
    """The protocol's table; with an oracle row, a column of each row's share of the oracle's reach."""
    shares = oracle_shares(summaries)
    rows = [
        [
            f"{s.policy} (privileged, non-causal)" if is_oracle(s.policy) else s.policy,
            s.level,
            s.episodes,
            f"{s.reaches:.3f}",
            f"{s.crashes:.3f}",
            f"{s.time_overs:.3f}",
            f"{s.mean_speed:.2f}",
            f"{s.mean_stop_line_time:.1f}",
            f"{s.mean_passives:.2f}",
            f"{s.share_permitted:.2f} / {s.share_not_permitted:.2f} / {s.share_caution:.2f}",
        ]
        + ([f"{shares[k]:.3f}"] if shares is not None else [])
        for k, s in enumerate(summaries)
    ]
    headers = [
        "policy",
        "level",
        "episodes",
        "reaches",
        "crashes",
        "time-overs",
        "mean speed (m/s)",
        "mean time to stop line (s)",
        "mean passives present",
        "decisions P / NP / C",
    ]
    return table(headers + (["share of the oracle's reach"] if shares is not None else []), rows)


def write_results(summaries, records, out: Path, name: str, command: str, meta: dict) -> list[Path]:
    """Write ``<name>.md``, ``<name>.json``, ``<name>.csv`` (summary) and ``<name>_episodes.csv``, each whole or
    not at all (:func:`~hwround.outputs.atomic_file`)."""
    out.mkdir(parents=True, exist_ok=True)
    md = out / f"{name}.md"
    stamp = provenance()
    atomic_write_text(md, f"# {name}\n\nMade by `{command}` ({provenance_line(stamp)}).\n\n{markdown(summaries)}\n")
    js = out / f"{name}.json"
    atomic_write_text(
        js, strict_json({"command": command, "made_by": stamp, **meta, "summary": [asdict(s) for s in summaries]})
    )
    paths = [md, js]
    for path, rows in ((out / f"{name}.csv", summaries), (out / f"{name}_episodes.csv", records)):
        with atomic_file(path, "w", newline="") as fh:
            writer = csv.writer(fh)
            fields = list(asdict(rows[0]).keys())
            writer.writerow(fields)
            writer.writerows([[asdict(r)[f] for f in fields] for r in rows])
        paths.append(path)
    return paths
