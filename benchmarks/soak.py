"""The safety soak of the test suite, with its figures printed: simulated minutes, passive-passive collisions,
deadlocks, and the longest time any passive spent in the network (bound: SimulationConfig.max_lifetime).

    .venv/bin/python -m benchmarks.soak                                          # the rule-based passives
    .venv/bin/python -m benchmarks.soak --passives models/passives_learned.zip    # the learned ones
    .venv/bin/python -m benchmarks.soak --passives models/passives_learned.zip \
        --set task.drivers.learned.shield.enabled=false                           # ... without their shield
"""

from __future__ import annotations

import argparse
import functools
import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor

from hwround.cli.options import add_traffic_options, learned_drivers
from hwround.config import SimulationConfig
from hwround.reporting import table
from hwround.traffic.drivers.learned import shield_label
from hwround.traffic.metrics import SOAK_JOBS, soak_run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_traffic_options(parser, "a learned-driver model: soak its traffic instead of the rule-based one")
    args = parser.parse_args()
    drivers = learned_drivers(args)
    print(f"passives: {'learned, ' + drivers.learned.model if drivers else 'rule-based'}{shield_label(drivers)}")
    with ProcessPoolExecutor(max_workers=2, mp_context=mp.get_context("forkserver")) as pool:
        results = list(pool.map(functools.partial(soak_run, drivers=drivers), SOAK_JOBS))
    rows = [
        [
            r.scenario,
            r.level,
            r.seed,
            r.simulated / 60.0,
            r.finished,
            len(r.collisions),
            len(r.deadlocks),
            r.max_in_system,
            "-" if r.overridden is None else f"{r.overridden:.3f}",
        ]
        for r in results
    ]
    print(
        table(
            [
                "scenario",
                "level",
                "seed",
                "minutes",
                "passives",
                "collisions",
                "deadlocks",
                "longest stay (s)",
                "shield share",
            ],
            rows,
        )
    )
    print(
        f"\ntotal {sum(r.simulated for r in results) / 60.0:.0f} simulated minutes; "
        f"{sum(len(r.collisions) for r in results)} collisions; {sum(len(r.deadlocks) for r in results)} deadlocks; "
        f"longest stay {max(r.max_in_system for r in results):.1f} s (bound {SimulationConfig().max_lifetime:.0f} s)"
    )


if __name__ == "__main__":
    main()
