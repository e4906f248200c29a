"""Drivers who enter while a crossing vehicle is about to reach their conflict zone: per entry, how soon it
arrives, predicted at its speed (what the simulator's gap rules read) and as recorded (when its front really
reached the zone), and how fast it drove.

    python -m studies.real_drivers.arrivals --interaction DIR --map DR_USA_Roundabout_FT [--files 0 1 2 3]

Only development files (``studies.real_drivers.report.DEVELOPMENT``); the output is aggregate (per entry).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

from hwround.outputs import made_by
from hwround.reporting import table
from studies.real_drivers.report import DATA_VARIABLE, DEVELOPMENT, development_files

#: A crossing vehicle due at the zone within this (s), with the zone empty: the frames looked at.
SOON = 3.0


def soon_arrivals(root: Path, name: str, numbers) -> dict[int, list[tuple[float, float, float, bool]]]:
    """Per entry, each frame of a sequence at which the zone is empty and a crossing vehicle is due within
    :data:`SOON`: (predicted arrival, recorded arrival, its speed, the driver entered)."""
    from hwround.config import load_scenario_config
    from hwround.replay import ReplayInsertionEnv, load_tracks, match_tracks
    from hwround.replay.decisions import find_sequences
    from hwround.scenarios import make_scenario
    from hwround.traffic.view import arrival_times

    config = load_scenario_config(str(root / "maps" / f"{name}.osm"))
    roundabout = make_scenario(config)
    out: dict[int, list] = {}
    for path in development_files(root, name, numbers):
        recorded = match_tracks(roundabout, load_tracks(path))
        sequences, _ = find_sequences(roundabout, recorded)
        env = ReplayInsertionEnv(recorded, {"task": {"scenario": str(root / "maps" / f"{name}.osm")}})
        for seq in sequences:
            env.start(seq.vehicle, seq.times[0], 0.5)
            sim, entry, me = env.sim, seq.entry, env.actives[0].vehicle_id
            for enter in seq.human_enters:
                live, t = sim.live(), sim.table
                start, end = t.span_start[live.route, entry], t.span_end[live.route, entry]
                crosses = np.isfinite(start) & ~t.span_entering[live.route, entry]
                crosses[sim.row_of(me)] = False
                front, rear = sim.view.front, live.s - live.length / 2
                inside = crosses & (front > start) & (rear < end)
                due = np.where(crosses & (front <= start), arrival_times(start - front, live.v), np.inf)
                if not inside.any() and due.min() < SOON:
                    row = int(due.argmin())
                    k = env.recorded_index(int(live.id[row]))
                    if k is not None:
                        other = recorded[k]
                        fronts = other.s + other.track.length / 2
                        now = env.recording_time()
                        real = float(np.interp(start[row], fronts, other.track.t)) - now
                        out.setdefault(entry, []).append((float(due[row]), real, float(live.v[row]), bool(enter)))
                env.step(1)
    return out


def markdown(found: dict[int, list]) -> str:
    rows = []
    for entry, frames in sorted(found.items()):
        a = np.array(frames, dtype=float)
        for label, mask in (("stay", a[:, 3] == 0), ("enter", a[:, 3] == 1)):
            if mask.any():
                m = a[mask]
                rows.append([entry, label, int(mask.sum()), *(f"{np.median(m[:, c]):.1f}" for c in range(3))])
    head = ["entry", "decision", "frames", "predicted arrival (s)", "recorded arrival (s)", "its speed (m/s)"]
    return table(head, rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m studies.real_drivers.arrivals", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--interaction", default=os.environ.get(DATA_VARIABLE))
    parser.add_argument("--map", required=True, choices=sorted(DEVELOPMENT))
    parser.add_argument("--files", nargs="+", type=int, help="development file numbers (default: all of the map's)")
    args = parser.parse_args(argv)
    if not args.interaction or not Path(args.interaction).is_dir():
        parser.error(f"--interaction DIR (or ${DATA_VARIABLE}): a copy of the INTERACTION dataset is needed")
    numbers = DEVELOPMENT[args.map]
    if args.files:
        outside = sorted(set(args.files) - set(numbers))
        if outside:
            parser.error(
                f"--files {outside} are not development files of {args.map} ({numbers.start}-{numbers.stop - 1})"
            )
        numbers = sorted(args.files)
    command = f"python -m studies.real_drivers.arrivals --interaction ${DATA_VARIABLE} --map {args.map}"
    command += "" if not args.files else " --files " + " ".join(map(str, numbers))
    print(f"{made_by(command)}.\n")
    print(markdown(soon_arrivals(Path(args.interaction), args.map, numbers)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
