"""``hwround evaluate``, ``aggressiveness`` and ``robustness``: the paper's protocol and its sweeps."""

from __future__ import annotations

import argparse
from pathlib import Path

from hwround.baselines.policies import SPECS
from hwround.cli.options import (
    AGGRESSIVENESS_RANGE,
    NOISE_HELP,
    add_traffic_options,
    aggressiveness_value,
    bounded,
    evaluation_noise,
    model_files,
    model_files_markdown,
    noise_preset_names,
    noise_spec,
    policy_spec,
    protocol_arguments,
    refuse_flag_keys,
    refuse_repeats,
    traffic_overrides,
    trust_argument,
    writable_dir,
)
from hwround.config.validation import deep_merge
from hwround.outputs import plain_name, refuse_overwrite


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
        scenario=args.scenario,
        episodes=args.episodes,
        levels=args.levels,
        workers=args.workers,
        seed=args.seed,
        aggressiveness=args.aggressiveness,
        task=task,
        checkpoint=checkpoint,
        batch=args.batch,
        progress=not args.no_progress,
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
    written = write_results(summaries, records, out=Path(args.out), name=name, command=args.command_line, meta=meta)
    for path in written:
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

    task, name, files = _sweep_inputs(args, "aggressiveness", [args.policy], "--values", args.values)
    values = tuple(args.values) if args.values else PAPER_VALUES
    rows = sweep(policy=args.policy, values=values, task=task, **_protocol_options(args))
    note = model_files_markdown(files)
    return _finish_sweep(
        args,
        name,
        markdown(rows),
        lambda: write_sweep(rows, out=Path(args.out), name=name, command=args.command_line, note=note),
    )


def _sweep_inputs(
    args: argparse.Namespace, kind: str, policies: list[str], flag: str, values: list[float] | None
) -> tuple[dict, str, list[dict[str, str]]]:
    """What a sweep checks before any episode: where it writes, its ``--set`` (not of what its flags set), no
    level, policy or value of ``flag`` given twice, its name, its model files, nothing of another command's to
    replace. Returns the task override, the results' name and the model files."""
    writable_dir(args.out)
    refuse_flag_keys(args.set, {"task.scenario": "--scenario", "task.level": "--levels"})
    refuse_repeats(args.levels, "--levels")
    refuse_repeats(policies, "--policy")
    refuse_repeats([f"{v:g}" for v in values or ()], flag)
    task = traffic_overrides(args)
    name = plain_name(f"{kind}_{args.scenario}" if args.name is None else args.name, "--name")
    files = model_files(policies)
    _refuse_sweep_overwrite(args, name)
    return task, name, files


def _protocol_options(args: argparse.Namespace) -> dict:
    """The protocol's options of a sweep's command line, as the sweeps' keyword arguments."""
    keys = ("scenario", "episodes", "levels", "workers", "seed", "batch")
    return {**{key: getattr(args, key) for key in keys}, "progress": not args.no_progress}


def _finish_sweep(args: argparse.Namespace, name: str, text: str, write) -> int:
    """Print a sweep's table, check again that nothing of another command's is to be replaced (it may have written
    them meanwhile), then ``write()`` its files."""
    print(text)
    _refuse_sweep_overwrite(args, name)
    for path in write():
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

    task, name, files = _sweep_inputs(args, "robustness", args.policy, "--scales", args.scales)
    scales = tuple(args.scales) if args.scales else DEFAULT_SCALES
    rows = sweep(policies=args.policy, preset=args.preset, scales=scales, task=task, **_protocol_options(args))
    note = model_files_markdown(files)
    return _finish_sweep(
        args,
        name,
        markdown(rows),
        lambda: write_sweep(
            rows, out=Path(args.out), name=name, command=args.command_line, preset=args.preset, note=note
        ),
    )


def register(sub) -> None:
    """Add ``evaluate``, ``aggressiveness`` and ``robustness`` to the ``hwround`` command's subparsers ``sub``."""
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
        type=policy_spec,
        required=True,
        help=f"{SPECS} (several: one row each)",
    )
    protocol_arguments(ev, 3000, "traffic level", "evaluate_<scenario>")
    ev.add_argument(
        "--aggressiveness",
        type=aggressiveness_value,
        help=f"fix the active's aggressiveness, {AGGRESSIVENESS_RANGE} (default: U[0, 1])",
    )
    ev.add_argument("--noise", type=noise_spec, help=NOISE_HELP)
    add_traffic_options(ev)
    trust_argument(ev)
    ev.set_defaults(func=_evaluate)

    ag = sub.add_parser(
        "aggressiveness", help="the paper's aggressiveness experiment: one policy at fixed aggressiveness values"
    )
    ag.add_argument("--policy", type=policy_spec, required=True, help=SPECS)
    protocol_arguments(ag, 300, "traffic level and value", "aggressiveness_<scenario>")
    ag.add_argument(
        "--values",
        nargs="+",
        type=aggressiveness_value,
        help=f"aggressiveness values, {AGGRESSIVENESS_RANGE} (default: the paper's -1 ... 2 in steps of 0.25)",
    )
    add_traffic_options(ag)
    trust_argument(ag)
    ag.set_defaults(func=_aggressiveness)

    rb = sub.add_parser("robustness", help="policies at a range of noise scales: reach and crash against the noise")
    rb.add_argument("--policy", nargs="+", type=policy_spec, required=True, help=f"{SPECS} (several: one curve each)")
    rb.add_argument(
        "--preset", choices=noise_preset_names(), default=evaluation_noise(), help="the noise preset scaled"
    )
    rb.add_argument(
        "--scales",
        nargs="+",
        type=bounded(float, 0.0),
        help="noise scales, 0 = clean (default: 0 0.5 1 1.5 2)",
    )
    protocol_arguments(rb, 300, "traffic level and scale", "robustness_<scenario>")
    add_traffic_options(rb)
    trust_argument(rb)
    rb.set_defaults(func=_robustness)
