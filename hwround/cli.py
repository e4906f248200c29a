"""The ``hwround`` command line."""

from __future__ import annotations

import argparse
import math
import os
import shlex
import sys
import tempfile
from pathlib import Path

from hwround.baselines.policies import SPECS, STOP_DISTANCE, STOP_SPEED
from hwround.config import CONFIG_DIR, ConfigError, load_experiment, load_scenario_config, load_yaml, scenario_names
from hwround.config.loader import MAP_DEFAULTS
from hwround.config.overrides import task_overrides
from hwround.config.schema import ScenarioConfig, TrafficExperimentConfig, TrainConfig
from hwround.config.shipped import TRUST_VARIABLE, resolve_model
from hwround.config.validation import deep_merge, from_mapping, parse_override
from hwround.evaluation.protocol import MAX_BATCH, MAX_EPISODES
from hwround.outputs import FORCE_FLAG, plain_name, refuse_overwrite
from hwround.replay.decisions import FREE_HORIZON, UNEXPLAINED_WAIT
from sb3_dA3C.common.model_file import inspect_model_file


def _train_keys() -> frozenset[str]:
    """Keys only a training config has (a traffic experiment and a scenario have none of them), from the schema."""
    from dataclasses import fields

    def names(cls) -> set[str]:
        return {f.name for f in fields(cls)}

    return frozenset(names(TrainConfig) - names(TrafficExperimentConfig) - names(ScenarioConfig))


TRAIN_KEYS = _train_keys()

# ------------------------------------------------------------------------------------------ argument checks


def _bounded(kind: type, low: float, strict: bool = False, high: float | None = None):
    """An argparse type: a finite ``kind`` (int or float) >= ``low`` (> ``low`` when ``strict``), <= ``high``."""
    symbol = ">" if strict else ">="
    noun = "an integer" if kind is int else "a number"
    upper = "" if high is None else f" and <= {high:,g}"

    def convert(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {noun}") from None
        too_low = value <= low if strict else value < low
        if not math.isfinite(value) or too_low or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"{text} is not allowed; allowed: {noun} {symbol} {low:g}{upper}")
        return value

    convert.__name__ = kind.__name__  # argparse names the type in its messages
    return convert


def _aggressiveness_bounds() -> tuple[float, float]:
    """The active's aggressiveness the env accepts (``TaskConfig.aggressiveness``'s bounds: one source)."""
    from dataclasses import fields

    from hwround.config.schema import TaskConfig

    meta = {f.name: f for f in fields(TaskConfig)}["aggressiveness"].metadata
    return meta["ge"], meta["le"]


AGGRESSIVENESS_LOW, AGGRESSIVENESS_HIGH = _aggressiveness_bounds()
#: An argparse type for a fixed aggressiveness, refused at parsing (before any worker) outside the env's range.
_aggressiveness_value = _bounded(float, AGGRESSIVENESS_LOW, high=AGGRESSIVENESS_HIGH)
AGGRESSIVENESS_RANGE = f"from {AGGRESSIVENESS_LOW:g} to {AGGRESSIVENESS_HIGH:g}; the paper trains in [0, 1]"
#: Most videos one render writes (each is an episode rendered at every simulated frame: ~1 s of work each).
MAX_VIDEOS = 1000
FORCE_HELP = "replace results that another command made (without it, they are kept and the command refuses)"


def _force_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(FORCE_FLAG, action="store_true", help=FORCE_HELP)


def writable_dir(path: str | Path, _named: Path | None = None) -> Path:
    """``path`` as a folder that exists or can be made and written to; raises before any work is done."""
    path = Path(path)
    named = _named or path
    probe = path
    while not probe.exists() and probe.parent != probe:
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise ValueError(f"cannot write to {named}: {probe} is a file, not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise ValueError(f"cannot write to {named}: {probe} is not writable")
    try:  # os.access says yes to root even where the file system says no (/proc, a read-only mount)
        os.rmdir(tempfile.mkdtemp(dir=probe, prefix=".hwround-write-probe-"))
    except OSError as err:
        raise ValueError(f"cannot write to {named}: {probe} refuses new files ({err.strerror or err})") from None
    return path


def writable_file(path: str | Path) -> Path:
    """``path`` as a file that can be written (its folder exists or can be made); raises before any work."""
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"cannot write to {path}: it is a folder")
    writable_dir(path.parent, _named=path)
    return path


NOISE_HELP = "perception and path noise: a preset of configs/noise.yaml, optionally scaled (camera, camera@0.5)"


def _noise_spec(text: str) -> str:
    """An argparse type: a noise spec that :func:`hwround.task.noise.parse_noise` accepts."""
    from hwround.task.noise import parse_noise

    try:
        parse_noise(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    return text


def _noise_preset_names() -> list[str]:
    from hwround.task.noise import noise_presets

    return sorted(noise_presets().presets)


def _passives_spec(text: str) -> str:
    """``rule`` or the path of a learned-driver model (checked here, so a typo fails before any episode)."""
    from hwround.traffic.drivers.learned import check_passives_spec

    try:
        return check_passives_spec(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


PASSIVES_HELP = "the passives' driver: rule, or a learned-driver model (.zip) (default: the scenario's, rule)"
SET_HELP = (
    "override task keys, dotted as in a training YAML, e.g. task.time_limit=60 or the learned passives' shield "
    "task.drivers.learned.shield.gap=3 (docs/config_reference.md lists every key); checked by the schema; "
    "merged last"
)
SHIELD_PREFIX = "task.drivers.learned.shield."


def _override(text: str) -> str:
    """An argparse type: ``KEY=VALUE`` with a dotted key (its value read as YAML); the schema checks it later."""
    try:
        parse_override(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    return text


def _task_override(text: str) -> str:
    """An argparse type: ``task.KEY=VALUE`` (dotted as in a training YAML's ``task:``), checked by the schema here
    so that a typo or a value out of range fails before any episode."""
    from hwround.config.overrides import check_task_override

    try:
        return check_task_override(_override(text))
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _shield_option(text: str) -> str:
    """An argparse type for the retired ``--passives-shield KEY=VALUE``: the ``--set`` override it stands for."""
    from hwround.config.schema import ShieldConfig

    key, sep, _ = text.partition("=")
    allowed = sorted(ShieldConfig.__dataclass_fields__)
    if not sep or key not in allowed:
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed; allowed: KEY=VALUE with KEY one of {allowed}")
    return _task_override(SHIELD_PREFIX + text)


class RetiredFlag(argparse.Action):
    """A flag replaced by ``--passives`` / ``--set``, still read so that the commands written into older results
    replay: it stores what it stands for (``--set`` overrides, or the ``--passives`` model) and prints the new
    spelling. Hidden from ``--help``.

    :param stands_for: the values given (None for a flag without one) -> ``("set", [overrides])`` or
        ``("passives", spec)``.
    """

    def __init__(self, option_strings, dest, stands_for, nargs=None, **kwargs):
        self.stands_for = stands_for
        super().__init__(option_strings, dest, nargs=nargs, help=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        dest, value = self.stands_for(values)
        if dest == "set":
            namespace.set = [*(namespace.set or []), *value]
            spelled = "--set " + " ".join(value)
        else:
            namespace.passives = value
            spelled = f"--passives {value}"
        print(f"note: {option_string} is retired; it stands for {spelled}", file=sys.stderr)


def _shield_key(key: str, convert=None):
    """The ``stands_for`` of a retired flag that sets one shield key (``convert``: its value's YAML text)."""

    def stands_for(value):
        text = value if convert is None else convert(value)
        return "set", [_task_override(f"{SHIELD_PREFIX}{key}={text}")]

    return stands_for


def add_traffic_options(
    parser: argparse.ArgumentParser, passives_help: str = PASSIVES_HELP, retired_benchmark_flags: bool = False
) -> None:
    """The traffic options every command and benchmark shares: ``--passives SPEC`` (rule, or a learned-driver
    model) and ``--set task.KEY=VALUE ...`` (any task key; the learned passives' shield is
    ``task.drivers.learned.shield.*``). :func:`traffic_overrides` turns them into the task override.

    The retired ``--passives-shield KEY=VALUE`` is still read; ``retired_benchmark_flags`` also reads the
    benchmarks' retired ``--learned MODEL``, ``--no-shield``, ``--shield-gap S``, ``--aggressive-gap S`` and
    ``--[no-]yield-to-entrants`` (each as the ``--passives`` / ``--set`` it stands for).
    """
    parser.add_argument("--passives", type=_passives_spec, help=passives_help)
    parser.add_argument(
        "--set", nargs="+", action="extend", type=_task_override, metavar="task.KEY=VALUE", help=SET_HELP
    )
    parser.add_argument(
        "--passives-shield", nargs="+", type=_shield_option, action=RetiredFlag, stands_for=lambda v: ("set", v)
    )
    if not retired_benchmark_flags:
        return
    parser.add_argument(
        "--learned", type=_passives_spec, action=RetiredFlag, stands_for=lambda v: ("passives", v), dest="passives"
    )
    for flag, key, value in (
        ("--no-shield", "enabled", "false"),
        ("--yield-to-entrants", "yield_to_entrants", "true"),
        ("--no-yield-to-entrants", "yield_to_entrants", "false"),
    ):
        override = f"{SHIELD_PREFIX}{key}={value}"
        parser.add_argument(flag, nargs=0, action=RetiredFlag, stands_for=lambda _, o=override: ("set", [o]))
    for flag, key in (("--shield-gap", "gap"), ("--aggressive-gap", "aggressive_gap")):
        parser.add_argument(
            flag,
            type=_bounded(float, 0.0),
            action=RetiredFlag,
            stands_for=lambda x, k=key: ("set", [_task_override(f"{SHIELD_PREFIX}{k}={x:g}")]),
        )


TRUST_HELP = (
    "let model files run code when loaded (a model file's pickled attributes can; by default they are read by a "
    "restricted unpickler and a file naming anything a model does not need is refused): only for files whose "
    "maker you trust"
)


def _trust_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--trust-model", action="store_true", help=TRUST_HELP)


def refuse_flag_keys(overrides: list[str] | None, flags: dict[str, str]) -> None:
    """Refuse a ``--set`` of a task key that the command sets by a flag of its own (``task.scenario`` by
    ``--scenario``): one precedence, the flag's, and never a ``--set`` silently ignored.

    :param flags: dotted key -> the flag to use instead.
    """
    from hwround.config.validation import parse_override

    for text in overrides or ():
        key = text.partition("=")[0].strip()
        if key in flags:
            raise ValueError(f"--set {text}: this command sets {key} with {flags[key]}; use {flags[key]} instead")
        parse_override(text)


def refuse_repeats(values: list[str] | None, flag: str) -> None:
    """Refuse a value given twice to ``flag`` (``--levels low low`` would count the level twice in the mean)."""
    seen: set[str] = set()
    for value in values or ():
        if value in seen:
            raise ValueError(f"{flag} names {value!r} twice; allowed: each once")
        seen.add(value)


def model_files(specs: list[str]) -> list[dict[str, str]]:
    """The model file each spec that names one resolves to, with its SHA-256: what a result records of the
    files that ran (a baseline names no file)."""
    from hwround.outputs import sha256

    out = []
    for spec in specs:
        if spec.endswith(".zip"):
            path = resolve_model(spec)
            out.append({"spec": spec, "path": str(path.resolve()), "sha256": sha256(path)})
    return out


def model_files_markdown(files: list[dict[str, str]]) -> str:
    """:func:`model_files` as a Markdown paragraph ("" when no model file ran)."""
    if not files:
        return ""
    return "Model files: " + "; ".join(f"`{f['spec']}` = `{f['path']}` (SHA-256 `{f['sha256']}`)" for f in files)


def traffic_overrides(args: argparse.Namespace) -> dict:
    """The task override of :func:`add_traffic_options`' ``--passives`` and ``--set`` (``--set`` wins).

    :raises ValueError: ``--set`` sets options of learned passives while the passives are not learned ones.
    """
    from hwround.config.overrides import task_overrides
    from hwround.traffic.drivers.learned import traffic_task

    return traffic_task(args.passives, task_overrides(args.set))


def _evaluation_noise() -> str:
    from hwround.task.noise import noise_presets

    return noise_presets().evaluation


def _simulate(args: argparse.Namespace) -> int:
    from hwround.rendering import TrafficRenderer, save_png
    from hwround.reporting import capacity_table, figures_table
    from hwround.scenarios import describe_roundabout, make_scenario
    from hwround.traffic.metrics import capacity_curve, simulate_experiment

    refuse_flag_keys(args.set, {"scenario": "--scenario", "level": "--level", "seed": "--seed"})
    cfg = load_experiment(
        args.config,
        sets=args.set or (),
        scenario=args.scenario,
        level=args.level,
        seed=args.seed,
        duration=args.duration,
        warmup=args.warmup,
    )
    if args.png:
        writable_file(args.png)
        refuse_overwrite([args.png], None, args.force, "choose another --png")
    roundabout = make_scenario(cfg.scenario, cfg.seed)
    print(describe_roundabout(roundabout))
    sim, fig, _ = simulate_experiment(roundabout, cfg)
    print(figures_table([(roundabout.name, cfg.level, fig)]))
    if args.png:
        Path(args.png).parent.mkdir(parents=True, exist_ok=True)
        save_png(TrafficRenderer(roundabout).render_traffic(sim), args.png)
        print(f"wrote {args.png}")
    if args.capacity:
        points = capacity_curve(
            roundabout,
            [0.0, 300.0, 600.0, 900.0, 1200.0],
            seed=cfg.seed,
            drivers=cfg.drivers,
            simulation=cfg.simulation,
        )
        print(capacity_table(points))
    return 0


def _scenarios(args: argparse.Namespace) -> int:
    for name in scenario_names():
        cfg = load_scenario_config(name)
        levels = ", ".join(f"{k} (max {v.max_vehicles})" for k, v in cfg.levels.items())
        print(f"{name}: {cfg.description}\n    levels: {levels}")
    return 0


def validate_file(path: str | Path) -> str:
    """Check one config file as what it holds (scenario, training run or traffic experiment).

    Returns the kind's name; raises ConfigError (naming the file, key and what is allowed) on a problem.
    """
    from hwround.scenarios import make_scenario

    if str(path).endswith(".osm"):  # a lanelet2 map: it must load as a roundabout
        roundabout = make_scenario(load_scenario_config(str(path)))
        text = f"lanelet2 map of a roundabout ({roundabout.n_legs} legs, {len(roundabout.routes)} routes)"
        return text + "".join(f"; {line}" for line in roundabout.map_notes)
    data = load_yaml(path)
    if "presets" in data:
        from hwround.config.schema import NoisePresets

        from_mapping(NoisePresets, data, source=str(path))
        return NoisePresets.__name__
    if Path(path).name == MAP_DEFAULTS:  # a scenario without its map: the settings any bare map gets
        from_mapping(ScenarioConfig, {**data, "name": "map defaults", "map": "any.osm"}, source=str(path))
        return f"{ScenarioConfig.__name__} (defaults of lanelet2 maps)"
    if TRAIN_KEYS & set(data):
        from hwround.training.run import load_train_config

        load_train_config(path)  # also checks its scenario and levels exist
        return TrainConfig.__name__
    if "levels" in data:
        from_mapping(ScenarioConfig, data, source=str(path))
        make_scenario(str(path))  # the geometry must build, too
        return ScenarioConfig.__name__
    load_experiment(path)  # the scenario it names must exist, with the level it names
    return TrafficExperimentConfig.__name__


def _validate(args: argparse.Namespace) -> int:
    failed = 0
    for path in args.files:
        try:
            print(f"{path}: valid {validate_file(path)}")
        except (ConfigError, FileNotFoundError, ValueError) as err:
            print(f"error: {err}", file=sys.stderr)
            failed += 1
    return 2 if failed else 0


def _evaluate(args: argparse.Namespace) -> int:
    from hwround.evaluation import evaluate, markdown, write_results
    from hwround.task.noise import noise_task

    writable_dir(args.out)
    refuse_flag_keys(args.set, {"task.scenario": "--scenario", "task.level": "--levels"})
    refuse_repeats(args.levels, "--levels")
    refuse_repeats(args.policy, "--policy")
    # Bad options are named before any refusal; --set goes last, over --noise and --passives.
    task = deep_merge(noise_task(args.noise), traffic_overrides(args))
    name = plain_name(f"evaluate_{args.scenario}" if args.name is None else args.name, "--name")
    out = Path(args.out)
    files = model_files(args.policy)  # a typo'd model path fails here, before any episode
    _refuse_evaluation_overwrite(args, out, name)
    # Finished chunks are kept here until the results are written: a killed run resumes from them.
    checkpoint = out / f"{name}.partial.jsonl"
    summaries, records = evaluate(
        args.policy,
        args.scenario,
        args.episodes,
        args.levels,
        args.workers,
        args.seed,
        args.aggressiveness,
        task=task,
        checkpoint=checkpoint,
        batch=args.batch,
    )
    print(markdown(summaries))
    meta = {
        "scenario": args.scenario,
        "episodes_per_level": args.episodes,
        "seed": args.seed,
        "aggressiveness": args.aggressiveness,
        "noise": args.noise,
        "noise_task": noise_task(args.noise),
        "passives": args.passives or "rule",
        "set": list(args.set or []),
        "batch": args.batch,
        "model_files": files,
    }
    _refuse_evaluation_overwrite(args, out, name)  # again: another command may have written them meanwhile
    for path in write_results(summaries, records, Path(args.out), name, args.command_line, meta):
        print(f"wrote {path}")
    checkpoint.unlink(missing_ok=True)
    return 0


def _refuse_evaluation_overwrite(args: argparse.Namespace, out: Path, name: str) -> None:
    """An evaluation writes ``<name>.md`` / ``.json`` (which name its command), ``.csv`` and ``_episodes.csv``."""
    refuse_overwrite(
        [out / f"{name}{suffix}" for suffix in (".md", ".json", ".csv", "_episodes.csv")],
        args.command_line,
        args.force,
        f"choose another --out or --name (the finished episodes are kept in {out / name}.partial.jsonl)",
        records=[out / f"{name}.json", out / f"{name}.md"],
    )


def _aggressiveness(args: argparse.Namespace) -> int:
    from hwround.evaluation.aggressiveness import PAPER_VALUES, markdown, sweep, write_sweep

    writable_dir(args.out)
    refuse_flag_keys(args.set, {"task.scenario": "--scenario", "task.level": "--levels"})
    refuse_repeats(args.levels, "--levels")
    refuse_repeats([f"{v:g}" for v in args.values or ()], "--values")
    task = traffic_overrides(args)
    name = plain_name(f"aggressiveness_{args.scenario}" if args.name is None else args.name, "--name")
    files = model_files([args.policy])
    _refuse_sweep_overwrite(args, name)
    values = tuple(args.values) if args.values else PAPER_VALUES
    rows = sweep(
        args.policy,
        args.scenario,
        values,
        args.episodes,
        args.levels,
        args.workers,
        args.seed,
        batch=args.batch,
        task=task,
    )
    print(markdown(rows))
    _refuse_sweep_overwrite(args, name)  # again: another command may have written them meanwhile
    for path in write_sweep(rows, Path(args.out), name, args.command_line, model_files_markdown(files)):
        print(f"wrote {path}")
    return 0


def _refuse_sweep_overwrite(args: argparse.Namespace, name: str) -> None:
    """A sweep writes ``<name>.md`` (which names its command), ``.csv`` and ``.png``."""
    out = Path(args.out)
    refuse_overwrite(
        [out / f"{name}{suffix}" for suffix in (".md", ".csv", ".png")],
        args.command_line,
        args.force,
        "choose another --out or --name",
        records=[out / f"{name}.md"],
    )


def _robustness(args: argparse.Namespace) -> int:
    from hwround.evaluation.robustness import DEFAULT_SCALES, markdown, sweep, write_sweep

    writable_dir(args.out)
    refuse_flag_keys(args.set, {"task.scenario": "--scenario", "task.level": "--levels"})
    refuse_repeats(args.levels, "--levels")
    refuse_repeats(args.policy, "--policy")
    refuse_repeats([f"{v:g}" for v in args.scales or ()], "--scales")
    task = traffic_overrides(args)
    name = plain_name(f"robustness_{args.scenario}" if args.name is None else args.name, "--name")
    files = model_files(args.policy)
    _refuse_sweep_overwrite(args, name)
    scales = tuple(args.scales) if args.scales else DEFAULT_SCALES
    rows = sweep(
        args.policy,
        args.preset,
        scales,
        args.scenario,
        args.episodes,
        args.levels,
        args.workers,
        args.seed,
        batch=args.batch,
        task=task,
    )
    print(markdown(rows))
    _refuse_sweep_overwrite(args, name)  # again: another command may have written them meanwhile
    for path in write_sweep(rows, Path(args.out), name, args.command_line, args.preset, model_files_markdown(files)):
        print(f"wrote {path}")
    return 0


def _stop_arguments(parser: argparse.ArgumentParser) -> None:
    """What counts as a recorded driver's stop at the line (the decision sequences start there)."""
    parser.add_argument(
        "--stop-speed",
        type=_bounded(float, 0.0, strict=True),
        default=STOP_SPEED,
        help=f"highest speed (m/s) that counts as stopping or nearly stopping at the line (default {STOP_SPEED:g})",
    )
    parser.add_argument(
        "--unexplained-wait",
        type=_bounded(float, 0.0),
        default=UNEXPLAINED_WAIT,
        help=f"leave out (and count) drivers who stay this long (s) while no recorded vehicle is in their conflict "
        f"zone or due there within {FREE_HORIZON:g} s: they wait for what the recording lacks (pedestrians, "
        f"cyclists); 0 keeps every one (default {UNEXPLAINED_WAIT:g})",
    )
    parser.add_argument(
        "--stop-distance",
        type=_bounded(float, 0.0, strict=True),
        default=STOP_DISTANCE,
        help=f"a stop counts when the front is within this (m) before the line (default {STOP_DISTANCE:g})",
    )


def _replay(args: argparse.Namespace) -> int:
    from hwround.replay import replay_decisions
    from hwround.replay.decisions import census_markdown, markdown, reference_baselines, write_replay

    writable_dir(args.out)
    out = Path(args.out)
    refuse_flag_keys(args.set, {"task.scenario": "--map", "task.level": "the map's scenario YAML"})
    refuse_repeats(args.policy, "--policy")
    refuse_repeats([f"{a:g}" for a in args.aggressiveness], "--aggressiveness")
    task = task_overrides(args.set)
    replay_targets = [out / "replay.md", out / "replay.json"]
    refuse_overwrite(replay_targets, args.command_line, args.force, "choose another --out")
    for spec in args.policy:
        if spec.endswith(".zip"):
            inspect_model_file(str(resolve_model(spec)))  # no file, or no model: named before any sequence is replayed
    files = model_files(args.policy)
    labels = None
    if args.labels:
        from hwround.replay.labels import check_labels_match, load_labels

        labels = load_labels(args.labels)
        check_labels_match(labels, args.labels, args.map, [Path(t).name for t in args.tracks])
    env, sequences, counts = _replay_inputs(args, task)
    print(census_markdown(counts))
    references = {"recorded drivers": sequences}
    if labels is not None:
        from hwround.replay.labels import labeller_agreement, profiles, with_profile

        for name, profile in profiles(labels).items():
            references[f"profile {name}"] = with_profile(sequences, profile)
            if not references[f"profile {name}"]:
                raise ValueError(
                    f"--labels {' '.join(args.labels)} label none of the {len(sequences)} sequences of --tracks "
                    f"{' '.join(args.tracks)} (another recording, or other stop settings?)"
                )
        agreement_rows = labeller_agreement(labels)
    results = [
        replay_decisions(env, spec, seqs, a, progress=not args.no_progress, reference=reference)
        for reference, seqs in references.items()
        for spec in args.policy
        for a in args.aggressiveness
    ]
    meta = {"map": args.map, "tracks": args.tracks, "labels": args.labels, "stop_speed": args.stop_speed}
    meta |= {"stop_distance": args.stop_distance, "sequences": len(sequences), "set": list(args.set or [])}
    meta["model_files"] = files
    if args.labels:
        meta["labeller_agreement"] = agreement_rows
    if args.baselines:
        rows, fitted = reference_baselines(env, sequences, args.aggressiveness[0], progress=not args.no_progress)
        results += rows
        meta["baselines"] = fitted
    print(markdown(results))
    if args.video:
        from hwround.replay.videos import disagreement_videos

        for r in results:
            if (
                r.policy in args.policy
                and r.reference == "recorded drivers"
                and r.aggressiveness == args.aggressiveness[0]
            ):
                folder = Path(args.out) / "videos" / f"{Path(r.policy).stem.replace(':', '')}_a{r.aggressiveness:g}"
                for path in disagreement_videos(env, r, sequences, folder, args.video):
                    print(f"wrote {path}")
    refuse_overwrite(replay_targets, args.command_line, args.force, "choose another --out")  # again, at writing
    for path in write_replay(results, Path(args.out), args.command_line, meta, counts):
        print(f"wrote {path}")
    return 0


def _replay_inputs(args: argparse.Namespace, task: dict | None = None):
    """The replay env, decision sequences and census of ``--map`` and ``--tracks`` (``task``: ``--set`` keys);
    each track file is one recording, with its own clock and track ids, named by its file name. Sequences whose
    wait no recorded vehicle explains (``--unexplained-wait``) are left out and counted."""
    from hwround.config import load_scenario_config
    from hwround.replay import ReplayInsertionEnv, load_tracks, match_tracks
    from hwround.replay.decisions import (
        WAITS_FOR_UNRECORDED,
        census,
        census_markdown,
        find_sequences,
        unexplained_waits,
    )
    from hwround.scenarios import make_scenario

    names: dict[str, str] = {}
    for path in args.tracks:
        if (name := Path(path).name) in names and names[name] != path:
            raise ValueError(f"--tracks {names[name]} and {path} have one file name: a recording is named by it")
        names[name] = path
    config = load_scenario_config(args.map)
    roundabout = make_scenario(config)
    read = {Path(path).name: load_tracks(path) for path in args.tracks}
    recorded = match_tracks(roundabout, [t for tracks in read.values() for t in tracks])
    sequences, left_out = find_sequences(
        roundabout, recorded, stop_speed=args.stop_speed, stop_distance=args.stop_distance
    )
    env = ReplayInsertionEnv(
        recorded, {"task": deep_merge(task or {}, {"scenario": args.map, "level": next(iter(config.levels))})}
    )
    dropped = set(unexplained_waits(env, sequences, args.unexplained_wait))
    left_out |= {sequences[k].vehicle: WAITS_FOR_UNRECORDED for k in dropped}
    sequences = [q for k, q in enumerate(sequences) if k not in dropped]
    counts = census(roundabout, {name: len(tracks) for name, tracks in read.items()}, recorded, sequences, left_out)
    total = counts[-1]
    print(
        f"{total.vehicles} recorded vehicles in {len(read)} recording(s), {total.on_routes} on the roundabout's "
        f"routes, {total.sequences} stop at the head of a queue at a yield line ({total.stay_frames} stay and "
        f"{total.enter_frames} enter frames; {total.waits_for_unrecorded} more wait for no recorded vehicle)"
    )
    if not sequences:
        print(census_markdown(counts))  # why: how many vehicles were left out, and for what
        raise ValueError(
            f"no recorded vehicle stops (speed <= {args.stop_speed} m/s within {args.stop_distance} m) at the head of "
            f"a queue at a yield line of {args.map}; the census above counts the vehicles left out"
        )
    return env, sequences, counts


def _label(args: argparse.Namespace) -> int:
    from hwround.replay.labels import label_sequences, write_labels

    writable_file(args.out)
    plain_name(args.labeller, "--labeller")
    refuse_overwrite([args.out], None, args.force, "choose another --out (a labels file holds a person's work)")
    env, sequences, _ = _replay_inputs(args)
    meta = {"map": args.map, "tracks": args.tracks, "stop_speed": args.stop_speed, "stop_distance": args.stop_distance}
    # Each finished sequence is written at once (atomically): a kill or a crash keeps every one before it.
    labels = label_sequences(
        env,
        sequences[: args.max_sequences],
        args.labeller,
        speed=args.speed,
        on_sequence=lambda so_far: write_labels(so_far, args.out, meta),
    )
    path = write_labels(labels, args.out, meta)
    print(f"wrote {path}: {sum(len(s['enter']) for s in labels['sequences'])} frames")
    return 0


def _render(args: argparse.Namespace) -> int:
    from hwround.evaluation.videos import record_episodes, video_paths

    writable_dir(args.out)
    refuse_flag_keys(args.set, {"task.scenario": "--scenario", "task.level": "--level"})
    task = traffic_overrides(args)  # bad options are named before any refusal
    targets = video_paths(args.policy, args.scenario, args.level, args.episodes, args.seed, args.out, args.gif)
    refuse_overwrite(targets, None, args.force, "choose another --out or --seed")
    results = record_episodes(
        args.policy,
        args.scenario,
        args.level,
        args.episodes,
        args.seed,
        args.out,
        layers=args.layers,
        gif=args.gif,
        actives=args.actives,
        noise=args.noise,
        task=task,
    )
    for r in results:
        for path in r["paths"]:
            print(
                f"wrote {path}  ({path.stat().st_size / 1e6:.2f} MB, {r['frames']} frames, "
                f"{r['seconds']:.1f} s, outcome: {r['outcome']})"
            )
    return 0


def _train(args: argparse.Namespace) -> int:
    from hwround.training import load_train_config, train
    from hwround.training.run import with_frames, with_seed

    cfg = with_seed(with_frames(load_train_config(args.config, args.set or ()), args.frames), args.seed)
    writable_dir(args.out)
    from hwround.training.curriculum import train_curriculum

    # A curriculum is a sequence of runs behind the same call.
    run = train_curriculum if cfg.curriculum.noise is not None else train
    try:
        folder = run(
            cfg,
            args.out,
            resume=args.resume,
            progress=not args.no_progress,
            command=args.command_line,
            force=args.force,
        )
    except KeyboardInterrupt:
        print(f"interrupted: the run goes on with `{resume_command(args)}`")
        return 130
    print(f"wrote {folder}: model.zip, best.zip, evals.csv, curve.png, meta.json")
    return 0


def resume_command(args: argparse.Namespace) -> str:
    """The ``hwround train`` command that resumes the run ``args`` started: every option that shapes the run
    (``--config``, ``--seed``, ``--frames``, ``--set``), then ``--out`` and ``--resume``."""
    words = ["hwround", "train", "--config", args.config]
    if args.seed is not None:
        words += ["--seed", str(args.seed)]
    if args.frames is not None:
        words += ["--frames", str(args.frames)]
    if args.set:
        words += ["--set", *args.set]
    return shlex.join([*words, "--out", str(args.out), "--resume"])


def _ship(args: argparse.Namespace) -> int:
    from hwround.training.run import ship

    model, card = ship(args.run, args.to, args.which, args.note, force=args.force)
    print(f"wrote {model} and its card {card}")
    return 0


def _demo(args: argparse.Namespace) -> int:
    from hwround.demo import run_demo

    writable_dir(args.out)
    run_demo(args.config, args.out)
    return 0


def _protocol_arguments(parser: argparse.ArgumentParser, episodes: int, per: str, name: str) -> None:
    """The protocol's options every evaluating command shares: scenario, episodes, levels, workers, seed, output."""
    parser.add_argument("--scenario", default="train")
    parser.add_argument(
        "--episodes",
        type=_bounded(int, 1, high=MAX_EPISODES),
        default=episodes,
        help=f"episodes per {per} (at most {MAX_EPISODES:,})",
    )
    parser.add_argument("--levels", nargs="+", help="traffic levels (default: all of the scenario's)")
    parser.add_argument("--workers", type=_bounded(int, 1), default=2)
    parser.add_argument(
        "--batch",
        type=_bounded(int, 1, high=MAX_BATCH),
        default=1,
        help="chunks each worker runs side by side, a saved model deciding for all in one forward pass (faster; "
        "equal to 1 but for near-ties of two logits, so a table records its batch)",
    )
    parser.add_argument("--seed", type=_bounded(int, 0), default=0)
    parser.add_argument("--out", default="results")
    parser.add_argument("--name", help=f"file name stem of the results (default: {name})")
    _force_argument(parser)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="hwround", description="Roundabout insertion: scenarios, traffic, agents.")
    # Not required=True: argparse would then report a missing command before an unknown flag.
    sub = parser.add_subparsers(dest="command", metavar="command")

    sim = sub.add_parser("simulate", help="simulate passive traffic and print its figures")
    sim.add_argument("--config", help="experiment YAML (defaults: see hwround.config.schema)")
    sim.add_argument("--scenario", help="train, campus, random, or a scenario YAML path")
    sim.add_argument("--level", help="traffic level, e.g. low / medium / high")
    sim.add_argument("--seed", type=_bounded(int, 0), help="seed of traffic (and of the geometry of random scenarios)")
    sim.add_argument("--duration", type=_bounded(float, 0.0, strict=True), help="measured simulated seconds")
    sim.add_argument(
        "--warmup",
        type=_bounded(float, 0.0),
        help=f"simulated seconds before measuring (default {TrafficExperimentConfig().warmup:g})",
    )
    sim.add_argument("--png", help="write a picture of the final state here")
    sim.add_argument("--capacity", action="store_true", help="also measure the entry-capacity curve of leg 0")
    sim.add_argument(FORCE_FLAG, action="store_true", help="replace an existing --png")
    sim.add_argument(
        "--set",
        nargs="+",
        action="extend",
        type=_override,
        metavar="KEY=VALUE",
        help="override keys of the traffic experiment, dotted as in its YAML (e.g. drivers.aggressiveness='[0, 1]' "
        "simulation.frequency=20; docs/config_reference.md, TrafficExperimentConfig); checked by the schema",
    )
    sim.set_defaults(func=_simulate)

    sc = sub.add_parser("scenarios", help="list the shipped scenarios")
    sc.set_defaults(func=_scenarios)

    val = sub.add_parser("validate", help="check config files without running anything")
    val.add_argument("files", nargs="+")
    val.set_defaults(func=_validate)

    ev = sub.add_parser(
        "evaluate",
        help="the paper's protocol: reaches / crashes / time-overs per traffic level",
        description="The paper's protocol: reaches / crashes / time-overs per traffic level. Finished chunks are "
        "kept in <out>/<name>.partial.jsonl until the results are written: the same command run again after a "
        "kill resumes from them, with the same table as an uninterrupted run.",
    )
    ev.add_argument(
        "--policy",
        nargs="+",
        required=True,
        help=f"{SPECS} (several: one row each)",
    )
    _protocol_arguments(ev, 3000, "traffic level", "evaluate_<scenario>")
    ev.add_argument(
        "--aggressiveness",
        type=_aggressiveness_value,
        help=f"fix the active's aggressiveness, {AGGRESSIVENESS_RANGE} (default: U[0, 1])",
    )
    ev.add_argument("--noise", type=_noise_spec, help=NOISE_HELP)
    add_traffic_options(ev)
    _trust_argument(ev)
    ev.set_defaults(func=_evaluate)

    ag = sub.add_parser(
        "aggressiveness", help="the paper's aggressiveness experiment: one policy at fixed aggressiveness values"
    )
    ag.add_argument("--policy", required=True, help=SPECS)
    _protocol_arguments(ag, 300, "traffic level and value", "aggressiveness_<scenario>")
    ag.add_argument(
        "--values",
        nargs="+",
        type=_aggressiveness_value,
        help=f"aggressiveness values, {AGGRESSIVENESS_RANGE} (default: the paper's -1 ... 2 in steps of 0.25)",
    )
    add_traffic_options(ag)
    _trust_argument(ag)
    ag.set_defaults(func=_aggressiveness)

    rb = sub.add_parser("robustness", help="policies at a range of noise scales: reach and crash against the noise")
    rb.add_argument("--policy", nargs="+", required=True, help=f"{SPECS} (several: one curve each)")
    rb.add_argument(
        "--preset", choices=_noise_preset_names(), default=_evaluation_noise(), help="the noise preset scaled"
    )
    rb.add_argument(
        "--scales",
        nargs="+",
        type=_bounded(float, 0.0),
        help="noise scales, 0 = clean (default: 0 0.5 1 1.5 2)",
    )
    _protocol_arguments(rb, 300, "traffic level and scale", "robustness_<scenario>")
    add_traffic_options(rb)
    _trust_argument(rb)
    rb.set_defaults(func=_robustness)

    rp = sub.add_parser(
        "replay", help="recorded drivers' entry decisions against a policy's, frame by frame (the paper's Table 4)"
    )
    rp.add_argument("--map", required=True, help="the recording's lanelet2 map (.osm) or a scenario YAML naming it")
    rp.add_argument("--tracks", nargs="+", required=True, help="INTERACTION-format track CSVs recorded on that map")
    rp.add_argument("--policy", nargs="+", required=True, help=f"{SPECS} (several: one row each)")
    rp.add_argument(
        "--aggressiveness",
        nargs="+",
        type=_aggressiveness_value,
        default=[-1.0, 0.5, 1.0],
        help=f"the active's aggressiveness, {AGGRESSIVENESS_RANGE} (default: the paper's -1, 0.5, 1)",
    )
    _stop_arguments(rp)
    rp.add_argument("--labels", nargs="+", help="labels files of hwround label: also compare with their 3 profiles")
    rp.add_argument(
        "--baselines",
        action="store_true",
        help="also permitted, caution, wait, random at the base rate, and the clock and gap acceptance fitted "
        "on the other recordings",
    )
    rp.add_argument(
        "--video",
        type=_bounded(int, 0),
        default=0,
        help="write videos of the N sequences each policy matched least (at the first aggressiveness)",
    )
    rp.add_argument("--out", default="results/replay")
    _force_argument(rp)
    rp.add_argument("--no-progress", action="store_true", help="no progress bar")
    rp.add_argument("--set", nargs="+", action="extend", type=_task_override, metavar="task.KEY=VALUE", help=SET_HELP)
    _trust_argument(rp)
    rp.set_defaults(func=_replay)

    lb = sub.add_parser("label", help="the paper's labelling interface: hold SPACE while you would enter")
    lb.add_argument("--map", required=True, help="the recording's lanelet2 map (.osm) or a scenario YAML naming it")
    lb.add_argument("--tracks", nargs="+", required=True, help="INTERACTION-format track CSVs recorded on that map")
    lb.add_argument("--labeller", required=True, help="your name or a code (goes into the labels file)")
    lb.add_argument("--out", required=True, help="the labels file to write (JSON)")
    _force_argument(lb)
    _stop_arguments(lb)
    lb.add_argument("--max-sequences", type=_bounded(int, 1), help="label only the first N sequences")
    lb.add_argument("--speed", type=_bounded(float, 0.0), default=1.0, help="playback speed (1: real time)")
    lb.set_defaults(func=_label)

    rd = sub.add_parser("render", help="offscreen MP4 videos of episodes, every simulated frame")
    rd.add_argument("--policy", default="gap:5", help=SPECS)
    rd.add_argument("--scenario", default="train")
    rd.add_argument("--level", default="high")
    rd.add_argument(
        "--episodes", type=_bounded(int, 1, high=MAX_VIDEOS), default=1, help=f"videos to write (at most {MAX_VIDEOS})"
    )
    rd.add_argument("--seed", type=_bounded(int, 0), default=0)
    rd.add_argument("--out", default="videos")
    _force_argument(rd)
    rd.add_argument("--layers", action="store_true", help="add the 4 semantic layers of the observation")
    rd.add_argument("--gif", action="store_true", help="write a GIF beside each MP4")
    rd.add_argument("--actives", type=_bounded(int, 1), default=1, help="actives in the roundabout at once")
    rd.add_argument(
        "--noise",
        nargs="?",
        const=_evaluation_noise(),
        type=_noise_spec,
        help=f"{NOISE_HELP}; --noise alone: the evaluation preset",
    )
    add_traffic_options(rd, f"{PASSIVES_HELP}; learned passives show their chosen actions")
    _trust_argument(rd)
    rd.set_defaults(func=_render)

    tr = sub.add_parser("train", help="train an agent: a run folder with model, config, curve; resumable")
    tr.add_argument("--config", required=True, help="a training YAML, or the name of one in hwround/configs/train")
    tr.add_argument("--out", default="runs", help="the run goes to OUT/<name of the config>")
    tr.add_argument(
        "--resume",
        action="store_true",
        help="go on from the run folder's checkpoint, with the same config and options (a finished run: nothing)",
    )
    tr.add_argument(FORCE_FLAG, action="store_true", help="delete an existing run folder and start afresh")
    tr.add_argument("--frames", type=_bounded(int, 1), help="override the config's frame budget")
    tr.add_argument(
        "--seed",
        type=_bounded(int, 0),
        help="override the config's seed; the run is then OUT/<name>_seed<SEED> (one folder per seed)",
    )
    tr.add_argument(
        "--set",
        nargs="+",
        type=_override,
        metavar="KEY=VALUE",
        help="override config keys, dotted as in the YAML (e.g. algorithm.ent_coef=0.03 'algorithm.hold=[1, 8]' "
        "name=my_run); checked by the schema as the file is; a resume needs the same overrides",
    )
    tr.add_argument("--no-progress", action="store_true", help="no progress bar")
    tr.set_defaults(func=_train)

    sh = sub.add_parser("ship", help="copy a run's model to models/ with its card (command, config, seed, frames, ...)")
    sh.add_argument("--run", required=True, help="a run folder of hwround train")
    sh.add_argument("--to", required=True, help="the model file to write, e.g. models/train_da3c.zip")
    sh.add_argument("--which", choices=("best", "model"), default="best", help="best.zip (default) or model.zip")
    sh.add_argument("--note", default="", help="what the model is, in a sentence (goes on the card)")
    sh.add_argument(FORCE_FLAG, action="store_true", help="replace an existing model at --to and its card")
    sh.set_defaults(func=_ship)

    demo = sub.add_parser("demo", help="the main job on the embedded default (what `make demo` runs)")
    demo.add_argument("--config", default=str(CONFIG_DIR / "demo.yaml"))
    demo.add_argument("--out", default="out")
    demo.set_defaults(func=_demo)
    parser.commands = list(sub.choices)
    return parser


def _interrupted_note(args: argparse.Namespace) -> str:
    """What a Ctrl-C leaves and how to go on, per command."""
    if args.command == "evaluate":
        name = args.name or f"evaluate_{args.scenario}"
        return (
            f"the finished episodes are kept in {Path(args.out) / name}.partial.jsonl; the same command resumes "
            "from them, with the same table as an uninterrupted run"
        )
    return "nothing was written beyond what the command printed"


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    # What results files name as the command that made them.
    args.command_line = "hwround " + shlex.join(sys.argv[1:] if argv is None else argv)
    if args.command is None:
        parser.error(f"a command is required: one of {', '.join(parser.commands)}")
    if getattr(args, "trust_model", False):
        os.environ[TRUST_VARIABLE] = "1"  # before any worker starts: they inherit it
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print(f"interrupted: {_interrupted_note(args)}", file=sys.stderr)
        return 130
    except (ConfigError, OSError, ValueError) as err:
        # OSError: a missing file, a refused overwrite, a folder that cannot be written after all.
        print(f"error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
