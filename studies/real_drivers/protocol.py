"""The paper's protocol on the real maps with their calibrated passives: does an agent stay skilled there?

    python -m studies.real_drivers.protocol --interaction DIR [--episodes 200] [--work out/real_drivers]

Each calibrated scenario (``studies/real_drivers/scenarios/<code>_calibrated.yaml``, the map's geometry with the
passives fitted to its development recordings) is evaluated at every level for :data:`POLICIES` (the agents,
gap:5 and the oracle beside them), ``--episodes`` per level, seed :data:`SEED`; the summaries go to
``--work/<map>/protocol.json`` and the study's report reads them (its section "The protocol on the real maps").
Only the maps are read, never a track file.
"""

from __future__ import annotations

import argparse
import json
import os
from dataclasses import asdict
from pathlib import Path

from hwround.outputs import atomic_write_text
from studies.real_drivers.calibrate import SCENARIO_DIR, short_name
from studies.real_drivers.report import DATA_VARIABLE, DEVELOPMENT, PROTOCOL_FILE

#: The policies evaluated on each calibrated map.
POLICIES = ("models/real_maps_calibrated_da3c.zip", "models/real_maps_da3c.zip", "gap:5", "oracle")
#: The protocol's seed (the project's default).
SEED = 0


def run_map(name: str, work: Path, episodes: int, policies=POLICIES, workers: int = 1) -> dict:
    """The protocol on map ``name``'s calibrated scenario; kept in ``work/<name>/protocol.json``."""
    from hwround.evaluation import evaluate

    scenario = SCENARIO_DIR / f"{short_name(name)}_calibrated.yaml"
    summaries, _ = evaluate(
        list(policies), scenario=str(scenario), episodes=episodes, workers=workers, seed=SEED, batch=8
    )
    out = {
        "scenario": str(scenario.relative_to(SCENARIO_DIR.parents[2])),
        "episodes": episodes,
        "seed": SEED,
        "summary": [asdict(s) for s in summaries],
    }
    atomic_write_text(work / name / PROTOCOL_FILE, json.dumps(out, indent=1))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m studies.real_drivers.protocol", description=__doc__.split("\n")[0])
    parser.add_argument("--interaction", default=os.environ.get(DATA_VARIABLE), help=f"the dataset (${DATA_VARIABLE})")
    parser.add_argument("--work", default="out/real_drivers", help="where each map's summary is kept")
    parser.add_argument("--episodes", type=int, default=200, help="episodes per level and policy")
    parser.add_argument("--workers", type=int, default=1)
    codes = {short_name(n): n for n in DEVELOPMENT}
    parser.add_argument("--maps", nargs="+", choices=sorted(codes), default=["SR", "FT", "EP"])
    parser.add_argument("--policies", nargs="+", default=list(POLICIES))
    args = parser.parse_args(argv)
    if not args.interaction:
        parser.error(f"--interaction DIR (or ${DATA_VARIABLE}): a copy of the INTERACTION dataset is needed")
    os.environ[DATA_VARIABLE] = str(args.interaction)  # the calibrated scenarios name their maps interaction:<map>
    for code in args.maps:
        result = run_map(codes[code], Path(args.work), args.episodes, args.policies, args.workers)
        print(f"{code}: {[(s['policy'], s['level'], s['reaches'], s['crashes']) for s in result['summary']]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
