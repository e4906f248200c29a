"""Seeds of one training config, side by side: the learning curves and the project's stability
target (each seed's deterministic evaluation reaches >= 0.95 at medium traffic, and none falls more than 0.05 below
its best later in its run).

Reads the run folders of ``hwround train --config CONFIG --seed S`` (``evals.csv``, ``meta.json``,
``config.yaml``), copies those small files to ``<results>/runs/<run>/`` so that the report is regenerated from
committed data, and writes ``benchmarks/results/<name>.md`` and ``.png``:

    .venv/bin/python -m benchmarks.seeds_report --runs runs/da3c_train_anchored_seed0 runs/da3c_train_anchored_seed1 \\
        runs/da3c_train_anchored_seed2 --name training_anchored
    .venv/bin/python -m benchmarks.seeds_report --runs runs/da3c_train_anchored_seed* \
        --results out/studies/imitation_warm_start --name training_anchored
"""

from __future__ import annotations

import argparse
import csv
import json
import shutil
import sys
from pathlib import Path

from hwround.outputs import stamp_markdown

KEPT = ("evals.csv", "meta.json", "config.yaml", "imitation.json")


def read_run(folder: Path) -> dict:
    with (folder / "evals.csv").open() as fh:
        evals = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(fh)]
    if not evals:
        raise ValueError(f"{folder}/evals.csv holds no evaluation")
    return {"folder": folder, "meta": json.loads((folder / "meta.json").read_text()), "evals": evals}


def stability(evals: list[dict[str, float]], target: float, max_drop: float) -> dict:
    """Best reach, the largest fall below the running best after it was reached, and whether the target holds:
    reach >= ``target`` at some evaluation after frame 0 (the network the run starts from does not count) and
    no later evaluation more than ``max_drop`` below the best so far."""
    learned = [e for e in evals if e["frames"] > 0] or evals
    best, drop = -1.0, 0.0
    for e in learned:
        best = max(best, e["reach"])
        drop = max(drop, best - e["reach"])
    first = next((e for e in learned if e["reach"] >= target), None)
    return {
        "best": best,
        "largest_drop": drop,
        "first_at_target": None if first is None else int(first["frames"]),
        "met": first is not None and drop <= max_drop + 1e-9,
    }


def markdown(runs: list[dict], target: float, max_drop: float, command: str, note: str = "") -> str:
    lines = [
        "# Seeds of one training config",
        "",
        f"Written by `{command}` from each run's `evals.csv` (kept in `runs/` beside this report). Evaluations: the",
        "protocol's own episodes with the deterministic policy on the held-out seed of the config (`evaluation:`);",
        "the first row of a run is the network it starts from. Target: reach >= "
        f"{target} at some evaluation after frame 0, and no later evaluation more than {max_drop} below the best "
        "so far.",
        "",
        "| run | seed | frames | wall (min) | reach at frame 0 | best | last | largest fall | first >= target at | "
        "target | greedy P / NP / C at the end |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---|",
    ]
    for r in runs:
        e, meta, s = r["evals"], r["meta"], r["stability"]
        last = e[-1]
        shares = " / ".join(f"{last[f'probe_greedy_{k}']:.2f}" for k in ("permitted", "not_permitted", "caution"))
        first = "-" if s["first_at_target"] is None else f"{s['first_at_target']:,}"
        lines.append(
            f"| {r['folder'].name} | {meta['seed']} | {int(meta['frames']):,} | {meta['wall_s'] / 60:.1f} | "
            f"{e[0]['reach']:.2f} | {s['best']:.2f} | {last['reach']:.2f} | {s['largest_drop']:.2f} | {first} | "
            f"{'met' if s['met'] else 'not met'} | {shares} |"
        )
    if note:
        lines += ["", note]
    lines += ["", "Every evaluation (reach / crash / time-over):", ""]
    for r in runs:
        lines.append(
            f"- `{r['folder'].name}` (`{r['meta']['command']}`): "
            + ", ".join(
                f"{int(e['frames'] / 1000)}k {e['reach']:.2f}/{e['crash']:.2f}/{e['time_over']:.2f}" for e in r["evals"]
            )
        )
    return "\n".join(lines) + "\n"


def plot(runs: list[dict], path: Path, target: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharex=True)
    for r in runs:
        frames = [e["frames"] for e in r["evals"]]
        axes[0].plot(frames, [e["reach"] for e in r["evals"]], marker="o", label=f"seed {r['meta']['seed']}")
        axes[1].plot(frames, [e["crash"] for e in r["evals"]], marker="o", label=f"seed {r['meta']['seed']}")
    axes[0].axhline(target, color="grey", ls="--", lw=1, label=f"target {target}")
    axes[0].set(xlabel="frames", ylabel="reach (deterministic evaluation)", ylim=(0.7, 1.0))
    axes[1].set(xlabel="frames", ylabel="crash", ylim=(0.0, 0.2))
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle(runs[0]["meta"]["name"].rsplit("_seed", 1)[0])
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", nargs="+", type=Path, required=True, help="run folders of hwround train")
    parser.add_argument("--name", required=True, help="benchmarks/results/<name>.md and .png")
    parser.add_argument("--results", type=Path, default=Path("out/benchmarks"))
    parser.add_argument("--target", type=float, default=0.95)
    parser.add_argument("--max-drop", type=float, default=0.05)
    parser.add_argument("--note", default="", help="a paragraph for the report (what the numbers do not say)")
    args = parser.parse_args(argv)
    command = "python -m benchmarks.seeds_report " + " ".join(sys.argv[1:] if argv is None else argv)
    runs = []
    for folder in args.runs:
        r = read_run(folder)
        r["stability"] = stability(r["evals"], args.target, args.max_drop)
        keep = args.results / "runs" / folder.name
        if keep.resolve() != folder.resolve():
            keep.mkdir(parents=True, exist_ok=True)
            for name in KEPT:
                if (folder / name).exists():
                    shutil.copyfile(folder / name, keep / name)
        runs.append(r)
    args.results.mkdir(parents=True, exist_ok=True)
    text = markdown(runs, args.target, args.max_drop, command, args.note)
    (args.results / f"{args.name}.md").write_text(stamp_markdown(text))
    plot(runs, args.results / f"{args.name}.png", args.target)
    print((args.results / f"{args.name}.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
