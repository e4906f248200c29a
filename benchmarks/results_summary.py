"""One page of every table's headline rows, read against the benchmark's ceiling: ``results/README.md``.

For each protocol result in ``results/`` (``table1_*``: train; ``table2_*``: the unseen campus; ``table3_*``: the
noised env), every policy's mean over the traffic levels, its number of episodes, the file it comes from, and,
for the clean tables, its reach as a share of the oracle's (the privileged, non-causal planner of
``hwround/baselines/oracle.py``, whose row is the ceiling no policy can pass). Rows are sorted by reach.

    .venv/bin/python -m benchmarks.results_summary
"""

from __future__ import annotations

import json
from pathlib import Path

from hwround.evaluation.protocol import is_oracle
from hwround.outputs import made_by
from hwround.reporting import table

ROOT = Path(__file__).resolve().parents[1]
#: (file prefix, heading, whether the oracle's row is the ceiling of these rows)
TABLES = (
    ("table1_", "Table 1: the training roundabout (train)", True),
    ("table2_", "Table 2: the unseen roundabout (campus)", True),
    ("table3_", "Table 3: the camera noise (train; noised and clean cells of the noise study)", False),
)


def mean_rows(results: Path, prefix: str) -> list[tuple[str, str, dict, dict]]:
    """(file stem, policy, its mean row, the file's metadata) of every policy in ``results/<prefix>*.json``."""
    out = []
    for path in sorted(results.glob(f"{prefix}*.json")):
        data = json.loads(path.read_text())
        for s in data.get("summary", []):
            if s["level"] == "mean":
                out.append((path.stem, s["policy"], s, data))
    return out


def section(results: Path, prefix: str, heading: str, ceiling: bool) -> list[str]:
    rows = mean_rows(results, prefix)
    oracle = next((s["reaches"] for _, policy, s, _ in rows if is_oracle(policy)), None) if ceiling else None
    body = []
    for stem, policy, s, data in sorted(rows, key=lambda r: -r[2]["reaches"]):
        name = f"{policy} (privileged, non-causal)" if is_oracle(policy) else policy
        noise = data.get("noise") or "-"
        cells = [name, noise, s["episodes"], f"{s['reaches']:.3f}", f"{s['crashes']:.3f}", f"{s['time_overs']:.3f}"]
        if ceiling:
            cells.append(f"{s['reaches'] / oracle:.3f}" if oracle else "-")
        body.append([*cells, f"`{stem}.md`"])
    head = ["policy", "noise", "episodes", "reach", "crash", "time-over"]
    head += ["share of the oracle's reach"] if ceiling else []
    return [f"## {heading}", "", table([*head, "file"], body), ""]


def main() -> None:
    results = ROOT / "results"
    lines = [
        "# Results: every table's mean rows",
        "",
        f"{made_by('python -m benchmarks.results_summary')} from the protocol results in `results/` (each file "
        "names the command that made it; per-level rows there). Mean over the traffic levels, sorted by reach.",
        "",
    ]
    for prefix, heading, ceiling in TABLES:
        lines += section(results, prefix, heading, ceiling)
    out = results / "README.md"
    out.write_text("\n".join(lines))
    print(out.read_text())


if __name__ == "__main__":
    main()
