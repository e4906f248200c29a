"""``hwround replay`` and ``label``: the human decision test on recorded traffic, and the labelling interface."""

from __future__ import annotations

import argparse
from pathlib import Path

from hwround.baselines.policies import SPECS
from hwround.cli.options import (
    AGGRESSIVENESS_RANGE,
    SET_HELP,
    aggressiveness_value,
    bounded,
    force_argument,
    model_files,
    policy_spec,
    refuse_flag_keys,
    refuse_repeats,
    stop_arguments,
    task_override,
    trust_argument,
    writable_dir,
    writable_file,
)
from hwround.config import load_scenario_config
from hwround.config.overrides import task_overrides
from hwround.config.shipped import resolve_model
from hwround.config.validation import deep_merge
from hwround.outputs import plain_name, refuse_overwrite
from sb3_dA3C.common.model_file import inspect_model_file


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
                for path in disagreement_videos(env, r, sequences, out=folder, count=args.video):
                    print(f"wrote {path}")
    refuse_overwrite(replay_targets, args.command_line, args.force, "choose another --out")  # again, at writing
    for path in write_replay(results, out=Path(args.out), command=args.command_line, meta=meta, counts=counts):
        print(f"wrote {path}")
    return 0


def _replay_inputs(args: argparse.Namespace, task: dict | None = None):
    """The replay env, decision sequences and census of ``--map`` and ``--tracks`` (``task``: ``--set`` keys);
    each track file is one recording, with its own clock and track ids, named by its file name. Sequences whose
    wait no recorded vehicle explains (``--unexplained-wait``) are left out and counted."""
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
    per_recording = {name: len(tracks) for name, tracks in read.items()}
    counts = census(
        roundabout, tracks_per_recording=per_recording, recorded=recorded, sequences=sequences, left_out=left_out
    )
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


def register(sub) -> None:
    """Add ``replay`` and ``label`` to the ``hwround`` command's subparsers ``sub``."""
    rp = sub.add_parser(
        "replay", help="recorded drivers' entry decisions against a policy's, frame by frame (the paper's Table 4)"
    )
    rp.add_argument("--map", required=True, help="the recording's lanelet2 map (.osm) or a scenario YAML naming it")
    rp.add_argument("--tracks", nargs="+", required=True, help="INTERACTION-format track CSVs recorded on that map")
    rp.add_argument("--policy", nargs="+", type=policy_spec, required=True, help=f"{SPECS} (several: one row each)")
    rp.add_argument(
        "--aggressiveness",
        nargs="+",
        type=aggressiveness_value,
        default=[-1.0, 0.5, 1.0],
        help=f"the active's aggressiveness, {AGGRESSIVENESS_RANGE} (default: the paper's -1, 0.5, 1)",
    )
    stop_arguments(rp)
    rp.add_argument("--labels", nargs="+", help="labels files of hwround label: also compare with their 3 profiles")
    rp.add_argument(
        "--baselines",
        action="store_true",
        help="also permitted, caution, wait, random at the base rate, and the clock and gap acceptance fitted "
        "on the other recordings",
    )
    rp.add_argument(
        "--video",
        type=bounded(int, 0),
        default=0,
        help="write videos of the N sequences each policy matched least (at the first aggressiveness)",
    )
    rp.add_argument("--out", default="out/replay")
    force_argument(rp)
    rp.add_argument("--no-progress", action="store_true", help="no progress bar")
    rp.add_argument("--set", nargs="+", action="extend", type=task_override, metavar="task.KEY=VALUE", help=SET_HELP)
    trust_argument(rp)
    rp.set_defaults(func=_replay)

    lb = sub.add_parser("label", help="the paper's labelling interface: hold SPACE while you would enter")
    lb.add_argument("--map", required=True, help="the recording's lanelet2 map (.osm) or a scenario YAML naming it")
    lb.add_argument("--tracks", nargs="+", required=True, help="INTERACTION-format track CSVs recorded on that map")
    lb.add_argument("--labeller", required=True, help="your name or a code (goes into the labels file)")
    lb.add_argument("--out", required=True, help="the labels file to write (JSON)")
    force_argument(lb)
    stop_arguments(lb)
    lb.add_argument("--max-sequences", type=bounded(int, 1), help="label only the first N sequences")
    lb.add_argument("--speed", type=bounded(float, 0.0), default=1.0, help="playback speed (1: real time)")
    lb.set_defaults(func=_label)
