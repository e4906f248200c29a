"""D-A3C from scratch: train each recipe's seeds, evaluate each run's end by the protocol, report.

A recipe is a training config (``scratch_da3c``, which the library ships, the ablations in this study's
``configs/``, or a path): no imitation, no ``init_from``, no anchor. Each run is made by ``hwround train
--config <recipe> --seed <seed>``; a run killed midway goes on from its checkpoint at the next call
(``--resume``) and a finished one is not made again. Each finished run is evaluated by the protocol
(``hwround evaluate``: deterministic policy, the 3 levels of train, ``--episodes`` per level), its small files
are copied to the study's working data (``out/studies/training_from_scratch/runs/<run>/``, unpacked from the
committed ``studies/training_from_scratch/data.tar.gz`` and packed into it again) and the report is regenerated
from what is there: ``studies/training_from_scratch/README.md`` and ``README.png``
(:mod:`studies.training_from_scratch.report`).

    python -m studies.training_from_scratch --recipes scratch_da3c --seeds 0 1 2
    python -m studies.training_from_scratch --recipes scratch_da3c --seeds 0 --frames 300000
    python -m studies.training_from_scratch --report        # only the report, from committed data
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from studies import study_config
from studies.archive import pack, unpacked
from studies.run_folders import relative, train_evaluate_keep
from studies.training_from_scratch.report import ARCHIVE, DATA, STUDY, load_probes, load_runs, write_report

ROOT = Path(__file__).resolve().parents[2]

#: Episodes per traffic level of the protocol evaluation of each run's end.
EVALUATION_EPISODES = 200
#: A run's files the report keeps (``progress*.csv`` too).
KEPT_FILES = ("episodes.csv", "evals.csv", "meta.json", "config.yaml", "pretraining.json")


def run_one(recipe: str, seed: int, runs: Path, data: Path, frames: int | None, episodes: int) -> None:
    """Train (or resume, or skip) one run, evaluate its end (unless done), and keep its small files."""
    name = f"{Path(recipe).stem}_seed{seed}"
    args = [
        "train",
        "--config",
        study_config("training_from_scratch", recipe),
        "--seed",
        str(seed),
        "--out",
        relative(runs),
        "--no-progress",
    ]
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
    parser.add_argument("--out", type=Path, default=STUDY, help="where the report goes (README.md)")
    parser.add_argument("--data", type=Path, default=ROOT / DATA, help="the working copy of the run data")
    parser.add_argument("--archive", type=Path, default=ARCHIVE, help="the committed run data (packed after each run)")
    parser.add_argument("--report", action="store_true", help="only regenerate the report from the kept run data")
    args = parser.parse_args(argv)
    data = unpacked(args.archive, args.data)
    if not args.report:
        for seed in args.seeds:
            for recipe in args.recipes:
                run_one(recipe, seed, args.runs, data, args.frames, args.episodes)
                pack(data, args.archive)
                _report(data, args.out)
    _report(data, args.out)
    return 0


#: Where the study's data keeps the records of ``python -m benchmarks.reward_terms --hold`` (what held exploration
#: does to the indecision penalty; their commands inside).
REWARD_TERMS = "reward_terms"


def _report(data: Path, out: Path) -> None:
    runs = load_runs(data)
    if not runs:
        print(f"no finished run in {data}/runs yet")
        return
    command = "python -m studies.training_from_scratch --report"
    indecision = [json.loads(p.read_text()) for p in sorted((data / REWARD_TERMS).glob("reward_terms_hold_*.json"))]
    paths = write_report(runs, out / "README", command=command, probes=load_probes(data), indecision=indecision)
    for path in paths:
        print(f"wrote {path}")


if __name__ == "__main__":
    raise SystemExit(main())
