"""Time to skill: wall-clock from the start of a training run to its first evaluation at >= 0.95 reach.

The run's evaluations (``evals.csv``, written by ``hwround train``: the protocol, a deterministic policy,
held-out seeds, the levels of its config) carry the run's wall clock, warm start and evaluations included. The
project's goal: <= 1 hour on 2 CPU cores.

    .venv/bin/python -m benchmarks.time_to_skill --config scratch_da3c --out runs/time_to_skill
    .venv/bin/python -m benchmarks.time_to_skill --run runs/da3c_train_anchored_seed0 \
        --stages models/retired/train_dagger_gap3.json models/retired/train_warm_start.json   # a run, and its stages

A run that starts from another stage's model (``init_from``) names the model cards of those stages with
``--stages``: their wall time (the imitation's, or the whole run's) is added to the run's own.

Writes ``<results>/<name>.md`` and ``.json`` (kept in ``studies/imitation_warm_start/`` and ``studies/ceiling/``).
Training is resumed when its folder already holds a checkpoint, so a killed benchmark goes on where it stopped.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import shlex
import sys
from pathlib import Path

from hwround.outputs import stamp_markdown, stamp_record, strict_json

GOAL_S = 3600.0


def first_at(evals: list[dict[str, float]], threshold: float) -> dict[str, float] | None:
    """The first evaluation whose reach is >= ``threshold``, or None."""
    return next((e for e in evals if e["reach"] >= threshold), None)


def read_evals(run: Path) -> list[dict[str, float]]:
    path = run / "evals.csv"
    if not path.exists():
        raise FileNotFoundError(f"{run} has no evals.csv: is it a run folder of hwround train?")
    with path.open() as fh:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(fh)]


def stage_wall(card_path: Path) -> dict:
    """The wall time of an earlier stage from its model card: its imitation's, else its whole run's."""
    card = json.loads(card_path.read_text())
    imitation = card.get("imitation") or {}
    wall = imitation.get("wall_s", card.get("imitation_wall_s", card.get("run_wall_s")))
    if wall is None:
        raise ValueError(f"{card_path}: a model card without a wall time")
    return {"card": str(card_path), "wall_s": float(wall), "note": card.get("imitation_wall_note", "")}


def report(run: Path, threshold: float, stages: list[Path] = ()) -> dict:
    meta = json.loads((run / "meta.json").read_text())
    before = [stage_wall(p) for p in stages]
    before_s = sum(b["wall_s"] for b in before)
    evals = read_evals(run)
    hit = first_at(evals, threshold)
    imitation = run / "imitation.json"
    warm = json.loads(imitation.read_text())["wall_s"] if imitation.exists() else 0.0
    return {
        "run": str(run),
        "command": meta.get("command"),
        "git": [s.get("git_commit") for s in meta.get("sessions", [])],
        "threshold": threshold,
        "reached": hit is not None,
        "wall_s": None if hit is None else before_s + hit["wall_s"],
        "run_wall_at_hit_s": None if hit is None else hit["wall_s"],
        "stages": before,
        "frames": None if hit is None else int(hit["frames"]),
        "warm_start_wall_s": warm,
        "evaluations": evals,
        "run_wall_s": meta.get("wall_s"),
        "run_frames": meta.get("frames"),
        "cpus": os.cpu_count(),
        "machine": platform.processor() or platform.machine(),
    }


def markdown(r: dict) -> str:
    lines = ["# Time to skill", ""]
    if r["reached"]:
        verdict = "met" if r["wall_s"] <= GOAL_S else "not met"
        lines.append(
            f"First evaluation at reach >= {r['threshold']}: **{r['wall_s'] / 60:.1f} min** of wall-clock after "
            f"{r['frames']:,} frames of the run (goal <= {GOAL_S / 60:.0f} min: {verdict}); the run's own warm "
            f"start took {r['warm_start_wall_s'] / 60:.1f} min of it."
        )
        for b in r["stages"]:
            lines.append(f"- earlier stage `{b['card']}`: {b['wall_s'] / 60:.1f} min {b['note']}".rstrip())
    else:
        lines.append(
            f"No evaluation reached {r['threshold']} in {r['run_frames']:,} frames ({r['run_wall_s'] / 60:.1f} min)."
        )
    lines += [
        "",
        f"Run `{r['run']}`, made by `{r['command']}` on {r['cpus']} CPUs; written by "
        f"`{r.get('report_command', 'python -m benchmarks.time_to_skill')}`. Every evaluation of the run "
        "(wall-clock includes the warm start and the evaluations themselves):",
        "",
        "| frames | wall-clock (min) | reach | crash | time-over |",
        "|---:|---:|---:|---:|---:|",
    ]
    for e in r["evaluations"]:
        lines.append(
            f"| {int(e['frames']):,} | {e['wall_s'] / 60:.1f} | {e['reach']:.3f} | {e['crash']:.3f} | "
            f"{e['time_over']:.3f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument("--config", help="a training config (name or path) to run, then measure")
    what.add_argument("--run", type=Path, help="an existing run folder to measure")
    parser.add_argument("--out", default="runs/time_to_skill", help="where --config's run folder goes")
    parser.add_argument("--stages", nargs="*", type=Path, default=[], help="model cards of the stages before")
    parser.add_argument("--threshold", type=float, default=0.95, help="reach of the first skilled evaluation")
    parser.add_argument("--results", type=Path, default=Path("out/benchmarks"))
    parser.add_argument("--name", default="time_to_skill")
    args = parser.parse_args(argv)
    if not 0.0 < args.threshold <= 1.0:
        parser.error(f"--threshold {args.threshold} is not allowed; allowed: a reach rate in (0, 1]")
    run = args.run
    command = "python -m benchmarks.time_to_skill " + shlex.join(sys.argv[1:] if argv is None else argv)
    if args.config is not None:
        from hwround.training.run import load_train_config, resolve_config_path, train

        cfg = load_train_config(resolve_config_path(args.config))
        folder = Path(args.out) / cfg.name
        resume = (folder / "checkpoint.zip").exists()
        run = train(cfg, args.out, resume=resume, command=command)
    r = {**report(run, args.threshold, args.stages), "report_command": command}
    args.results.mkdir(parents=True, exist_ok=True)
    (args.results / f"{args.name}.md").write_text(stamp_markdown(markdown(r)))
    (args.results / f"{args.name}.json").write_text(strict_json(stamp_record(r)))
    print(markdown(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
