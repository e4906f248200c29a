"""The studies' index, ``studies/README.md``: every study with its report and command, then every table's headline
rows read against the benchmark's ceiling.

Each study is a package here (``studies/<study>/``) whose docstring's first paragraph says what it is and whose
``README.md`` is its generated report. For each protocol result kept in a study's archive (``table1_*``: train;
``table2_*``: the unseen campus; ``table3_*``: the noised env), every policy's mean over the traffic levels, its
number of episodes, the study section it comes from, and, for the clean tables, its reach as a share of the oracle's
(the privileged, non-causal planner of ``hwround/baselines/oracle.py``, whose row is the ceiling no policy can pass).
Rows are sorted by reach.

    python -m studies.summary
"""

from __future__ import annotations

from pathlib import Path

from hwround.evaluation.protocol import is_oracle
from hwround.outputs import atomic_write_text, made_by
from hwround.reporting import table
from studies.kept import KeptStudy

ROOT = Path(__file__).resolve().parents[1]
STUDIES = Path(__file__).parent
#: (file prefix, heading, whether the oracle's row is the ceiling of these rows)
TABLES = (
    ("table1_", "Table 1: the training roundabout (train)", True),
    ("table2_", "Table 2: the unseen roundabout (campus)", True),
    ("table3_", "Table 3: the camera noise (train; noised and clean cells of the noise study)", False),
)


def kept_studies() -> list[KeptStudy]:
    """The studies kept as archives of the library's outputs (:mod:`studies.kept`)."""
    import importlib

    found = []
    for folder in sorted(p for p in STUDIES.iterdir() if (p / "__init__.py").is_file()):
        study = getattr(importlib.import_module(f"studies.{folder.name}"), "STUDY", None)
        if isinstance(study, KeptStudy):
            found.append(study)
    return found


def mean_rows(prefix: str) -> list[tuple[str, str, dict, dict]]:
    """(link to the study's section, policy, its mean row, the file's metadata) of every policy in each kept
    study's ``<prefix>*.json``."""
    out = []
    for study in kept_studies():
        members = study.members()
        for name in members.names():
            if "/" in name or not (name.startswith(prefix) and name.endswith(".json")):
                continue
            data = members.json(name)
            stem = name.removesuffix(".json")
            link = f"[{study.name}: {stem}]({study.name}/README.md#{stem})"
            out += [(link, s["policy"], s, data) for s in data.get("summary", []) if s["level"] == "mean"]
    return out


def section(prefix: str, heading: str, ceiling: bool) -> list[str]:
    rows = mean_rows(prefix)
    oracle = next((s["reaches"] for _, policy, s, _ in rows if is_oracle(policy)), None) if ceiling else None
    body = []
    for link, policy, s, data in sorted(rows, key=lambda r: -r[2]["reaches"]):
        name = f"{policy} (privileged, non-causal)" if is_oracle(policy) else policy
        noise = data.get("noise") or "-"
        cells = [name, noise, s["episodes"], f"{s['reaches']:.3f}", f"{s['crashes']:.3f}", f"{s['time_overs']:.3f}"]
        if ceiling:
            cells.append(f"{s['reaches'] / oracle:.3f}" if oracle else "-")
        body.append([*cells, link])
    head = ["policy", "noise", "episodes", "reach", "crash", "time-over"]
    head += ["share of the oracle's reach"] if ceiling else []
    return [f"## {heading}", "", table([*head, "kept in"], body), ""]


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
    lines = [
        "# Studies: the paper's experiments and beyond, apart from the library",
        "",
        f"{made_by('python -m studies.summary')}. Each study is a package (`python -m studies.<study> --help`) with "
        "its generated report. The protocol tables below are kept in the studies' archives (each file names the "
        "command that made it; per-level rows in the study's report). Mean over the traffic levels, sorted by reach.",
        "",
        table(["study", "what", "report"], study_rows()),
        "",
    ]
    for prefix, heading, ceiling in TABLES:
        lines += section(prefix, heading, ceiling)
    return "\n".join(lines)


def main() -> None:
    out = atomic_write_text(STUDIES / "README.md", index())
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
