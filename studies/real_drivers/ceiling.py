"""How much of the recorded drivers' stay / enter decisions the entry's conflict timing explains.

A classifier reads per-frame features of the replay (``hwround replay``'s ``replay.json``, whichever policy ran:
the features are the traffic's, not the policy's) and says *enter* where, among the frames of the map's other
recordings with the same binned features, the drivers entered more often than not (leave one track file out).
Its balanced accuracy on each held-out file's frames, pooled, estimates what a policy that reads those
quantities can reach on these labels. Features: the seconds until the next crossing vehicle reaches the entry's
conflict zone (*arrival*), until every vehicle inside has left it (*clearing*), until the next conflicting
vehicle reaches the merge point (*lag*) and the gap behind it (*gap*), and the seconds the driver has waited.
Prints aggregates only (no recording's rows).

    python -m studies.real_drivers.ceiling out/real_drivers/DR_USA_Roundabout_SR/replay.json [...]
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hwround.reporting import table

#: Seconds beyond which a time is "none soon" (also JSON's null: none coming, or one standing inside).
CAP = 15.0
#: Bin edges of each feature (s).
EDGES: dict[str, tuple[float, ...]] = {
    "arrival": (0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0),
    "clearing": (0.01, 0.5, 1.0, 2.0, 3.0),
    "lag": (0.01, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0),
    "gap": (0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0),
    "waited": (1.0, 2.0, 4.0, 8.0, 16.0),
}
#: The feature sets compared (each a classifier of its own).
FEATURE_SETS: tuple[tuple[str, ...], ...] = (
    ("waited",),
    ("arrival",),
    ("lag",),
    ("lag", "gap"),
    ("arrival", "clearing"),
    ("lag", "clearing"),
    ("arrival", "clearing", "waited"),
)


def _capped(value: float | None) -> float:
    return CAP if value is None or value > CAP else float(value)


def frame_features(replay: dict) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """Every frame of the replay's sequences (against the recorded drivers): its features, the driver's decision
    (enter: True) and its recording."""
    row = next(r for r in replay["results"] if r["reference"] == "recorded drivers")
    values: dict[str, list[float]] = {name: [] for name in EDGES}
    enters, recordings = [], []
    for seq in row["per_sequence"]:
        start = seq["times"][0]
        for k in range(seq["frames"]):
            values["arrival"].append(_capped(seq["arrivals"][k]))
            values["clearing"].append(_capped(seq["clearings"][k]))
            values["lag"].append(_capped(seq["lags"][k]))
            values["gap"].append(_capped(seq["gaps"][k]))
            values["waited"].append(seq["times"][k] - start)
            enters.append(bool(seq["human_enters"][k]))
            recordings.append(seq["recording"])
    return {k: np.asarray(v) for k, v in values.items()}, np.asarray(enters), np.asarray(recordings)


def balanced_accuracy(truth: np.ndarray, said: np.ndarray) -> float:
    """The mean of the true-positive and true-negative rates (enter the positive class; 0.5 for a constant)."""
    positives, negatives = truth.sum(), (~truth).sum()
    tpr = (said & truth).sum() / positives if positives else 0.0
    tnr = (~said & ~truth).sum() / negatives if negatives else 0.0
    return float((tpr + tnr) / 2)


def held_out_decisions(bins: np.ndarray, enters: np.ndarray, recordings: np.ndarray) -> np.ndarray:
    """Each frame's *enter* as the other recordings' frames of its bin say it (their enter share, with one enter
    and one stay added to every bin, at least a half; a bin they never saw takes their overall share)."""
    said = np.zeros(len(enters), dtype=bool)
    for held in np.unique(recordings):
        train, test = recordings != held, recordings == held
        share = {}
        for key in np.unique(bins[train]):
            in_bin = enters[train][bins[train] == key]
            share[key] = (in_bin.sum() + 1) / (len(in_bin) + 2)
        prior = enters[train].mean() if train.any() else 0.5
        said[test] = [share.get(key, prior) >= 0.5 for key in bins[test]]
    return said


#: The table's head (the feature sets after the frames' counts).
HEAD = ["map", "frames", "recordings", "enter share", *(" + ".join(s) for s in FEATURE_SETS)]


def ceiling_rows(replays: Sequence[tuple[str, dict]]) -> list[list[object]]:
    """Per map's replay (name, ``replay.json``'s content) and pooled: the leave-one-file-out balanced accuracy of
    each feature set."""
    loaded = [(name, frame_features(replay)) for name, replay in replays]
    if len(loaded) > 1:
        pooled = [np.concatenate([f[0][k] for _, f in loaded]) for k in EDGES]
        features = dict(zip(EDGES, pooled))
        enters = np.concatenate([f[1] for _, f in loaded])
        recordings = np.concatenate([np.char.add(f"{name}/", f[2].astype(str)) for name, f in loaded])
        loaded.append(("pooled", (features, enters, recordings)))
    rows = []
    for name, (features, enters, recordings) in loaded:
        row: list[object] = [name, len(enters), len(np.unique(recordings)), f"{enters.mean():.2f}"]
        for chosen in FEATURE_SETS:
            digits = [np.digitize(features[f], EDGES[f]) for f in chosen]
            bins = np.array(["/".join(map(str, key)) for key in zip(*digits)])
            said = held_out_decisions(bins, enters, recordings)
            single = len(np.unique(recordings)) < 2
            row.append("-" if single else f"{balanced_accuracy(enters, said):.3f}")
        rows.append(row)
    return rows


#: The quantiles of the timing at the go instant.
QUANTILES = (10, 25, 50, 75, 90)
GO_HEAD = ["map", "sequences", *(f"{name} p{q}" for name in ("arrival", "lag") for q in QUANTILES), "arrival < 2 s"]


def go_rows(replays: Sequence[tuple[str, dict]]) -> list[list[object]]:
    """Per map: at each driver's go instant (its first *enter* frame), the quantiles of the seconds until the next
    crossing vehicle reaches the zone (arrival) and the merge point (lag), and the share who go with one due at
    the zone within 2 s (15: none due soon)."""
    rows = []
    for name, replay in replays:
        row = next(r for r in replay["results"] if r["reference"] == "recorded drivers")
        at_go = [
            (_capped(seq["arrivals"][k]), _capped(seq["lags"][k]))
            for seq in row["per_sequence"]
            if True in seq["human_enters"][: seq["frames"]]
            for k in [seq["human_enters"].index(True)]
        ]
        if not at_go:
            continue
        arrival, lag = (np.array(v) for v in zip(*at_go))
        quantiles = [f"{x:.1f}" for values in (arrival, lag) for x in np.percentile(values, QUANTILES)]
        rows.append([name, len(at_go), *quantiles, f"{np.mean(arrival < 2.0):.2f}"])
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("replays", nargs="+", type=Path, help="replay.json files (hwround replay), one per map")
    args = parser.parse_args(argv)
    missing = [str(p) for p in args.replays if not p.is_file()]
    if missing:
        parser.error(f"no replay file {missing[0]}: run hwround replay (or python -m studies.real_drivers) first")
    replays = [(p.parent.name or p.stem, json.loads(p.read_text())) for p in args.replays]
    print(table(HEAD, ceiling_rows(replays)))
    print("\nAt the go instant (s):\n")
    print(table(GO_HEAD, go_rows(replays)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
