"""The human decision test on the INTERACTION roundabouts' *development* recordings, per map and pooled.

    python -m studies.real_drivers --interaction DIR [--work out/real_drivers] [--out studies/real_drivers]

``DIR`` is a copy of the dataset in its own layout (``maps/<map>.osm``, ``recorded_trackfiles/<map>/
vehicle_tracks_NNN.csv``; ``$HWROUND_INTERACTION`` when ``--interaction`` is not given). Only the development
files are read (:data:`DEVELOPMENT`); the others are held out, and no command of this study opens them. Each map
runs ``hwround replay`` (its census, the policies, the baselines fitted on the other recordings of the map) into
``--work`` (per-vehicle frames: never committed, the dataset's licence forbids redistribution); the report
(``--out``/README.md) holds aggregate figures only: the census per map, and each policy's scores per map and
pooled over the maps (every sequence of every map, one bootstrap over vehicles). A map that does not load is
named with its error.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
from pathlib import Path

import numpy as np

from hwround.cli import main as hwround
from hwround.outputs import atomic_write_text, made_by
from hwround.replay.decisions import ReplayResult
from hwround.reporting import table
from studies.real_drivers.ceiling import HEAD as CEILING_HEAD
from studies.real_drivers.ceiling import ceiling_rows

#: The development recordings (file numbers) of each public roundabout; the rest are held out.
DEVELOPMENT = {
    "DR_USA_Roundabout_SR": range(0, 5),
    "DR_USA_Roundabout_FT": range(0, 20),
    "DR_USA_Roundabout_EP": range(0, 4),
    "DR_CHN_Roundabout_LN": range(0, 3),
}
#: The policies beside the test's baselines.
POLICIES = ("gap:3", "models/train_da3c_scratch.zip")
#: The aggressiveness the agent is asked at (the paper's middle pairing, profile >= 50 %).
AGGRESSIVENESS = 0.5
DATA_VARIABLE = "HWROUND_INTERACTION"


def development_files(root: Path, name: str, numbers: range) -> list[Path]:
    """The development track files of map ``name`` under ``root`` (only those: a held-out file is never listed)."""
    folder = root / "recorded_trackfiles" / name
    return [
        folder / f"vehicle_tracks_{k:03d}.csv" for k in numbers if (folder / f"vehicle_tracks_{k:03d}.csv").is_file()
    ]


def replay_map(root: Path, name: str, numbers: range, work: Path, policies=POLICIES) -> dict:
    """Run the test on one map's development files into ``work/<name>``; returns its replay.json, or
    ``{"error": ...}`` when the map does not load or holds no sequence."""
    tracks = development_files(root, name, numbers)
    osm = root / "maps" / f"{name}.osm"
    out = work / name
    if not osm.is_file() or not tracks:
        return _failed(out, f"no map {osm.name} or no development track file of it in the dataset")
    argv = ["replay", "--map", str(osm), "--tracks", *map(str, tracks), "--policy", *policies]
    argv += ["--aggressiveness", f"{AGGRESSIVENESS:g}", "--baselines", "--out", str(out), "--no-progress", "--force"]
    print("hwround " + shlex.join(argv))
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        rc = hwround(argv)
    if rc != 0:  # the command's own error line, without the dataset's path
        last = err.getvalue().strip().splitlines()[-1] if err.getvalue().strip() else f"exit {rc}"
        return _failed(out, last.replace(str(root), "$HWROUND_INTERACTION"))
    (out / ERROR_FILE).unlink(missing_ok=True)
    return json.loads((out / "replay.json").read_text())


#: The simulated side of the traffic comparison: the map's level, its minutes (after a warm-up of WARMUP s), seed.
SIM_LEVEL, SIM_MINUTES, SIM_WARMUP, SIM_SEED = "high", 30.0, 60.0, 0
CALIBRATION_FILE = "calibration.json"


def traffic_map(root: Path, name: str, numbers: range, work: Path) -> dict:
    """What drivers do on one map (:mod:`hwround.replay.calibration`), recorded (the development files) against
    simulated (the project's passives on the same map, :data:`SIM_LEVEL`, :data:`SIM_MINUTES`): per measure the
    samples' sizes, medians and KS distance. Kept in ``work/<name>/calibration.json``."""
    from hwround.config import load_scenario_config
    from hwround.replay import load_tracks, match_tracks, record_tracks
    from hwround.replay.calibration import ks_two_sample, measure
    from hwround.scenarios import make_scenario
    from hwround.traffic import TrafficSimulator

    osm = root / "maps" / f"{name}.osm"
    roundabout = make_scenario(load_scenario_config(str(osm)))
    recorded = match_tracks(roundabout, [t for f in development_files(root, name, numbers) for t in load_tracks(f)])
    sim = TrafficSimulator(roundabout, SIM_LEVEL, seed=SIM_SEED)
    sim.run(SIM_WARMUP)
    simulated = match_tracks(roundabout, record_tracks(sim, SIM_MINUTES * 60.0))
    real, ours = measure(roundabout, recorded), measure(roundabout, simulated)
    rows = {}
    for key in real:
        a, b = real[key], ours[key]
        ks = ks_two_sample(a, b) if len(a) and len(b) else None
        rows[key] = {
            "recorded": {"n": len(a), "median": float(np.median(a)) if len(a) else None},
            "simulated": {"n": len(b), "median": float(np.median(b)) if len(b) else None},
            "ks_distance": None if ks is None else ks.distance,
            "ks_p": None if ks is None else ks.p_value,
        }
    out = {"level": SIM_LEVEL, "minutes": SIM_MINUTES, "measures": rows}
    atomic_write_text(work / name / CALIBRATION_FILE, json.dumps(out))
    return out


def _median(side: dict) -> str:
    return "—" if side["median"] is None else f"{side['median']:.2f}"


def traffic_table(calibrations: dict[str, dict]) -> str:
    """The traffic comparison of every map as one table."""
    rows = []
    for name, cal in calibrations.items():
        for key, r in cal["measures"].items():
            ks = "—" if r["ks_distance"] is None else f"{r['ks_distance']:.2f} (p {r['ks_p']:.2g})"
            rows.append(
                [
                    name,
                    key,
                    r["recorded"]["n"],
                    _median(r["recorded"]),
                    r["simulated"]["n"],
                    _median(r["simulated"]),
                    ks,
                ]
            )
    head = ["map", "measure", "recorded n", "recorded median", "simulated n", "simulated median", "KS distance"]
    return table(head, rows)


#: What ``python -m studies.real_drivers.calibrate`` keeps per map in ``--work`` (its search and validation).
CALIBRATED_FILE = "calibrated.json"


def kept_calibrated(work: Path, name: str) -> dict | None:
    path = work / name / CALIBRATED_FILE
    return json.loads(path.read_text()) if path.is_file() else None


def _ks(value: float | None) -> str:
    return "—" if value is None else f"{value:.2f}"


def calibrated_table(calibrated: dict[str, dict]) -> str:
    """Per map and measure: the recorded median, then the default and the calibrated passives' median and KS
    distance to the recordings, both simulated on the validation seed (not the search's)."""
    rows = []
    for name, cal in calibrated.items():
        for key, recorded in cal["recorded"].items():
            row = [name, key, recorded["n"], _median(recorded)]
            for label in ("default", "calibrated"):
                side = cal["check"][label]
                median = side["median"][key]
                row += ["—" if median is None else f"{median:.2f}", _ks(side["distances"][key])]
            rows.append(row)
        means = [
            np.mean([v for v in cal["check"][label]["distances"].values() if v is not None] or [np.nan])
            for label in ("default", "calibrated")
        ]
        rows.append([name, "mean KS distance", "", "", "", f"{means[0]:.2f}", "", f"{means[1]:.2f}"])
    head = ["map", "measure", "recorded n", "recorded median", "default median", "default KS"]
    return table([*head, "calibrated median", "calibrated KS"], rows)


def style_table(calibrated: dict[str, dict]) -> str:
    """The fitted style of every map: each searched parameter's factor on the default pair, and the pair."""
    rows = []
    for name, cal in calibrated.items():
        for key, factor in cal["scales"].items():
            pair = cal["style"].get(key)
            rows.append([name, key, f"{factor:g}", "default" if pair is None else f"({pair[0]:g}, {pair[1]:g})"])
    return table(["map", "parameter", "factor", "pair (aggressiveness 0, 1)"], rows)


#: What ``python -m studies.real_drivers.protocol`` keeps per map in ``--work``, and the targets it is read for
#: (an agent stays skilled on each real map: at every level, reach and crash rates).
PROTOCOL_FILE = "protocol.json"
TARGET_REACH, TARGET_CRASH = 0.95, 0.01


def kept_protocol(work: Path, name: str) -> dict | None:
    path = work / name / PROTOCOL_FILE
    return json.loads(path.read_text()) if path.is_file() else None


def protocol_table(protocols: dict[str, dict]) -> str:
    """Per map, policy and level: reach / crash / time-over, and for each model whether it meets the targets at
    every level of that map (computed from the rows)."""
    rows = []
    for name, kept in protocols.items():
        by_policy: dict[str, list[dict]] = {}
        for s in kept["summary"]:
            by_policy.setdefault(s["policy"], []).append(s)
        for policy, summaries in by_policy.items():
            levels = [s for s in summaries if s["level"] != "mean"]
            verdict = ""
            if policy.endswith(".zip"):
                ok = all(s["reaches"] >= TARGET_REACH and s["crashes"] <= TARGET_CRASH for s in levels)
                verdict = _met(ok)
            for s in summaries:
                rows.append(
                    [
                        name,
                        policy,
                        s["level"],
                        s["episodes"],
                        f"{s['reaches']:.3f}",
                        f"{s['crashes']:.3f}",
                        f"{s['time_overs']:.3f}",
                        verdict if s["level"] == "mean" else "",
                    ]
                )
    head = ["map", "policy", "level", "episodes", "reach", "crash", "time-over"]
    return table([*head, f"reach >= {TARGET_REACH:g} and crash <= {TARGET_CRASH:g} at every level"], rows)


#: Where a map's failure is kept in ``--work`` (so ``--report-only`` rebuilds the report from it).
ERROR_FILE = "error.json"


def _failed(out: Path, error: str) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / ERROR_FILE, json.dumps({"error": error}))
    return {"error": error}


def kept_calibration(work: Path, name: str) -> dict | None:
    path = work / name / CALIBRATION_FILE
    return json.loads(path.read_text()) if path.is_file() else None


def kept_result(work: Path, name: str) -> dict:
    """A map's result as the last run left it in ``work`` (its replay.json, or its error)."""
    for file in (ERROR_FILE, "replay.json"):
        if (work / name / file).is_file():
            return json.loads((work / name / file).read_text())
    raise FileNotFoundError(f"{work / name} holds no result of the study: run it without --report-only")


def _rows(data: dict) -> dict[str, ReplayResult]:
    """The results of one map's replay.json by policy name, rebuilt to be pooled."""
    out = {}
    for r in data["results"]:
        if r["reference"] != "recorded drivers":
            continue
        result = ReplayResult(r["policy"], r["aggressiveness"], r["reference"])
        for row in r["per_sequence"]:
            result.add(row)
        out[r["policy"]] = result
    return out


def _score_row(label: str, result: ReplayResult) -> list:
    s = result.scores()
    low, high = s["balanced_accuracy_interval"]
    return [
        label,
        result.sequences,
        result.frames,
        f"{s['balanced_accuracy']:.3f} [{low:.2f}, {high:.2f}]",
        f"{s['kappa']:.3f}",
        f"{s['go_time_median_abs_error']:.1f}",
        f"{s['premature']:.3f}",
        f"{s['reference_premature']:.3f}",
    ]


SCORE_HEAD = [
    "policy",
    "sequences",
    "frames",
    "balanced accuracy [95 % CI]",
    "kappa",
    "go-time median error (s)",
    "premature enter",
    "recorded drivers' premature enter",
]
CENSUS_KEYS = ("vehicles", "on_routes", "sequences", "rolls_through", "waits_for_unrecorded", "stay_frames")


SITUATIONS = ("occupied", "arrival < 3 s", "arrival 3-10 s", "free")
SITUATION_HEAD = ["map", *(f"stay: {k}" for k in SITUATIONS), *(f"enter: {k}" for k in SITUATIONS)]


def situation(arrival: float | None, clearing: float | None) -> str:
    """The conflict zone at one frame (JSON's null: inf): occupied, a vehicle due within 3 s, 3-10 s, free."""
    arrival = float("inf") if arrival is None else arrival
    if clearing is None or clearing > 0.0:
        return SITUATIONS[0]
    return SITUATIONS[1] if arrival < 3.0 else SITUATIONS[2] if arrival < 10.0 else SITUATIONS[3]


#: A go-to-line time longer than this (s) is a creep, not an entry from a stop.
CREEP_SECONDS = 4.0


def go_to_line(data: dict) -> list:
    """One map's sequences, the median and 90th percentile of the time from the recorded go instant to the line
    (its enter frames), and the share longer than :data:`CREEP_SECONDS`."""
    row = next(r for r in data["results"] if r["policy"] == "wait" and r["reference"] == "recorded drivers")
    seconds = []
    for seq in row["per_sequence"]:
        times = [t for t, enter in zip(seq["times"], seq["human_enters"]) if enter]
        if times:
            seconds.append(times[-1] - times[0] + (times[1] - times[0] if len(times) > 1 else 0.0))
    if not seconds:
        return [0, "—", "—", "—"]
    share = float(np.mean(np.array(seconds) > CREEP_SECONDS))
    return [len(seconds), f"{np.median(seconds):.1f}", f"{np.percentile(seconds, 90):.1f}", f"{share:.2f}"]


def situations(data: dict) -> list[str]:
    """Of one map's stay frames and of its enter frames, the share in each :data:`SITUATIONS` (read from the
    ``wait`` row: the ego is held at its recorded poses whatever the policy, so every row saw the same)."""
    row = next(r for r in data["results"] if r["policy"] == "wait" and r["reference"] == "recorded drivers")
    counts = {(enter, k): 0 for enter in (False, True) for k in SITUATIONS}
    for seq in row["per_sequence"]:
        for enter, a, c in zip(seq["human_enters"], seq["arrivals"], seq["clearings"]):
            counts[enter, situation(a, c)] += 1
    out = []
    for enter in (False, True):
        total = sum(counts[enter, k] for k in SITUATIONS) or 1
        out += [f"{counts[enter, k] / total:.2f}" for k in SITUATIONS]
    return out


def enter_rates(data: dict, policy: str) -> list[str]:
    """How often ``policy`` says enter on one map's stay frames and on its enter frames, in each of
    :data:`SITUATIONS`: where a policy enters while people wait (— : no such frame)."""
    row = next(r for r in data["results"] if r["policy"] == policy and r["reference"] == "recorded drivers")
    said = {(enter, k): [] for enter in (False, True) for k in SITUATIONS}
    for seq in row["per_sequence"]:
        for decided, enter, a, c in zip(seq["agent_enters"], seq["human_enters"], seq["arrivals"], seq["clearings"]):
            said[enter, situation(a, c)].append(decided)
    return [f"{np.mean(v):.2f}" if v else "—" for v in said.values()]


def enter_rate_table(results: dict[str, dict]) -> str:
    """:func:`enter_rates` of every model and fitted baseline on every map."""
    rows = []
    for name, data in results.items():
        if "error" in data:
            continue
        for policy in _rows(data):
            if policy.endswith(".zip") or _pooled_label(policy) in FITTED:
                rows.append([name, _pooled_label(policy), *enter_rates(data, policy)])
    return table(["map", "policy", *SITUATION_HEAD[1:]], rows)


def report(
    results: dict[str, dict],
    command: str,
    calibrations: dict[str, dict] | None = None,
    calibrated: dict[str, dict] | None = None,
    protocols: dict[str, dict] | None = None,
) -> str:
    """The study's Markdown: census and scores per map, then pooled (aggregate figures only)."""
    lines = [f"# Real drivers: the human decision test on INTERACTION's roundabouts\n\n{made_by(command)}.\n"]
    lines.append(
        "Development recordings only (SR 000–004, FT 000–019, EP 000–003, LN 000–002); the others are held out. "
        f"Policies at aggressiveness {AGGRESSIVENESS:g}; the clock, gap and clearance baselines are fitted per "
        "recording on the map's other recordings. A driver who stays >= 2 s while no recorded vehicle is in or "
        "due at its conflict zone within 10 s waits for what the track files lack (pedestrians, cyclists) and is "
        "left out (census: waits for no recorded vehicle). `docs/maps_and_replay.md` says what each figure "
        "means.\n"
    )
    census_rows, pooled = [], {}
    for name, data in results.items():
        if "error" in data:
            census_rows.append([name, *(["—"] * (len(CENSUS_KEYS) + 1)), "yes (below)"])
            continue
        total = data["census"][-1]
        census_rows.append([name, *(total[k] for k in CENSUS_KEYS), total["enter_frames"], ""])
        for policy, result in _rows(data).items():
            pooled.setdefault(_pooled_label(policy), []).append(result)
    head = ["map", *(k.replace("_", " ") for k in CENSUS_KEYS), "enter_frames".replace("_", " "), "not loaded"]
    errors = "".join(f"- {name} does not load: {d['error']}\n" for name, d in results.items() if "error" in d)
    lines.append("## What the recordings hold\n\n" + table(head, census_rows) + "\n\n" + errors)
    go_rows = [[name, *go_to_line(data)] for name, data in results.items() if "error" not in data]
    lines.append(
        "## From the recorded go instant to the line\n\nThe recorded decision turns to *enter* at the go instant "
        "(the last frame of the driver's lowest speed); its enter frames then last until the front is past the "
        "line. A driver who accelerates from a stop a few metres before the line takes 2–3 s; one who creeps "
        "takes longer, and its early enter frames are a crawl, not yet an entry. Per map, and the share whose enter "
        f"frames last more than {CREEP_SECONDS:g} s:\n\n"
        + table(
            ["map", "sequences", "median go to line (s)", "90th percentile (s)", f"over {CREEP_SECONDS:g} s"], go_rows
        )
        + "\n"
    )
    situation_rows = [[name, *situations(data)] for name, data in results.items() if "error" not in data]
    lines.append(
        "## What the drivers saw when they stayed and when they entered\n\nShares of each decision's frames by "
        "the entry's conflict zone at that frame (at the recorded poses, current speeds; "
        "`TrafficSimulator.conflict_timing`): *occupied* — a crossing vehicle inside the zone; *arrival < 3 s* — "
        "none inside, the next due within 3 s; *3–10 s*; *free* — none inside, none due within 10 s. A gap rule "
        "that sees what drivers see stays in the first two and enters in the last two; the shares say where the "
        "recorded drivers do otherwise.\n\n" + table(SITUATION_HEAD, situation_rows) + "\n"
    )
    lines.append(
        "## Where each policy says enter\n\nOn the same frames, the share a policy says *enter*, by the decision "
        "the driver made (stay, enter) and the conflict zone at that frame (as above). A policy that sees what the "
        "drivers see enters rarely in *stay: occupied* and *stay: arrival < 3 s*.\n\n"
        + enter_rate_table(results)
        + "\n"
    )
    loaded_replays = [(name, data) for name, data in results.items() if "error" not in data]
    if loaded_replays:
        lines.append(
            "## What the timing can explain\n\nMade by `python -m studies.real_drivers.ceiling` on each map's "
            "`replay.json`: a classifier fitted on the map's other recordings (leave one track file out) says *enter* "
            "where their drivers mostly entered at the same binned seconds to the next arrival at the zone "
            "(arrival), until it is clear (clearing), to the next conflicting vehicle at the merge point (lag), its "
            "gap behind, or seconds waited. Its balanced accuracy on the held-out frames is what a policy reading "
            "those quantities can reach on these labels (- : one recording, nothing held out).\n\n"
            + table(CEILING_HEAD, ceiling_rows(loaded_replays))
            + "\n"
        )
    if calibrations:
        lines.append(
            "## Traffic: the recorded drivers against the project's passives on the same map\n\nThe measures of "
            "`hwround.replay.calibration` on the development recordings and on "
            f"{SIM_MINUTES:g} simulated minutes of the rule drivers at each map's `{SIM_LEVEL}` level (seed "
            f"{SIM_SEED}; at most as many vehicles at once as that level allows), the distance between the two "
            "distributions by the two-sample Kolmogorov-Smirnov statistic (0: the same; 1: apart). These are the "
            "project's default passives; the calibrated ones are in the next section.\n\n"
            + traffic_table(calibrations)
            + "\n"
        )
    if calibrated:
        first = next(iter(calibrated.values()))
        lines.append(
            "## Passives calibrated to each map\n\nMade by `python -m studies.real_drivers.calibrate --interaction "
            "$HWROUND_INTERACTION`: a coordinate search over scale factors of the rule drivers' target speed, "
            "lateral acceleration, critical gap and IDM headway (each pair scaled whole, within plausible bounds) "
            "minimizing the mean KS distance of the measures above, simulated at the map's `high` level; the "
            f"style is written as `studies/real_drivers/scenarios/<map>_calibrated.yaml`. Checked on an unseen "
            f"seed ({first['check_seed']}, {first['check_minutes']:g} simulated minutes), default against "
            "calibrated (— : fewer than 20 values on a side):\n\n"
            + calibrated_table(calibrated)
            + "\n\nThe fitted styles:\n\n"
            + style_table(calibrated)
            + "\n"
        )
    if protocols:
        first = next(iter(protocols.values()))
        lines.append(
            "## The protocol on the real maps\n\nMade by `python -m studies.real_drivers.protocol --interaction "
            f"$HWROUND_INTERACTION --episodes {first['episodes']}`: the paper's protocol (seed {first['seed']}) on "
            "each map's calibrated scenario, with its passives fitted to the recordings; does an agent stay "
            "skilled there?\n\n" + protocol_table(protocols) + "\n"
        )
    for name, data in results.items():
        if "error" in data:
            continue
        rows = [_score_row(p, r) for p, r in _rows(data).items()]
        lines.append(f"## {name}\n\n" + table(SCORE_HEAD, rows) + "\n")
    loaded = [n for n, d in results.items() if "error" not in d]
    merged = {label: ReplayResult.merged(parts, label) for label, parts in pooled.items()}
    rows = [_score_row(label, result) for label, result in merged.items()]
    lines.append(f"## Pooled over {', '.join(loaded)}\n\n" + table(SCORE_HEAD, rows) + "\n")
    agents = [label for label in merged if label.endswith(".zip")]
    if agents:
        lines.append(
            "## Targets (issue: an agent that enters as people do), pooled\n\n" + verdicts(merged, agents) + "\n"
        )
    return "\n".join(lines)


#: The targets, read for every model among the policies.
TARGET_BALANCED_ACCURACY, TARGET_GO_ERROR, TARGET_PREMATURE = 0.80, 0.5, 0.05
#: The fitted baselines the agent has to beat (constants and random score 0.5 by construction).
FITTED = ("clock", "gap", "clearance")


def _pooled_label(policy: str) -> str:
    """A row's name pooled over maps: the fitted baselines' names say what they were fitted on, and random's its
    map's base rate; pooled, each is one row."""
    if policy.startswith("random:"):
        return "random (at each map's base rate)"
    return policy.split(" (")[0]


def verdicts(merged: dict[str, ReplayResult], agents: list[str]) -> str:
    """Each target's figure for each of ``agents`` (models among the rows) and whether it is met, computed from the
    pooled scores: one row per target and agent."""
    best_name, best = max(
        ((n, merged[n].scores()["balanced_accuracy"]) for n in FITTED if n in merged), key=lambda item: item[1]
    )
    rows = []
    for name in agents:
        agent = merged[name].scores()
        low, high = agent["balanced_accuracy_interval"]
        half = (high - low) / 2
        premature_gap = abs(agent["premature"] - agent["reference_premature"])
        rows += [
            [
                name,
                "balanced accuracy",
                f">= {TARGET_BALANCED_ACCURACY:.2f}",
                f"{agent['balanced_accuracy']:.3f}",
                _met(agent["balanced_accuracy"] >= TARGET_BALANCED_ACCURACY),
            ],
            [
                name,
                "above every fitted baseline by more than the half-width",
                f"> {best:.3f} + {half:.3f} ({best_name})",
                f"{agent['balanced_accuracy']:.3f}",
                _met(agent["balanced_accuracy"] > best + half),
            ],
            [
                name,
                "go-time median error",
                f"<= {TARGET_GO_ERROR:g} s",
                f"{agent['go_time_median_abs_error']:.1f} s",
                _met(agent["go_time_median_abs_error"] <= TARGET_GO_ERROR),
            ],
            [
                name,
                "premature enter within the recorded drivers' +-0.05",
                f"{agent['reference_premature']:.3f} +- 0.05",
                f"{agent['premature']:.3f}",
                _met(premature_gap <= TARGET_PREMATURE),
            ],
        ]
    return table(["agent", "target", "wanted", "here", "verdict"], rows)


def _met(ok: bool) -> str:
    return "met" if ok else "missed"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m studies.real_drivers", description=__doc__.split("\n\n")[0])
    parser.add_argument("--interaction", default=os.environ.get(DATA_VARIABLE), help=f"the dataset (${DATA_VARIABLE})")
    parser.add_argument("--work", default="out/real_drivers", help="per-vehicle outputs (never commit them)")
    parser.add_argument("--out", default="studies/real_drivers", help="where README.md (the report) goes")
    parser.add_argument("--maps", nargs="+", choices=sorted(DEVELOPMENT), default=list(DEVELOPMENT))
    parser.add_argument(
        "--policies", nargs="+", default=list(POLICIES), help="the policies beside the baselines (models: .zip)"
    )
    parser.add_argument(
        "--report-only", action="store_true", help="rebuild the report from what the last run left in --work"
    )
    args = parser.parse_args(argv)
    work = Path(args.work)
    if args.report_only:
        results = {name: kept_result(work, name) for name in args.maps}
        calibrations = {name: kept_calibration(work, name) for name in args.maps}
    else:
        if not args.interaction or not Path(args.interaction).is_dir():
            parser.error(f"--interaction DIR (or ${DATA_VARIABLE}): a copy of the INTERACTION dataset is needed")
        root = Path(args.interaction)
        results = {name: replay_map(root, name, DEVELOPMENT[name], work, args.policies) for name in args.maps}
        calibrations = {
            name: traffic_map(root, name, DEVELOPMENT[name], work) for name in args.maps if "error" not in results[name]
        }
    calibrations = {name: c for name, c in calibrations.items() if c is not None}
    calibrated = {name: c for name in args.maps if (c := kept_calibrated(work, name)) is not None}
    protocols = {name: c for name in args.maps if (c := kept_protocol(work, name)) is not None}
    # The command names the dataset by its variable: the report holds no path of the user's machine.
    command = "python -m studies.real_drivers --interaction $HWROUND_INTERACTION" + (
        "" if args.maps == list(DEVELOPMENT) else " --maps " + " ".join(args.maps)
    )
    if args.policies != list(POLICIES):
        command += " --policies " + " ".join(args.policies)
    path = atomic_write_text(
        Path(args.out) / "README.md", report(results, command, calibrations, calibrated, protocols)
    )
    print(f"wrote {path}")
    return 0
