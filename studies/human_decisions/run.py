"""The real-data pipeline on the project's own data: a lanelet2 map and INTERACTION-format recordings made here,
since the INTERACTION dataset may not be redistributed.

    python -m studies.human_decisions.run   # then python -m studies.human_decisions --pack

1. writes the unseen ``campus`` roundabout as a lanelet2 map (``out/own_map/campus.osm``, projected as
   INTERACTION's maps);
2. records ``RECORDINGS`` sessions of ``MINUTES`` minutes of rule-based traffic on that map, each a track file in
   INTERACTION's format with its own clock and track ids from 1 (``out/own_map/campus_tracks_<n>.csv``, seeds
   0, 1, ...): the "recorded drivers" are the project's rule-based passives;
3. runs the human decision test on them (``hwround replay --baselines``) for the shipped agents, gap acceptance,
   the paper's rule and the test's baselines (constants, random at the base rate, the clock and the critical gap
   fitted on the other recordings), with videos of the worst-matched sequences, into
   the study's working copy (``out/studies/human_decisions/replay_own_map/``);
4. evaluates the shipped agent by the protocol on the map with synthetic traffic (``hwround evaluate --scenario
   out/own_map/campus.osm``) into ``out/studies/human_decisions/map_campus_protocol.*``.

Every step is an ``hwround`` command or a library call printed before it runs; a step whose output exists is
skipped. On the real data, run the same ``hwround replay`` / ``hwround evaluate`` commands with the dataset's map
and track files (docs/maps_and_replay.md).
"""

from __future__ import annotations

import shlex
from pathlib import Path

from hwround.cli import main as hwround
from hwround.replay import record_tracks, write_tracks
from hwround.scenarios import make_scenario
from hwround.scenarios.lanelet import export_lanelet_map
from hwround.traffic import TrafficSimulator
from studies.human_decisions import STUDY

OUT = Path("out/own_map")
POLICIES = ["models/train_da3c_scratch.zip", "gap:3", "gap:5", "rule:20"]
#: Recordings, the minutes of each, and the warm-up before each starts (s).
RECORDINGS, MINUTES, WARMUP = 4, 5, 60.0
DATA = Path(STUDY.data)
REPLAY = DATA / "replay_own_map"


def run(argv: list[str]) -> None:
    print("$ hwround " + shlex.join(argv), flush=True)
    if hwround(argv) != 0:
        raise SystemExit(f"failed: hwround {shlex.join(argv)}")


def main() -> None:
    osm = OUT / "campus.osm"
    print(f"export_lanelet_map(make_scenario('campus'), {str(osm)!r})")
    export_lanelet_map(make_scenario("campus"), osm)
    tracks = []
    for n in range(RECORDINGS):
        path = OUT / f"campus_tracks_{n}.csv"
        print(
            f"record_tracks(TrafficSimulator(<{osm}>, 'high', seed={n}), {MINUTES * 60}) after {WARMUP:g} s -> {path}"
        )
        sim = TrafficSimulator(make_scenario(osm), "high", seed=n)
        sim.run(WARMUP)
        write_tracks(record_tracks(sim, MINUTES * 60.0), path)
        tracks.append(str(path))
    if not (REPLAY / "replay.md").exists():
        run(
            ["replay", "--map", str(osm), "--tracks", *tracks, "--policy", *POLICIES, "--baselines"]
            + ["--aggressiveness", "0.5", "--video", "2", "--out", str(REPLAY)]
        )
    if not (DATA / "map_campus_protocol.md").exists():
        run(
            ["evaluate", "--policy", "models/train_da3c_scratch.zip", "gap:3", "--scenario", str(osm)]
            + ["--episodes", "300", "--out", str(DATA), "--name", "map_campus_protocol"]
        )


if __name__ == "__main__":
    main()
