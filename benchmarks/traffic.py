"""Traffic figures of every scenario and level, and entry-capacity curves beside HCM 2010.

Per scenario and level: vehicles per hour through each entry, mean delay at the yield line (time from
arrival to the yield line beyond the free-flow time), the longest time a passive spent in the network,
passive-passive collisions and deadlocks. Then, per scenario, the capacity of leg 0 kept saturated against
the circulating flow in front of it, beside HCM 2010's c = 1130 exp(-0.001 v_c).

    .venv/bin/python -m benchmarks.traffic [--duration 1800] [--seed 0] [--out benchmarks/results/traffic.md]
    .venv/bin/python -m benchmarks.traffic --passives models/passives_learned.zip \
        --out out/studies/learned_passives/traffic_learned.md
"""

from __future__ import annotations

import argparse
from pathlib import Path

from benchmarks.report import command_line
from hwround.cli.options import add_traffic_options, learned_drivers
from hwround.outputs import made_by
from hwround.reporting import capacity_table, figures_table
from hwround.scenarios import make_scenario
from hwround.traffic.drivers.learned import shield_label
from hwround.traffic.metrics import capacity_curve, simulate_figures

CIRCULATING_DEMANDS = [0.0, 200.0, 400.0, 600.0, 800.0, 1000.0, 1200.0, 1500.0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=1800.0, help="measured simulated seconds per run")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--scenarios", nargs="+", default=["train", "campus"])
    parser.add_argument("--out", help="also write the tables to this markdown file")
    add_traffic_options(parser, "a learned-driver model: its traffic instead of the rule-based one")
    args = parser.parse_args()
    drivers = learned_drivers(args)

    sections = []
    results = []
    for name in args.scenarios:
        roundabout = make_scenario(name, args.seed)
        for level in roundabout.levels:
            results.append(
                (roundabout.name, level, simulate_figures(roundabout, level, args.duration, args.seed, drivers=drivers))
            )
    sections.append(
        f"## Flows and delays ({args.duration:.0f} s measured after 60 s warm-up, seed {args.seed})\n\n"
        + figures_table(results)
    )
    print(sections[-1], "\n", flush=True)
    for name in args.scenarios:
        roundabout = make_scenario(name, args.seed)
        points = capacity_curve(
            roundabout, CIRCULATING_DEMANDS, duration=args.duration, seed=args.seed, drivers=drivers
        )
        sections.append(f"## Entry capacity of leg 0, {roundabout.name}\n\n" + capacity_table(points))
        print(sections[-1], "\n", flush=True)
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        command = command_line("traffic.py", args)
        kind = (
            f"learned passives ({drivers.learned.model}{shield_label(drivers)})" if drivers else "rule-based passives"
        )
        Path(args.out).write_text(
            f"# Traffic figures: {kind}\n\n{made_by(command)}.\n\n" + "\n\n".join(sections) + "\n"
        )


if __name__ == "__main__":
    main()
