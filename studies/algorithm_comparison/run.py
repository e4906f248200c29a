"""The paper's algorithm comparison: D-A3C, A3C, SB3 A2C and SB3 PPO on one network, one task and one budget.

Each algorithm trains from scratch with its ``compare_<algorithm>`` config (``hwround/configs/train/``: train at
high traffic, aggressiveness U[0, 1], the paper's reward and network, 2 learner processes or 2 envs, the same
frame budget and the same common hyperparameters), one run per seed, through ``hwround train``; every finished
run is then evaluated by the protocol (``hwround evaluate``: deterministic policy, the 3 levels). Runs are made
seed by seed (every algorithm at seed 0, then at seed 1, ...) so that a comparison cut short stays balanced.

A run killed midway goes on from its checkpoint at the next call (``hwround train --resume``); a finished run or
evaluation is not made again. After each run, its small files (``episodes.csv``, ``evals.csv``, ``meta.json``,
``config.yaml``) are copied to the study's working data (``out/studies/algorithm_comparison/<configs>/runs/<run>/``,
unpacked from the committed ``studies/algorithm_comparison/data.tar.gz`` and packed into it again), with its
evaluation's summary (``evals/<run>.json``), and the report is regenerated from what is there:

* ``studies/algorithm_comparison/README.png``: the moving average of the positive-episode ratio (reaches) of the
  training episodes against episodes and against wall clock, mean and spread over seeds, one colour per algorithm;
* ``studies/algorithm_comparison/README.md``: per algorithm and seed, the protocol evaluation at the end (reach /
  crash / time-over, 3 levels), frames/s, episodes and wall clock to first reach the target ratio, the share of
  Permitted outputs, the command of each row; the paper's claims checked against the data.

    python -m studies.algorithm_comparison                    # the whole comparison (resumes)
    python -m studies.algorithm_comparison --seeds 3          # one more seed of every algorithm
    python -m studies.algorithm_comparison --frames 160000    # every run on to a larger budget
    python -m studies.algorithm_comparison --report           # only the report, from committed data
    python -m studies.algorithm_comparison --configs recipe   # the from-scratch recipe for all four

``--configs recipe`` compares the ``recipe_<algorithm>`` configs: every option of the from-scratch recipe that an
algorithm can take (feature pre-training, held exploration, GAE, its learning rate), the auxiliary loss for
sb3_dA3C's two (SB3's policies have no auxiliary head during RL); its runs go to
``runs/algorithm_comparison_recipe`` and its report to ``studies/algorithm_comparison/recipe.md``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from studies.algorithm_comparison.report import (
    ALGORITHMS,
    ARCHIVE,
    DATA,
    KEPT_FILES,
    PREFIXES,
    REPORTS,
    STUDY,
    evaluate_command,
    load_runs,
    study_paths,
    train_command,
    write_report,
)
from studies.archive import pack, unpacked
from studies.run_folders import relative, train_evaluate_keep

ROOT = Path(__file__).resolve().parents[2]

#: Episodes per traffic level of the protocol evaluation at the end of each run.
EVALUATION_EPISODES = 150


def run_one(
    algorithm: str, seed: int, runs: Path, results: Path, frames: int | None, episodes: int, prefix: str = "compare"
) -> None:
    """Train (or resume, or skip) one run, evaluate it (unless done), and copy its small files to ``results``."""
    name = f"{prefix}_{algorithm}_seed{seed}"
    args = train_command(algorithm, seed, relative(runs), frames, prefix)
    evaluate = evaluate_command(name, episodes, relative(runs), relative(results / "evals"))
    train_evaluate_keep(runs / name, args, evaluate, results, frames, KEPT_FILES)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--algorithms", nargs="+", default=list(ALGORITHMS), choices=list(ALGORITHMS))
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="seeds, each for every algorithm")
    parser.add_argument("--frames", type=int, default=None, help="frame budget per run (default: the configs')")
    parser.add_argument("--episodes", type=int, default=EVALUATION_EPISODES, help="protocol episodes per level")
    parser.add_argument(
        "--configs",
        default="compare",
        choices=list(PREFIXES),
        help="the configs <configs>_<algorithm>: compare (the paper's setting, default) or recipe (the from-scratch "
        "recipe for all four); recipe keeps its runs and report apart (algorithm_comparison_recipe)",
    )
    parser.add_argument("--runs", type=Path, default=None, help="run folders (default: runs/<the study>)")
    parser.add_argument("--out", type=Path, default=STUDY, help="where the report goes (README.md / recipe.md)")
    parser.add_argument("--data", type=Path, default=ROOT / DATA, help="the working copy of the run data")
    parser.add_argument("--archive", type=Path, default=ARCHIVE, help="the committed run data (packed after each run)")
    parser.add_argument("--report", action="store_true", help="only regenerate the report from the kept run data")
    args = parser.parse_args(argv)
    runs_folder, _ = study_paths(args.configs)
    runs = args.runs if args.runs is not None else ROOT / runs_folder
    data = unpacked(args.archive, args.data) / args.configs
    if not args.report:
        for seed in args.seeds:
            for algorithm in args.algorithms:
                run_one(algorithm, seed, runs, data, args.frames, args.episodes, args.configs)
                pack(args.data, args.archive)
                _report(data, args.out, args.configs)
    _report(data, args.out, args.configs)
    return 0


def _report(data: Path, out: Path, prefix: str = "compare") -> None:
    runs = load_runs(data)
    if not runs:
        print(f"no finished run in {data}/runs yet")
        return
    for path in write_report(runs, out / REPORTS[prefix], command=_command_line(prefix)):
        print(f"wrote {path}")


def _command_line(prefix: str = "compare") -> str:
    configs = "" if prefix == "compare" else f" --configs {prefix}"
    return f"python -m studies.algorithm_comparison{configs} --report"


if __name__ == "__main__":
    raise SystemExit(main())
