"""Where a benchmark's table goes: printed, and written to ``--out`` when given (folders created)."""

from __future__ import annotations

import argparse
import shlex
from pathlib import Path

from hwround.outputs import atomic_write_text, stamp_markdown


def write_report(lines: list[str], out: Path | None) -> None:
    """Print the markdown ``lines``; also write them to ``out`` if it is set, stamped with the version and commit
    that made them."""
    text = "\n".join(lines)
    print(text)
    if out:
        atomic_write_text(out, stamp_markdown(text + "\n"))


def command_line(script: str, args: argparse.Namespace, skip: tuple[str, ...] = ()) -> str:
    """The command that remakes a report: ``python -m benchmarks.<script>`` (``script``: its file name or module
    name) with every option of ``args`` that is set (flags as typed, values shell-quoted), except those named in
    ``skip``."""
    parts = [f"python -m benchmarks.{script.removesuffix('.py')}"]
    for key, value in vars(args).items():
        if value is None or value is False or key in skip:
            continue
        flag = "--" + key.replace("_", "-")
        if value is True:
            parts.append(flag)
        else:
            values = value if isinstance(value, list) else [value]
            parts.append(f"{flag} {' '.join(shlex.quote(str(v)) for v in values)}")
    return " ".join(parts)
