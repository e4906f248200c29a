"""The paper's baseline rows beside ours: how well the calibrated benchmark reproduces Tables 1 and 2.

Reads the tables that ``hwround evaluate`` wrote (every row 3,000 episodes per level):

    hwround evaluate --policy rule:25 rule:20 rule:15 rule:10 conflict:20 gap:5 random permitted caution wait \
        --scenario train --episodes 3000 --out out/studies/rule_comparison --name table1_train
    hwround evaluate --policy random permitted caution gap:5 rule:20 \
        --scenario campus --episodes 3000 --out out/studies/unseen_roundabout --name table2_campus

and writes ``<results>/calibration.md`` (by default the study's working copy, ``out/studies/rule_comparison/``;
then ``python -m studies.rule_comparison --pack``): each target of the calibration (reaches within +-0.07 of the
paper's, crash bounds, no constant policy above 0.80 on ``train``), ours beside the paper's, met or not, and the mean
number of passives present per level. ``--sweep N`` also runs the sensitivity sweeps behind the choices (the
available time on ``train``, the demand on ``campus``, the passives' reaction to an intruder) at N episodes per
level and writes them to ``<results>/calibration_sweep.md``:

    .venv/bin/python -m studies.rule_comparison.calibration [--sweep 300]
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import yaml

from benchmarks.report import write_report
from hwround.config import CONFIG_DIR
from hwround.evaluation import evaluate
from hwround.outputs import made_by
from studies.archive import unpacked
from studies.rule_comparison import STUDY
from studies.unseen_roundabout import STUDY as TABLE2

#: The study's working copy: where Table 1's table is and the reports go; Table 2's is the unseen roundabout study's.
RESULTS = Path(STUDY.data)
#: The paper's rows (reaches, crashes, time-overs): Table 1 (train, mean of the levels) and Table 2 (campus).
PAPER = {
    ("train", "rule:25"): (0.456, 0.0, 0.544),
    ("train", "rule:20"): (0.732, 0.002, 0.266),
    ("train", "rule:15"): (0.831, 0.012, 0.157),
    ("train", "rule:10"): (0.783, 0.100, 0.117),
    ("campus", "random"): (0.684, 0.270, 0.046),
    ("campus", "permitted"): (0.676, 0.324, 0.0),
}
#: The calibration's targets: reaches within this of the paper's.
REACH_TOLERANCE = 0.07
#: Crash bounds of the two most conservative rules.
CRASH_BOUNDS = {("train", "rule:25"): 0.01, ("train", "rule:20"): 0.01}
#: No constant policy may reach more than this on train (below the paper's best rule).
CONSTANT_CEILING = 0.80
CONSTANTS = ("permitted", "caution")


def _means(path: Path) -> tuple[dict[str, dict], dict[str, dict[str, float]], str]:
    """Per policy its mean-over-levels row; per policy and level the mean passives present; the command."""
    data = json.loads(path.read_text())
    means = {row["policy"]: row for row in data["summary"] if row["level"] == "mean"}
    present: dict[str, dict[str, float]] = {}
    for row in data["summary"]:
        if row["level"] != "mean":
            present.setdefault(row["policy"], {})[row["level"]] = row["mean_passives"]
    return means, present, data["command"]


def _fmt(triple) -> str:
    return " / ".join(f"{x:.3f}" for x in triple)


def calibration_report(results: Path) -> list[str]:
    campus = results / "table2_campus.json"
    if not campus.exists():
        campus = unpacked(TABLE2.archive, Path(TABLE2.data)) / "table2_campus.json"
    tables = {"train": results / "table1_train.json", "campus": campus}
    loaded = {name: _means(path) for name, path in tables.items()}
    lines = [
        "# Calibration: the paper's baseline rows beside ours",
        "",
        made_by(".venv/bin/python -m studies.rule_comparison.calibration") + " from the tables made by:",
        "",
        *[f"- `{command}`" for _, _, command in loaded.values()],
        "",
        "Every row is 3,000 episodes per traffic level, the mean of the levels as the paper's tables. "
        "Targets: reaches within +-0.07 of the paper's; rule 25 m and 20 m crash <= 0.01; no constant policy above "
        "0.80 reach on `train`.",
        "",
        "| scenario | policy | paper: reach / crash / time-over | ours: reach / crash / time-over | target | met |",
        "|---|---|---|---|---|---|",
    ]
    for (scenario, policy), paper in PAPER.items():
        row = loaded[scenario][0][policy]
        ours = (row["reaches"], row["crashes"], row["time_overs"])
        checks = [abs(ours[0] - paper[0]) <= REACH_TOLERANCE]
        target = f"reach {paper[0] - REACH_TOLERANCE:.3f}-{paper[0] + REACH_TOLERANCE:.3f}"
        bound = CRASH_BOUNDS.get((scenario, policy))
        if bound is not None:
            checks.append(ours[1] <= bound)
            target += f", crash <= {bound}"
        lines.append(
            f"| {scenario} | {policy} | {_fmt(paper)} | {_fmt(ours)} | {target} | {'yes' if all(checks) else 'no'} |"
        )
    for policy in CONSTANTS:
        row = loaded["train"][0][policy]
        ours = (row["reaches"], row["crashes"], row["time_overs"])
        met = "yes" if ours[0] <= CONSTANT_CEILING else "no"
        lines.append(f"| train | {policy} | - | {_fmt(ours)} | reach <= {CONSTANT_CEILING} | {met} |")
    lines += ["", "Mean number of passives present while an active drives (all policies of the table together):", ""]
    lines += ["| scenario | level | cap (max passives) | mean present |", "|---|---|---|---|"]
    for scenario, (_, present, _) in loaded.items():
        levels = next(iter(present.values()))
        caps = yaml.safe_load((CONFIG_DIR / "scenarios" / f"{scenario}.yaml").read_text())["levels"]
        for level in levels:
            values = [p[level] for p in present.values()]
            lines.append(f"| {scenario} | {level} | {caps[level]['max_vehicles']} | {sum(values) / len(values):.2f} |")
    return lines


# ---------------------------------------------------------------------------------------------- sweeps

TRAIN_POLICIES = ["rule:25", "rule:20", "rule:15", "rule:10", "permitted", "caution", "gap:5"]


def _row(summaries) -> str:
    return " | ".join(f"{s.reaches:.3f} / {s.crashes:.3f} / {s.time_overs:.3f}" for s in summaries if s.level == "mean")


def _campus_with_demand(rate: float, folder: Path) -> str:
    config = yaml.safe_load((CONFIG_DIR / "scenarios" / "campus.yaml").read_text())
    for level in config["levels"].values():
        level["arrival_rate"] = rate
    path = folder / f"campus_{rate:g}.yaml"
    path.write_text(yaml.safe_dump(config))
    return str(path)


def sweep_report(episodes: int) -> list[str]:
    header = " | ".join(TRAIN_POLICIES)
    lines = [
        "# Calibration sweeps",
        "",
        f"{made_by(f'.venv/bin/python -m studies.rule_comparison.calibration --sweep {episodes}')} "
        f"({episodes} episodes per level; each cell reach / crash / time-over, mean of the levels).",
        "",
        "## Available time on `train` (the shipped value: 28 s)",
        "",
        f"| time limit (s) | {header} |",
        "|---|" + "---|" * len(TRAIN_POLICIES),
    ]
    for limit in (24.0, 28.0, 32.0, 40.0):
        summaries, _ = evaluate(TRAIN_POLICIES, "train", episodes, progress=False, task={"time_limit": limit})
        lines.append(f"| {limit:g} | {_row(summaries)} |")
        print(lines[-1], flush=True)
    lines += [
        "",
        "## Passives' reaction to an intruding active on `train` (shipped: 1.0 s), at 28 s",
        "",
        f"| reaction time (s) | {header} |",
        "|---|" + "---|" * len(TRAIN_POLICIES),
    ]
    for reaction in (0.0, 1.0, 1.5):
        task = {"drivers": {"intruder_reaction_time": reaction}}
        summaries, _ = evaluate(TRAIN_POLICIES, "train", episodes, progress=False, task=task)
        lines.append(f"| {reaction:g} | {_row(summaries)} |")
        print(lines[-1], flush=True)
    lines += [
        "",
        "## Demand on `campus` (shipped: 200 veh/h per entry), at 130 s",
        "",
        "| veh/h per entry | random | permitted |",
        "|---|---|---|",
    ]
    with tempfile.TemporaryDirectory() as folder:
        for rate in (150.0, 200.0, 300.0, 900.0):
            summaries, _ = evaluate(
                ["random", "permitted"], _campus_with_demand(rate, Path(folder)), episodes, progress=False
            )
            lines.append(f"| {rate:g} | {_row(summaries)} |")
            print(lines[-1], flush=True)
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--results", type=Path, default=RESULTS, help="where the tables are and the reports go")
    parser.add_argument("--sweep", type=int, metavar="N", help="also run the sweeps, N episodes per level")
    args = parser.parse_args()
    if args.results == RESULTS:
        unpacked(STUDY.archive, RESULTS)
    if args.sweep:
        write_report(sweep_report(args.sweep), args.results / "calibration_sweep.md")
    write_report(calibration_report(args.results), args.results / "calibration.md")


if __name__ == "__main__":
    main()
