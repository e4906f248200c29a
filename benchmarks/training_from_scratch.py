"""D-A3C from scratch: train each recipe's seeds, evaluate each run's end by the protocol, report.

A recipe is a training config (``hwround/configs/train/scratch_*.yaml``, or a path): no imitation, no
``init_from``, no anchor. Each run is made by ``hwround train --config <recipe> --seed <seed>``; a run killed
midway goes on from its checkpoint at the next call (``--resume``) and a finished one is not made again. Each
finished run is evaluated by the protocol (``hwround evaluate``: deterministic policy, the 3 levels of train,
``--episodes`` per level), its small files are copied to ``results/training_from_scratch/runs/<run>/`` and the
report is regenerated from what is there: ``results/training_from_scratch.md`` and ``.png``
(``benchmarks/from_scratch_report.py``).

    .venv/bin/python -m benchmarks.training_from_scratch --recipes scratch_da3c --seeds 0 1 2
    .venv/bin/python -m benchmarks.training_from_scratch --recipes scratch_da3c --seeds 0 --frames 300000
    .venv/bin/python -m benchmarks.training_from_scratch --report        # only the report, from committed data
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from benchmarks.from_scratch_report import load_probes, load_runs, write_report
from benchmarks.run_folders import relative, train_evaluate_keep

ROOT = Path(__file__).resolve().parents[1]

#: Episodes per traffic level of the protocol evaluation of each run's end.
EVALUATION_EPISODES = 200
#: A run's files the report keeps (``progress*.csv`` too).
KEPT_FILES = ("episodes.csv", "evals.csv", "meta.json", "config.yaml", "pretraining.json")


def run_one(recipe: str, seed: int, runs: Path, data: Path, frames: int | None, episodes: int) -> None:
    """Train (or resume, or skip) one run, evaluate its end (unless done), and keep its small files."""
    name = f"{Path(recipe).stem}_seed{seed}"
    args = ["train", "--config", recipe, "--seed", str(seed), "--out", relative(runs), "--no-progress"]
    args += ["--frames", str(frames)] if frames is not None else []
    evaluate = ["evaluate", "--policy", f"{relative(runs)}/{name}/model.zip", "--scenario", "train"]
    evaluate += ["--episodes", str(episodes), "--out", relative(data / "evals"), "--name", name, "--force"]
    train_evaluate_keep(runs / name, args, evaluate, data, frames, KEPT_FILES)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--recipes", nargs="+", default=["scratch_da3c"], help="training configs (names or paths)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--frames", type=int, default=None, help="frame budget per run (default: the configs')")
    parser.add_argument("--episodes", type=int, default=EVALUATION_EPISODES, help="protocol episodes per level")
    parser.add_argument("--runs", type=Path, default=ROOT / "runs" / "from_scratch", help="run folders")
    parser.add_argument("--results", type=Path, default=ROOT / "results", help="where the report goes")
    parser.add_argument("--report", action="store_true", help="only regenerate the report from the kept run data")
    args = parser.parse_args(argv)
    data = args.results / "training_from_scratch"
    if not args.report:
        for seed in args.seeds:
            for recipe in args.recipes:
                run_one(recipe, seed, args.runs, data, args.frames, args.episodes)
                _report(data, args.results)
    _report(data, args.results)
    return 0


def _report(data: Path, results: Path) -> None:
    runs = load_runs(data)
    if not runs:
        print(f"no finished run in {data}/runs yet")
        return
    command = ".venv/bin/python -m benchmarks.training_from_scratch --report"
    # What held exploration does to the indecision penalty: benchmarks/reward_terms.py --hold (their commands inside).
    indecision = [json.loads(p.read_text()) for p in sorted(results.glob("reward_terms_hold_*.json"))]
    paths = write_report(
        runs, results / "training_from_scratch", command=command, probes=load_probes(data), indecision=indecision
    )
    for path in paths:
        print(f"wrote {path}")


if __name__ == "__main__":
    raise SystemExit(main())
