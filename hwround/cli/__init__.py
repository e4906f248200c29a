"""The ``hwround`` command line: one module per command group (:mod:`~hwround.cli.traffic`,
:mod:`~hwround.cli.evaluation`, :mod:`~hwround.cli.replay`, :mod:`~hwround.cli.rendering`,
:mod:`~hwround.cli.training`), each with its parsers beside its handlers; the options they share in
:mod:`~hwround.cli.options`."""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from pathlib import Path

from hwround.cli import evaluation, rendering, replay, traffic, training
from hwround.cli.options import add_traffic_options, traffic_overrides, writable_dir, writable_file
from hwround.cli.traffic import TRAIN_KEYS, validate_file
from hwround.cli.training import resume_command
from hwround.config import ConfigError
from hwround.config.shipped import TRUST_VARIABLE

#: The command groups, in the order ``hwround --help`` lists their commands.
GROUPS = (traffic, evaluation, replay, rendering, training)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="hwround", description="Roundabout insertion: scenarios, traffic, agents.")
    # Not required=True: argparse would then report a missing command before an unknown flag.
    sub = parser.add_subparsers(dest="command", metavar="command")
    for group in GROUPS:
        group.register(sub)
    parser.set_defaults(commands=list(sub.choices))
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
        parser.error(f"a command is required: one of {', '.join(args.commands)}")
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


__all__ = [
    "TRAIN_KEYS",
    "add_traffic_options",
    "build_parser",
    "main",
    "resume_command",
    "traffic_overrides",
    "validate_file",
    "writable_dir",
    "writable_file",
]
