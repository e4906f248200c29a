"""The negotiation the paper describes, measured: at each conflict between an entrant and a circulating vehicle
(:func:`hwround.traffic.metrics.negotiations`), who went first, by the aggressiveness of both drivers; for the
rule-based passives and, with ``--passives MODEL``, the learned ones.

Writes ``<out>/negotiation.md`` (per traffic: conflicts, the share the timid driver yielded, and the share of
conflicts the entrant won per aggressiveness bin of both) and ``<out>/negotiation.png`` (those shares as heat maps,
one per traffic); the learned passives' are kept in ``studies/learned_passives/``.

    .venv/bin/python -m benchmarks.negotiation --passives models/passives_learned.zip [--duration 3600]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from benchmarks.report import command_line
from hwround.cli.options import add_traffic_options, learned_drivers
from hwround.outputs import made_by
from hwround.reporting import table
from hwround.scenarios import make_scenario
from hwround.traffic.metrics import Conflict, negotiations

ROOT = Path(__file__).resolve().parents[1]

#: Aggressiveness bins (the passives' U[0, 1] in thirds).
BINS = (0.0, 1 / 3, 2 / 3, 1.0 + 1e-9)
BIN_NAMES = ("timid [0, 1/3)", "middle [1/3, 2/3)", "aggressive [2/3, 1]")


def entrant_first_grid(conflicts: list[Conflict]) -> tuple[np.ndarray, np.ndarray]:
    """(3, 3) share of conflicts the entrant won and their counts, by entrant bin (rows), circulating bin (cols)."""
    share, count = np.full((3, 3), np.nan), np.zeros((3, 3), dtype=int)
    e = np.digitize([c.entrant_aggressiveness for c in conflicts], BINS[1:-1])
    c_ = np.digitize([c.circulating_aggressiveness for c in conflicts], BINS[1:-1])
    first = np.array([c.entrant_first for c in conflicts], dtype=float)
    for i in range(3):
        for j in range(3):
            m = (e == i) & (c_ == j)
            count[i, j] = int(m.sum())
            if m.any():
                share[i, j] = float(first[m].mean())
    return share, count


def timid_yield_share(conflicts: list[Conflict]) -> float:
    yielded = [c.timid_yielded for c in conflicts if c.timid_yielded is not None]
    return float(np.mean(yielded)) if yielded else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_traffic_options(parser, "a learned-driver model (its traffic beside the rule-based one)")
    parser.add_argument("--scenario", default="train")
    parser.add_argument("--levels", nargs="+", default=["medium", "high"])
    parser.add_argument("--duration", type=float, default=3600.0, help="simulated seconds per level and seed")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "benchmarks")
    parser.add_argument("--name", default="negotiation", help="the report's file name in --out (.md and .png)")
    args = parser.parse_args()
    kinds = {"rule-based": None}
    drivers = learned_drivers(args)
    if drivers is not None:
        kinds["learned"] = drivers
    roundabout = make_scenario(args.scenario)
    found: dict[str, list[Conflict]] = {}
    for name, drivers in kinds.items():
        found[name] = [
            c
            for level in args.levels
            for seed in args.seeds
            for c in negotiations(roundabout, level, args.duration, seed=seed, drivers=drivers)
        ]
        print(f"{name}: {len(found[name])} conflicts", flush=True)
    command = command_line("negotiation.py", args, skip=("out",) + (("name",) if args.name == "negotiation" else ()))
    lines = [
        "# Negotiation at the conflict zones",
        "",
        f"{made_by(command)}; {args.scenario}, levels {', '.join(args.levels)}, {args.duration:.0f} simulated s "
        f"per level and seed, seeds {args.seeds}. A conflict: the first entrant of a queue within its decision "
        "distance of the yield line while a circulating vehicle is due at the conflict zone within 4 s; resolved "
        "by whichever front reaches the zone first.",
        "",
        table(
            ["passives", "conflicts", "entrant went first", "the less aggressive driver yielded"],
            [
                [
                    name,
                    len(cs),
                    f"{np.mean([c.entrant_first for c in cs]):.3f}" if cs else "-",
                    f"{timid_yield_share(cs):.3f}",
                ]
                for name, cs in found.items()
            ],
        ),
    ]
    for name, cs in found.items():
        share, count = entrant_first_grid(cs)
        rows = [
            [BIN_NAMES[i]] + [f"{share[i, j]:.2f} ({count[i, j]})" if count[i, j] else "-" for j in range(3)]
            for i in range(3)
        ]
        lines += [
            "",
            f"## {name}: share of conflicts the entrant won (conflicts), entrant's aggressiveness by row, "
            "circulating driver's by column",
            "",
            table(["entrant \\ circulating", *BIN_NAMES], rows),
        ]
    args.out.mkdir(parents=True, exist_ok=True)
    md = args.out / f"{args.name}.md"
    md.write_text("\n".join(lines) + "\n")
    png = plot(found, md.with_suffix(".png"))
    print(f"wrote {md} and {png}")


def plot(found: dict[str, list[Conflict]], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(found), figsize=(5.2 * len(found), 4.4), squeeze=False)
    for ax, (name, cs) in zip(axes[0], found.items()):
        share, count = entrant_first_grid(cs)
        image = ax.imshow(share, vmin=0.0, vmax=1.0, cmap="RdYlGn", origin="lower")
        for i in range(3):
            for j in range(3):
                if count[i, j]:
                    ax.text(j, i, f"{share[i, j]:.2f}\n({count[i, j]})", ha="center", va="center", fontsize=8)
        ax.set_xticks(range(3), ["timid", "middle", "aggressive"])
        ax.set_yticks(range(3), ["timid", "middle", "aggressive"])
        ax.set(xlabel="circulating driver", ylabel="entrant", title=f"{name}: entrant goes first")
        fig.colorbar(image, ax=ax, fraction=0.046)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


if __name__ == "__main__":
    main()
