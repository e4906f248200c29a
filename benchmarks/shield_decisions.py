"""Who holds the learned passives back at a busy entry: their policy or their shield.

At each decision of the capacity measurement (``benchmarks/traffic.py``: train's leg 0 saturated, the circulating
demand swept), for every entrant waiting at its yield line (not committed, its front within 4 m of the line,
slower than 1 m/s): the action its policy chose and the one its shield drove, by the time the most pressing
crossing vehicle needs to reach the entrant's conflict zone (the observation's ``other_time``; 0 while it is in
the zone).

    .venv/bin/python -m benchmarks.shield_decisions --passives models/passives_learned.zip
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
from hwround.traffic.drivers.learned import FEATURE_INDEX
from hwround.traffic.metrics import capacity_simulator, traffic_figures

#: Bins of the crossing vehicle's time to the zone (s); the last: none due within the observation's time scale.
LAG_BINS = (0.0, 3.0, 5.0, 7.0, np.inf)
LAG_NAMES = ("in the zone or < 3 s", "3-5 s", "5-7 s", ">= 7 s or none")
#: An entrant waiting at its line: front within this distance of it (m), slower than this (m/s).
AT_LINE, WAITING_SPEED = 4.0, 1.0


def at_the_line(sim, driver, warmup: float, duration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Run ``sim`` for ``warmup + duration`` s; per decision of a waiting entrant after the warm-up: the
    crossing vehicle's time to the zone (s), the action the policy chose, the action driven."""
    f, cfg = FEATURE_INDEX, driver.learned
    lags, chosen, driven = [], [], []
    while sim.time < warmup + duration:
        view = sim.driver_view()
        obs = driver.observe(view) if view.decide and sim.n and sim.time >= warmup else None
        ids = view.vehicles.id.copy()
        sim.step()
        if obs is None:
            continue
        to_line = obs[:, f["to_yield_line"]] * cfg.horizon
        waiting = (
            (obs[:, f["entering_zone"]] == 1.0)
            & (obs[:, f["committed"]] == 0.0)
            & (np.abs(to_line) < AT_LINE)
            & (obs[:, f["speed"]] * cfg.speed_scale < WAITING_SPEED)
        )
        for r in np.flatnonzero(waiting):
            now = sim.find_row(int(ids[r]))  # rows move when vehicles leave during the step
            if now is not None:
                lags.append(obs[r, f["other_time"]] * cfg.time_scale)
                chosen.append(driver.chosen[now])
                driven.append(driver.last_action[now])
    return np.array(lags), np.array(chosen, dtype=np.int64), np.array(driven, dtype=np.int64)


def accelerate_share(actions: np.ndarray) -> str:
    """Share of action 0 (accelerate) among ``actions``; '-' for none."""
    return f"{(actions == 0).mean():.3f}" if len(actions) else "-"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_traffic_options(parser, "a learned-driver model (required)")
    parser.add_argument("--demands", type=float, nargs="+", default=[400.0, 800.0, 1200.0], help="veh/h upstream")
    parser.add_argument("--duration", type=float, default=600.0, help="measured simulated seconds per demand")
    parser.add_argument("--warmup", type=float, default=120.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, help="also write the table to this markdown file")
    args = parser.parse_args()
    roundabout = make_scenario("train", args.seed)
    drivers = learned_drivers(args)
    if drivers is None:
        parser.error("--passives MODEL (a learned-driver model) is required")
    rows = []
    for k, demand in enumerate(args.demands):
        sim = capacity_simulator(roundabout, demand, seed=args.seed + k, drivers=drivers)
        lag, chosen, driven = at_the_line(sim, sim.policy, args.warmup, args.duration)
        fig = traffic_figures(sim.log, roundabout.n_legs, args.warmup, args.warmup + args.duration)
        bins = np.digitize(lag, LAG_BINS[1:-1])
        for b, name in enumerate(LAG_NAMES):
            sel = bins == b
            rows.append(
                [
                    f"{fig.circulating_flow[0]:.0f}",
                    f"{fig.entry_flow[0]:.0f}",
                    name,
                    int(sel.sum()),
                    accelerate_share(chosen[sel]),
                    accelerate_share(driven[sel]),
                ]
            )
    text = (
        f"# At the yield line of a busy entry: the policy's choice and the shield's (`{drivers.learned.model}`)\n\n"
        f"{made_by(command_line('shield_decisions.py', args))}: decisions of "
        f"entrants waiting at train's leg 0 (front within {AT_LINE:g} m of the line, slower than "
        f"{WAITING_SPEED:g} m/s), {args.duration:.0f} s after {args.warmup:.0f} s of warm-up per demand.\n\n"
        + table(
            [
                "circulating flow v_c (veh/h)",
                "entry flow (veh/h)",
                "crossing vehicle due at the zone in",
                "decisions",
                "policy chose accelerate",
                "driven: accelerate",
            ],
            rows,
        )
        + "\n"
    )
    print(text)
    if args.out:
        args.out.write_text(text)
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
