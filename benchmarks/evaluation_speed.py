"""The protocol's speed with a saved model: chunks one by one (``--batch 1``) against chunks side by side, the
model deciding for all of them in one forward pass (``hwround evaluate --batch B``), in the same run; and whether
the records agree (they may differ only at a near-tie of two logits).

    .venv/bin/python -m benchmarks.evaluation_speed                     # the from-scratch agent, train/high
    .venv/bin/python -m benchmarks.evaluation_speed --episodes 1600 --batches 1 4 8 16

Writes ``benchmarks/results/evaluation_speed.md``. Each batch runs the same episodes (``--episodes`` per worker and
level, 2 workers); report the ratio, as absolute episodes/s vary between days on these machines.
"""

from __future__ import annotations

import argparse
import platform
import time
from dataclasses import asdict
from pathlib import Path

import torch

from benchmarks.report import command_line, write_report
from hwround.evaluation import evaluate
from hwround.outputs import json_safe, made_by
from hwround.reporting import table

ROOT = Path(__file__).resolve().parents[1]


def same_record(a, b) -> bool:
    """Equal records (``json_safe`` makes the NaN of a never-crossed stop line None, equal to itself)."""
    return json_safe(asdict(a)) == json_safe(asdict(b))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", default="models/train_da3c_scratch.zip", help="a saved model")
    parser.add_argument("--level", default="high", help="traffic level of train")
    parser.add_argument("--episodes", type=int, default=400, help="episodes (a multiple of 100 keeps chunks whole)")
    # 400 episodes are 8 chunks: batch 4 gives each of 2 workers a group (batch 8 would leave one idle).
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 4], help="the first is the reference")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "evaluation_speed.md")
    args = parser.parse_args()
    rows, reference, base_rate = [], None, None
    for batch in args.batches:
        t0 = time.perf_counter()
        summaries, records = evaluate(
            [args.policy], "train", args.episodes, [args.level], args.workers, progress=False, batch=batch
        )
        wall = time.perf_counter() - t0
        rate = len(records) / wall
        if reference is None:
            reference, base_rate = records, rate
        same = sum(same_record(a, b) for a, b in zip(records, reference))
        rows.append(
            [batch, len(records), f"{wall:.1f}", f"{rate:.2f}", f"{rate / base_rate:.2f}x", f"{same} / {len(records)}"]
            + [f"{summaries[0].reaches:.3f}", f"{summaries[0].crashes:.3f}"]
        )
    head = ["batch", "episodes", "wall (s)", "episodes/s", "speed-up", "records equal to batch 1", "reach", "crash"]
    write_report(
        [
            f"# Evaluation speed: {Path(args.policy).name} on train/{args.level}, {args.workers} workers",
            "",
            f"{made_by(command_line('evaluation_speed.py', args, skip=('out',)))}; torch {torch.__version__}, "
            f"Python {platform.python_version()}.",
            "",
            table(head, rows),
        ],
        args.out,
    )


if __name__ == "__main__":
    main()
