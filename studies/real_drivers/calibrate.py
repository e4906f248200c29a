"""Passives calibrated to a real map: a driver style whose traffic measures match the recorded drivers'.

    python -m studies.real_drivers.calibrate --interaction DIR [--maps SR FT EP] [--work out/real_drivers]

For each map, the development recordings' measures (:mod:`hwround.replay.calibration`: follow-up headway,
approach speed, ring speed, entry time) are the target; the project's rule drivers on the same map are simulated
(:data:`FIT_MINUTES` at the map's ``high`` level, seed :data:`FIT_SEED`) under a driver style, and the style's
score is the mean two-sample KS distance over the measures both sides hold at least :data:`MIN_SAMPLES` of. The
style is searched by coordinate descent over scale factors (:data:`FACTORS`) of the driver parameters that set
those measures (:data:`PARAMETERS`, each pair scaled as a whole, so the aggressiveness spread is kept), two passes.

Written: ``studies/real_drivers/scenarios/<map>_calibrated.yaml`` (the map with its default levels and the fitted
``drivers:`` style: a scenario any command can name), and ``--work/<map>/calibrated.json`` (the search and a
validation: the default and the fitted style simulated again on an unseen seed, :data:`CHECK_SEED`, for
:data:`CHECK_MINUTES`, each measure's KS distance to the recordings). Only aggregate figures leave ``--work``.
"""

from __future__ import annotations

import argparse
import json
import os
from dataclasses import replace
from pathlib import Path

import numpy as np

from hwround.config import CONFIG_DIR, load_scenario_config, load_yaml
from hwround.config.loader import INTERACTION_PREFIX, MAP_DEFAULTS
from hwround.outputs import atomic_write_text
from studies.real_drivers.report import DATA_VARIABLE, DEVELOPMENT, development_files

#: The driver parameters searched (each a pair over aggressiveness, scaled as a whole) and what each mostly sets.
PARAMETERS = {
    "target_speed": "approach speed",
    "lateral_acceleration": "ring speed (curve speed sqrt(a / kappa))",
    "critical_gap": "entry time (how long an entrant waits for a gap)",
    "time_headway": "follow-up headway (IDM's desired headway of a queue discharging)",
}
#: The range each parameter's overall factor is kept in: drivers a person would believe (the target speed at most
#: 1.3 x 13.9 m/s, 65 km/h; a critical gap of 1.6-8.8 s; a headway of 0.45-3.6 s).
BOUNDS = {
    "target_speed": (0.7, 1.3),
    "lateral_acceleration": (0.5, 1.5),
    "critical_gap": (0.5, 1.6),
    "time_headway": (0.5, 2.0),
}
#: The scale factors tried for one parameter while the others stay (1.0: the current value).
FACTORS = (0.7, 0.85, 1.15, 1.3)
#: Passes of the coordinate descent.
PASSES = 2
#: The search's simulation (minutes after a warm-up of WARMUP s, seed) and the validation's (unseen seed).
FIT_MINUTES, FIT_SEED, CHECK_MINUTES, CHECK_SEED, WARMUP, LEVEL = 20.0, 0, 30.0, 1, 60.0, "high"
#: A measure enters the score when both samples hold at least this many values.
MIN_SAMPLES = 20
#: Where the fitted scenarios are written (tracked: they hold parameters, no recorded data).
SCENARIO_DIR = Path(__file__).parent / "scenarios"


def short_name(name: str) -> str:
    """``DR_USA_Roundabout_SR`` -> ``SR``."""
    return name.rsplit("_", 1)[-1]


def recorded_measures(root: Path, name: str) -> dict[str, np.ndarray]:
    """The development recordings' measures of map ``name``."""
    from hwround.replay import load_tracks, match_tracks
    from hwround.replay.calibration import measure
    from hwround.scenarios import make_scenario

    roundabout = make_scenario(load_scenario_config(root / "maps" / f"{name}.osm"))
    files = development_files(root, name, DEVELOPMENT[name])
    return measure(roundabout, match_tracks(roundabout, [t for f in files for t in load_tracks(f)]))


def simulated_measures(map_path: Path, style: dict, minutes: float, seed: int) -> dict[str, np.ndarray]:
    """The measures of the rule drivers under ``style`` (DriverConfig keys) on the map, ``minutes`` at LEVEL."""
    from hwround.replay import match_tracks, record_tracks
    from hwround.replay.calibration import measure
    from hwround.scenarios import make_scenario
    from hwround.traffic import TrafficSimulator

    config = replace(load_scenario_config(map_path), drivers=dict(style) or None)
    roundabout = make_scenario(config)
    sim = TrafficSimulator(roundabout, LEVEL, seed=seed)
    sim.run(WARMUP)
    return measure(roundabout, match_tracks(roundabout, record_tracks(sim, minutes * 60.0)))


def distances(real: dict[str, np.ndarray], ours: dict[str, np.ndarray]) -> dict[str, float | None]:
    """Each measure's KS distance (None: a side with fewer than MIN_SAMPLES values)."""
    from hwround.replay.calibration import ks_two_sample

    out: dict[str, float | None] = {}
    for key, a in real.items():
        b = ours[key]
        out[key] = ks_two_sample(a, b).distance if min(len(a), len(b)) >= MIN_SAMPLES else None
    return out


def score(d: dict[str, float | None]) -> float:
    """The mean KS distance over the measures that count (1.0 when none does)."""
    counted = [v for v in d.values() if v is not None]
    return float(np.mean(counted)) if counted else 1.0


def styled(scales: dict[str, float]) -> dict[str, list[float]]:
    """The driver style of ``scales``: each parameter's default pair times its factor (rounded for the YAML)."""
    from hwround.config.schema import DriverConfig

    default = DriverConfig()
    return {k: [round(v * f, 3) for v in getattr(default, k)] for k, f in scales.items() if f != 1.0}


def fit(real: dict[str, np.ndarray], map_path: Path, log=print) -> tuple[dict[str, float], list[dict]]:
    """Coordinate descent over PARAMETERS' factors within BOUNDS; returns the best factors and every evaluation."""
    scales = dict.fromkeys(PARAMETERS, 1.0)
    history: list[dict] = []
    scores: dict[tuple, float] = {}

    def evaluate(candidate: dict[str, float]) -> float:
        key = tuple(candidate.values())
        if key not in scores:  # the second pass meets the first's candidates again
            d = distances(real, simulated_measures(map_path, styled(candidate), FIT_MINUTES, FIT_SEED))
            scores[key] = score(d)
            history.append({"scales": dict(candidate), "distances": d, "score": scores[key]})
            log(f"  {candidate} -> {scores[key]:.3f}")
        return scores[key]

    best = evaluate(scales)
    for _ in range(PASSES):
        for name in PARAMETERS:
            low, high = BOUNDS[name]
            for factor in FACTORS:
                candidate = {**scales, name: round(min(max(scales[name] * factor, low), high), 4)}
                got = evaluate(candidate)
                if got < best:
                    best, scales = got, candidate
    return scales, history


def scenario_yaml(name: str, style: dict[str, list[float]], command: str) -> str:
    """The calibrated scenario: the map's defaults (levels, time limit, road lengths) with its fitted style."""
    import yaml

    data = {**load_yaml(CONFIG_DIR / MAP_DEFAULTS)}
    data.update(
        name=f"{short_name(name)}_calibrated",
        description=f"{name} with the rule drivers calibrated to its development recordings",
        map=f"{INTERACTION_PREFIX}{name}",
        drivers=style,
    )
    head = (
        f"# {name} (a copy of the INTERACTION dataset in $HWROUND_INTERACTION) with passives calibrated to its\n"
        f"# development recordings: written by\n#   {command}\n"
    )
    return head + yaml.safe_dump(data, sort_keys=False)


def calibrate_map(root: Path, name: str, work: Path, command: str) -> dict:
    """Fit, validate and write one map's calibrated scenario; returns the kept JSON."""
    print(f"{name}: recorded measures")
    real = recorded_measures(root, name)
    map_path = root / "maps" / f"{name}.osm"
    scales, history = fit(real, map_path)
    style = styled(scales)
    check = {}
    for label, candidate in (("default", {}), ("calibrated", style)):
        ours = simulated_measures(map_path, candidate, CHECK_MINUTES, CHECK_SEED)
        check[label] = {
            "distances": distances(real, ours),
            "n": {k: len(v) for k, v in ours.items()},
            "median": {k: float(np.median(v)) if len(v) else None for k, v in ours.items()},
        }
    out = {
        "map": name,
        "scales": scales,
        "style": style,
        "search": history,
        "recorded": {k: {"n": len(v), "median": float(np.median(v)) if len(v) else None} for k, v in real.items()},
        "check": check,
        "check_seed": CHECK_SEED,
        "check_minutes": CHECK_MINUTES,
    }
    atomic_write_text(work / name / "calibrated.json", json.dumps(out, indent=1))
    atomic_write_text(SCENARIO_DIR / f"{short_name(name)}_calibrated.yaml", scenario_yaml(name, style, command))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m studies.real_drivers.calibrate", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--interaction", default=os.environ.get(DATA_VARIABLE), help=f"the dataset (${DATA_VARIABLE})")
    parser.add_argument("--work", default="out/real_drivers", help="per-map search and validation (not committed)")
    codes = {short_name(n): n for n in DEVELOPMENT}
    parser.add_argument("--maps", nargs="+", choices=sorted(codes), default=["SR", "FT", "EP"])
    args = parser.parse_args(argv)
    if not args.interaction:
        parser.error(f"--interaction DIR (or ${DATA_VARIABLE}): a copy of the INTERACTION dataset is needed")
    command = f"python -m studies.real_drivers.calibrate --interaction ${DATA_VARIABLE} --maps {' '.join(args.maps)}"
    for code in args.maps:
        result = calibrate_map(Path(args.interaction), codes[code], Path(args.work), command)
        print(f"{code}: scales {result['scales']}; check {result['check']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
