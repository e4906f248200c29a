"""``hwround train``: one training run in its own folder, resumable after a kill.

A run folder holds everything needed to trust and repeat it:

* ``config.yaml``: the exact config (every default written out); ``meta.json``: the command, the git commit,
  the seed, frames and wall time so far, the best evaluation;
* ``model.zip`` (the end of the run), ``best.zip`` (the best periodic evaluation), ``checkpoint.zip`` (the
  latest checkpoint: ``--resume`` goes on from it);
* ``evals.csv`` (the periodic evaluations), ``episodes.csv`` (every training episode: frame, wall time,
  outcome, output states chosen), ``progress*.csv`` and ``tb/`` (the learner's logs: one CSV per
  session of the run), ``curve.png`` (the learning curve).
"""

from __future__ import annotations

import os
import shlex
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.logger import configure

from hwround.config import CONFIG_DIR, ConfigError, load_scenario_config, load_yaml
from hwround.config.schema import TrainConfig
from hwround.config.shipped import find_model, resolve_model
from hwround.config.validation import check_scalar, config_differences, from_mapping, to_mapping, with_overrides
from hwround.outputs import (
    OverwriteRefused,
    atomic_target,
    atomic_write_text,
    default_file_mode,
    git_commit,
    inside,
    plain_name,
    read_json,
    sha256,
    strict_json,
)
from hwround.training.algorithms import (
    ALGORITHMS,
    algorithm_problem,
    build_model,
    env_factory,
    frame_callbacks,
    load_for_resume,
    n_steps_of,
)
from hwround.training.callbacks import EpisodeLog, OutputStateShares, ProtocolEvaluation
from hwround.training.curves import plot_run

#: Frames between two writes of the learner's log (stdout-free: CSV and tensorboard).
LOG_EVERY = 5_000
#: Observations in the probe set (the policy's drift is measured on them at every evaluation).
PROBES = 256


def resolve_config_path(name_or_path: str | Path) -> Path:
    """A training config by path, or by name in the shipped ``configs/train`` folder."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") or path.is_file():  # a folder of that name (a run) is not a config
        return path
    shipped = CONFIG_DIR / "train" / f"{name_or_path}.yaml"
    if shipped.is_file():
        return shipped
    names = sorted(p.stem for p in (CONFIG_DIR / "train").glob("*.yaml"))
    raise ConfigError("<arguments>", "config", str(name_or_path), f"a YAML path or one of {names}")


def _check_scenarios(cfg: TrainConfig, path: str, source: str) -> None:
    """The levels the run trains and evaluates exist in its scenario; every scenario of its mix exists and has the
    levels it trains."""
    levels = load_scenario_config(cfg.task.scenario).levels
    for key, names in (("level_mix", cfg.level_mix), ("evaluation.levels", cfg.evaluation.levels)):
        for name in names:
            if name not in levels:
                raise ConfigError(path, key, name, f"levels of {cfg.task.scenario}: {list(levels)}")
    for scenario in cfg.scenario_mix:
        try:
            mixed = load_scenario_config(scenario).levels
        except ConfigError as err:
            raise ConfigError(source, "scenario_mix", scenario, err.allowed) from None
        for name in cfg.level_mix:
            if name not in mixed:
                raise ConfigError(source, "scenario_mix", scenario, f"a scenario with the levels {list(cfg.level_mix)}")


def load_train_config(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> TrainConfig:
    """Load and check a training config (the levels it trains and evaluates must exist in its scenario), with
    ``overrides`` (``KEY=VALUE``, dotted keys: ``hwround train --set``) merged over the file."""
    path = resolve_config_path(path)
    source = str(path) + (f" with --set {' '.join(overrides)}" if overrides else "")
    cfg = from_mapping(TrainConfig, with_overrides(load_yaml(path), overrides), source=source)
    _check_scenarios(cfg, str(path), source)
    low, high = cfg.task.aggressiveness
    if cfg.agent == "active" and not cfg.extrapolated_aggressiveness and (low < 0.0 or high > 1.0):
        raise ConfigError(
            str(path),
            "task.aggressiveness",
            [low, high],
            "a range inside [0, 1], the paper's training range (or extrapolated_aggressiveness: true)",
        )
    teacher = cfg.imitation.teacher
    if teacher is not None:
        from hwround.baselines import BASELINE_SPECS, make_policy

        try:
            if teacher.endswith(".zip"):
                raise ValueError("a model file")
            make_policy(teacher)
        except ValueError:
            raise ConfigError(
                str(path),
                "imitation.teacher",
                teacher,
                f"a baseline ({BASELINE_SPECS})",
            ) from None
    if cfg.curriculum.noise is not None:
        from hwround.task.noise import noise_preset

        try:
            noise_preset(cfg.curriculum.noise)
        except ValueError as err:
            raise ConfigError(
                str(path), "curriculum.noise", cfg.curriculum.noise, str(err).split("allowed: ")[-1]
            ) from None
    if cfg.agent == "passives":
        for key, value, unset in (
            ("imitation.teacher", cfg.imitation.teacher, None),
            ("curriculum.noise", cfg.curriculum.noise, None),
            ("init_from", cfg.init_from, None),
        ):
            if value is not unset:
                raise ConfigError(str(path), key, value, "null for agent: passives (the active's tools)")
        if not cfg.network.heads:
            raise ConfigError(str(path), "network.heads", [], "hidden layers of the passives' MLP, e.g. [64, 64]")
    if cfg.algorithm.aux_coef > 0 and not cfg.task.auxiliary_targets.enabled:
        raise ConfigError(
            str(path),
            "task.auxiliary_targets.enabled",
            False,
            "true when algorithm.aux_coef > 0 (the env computes the targets the auxiliary loss needs)",
        )
    if cfg.pretraining.decisions > 0 and (not cfg.task.auxiliary_targets.enabled or cfg.agent != "active"):
        raise ConfigError(
            str(path),
            "pretraining.decisions",
            cfg.pretraining.decisions,
            "0 unless the active trains with task.auxiliary_targets.enabled (pre-training regresses the targets)",
        )
    problem = algorithm_problem(cfg.algorithm)
    if problem is not None:
        bad_key, bad_value, allowed = problem
        raise ConfigError(str(path), f"algorithm.{bad_key}", bad_value, allowed)
    return cfg


def collect_probes(cfg: TrainConfig, n: int = PROBES, seed: int = 7) -> dict[str, np.ndarray]:
    """A fixed set of observations of the training task, from episodes driven by the constant and the
    critical-gap policies at every trained level (the situations a collapse changes the policy on)."""
    from hwround.baselines import make_policy
    from hwround.envs.insertion import RoundaboutInsertionEnv

    task = to_mapping(cfg.task)
    seen: list[dict[str, np.ndarray]] = []
    for k, level in enumerate(cfg.level_mix):
        env = RoundaboutInsertionEnv(config={"task": {**task, "level": level}})
        for j, spec in enumerate(("caution", "wait", "gap:5")):
            policy = make_policy(spec, env, seed=seed)
            obs, _ = env.reset(seed=seed + 100 * k + j)
            done = False
            while not done:
                seen.append(obs)
                obs, _, terminated, truncated, _ = env.step(policy.act())
                done = terminated or truncated
        env.close()
    pick = np.linspace(0, len(seen) - 1, min(n, len(seen))).astype(int)
    return {key: np.stack([seen[i][key] for i in pick]) for key in seen[0]}


class Checkpoints(BaseCallback):
    """Every ``every`` frames: ``checkpoint.zip`` (written beside, then renamed) and ``meta.json`` updated."""

    def __init__(self, every: int, run: Run) -> None:
        super().__init__()
        self.every, self.run = every, run
        self.next_at: int | None = None

    def _on_training_start(self) -> None:
        self.next_at = self.num_timesteps + self.every

    def _on_step(self) -> bool:
        assert self.next_at is not None, "set when training starts"
        if self.num_timesteps >= self.next_at:
            self.run.checkpoint(self.model)
            self.next_at += self.every
        return True


def atomic_save(model, path: Path) -> None:
    """Save ``model`` to ``path`` through a temporary file in the same folder (a crash keeps the old file), with
    the mode a plain write gives a file."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        model.save(tmp)
        written = tmp if Path(tmp).exists() else f"{tmp}.zip"
        os.chmod(written, default_file_mode())
        os.replace(written, path)
    finally:
        for leftover in (tmp, f"{tmp}.zip"):
            if Path(leftover).exists():
                os.unlink(leftover)


class Run:
    """A run folder: its config, metadata and files."""

    def __init__(self, cfg: TrainConfig, folder: Path) -> None:
        self.cfg, self.folder = cfg, folder
        self.meta_path = folder / "meta.json"
        self.meta: dict[str, Any] = _meta(self.meta_path) if self.meta_path.exists() else {}
        self.session_start = time.time()
        self.wall_before = float(self.meta.get("wall_s", 0.0))

    @property
    def checkpoint_path(self) -> Path:
        return self.folder / "checkpoint.zip"

    def wall(self) -> float:
        return self.wall_before + time.time() - self.session_start

    def start(self, command: str) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        atomic_write_text(self.folder / "config.yaml", yaml.safe_dump(to_mapping(self.cfg), sort_keys=False))
        sessions = self.meta.get("sessions", [])
        sessions.append({"command": command, "started": time.strftime("%Y-%m-%d %H:%M:%S"), **git_commit()})
        self.meta.update(
            {
                "name": self.cfg.name,
                "algorithm": self.cfg.algorithm.name,
                "seed": self.cfg.seed,
                "frames_budget": self.cfg.frames,
                "command": self.meta.get("command") or command,
                "sessions": sessions,
            }
        )
        self.meta.setdefault("frames", 0)
        self.meta.setdefault("wall_s", 0.0)
        self.meta.pop("finished", None)  # a session that trains: finished again only when it ends
        self.write_meta()

    def write_meta(self) -> None:
        atomic_write_text(self.meta_path, strict_json(self.meta))

    def checkpoint(self, model) -> None:
        atomic_save(model, self.checkpoint_path)
        self.meta.update({"frames": int(model.num_timesteps), "wall_s": round(self.wall(), 1)})
        self.write_meta()


def _meta(path: Path) -> dict[str, Any]:
    """A run's ``meta.json``, named in the error when it is damaged (e.g. written by a version without atomic
    writes and cut short by a kill)."""
    meta = read_json(path, "a run's meta.json")
    if not isinstance(meta, dict):
        raise ValueError(f"{path} is not a run's meta.json: not a JSON object")
    return meta


def prepare_run_folder(cfg: TrainConfig, folder: Path, resume: bool, force: bool = False) -> bool:
    """Check the run folder before anything is written; True when ``resume`` finds the run already finished.

    A new run refuses a folder that holds files (``force`` deletes them first). A resume needs the folder's
    checkpoint and continues the same run only: ``cfg`` must equal the saved ``config.yaml``, key by key (the
    keys that differ are named), except ``frames``, the run's total budget, which a resume may raise. A run is
    finished when it wrote its ``model.zip`` and has trained ``cfg.frames`` or more.
    """
    plain_name(cfg.name, "the run's name")  # the folder is <out>/<name>: never a path that leaves --out
    if folder.name != cfg.name:
        raise ValueError(f"run folder {folder} is not named after the run {cfg.name!r}")
    if not resume:
        if folder.exists() and any(folder.iterdir()):
            if not force:
                raise ValueError(
                    f"run folder {folder} exists: pass --resume to go on with it, --force to delete it and start "
                    "afresh, or choose another --out"
                )
            import shutil

            shutil.rmtree(folder)
        return False
    saved_path = folder / "config.yaml"
    if not saved_path.is_file():
        raise FileNotFoundError(f"nothing to resume in {folder}: no config.yaml (start it without --resume)")
    differ = [k for k in config_differences(yaml.safe_load(saved_path.read_text()), to_mapping(cfg)) if k != "frames"]
    if differ:
        raise ValueError(
            f"--resume continues the run in {folder} with the config it started with; this command's config "
            f"differs in: {', '.join(differ)} (resume with the same config and options, or start another run)"
        )
    meta_path = folder / "meta.json"
    meta = _meta(meta_path) if meta_path.exists() else {}
    # A curriculum's budget is its stages' (curriculum.stage_frames each), not ``frames``.
    spent = cfg.curriculum.noise is not None or int(meta.get("frames", 0)) >= cfg.frames
    if "finished" in meta and (folder / "model.zip").is_file() and spent:
        return True
    if cfg.curriculum.noise is None and not (folder / "checkpoint.zip").exists():
        raise FileNotFoundError(f"nothing to resume in {folder}: no checkpoint.zip")
    return False


def train(
    cfg: TrainConfig,
    out: str | Path = "runs",
    resume: bool = False,
    progress: bool = True,
    command: str | None = None,
    force: bool = False,
) -> Path:
    """Run (or resume) the training ``cfg`` describes in ``out/<name>``; returns the run folder.

    ``cfg.frames`` is the run's whole budget: a resumed run trains only the frames its checkpoint lacks, and
    resuming a finished run trains nothing. ``command`` is what the run's metadata names as the command that
    trains it (default: this process's). ``force`` deletes an existing run folder before a new run.
    """
    folder = inside(out, Path(out) / plain_name(cfg.name, "the run's name"))
    if not resume and cfg.init_from is not None and find_model(cfg.init_from) is None:
        raise FileNotFoundError(f"init_from: no model file at {cfg.init_from}")  # before --force deletes anything
    if prepare_run_folder(cfg, folder, resume, force):
        meta = _meta(folder / "meta.json")
        print(f"{folder}: already finished ({meta['frames']} of {cfg.frames} frames); nothing to train")
        return folder
    run = Run(cfg, folder)
    model = load_for_resume(cfg, str(run.checkpoint_path)) if resume else build_model(cfg)
    run.start(command or "hwround " + " ".join(shlex.quote(a) for a in sys.argv[1:]))
    if resume:
        print(f"{folder}: resuming at {model.num_timesteps} of {cfg.frames} frames")
    else:
        if cfg.init_from is not None:
            model.set_parameters(str(resolve_model(cfg.init_from)), exact_match=False)
        if cfg.imitation.teacher is not None:
            _warm_start(cfg, model, run, progress)
        if cfg.pretraining.decisions > 0:
            _pretrain(cfg, model, run, progress)
        if cfg.algorithm.anchor_coef > 0:
            model.set_anchor()  # pi_0 of the anchor: the warm start (a resumed run loads its own)
    sessions = len(run.meta["sessions"])
    # One CSV per session: SB3's CSV writer truncates progress.csv when it opens it, so the earlier session's
    # file moves aside first. Tensorboard appends.
    if sessions > 1 and (folder / "progress.csv").exists():
        os.replace(folder / "progress.csv", folder / f"progress.{sessions - 1}.csv")
    model.set_logger(configure(str(folder), ["csv", "tensorboard"]))

    evaluation = cfg.evaluation
    evals = _previous_evals(folder)
    passives = cfg.agent == "passives"
    if passives:
        from hwround.training.passives import passive_measure
    evaluator = ProtocolEvaluation(
        folder,
        cfg.task.scenario,
        evaluated_task(cfg),
        evaluation.every,
        evaluation.episodes,
        list(evaluation.levels),
        evaluation.seed,
        None if passives else collect_probes(cfg),
        clock=run.wall,
        best_reach=max((e["reach"] for e in evals), default=-np.inf),
        next_at=(int(evals[-1]["frames"]) + evaluation.every) if evals else None,
        evaluate_first=not evals
        and (cfg.imitation.teacher is not None or cfg.init_from is not None or cfg.pretraining.decisions > 0),
        measure=passive_measure(cfg) if passives else None,
    )
    callbacks = CallbackList(
        [
            *frame_callbacks(cfg),
            evaluator,
            OutputStateShares(LOG_EVERY),
            EpisodeLog(folder / "episodes.csv", clock=run.wall),
            Checkpoints(cfg.checkpoint_every, run),
        ]
    )
    # SB3 counts a resumed learn()'s budget on top of the model's frames: pass only what is left of the run's.
    remaining = cfg.frames - int(model.num_timesteps) if resume else cfg.frames
    if remaining > 0:
        try:
            model.learn(
                total_timesteps=remaining,
                callback=callbacks,
                log_interval=_log_interval(cfg),
                reset_num_timesteps=not resume,
                progress_bar=progress,
            )
        finally:
            run.checkpoint(model)  # a Ctrl-C or a failing learner keeps what was learned
    done = _previous_evals(folder)
    if not done or done[-1]["frames"] < model.num_timesteps - evaluation.every // 10:
        if getattr(evaluator, "model", None) is None:  # learn() did not run: the checkpoint held the budget
            evaluator.init_callback(model)
            evaluator.num_timesteps = int(model.num_timesteps)
        evaluator.evaluate_now()  # the end of the run, unless an evaluation was just made
    atomic_save(model, folder / "model.zip")
    best = max(_previous_evals(folder), key=lambda e: e["reach"])
    run.meta.update(
        {
            "frames": int(model.num_timesteps),
            "wall_s": round(run.wall(), 1),
            "finished": time.strftime("%Y-%m-%d %H:%M:%S"),
            "best": {
                "frames": int(best["frames"]),
                "reach": best["reach"],
                "crash": best["crash"],
                "time_over": best["time_over"],
            },
        }
    )
    run.write_meta()
    plot_run(folder)
    return folder


def evaluated_task(cfg: TrainConfig) -> dict[str, Any]:
    """The task the periodic evaluations drive (their own scenario and levels; no training-only targets; the
    top of the training's noise range, so a curriculum stage is judged at the noise it is meant to master)."""
    task = {k: v for k, v in to_mapping(cfg.task).items() if k not in ("scenario", "level")}
    task["auxiliary_targets"] = {**task["auxiliary_targets"], "enabled": False}
    top = cfg.task.noise_scale[1]
    task["noise_scale"] = [top, top]
    return task


def _pretrain(cfg: TrainConfig, model, run: Run, progress: bool) -> None:
    """Pre-train the features, auxiliary head and critic on the untrained agent's drive (see
    :mod:`hwround.training.pretraining`); the held-out R^2 and the wall time go to ``pretraining.json``."""
    from hwround.training.pretraining import collect_experience, pretrain

    p = cfg.pretraining
    t0 = time.time()
    env = env_factory(cfg)()
    experience = collect_experience(env, p, cfg.algorithm.gamma, progress)
    env.close()
    collected = time.time() - t0
    metrics = pretrain(model.policy, experience, cfg=p, vf_coef=cfg.algorithm.vf_coef, progress=progress)
    summary = {
        "decisions": len(experience),
        "episodes": experience.episodes,
        "collect_s": round(collected, 1),
        "wall_s": round(time.time() - t0, 1),
        **metrics,
    }
    del experience
    atomic_write_text(run.folder / "pretraining.json", strict_json(summary))
    after = metrics["r2_after"]
    print(
        f"feature pre-training: {summary['decisions']} decisions of the untrained agent, {p.steps} steps, held-out "
        "R^2 " + ", ".join(f"{k} {v:.2f}" for k, v in after.items()) + f" ({summary['wall_s']:.0f} s)"
    )


def _warm_start(cfg: TrainConfig, model, run: Run, progress: bool) -> None:
    """Imitate ``cfg.imitation.teacher`` (see :mod:`hwround.training.imitation`): behaviour cloning, then the
    DAgger rounds; the metrics of each go to ``imitation.json``, and its wall time into the run's."""
    from hwround.training.imitation import clone, collect_demonstrations

    im = cfg.imitation
    t0 = time.time()
    env = env_factory(cfg)()
    demos = collect_demonstrations(env, im, cfg.algorithm.gamma, progress)
    rounds: list[dict[str, Any]] = [
        {"round": 0, "driver": im.teacher, "decisions": len(demos), "episodes": demos.episodes}
    ]
    rounds[0]["epochs"] = clone(model.policy, demos, cfg=im, vf_coef=cfg.algorithm.vf_coef, progress=progress)
    for k in range(1, im.dagger_rounds + 1):
        new = collect_demonstrations(
            env, im, cfg.algorithm.gamma, progress, decisions=im.dagger_decisions, actor=model, seed=im.seed + k
        )
        demos = demos + new
        rounds.append({"round": k, "driver": "network", "decisions": len(new), "episodes": new.episodes})
        rounds[-1]["epochs"] = clone(model.policy, demos, cfg=im, vf_coef=cfg.algorithm.vf_coef, progress=progress)
    env.close()
    summary = {
        "teacher": im.teacher,
        "decisions": len(demos),
        "share_per_state": (np.bincount(demos.action, minlength=3) / len(demos)).round(4).tolist(),
        "wall_s": round(time.time() - t0, 1),
        "rounds": rounds,
    }
    atomic_write_text(run.folder / "imitation.json", strict_json(summary))
    last = rounds[-1]["epochs"][-1]
    print(
        f"imitation of {im.teacher}: {len(demos)} decisions, {im.dagger_rounds} DAgger rounds, held-out accuracy "
        f"{last['accuracy']:.3f}, Not Permitted recall {last['np_recall']:.3f} ({summary['wall_s']:.0f} s)"
    )


def _previous_evals(folder: Path) -> list[dict[str, float]]:
    path = folder / "evals.csv"
    if not path.exists():
        return []
    import csv

    with path.open() as fh:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(fh)]


def _log_interval(cfg: TrainConfig) -> int:
    """The learner's log interval in its own unit (updates for D-A3C, iterations for the others)."""
    a = cfg.algorithm
    n_steps = n_steps_of(a)
    if n_steps is None:
        return max(1, LOG_EVERY // 100)  # whole episodes (D-A3C): about 100 decisions an episode
    # An asynchronous learner's iteration is its own n_steps; SB3's steps every env at once.
    per_iteration = n_steps if ALGORITHMS[a.name].learner_processes else n_steps * a.learners
    return max(1, LOG_EVERY // per_iteration)


def with_frames(cfg: TrainConfig, frames: int | None) -> TrainConfig:
    """``cfg`` with another frame budget, checked against the schema's bounds as the config's own would be."""
    if frames is None:
        return cfg
    return replace(cfg, frames=check_scalar(TrainConfig, "frames", frames, int, source="--frames"))


def with_seed(cfg: TrainConfig, seed: int | None) -> TrainConfig:
    """``cfg`` with another seed, named ``<name>_seed<seed>`` so that each seed has its own run folder."""
    if seed is None:
        return cfg
    seed = check_scalar(TrainConfig, "seed", seed, int, source="--seed")
    return replace(cfg, seed=seed, name=f"{cfg.name}_seed{seed}")


#: Files of a run folder that ``ship`` may copy: the best periodic evaluation, or the run's last network.
SHIPPABLE = ("best", "model")


def _from_scratch(config: dict) -> bool:
    """Whether a run's policy learned from the reward alone: no imitation, no init_from, no anchor."""
    return (
        (config.get("imitation") or {}).get("teacher") is None
        and config.get("init_from") is None
        and (config.get("algorithm") or {}).get("anchor_coef", 0.0) == 0.0
    )


def ship(
    run_folder: str | Path, target: str | Path, which: str = "best", note: str = "", force: bool = False
) -> tuple[Path, Path]:
    """Copy a run's ``best.zip`` (or ``model.zip``) to ``target`` and write its card beside it (``.json``): the
    command that trains it again, its exact config, seed, frames, wall time, git commits, whether the run had
    finished, and every evaluation of the run. Returns the model's and the card's paths.

    An existing ``target`` or card is refused (a shipped model is what users keep) unless ``force``. An sb3_dA3C
    model ships slim (the policy only, no optimizer or anchor copy); the run's ``checkpoint.zip`` keeps the rest."""
    import shutil

    from sb3_dA3C.common.model_file import inspect_model_file, write_slim_model

    if which not in SHIPPABLE:
        raise ValueError(f"which = {which!r} is not allowed; allowed: {SHIPPABLE}")
    folder = Path(run_folder)
    source = folder / f"{which}.zip"
    for needed in (source, folder / "meta.json", folder / "config.yaml"):
        if not needed.is_file():
            raise FileNotFoundError(f"{folder} is not a finished run of hwround train: no {needed.name}")
    target = Path(target)
    if target.suffix != ".zip":
        raise ValueError(f"target {target} is not allowed; allowed: a path ending in .zip")
    plain_name(target.stem, "--to's file name")
    card_path = target.with_suffix(".json")
    _refuse_replacing_shipped(target, card_path, force)
    meta = _meta(folder / "meta.json")
    evals = _previous_evals(folder)
    if which == "best":
        best = meta.get("best") or max(evals, key=lambda e: e["reach"])
        frames = int(best["frames"])
    else:
        frames = int(meta["frames"])
    imitation = folder / "imitation.json"
    pretraining = folder / "pretraining.json"
    config = yaml.safe_load((folder / "config.yaml").read_text())
    card = {
        "model": str(target),
        "what": note,
        "from_run": str(folder),
        "file_of_run": source.name,
        "command": meta["command"],
        "seed": meta["seed"],
        "rl_frames": frames,
        "run_frames": meta["frames"],
        "run_wall_s": meta["wall_s"],
        # A killed run's best.zip ships too, but says so: its budget was not spent.
        "run_finished": "finished" in meta,
        "run_frames_budget": meta.get("frames_budget"),
        "git_commits": [{"commit": s["git_commit"], "dirty": s["git_dirty"]} for s in meta["sessions"]],
        "imitation": read_json(imitation, "a run's imitation.json") if imitation.exists() else None,
        # Feature pre-training on simulator targets (no teacher, no action labels), when the run had one.
        "pretraining": read_json(pretraining, "a run's pretraining.json") if pretraining.exists() else None,
        "from_scratch": _from_scratch(config),
        "evaluations_of_the_run": evals,
        "config": config,
    }
    # Both files are written beside their targets and renamed onto them only when complete: a full disk or a
    # kill leaves the shipped model and card as they were.
    with atomic_target(target) as model_tmp:
        if inspect_model_file(source).algorithm in ("DA3C", "A3C"):
            write_slim_model(source, model_tmp)  # inference only: the run's checkpoint.zip keeps the training state
            card["slim"] = True
        else:
            shutil.copyfile(source, model_tmp)
        card["sha256"] = sha256(model_tmp)
        with atomic_target(card_path) as card_tmp:
            card_tmp.write_text(strict_json(card) + "\n")
    return target, card_path


def _refuse_replacing_shipped(target: Path, card_path: Path, force: bool) -> None:
    """A shipped model and its card are what users keep: an existing one is replaced only with ``force``; the
    refusal says what is there (a model with its card, a card alone, or a damaged file an interrupted write
    left)."""
    from sb3_dA3C.common.model_file import ModelFileError, inspect_model_file

    existing = [p for p in (target, card_path) if p.exists() or p.is_symlink()]
    if force or not existing:
        return
    if target.exists():
        try:
            inspect_model_file(target)
            what = f"the shipped model {target}" + (f" and its card {card_path.name}" if card_path.exists() else "")
        except ModelFileError:
            what = f"{target}, a damaged or truncated model file (an interrupted write?)"
    else:
        what = f"the card {card_path} (its model {target.name} is missing)"
    raise OverwriteRefused(f"refusing to replace {what}: pass --force to replace it, or choose another --to")
