"""Plain-text tables of traffic figures, shared by the CLI, the demo and the benchmarks."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from hwround.outputs import atomic_file, atomic_write_text, provenance_line
from hwround.traffic.metrics import CapacityPoint, TrafficFigures


def table(headers: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A markdown table with right-aligned columns."""
    cells = [[str(h) for h in headers]] + [[_fmt(c) for c in row] for row in rows]
    widths = [max(len(r[k]) for r in cells) for k in range(len(headers))]
    lines = ["| " + " | ".join(c.rjust(w) for c, w in zip(r, widths)) + " |" for r in cells]
    lines.insert(1, "|" + "|".join("-" * (w + 1) + ":" for w in widths) + "|")
    return "\n".join(lines)


def _fmt(value: object) -> str:
    if isinstance(value, float):
        return "n/a" if not np.isfinite(value) else f"{value:.1f}"
    return str(value)


def figures_table(results: Sequence[tuple[str, str, TrafficFigures]]) -> str:
    """One row per (scenario, level): flows through each entry, delays, safety counts."""
    rows = []
    for scenario, level, fig in results:
        flows = " / ".join(f"{f:.0f}" for f in fig.entry_flow)
        rows.append(
            [
                scenario,
                level,
                flows,
                float(fig.entry_flow.sum()),
                fig.mean_delay,
                fig.max_time_in_system,
                fig.yields_per_hour,
                "n/a" if np.isnan(fig.yielder_aggressiveness) else f"{fig.yielder_aggressiveness:.2f}",
                fig.collisions,
                fig.deadlocks,
            ]
        )
    return table(
        [
            "scenario",
            "level",
            "veh/h per entry",
            "veh/h total",
            "mean yield delay (s)",
            "max time in system (s)",
            "courtesy yields/h",
            "yielders' mean aggr.",
            "collisions",
            "deadlocks",
        ],
        rows,
    )


def capacity_table(points: Sequence[CapacityPoint]) -> str:
    rows = [[p.circulating_flow, p.entry_flow, p.hcm, p.entry_flow / p.hcm if p.hcm else float("nan")] for p in points]
    return table(
        [
            "circulating flow v_c (veh/h)",
            "entry capacity, simulated (veh/h)",
            "HCM 2010 1130*exp(-0.001 v_c)",
            "ratio",
        ],
        [[r[0], r[1], r[2], f"{r[3]:.2f}"] for r in rows],
    )


def write_rows(rows: Sequence[Any], out: Path, name: str, command: str, text: str) -> list[Path]:
    """``<name>.md`` (a title, the command that made it, ``text``) and ``<name>.csv`` (the dataclass ``rows``)."""
    out.mkdir(parents=True, exist_ok=True)
    md = out / f"{name}.md"
    atomic_write_text(md, f"# {name}\n\nMade by `{command}` ({provenance_line()}).\n\n{text}\n\nPlot: `{name}.png`.\n")
    path = out / f"{name}.csv"
    with atomic_file(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(asdict(rows[0])))
        writer.writeheader()
        writer.writerows(asdict(r) for r in rows)
    return [md, path]
