"""The studies' index, ``studies/README.md``: every study with its report and command, then every table's headline
rows read against the benchmark's ceiling.

Each study is a package here (``studies/<study>/``) whose docstring's first paragraph says what it is and whose
``README.md`` is its generated report. For each protocol result in ``results/`` (``table1_*``: train;
``table2_*``: the unseen campus; ``table3_*``: the noised env), every policy's mean over the traffic levels, its
number of episodes, the file it comes from, and, for the clean tables, its reach as a share of the oracle's (the
privileged, non-causal planner of ``hwround/baselines/oracle.py``, whose row is the ceiling no policy can pass).
Rows are sorted by reach.

    python -m studies.summary
"""

from __future__ import annotations

import json
from pathlib import Path

from hwround.evaluation.protocol import is_oracle
from hwround.outputs import atomic_write_text, made_by
from hwround.reporting import table

ROOT = Path(__file__).resolve().parents[1]
STUDIES = Path(__file__).parent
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
        body.append([*cells, f"`results/{stem}.md`"])
    head = ["policy", "noise", "episodes", "reach", "crash", "time-over"]
    head += ["share of the oracle's reach"] if ceiling else []
    return [f"## {heading}", "", table([*head, "file"], body), ""]


def study_rows() -> list[list[str]]:
    """(study, what it is, its report) of every study package beside this module."""
    import importlib

    rows = []
    for folder in sorted(p for p in STUDIES.iterdir() if (p / "__init__.py").is_file()):
        doc = (importlib.import_module(f"studies.{folder.name}").__doc__ or "").strip().split("\n\n")[0]
        report = folder / "README.md"
        what = " ".join(doc.split()).replace("``", "`").replace(":mod:", "")
        rows.append([f"`{folder.name}/`", what, f"[{folder.name}/README.md]({folder.name}/README.md)"])
        if not report.is_file():
            rows[-1][-1] = "—"
    return rows


def index() -> str:
    """The index's Markdown."""
    results = ROOT / "results"
    lines = [
        "# Studies: the paper's experiments and beyond, apart from the library",
        "",
        f"{made_by('python -m studies.summary')}. Each study is a package (`python -m studies.<study> --help`) with "
        "its generated report; the protocol tables below are still in `results/` (each file names the command that "
        "made it; per-level rows there). Mean over the traffic levels, sorted by reach.",
        "",
        table(["study", "what", "report"], study_rows()),
        "",
    ]
    for prefix, heading, ceiling in TABLES:
        lines += section(results, prefix, heading, ceiling)
    return "\n".join(lines)


def main() -> None:
    out = atomic_write_text(STUDIES / "README.md", index())
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
