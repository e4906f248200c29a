"""``hwround train`` and ``ship``: training runs in their folders, and shipping a run's model with its card."""

from __future__ import annotations

import argparse
import shlex

from hwround.cli.options import (
    bounded,
    override,
    writable_dir,
)
from hwround.outputs import FORCE_FLAG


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


def register(sub) -> None:
    """Add ``train`` and ``ship`` to the ``hwround`` command's subparsers ``sub``."""
    tr = sub.add_parser("train", help="train an agent: a run folder with model, config, curve; resumable")
    tr.add_argument("--config", required=True, help="a training YAML, or the name of one in hwround/configs/train")
    tr.add_argument("--out", default="runs", help="the run goes to OUT/<name of the config>")
    tr.add_argument(
        "--resume",
        action="store_true",
        help="go on from the run folder's checkpoint, with the same config and options (a finished run: nothing)",
    )
    tr.add_argument(FORCE_FLAG, action="store_true", help="delete an existing run folder and start afresh")
    tr.add_argument("--frames", type=bounded(int, 1), help="override the config's frame budget")
    tr.add_argument(
        "--seed",
        type=bounded(int, 0),
        help="override the config's seed; the run is then OUT/<name>_seed<SEED> (one folder per seed)",
    )
    tr.add_argument(
        "--set",
        nargs="+",
        type=override,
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
