"""The real-data pipeline on the project's own data: a lanelet2 map and an INTERACTION-format recording made here,
since the INTERACTION dataset may not be redistributed.

    python examples/replay_own_map.py

1. writes the unseen ``campus`` roundabout as a lanelet2 map (``out/own_map/campus.osm``, projected as
   INTERACTION's maps);
2. records 10 minutes of rule-based traffic on that map as a track file in INTERACTION's format
   (``out/own_map/campus_tracks.csv``): the "recorded drivers" are the project's rule-based passives;
3. runs the human decision test on it (``hwround replay``) for the shipped agents and the baselines, with videos of
   the worst-matched sequences, into ``results/replay_own_map/``;
4. evaluates the shipped agent by the protocol on the map with synthetic traffic (``hwround evaluate --scenario
   out/own_map/campus.osm``) into ``results/map_campus_protocol.*``.

Every step is an ``hwround`` command or a library call printed before it runs; on the real data, run the same
``hwround replay`` / ``hwround evaluate`` commands with the dataset's map and track files (see the README).
"""

from __future__ import annotations

import shlex
from pathlib import Path

from hwround.cli import main as hwround
from hwround.replay import record_tracks, write_tracks
from hwround.scenarios import make_scenario
from hwround.scenarios.lanelet import export_lanelet_map
from hwround.traffic import TrafficSimulator

OUT = Path("out/own_map")
POLICIES = ["models/train_da3c_anchored.zip", "models/train_da3c_styled.zip", "gap:3", "gap:5", "rule:20"]
#: Recorded minutes, and the warm-up before the recording starts (s).
MINUTES, WARMUP = 10, 60.0


def run(argv: list[str]) -> None:
    print("$ hwround " + shlex.join(argv), flush=True)
    if hwround(argv) != 0:
        raise SystemExit(f"failed: hwround {shlex.join(argv)}")


def main() -> None:
    osm = OUT / "campus.osm"
    print(f"export_lanelet_map(make_scenario('campus'), {str(osm)!r})")
    export_lanelet_map(make_scenario("campus"), osm)
    tracks = OUT / "campus_tracks.csv"
    print(f"record_tracks(TrafficSimulator(<{osm}>, 'high', seed=0), {MINUTES * 60}) after {WARMUP:g} s -> {tracks}")
    sim = TrafficSimulator(make_scenario(osm), "high", seed=0)
    sim.run(WARMUP)
    write_tracks(record_tracks(sim, MINUTES * 60.0), tracks)
    run(
        ["replay", "--map", str(osm), "--tracks", str(tracks), "--policy", *POLICIES]
        + ["--aggressiveness", "-1", "0.5", "1", "--video", "2", "--out", "results/replay_own_map"]
    )
    run(
        ["evaluate", "--policy", POLICIES[0], "gap:3", "--scenario", str(osm), "--episodes", "300"]
        + ["--out", "results", "--name", "map_campus_protocol"]
    )


if __name__ == "__main__":
    main()
