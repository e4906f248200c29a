"""Where a benchmark's table goes: printed, and written to ``--out`` when given (folders created)."""

from __future__ import annotations

from pathlib import Path


def write_report(lines: list[str], out: Path | None) -> None:
    """Print the markdown ``lines``; also write them to ``out`` if it is set."""
    text = "\n".join(lines)
    print(text)
    if out:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text + "\n")
