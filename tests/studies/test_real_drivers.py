"""The real-drivers study on a folder in INTERACTION's layout: the project's own map and recordings stand in for
the dataset (which may not be redistributed), so the pipeline is tested in CI; with ``$HWROUND_INTERACTION`` set,
its map list and development files are checked on the real one."""

import json
import os
import re
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("lanelet2")

from hwround.replay import record_tracks, write_tracks
from hwround.scenarios import make_scenario
from hwround.scenarios.lanelet import export_lanelet_map
from hwround.traffic import TrafficSimulator
from studies.real_drivers.report import DEVELOPMENT, development_files, main

pytestmark = pytest.mark.maps
NAME = "DR_USA_Roundabout_SR"


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    """``maps/DR_USA_Roundabout_SR.osm`` (the train roundabout, exported) and two recordings of rule traffic, plus a
    held-out file number that the study must not read (it is not a track file: reading it would fail)."""
    root = tmp_path_factory.mktemp("interaction")
    osm = export_lanelet_map(make_scenario("train"), root / "maps" / f"{NAME}.osm")
    folder = root / "recorded_trackfiles" / NAME
    for n in range(2):
        sim = TrafficSimulator(make_scenario(str(osm)), "high", seed=n)
        sim.run(30.0)
        write_tracks(record_tracks(sim, 180.0), folder / f"vehicle_tracks_{n:03d}.csv")
    (folder / "vehicle_tracks_005.csv").write_text("held out: never read\n")
    return root


def test_the_study_reports_aggregates_per_map_and_pooled(dataset, tmp_path):
    out, work = tmp_path / "report", tmp_path / "work"
    argv = ["--interaction", str(dataset), "--maps", NAME, "DR_CHN_Roundabout_LN", "--work", str(work)]
    assert main([*argv, "--out", str(out)]) == 0
    text = (out / "README.md").read_text()
    assert "python -m studies.real_drivers --interaction $HWROUND_INTERACTION --maps" in text
    assert f"## {NAME}" in text and "## Pooled over DR_USA_Roundabout_SR" in text
    assert "clearance" in text and "models/train_da3c_scratch.zip" in text
    targets = text[text.index("## Targets") :]
    assert len(re.findall(r"\|\s+(met|missed) \|", targets)) == 4  # each verdict computed, none hard-coded
    assert "DR_CHN_Roundabout_LN does not load: no map DR_CHN_Roundabout_LN.osm" in text  # named, not skipped
    assert str(dataset) not in text  # no path of the user's machine
    assert "vehicle_tracks_000.csv" not in text  # aggregates only: no recording's rows
    assert (work / NAME / "replay.json").is_file()
    assert "## What the drivers saw when they stayed and when they entered" in text
    assert "## Traffic: the recorded drivers against the project's passives" in text
    assert "## From the recorded go instant to the line" in text
    assert "follow-up headway (s)" in text and "KS distance" in text
    assert "## What the timing can explain" in text and "arrival + clearing" in text
    # The report again from what the run left in --work, with no dataset: the same figures.
    assert main(["--report-only", "--maps", NAME, "DR_CHN_Roundabout_LN", "--work", str(work), "--out", str(out)]) == 0
    assert (out / "README.md").read_text() == text


def test_only_development_files_are_listed(dataset):
    files = development_files(dataset, NAME, DEVELOPMENT[NAME])
    assert [f.name for f in files] == ["vehicle_tracks_000.csv", "vehicle_tracks_001.csv"]


@pytest.mark.skipif(not os.environ.get("HWROUND_INTERACTION"), reason="$HWROUND_INTERACTION: no copy of the dataset")
def test_the_development_files_of_the_real_dataset_are_there():
    root = Path(os.environ["HWROUND_INTERACTION"])
    counts = {name: len(development_files(root, name, numbers)) for name, numbers in DEVELOPMENT.items()}
    assert counts == {name: len(numbers) for name, numbers in DEVELOPMENT.items()}


def test_a_frame_is_classed_by_its_conflict_zone():
    from studies.real_drivers.report import situation

    assert situation(1.0, 0.5) == "occupied"  # one inside, whatever comes next
    assert situation(None, None) == "occupied"  # JSON's null clearing: one stands in the zone (inf)
    assert situation(2.9, 0.0) == "arrival < 3 s"
    assert situation(3.0, 0.0) == "arrival 3-10 s"
    assert situation(None, 0.0) == "free"  # none coming


def test_the_go_to_line_time_counts_the_enter_frames():
    from studies.real_drivers.report import go_to_line

    seq = lambda n_stay, n_enter: {
        "times": [0.2 * k for k in range(n_stay + n_enter)],
        "human_enters": [False] * n_stay + [True] * n_enter,
    }
    wait = {"policy": "wait", "reference": "recorded drivers", "per_sequence": [seq(2, 4), seq(0, 25), seq(3, 0)]}
    assert go_to_line({"results": [wait]}) == [2, "2.9", "4.6", "0.50"]  # 0.8 s and 5.0 s; the last never went


def test_the_arrivals_of_crossing_vehicles_are_read_per_entry(dataset, capsys):
    from studies.real_drivers.arrivals import main as arrivals

    assert arrivals(["--interaction", str(dataset), "--map", NAME, "--files", "0"]) == 0
    out = capsys.readouterr().out
    assert "predicted arrival (s)" in out and "recorded arrival (s)" in out
    with pytest.raises(SystemExit):  # a held-out file number is refused, never read
        arrivals(["--interaction", str(dataset), "--map", NAME, "--files", "5"])


def test_the_calibration_writes_a_scenario_of_the_fitted_style_and_the_report_shows_it(dataset, tmp_path, monkeypatch):
    from hwround.config import load_scenario_config
    from studies.real_drivers import calibrate

    # A short search (one pass, one factor, 3 simulated minutes): what is written, not the fit's quality.
    monkeypatch.setattr(calibrate, "FACTORS", (1.3,))
    monkeypatch.setattr(calibrate, "PASSES", 1)
    monkeypatch.setattr(calibrate, "FIT_MINUTES", 3.0)
    monkeypatch.setattr(calibrate, "CHECK_MINUTES", 3.0)
    monkeypatch.setattr(calibrate, "MIN_SAMPLES", 3)
    monkeypatch.setattr(calibrate, "SCENARIO_DIR", tmp_path / "scenarios")
    work = tmp_path / "work"
    assert calibrate.main(["--interaction", str(dataset), "--maps", "SR", "--work", str(work)]) == 0
    kept = (work / NAME / "calibrated.json").read_text()
    assert '"check"' in kept and "vehicle_tracks" not in kept
    monkeypatch.setenv("HWROUND_INTERACTION", str(dataset))
    scenario = load_scenario_config(tmp_path / "scenarios" / "SR_calibrated.yaml")
    assert scenario.map == str(dataset / "maps" / f"{NAME}.osm")  # named by interaction:, no path of this machine
    assert str(dataset) not in (tmp_path / "scenarios" / "SR_calibrated.yaml").read_text()
    searched = json.loads(kept)["scales"]
    assert set(searched) == set(calibrate.PARAMETERS)
    assert (scenario.drivers or {}) == {k: tuple(v) for k, v in json.loads(kept)["style"].items()}
    # The protocol on the calibrated scenario: its rows, and a verdict for the model computed from them.
    from studies.real_drivers import protocol

    monkeypatch.setattr(protocol, "SCENARIO_DIR", tmp_path / "scenarios")
    policies = ["--policies", "gap:5", "models/train_da3c_scratch.zip"]
    argv = ["--interaction", str(dataset), "--maps", "SR", "--work", str(work), "--episodes", "2", *policies]
    assert protocol.main(argv) == 0
    out = tmp_path / "report"
    main(["--interaction", str(dataset), "--maps", NAME, "--work", str(work), "--out", str(out)])
    text = (out / "README.md").read_text()
    assert "## Passives calibrated to each map" in text and "mean KS distance" in text
    section = text[text.index("## The protocol on the real maps") :]
    assert "gap:5" in section and re.search(r"train_da3c_scratch.zip \|\s+mean \|.*\|\s+(met|missed) \|", section)


def test_the_ceiling_of_the_timing_is_measured_on_held_out_recordings(tmp_path, capsys):
    from studies.real_drivers.ceiling import balanced_accuracy, held_out_decisions, main

    # Two recordings whose drivers enter exactly when the arrival bin says so: held out, each is predicted.
    bins = np.array(["far", "near", "far", "near"] * 5)
    enters = bins == "far"
    recordings = np.array(["a"] * 10 + ["b"] * 10)
    said = held_out_decisions(bins, enters, recordings)
    assert balanced_accuracy(enters, said) == 1.0
    assert balanced_accuracy(enters, np.ones_like(enters)) == 0.5  # a constant policy
    # On a replay's file: one row per map with a balanced accuracy per feature set, aggregates only.
    seq = {
        "recording": "r0",
        "times": [0.0, 0.2],
        "frames": 2,
        "human_enters": [False, True],
        "arrivals": [1.0, None],
        "clearings": [0.0, 0.0],
        "lags": [1.0, None],
        "gaps": [1.0, None],
    }
    other = {**seq, "recording": "r1"}
    replay = {"results": [{"reference": "recorded drivers", "per_sequence": [seq, other]}]}
    path = tmp_path / "SR" / "replay.json"
    path.parent.mkdir()
    path.write_text(json.dumps(replay))
    assert main([str(path)]) == 0
    out = capsys.readouterr().out
    first = out[: out.index("At the go instant")]
    rows = [line for line in first.splitlines() if line.startswith("|") and " SR " in line]
    cells = [c.strip() for c in rows[0].strip("|").split("|")]
    assert len(rows) == 1 and cells[:4] == ["SR", "4", "2", "0.50"]
    assert all(0.0 <= float(c) <= 1.0 for c in cells[4:]) and "arrival + clearing" in out
    go = out[out.index("At the go instant") :]
    go_row = next(line for line in go.splitlines() if line.startswith("|") and " SR " in line)
    assert [c.strip() for c in go_row.strip("|").split("|")][1] == "2"  # both drivers went, once each
    assert go_row.rstrip(" |").endswith("0.00")  # none due when they went (null: none coming, capped at 15 s)
    assert "r0" not in out  # no recording's rows


def test_the_zone_length_experiment_rewrites_only_the_circulating_spans(dataset):
    from hwround.scenarios import make_scenario
    from studies.real_drivers.zone_length import spans_of_length

    roundabout = make_scenario(str(dataset / "maps" / f"{NAME}.osm"))
    rewritten = spans_of_length(roundabout, 3.0)
    for before, after in zip(roundabout.routes, rewritten.routes, strict=True):
        entering = [c for c in before.conflicts if c.entering]
        assert [c for c in after.conflicts if c.entering] == entering  # the yielding span stays
        for span in (c for c in after.conflicts if not c.entering):
            assert span.s_end - span.s_start == pytest.approx(3.0, abs=0.05) or span.s_start == before.merge_s
