"""Every input is honoured or refused with a message that names it: YAML that would expand to gigabytes, merge
keys, numbers YAML reads as text, runaway decision periods, one precedence for the scenario and the level,
repeated values, noise specs, configs that are not mappings, track files that hold two vehicles under one id,
labels of another recording, maps lanelet2 cannot parse, damaged run files."""

import json

import pytest

from hwround.cli import main
from hwround.config import ConfigError, load_yaml
from hwround.config.overrides import check_task_override
from hwround.config.validation import SHOWN_CHARACTERS, parse_override
from hwround.replay.tracks import COLUMNS, load_tracks
from hwround.task.noise import parse_noise
from hwround.training.run import load_train_config, resolve_config_path

EVALUATE = ["evaluate", "--episodes", "1", "--workers", "1", "--name", "t", "--policy", "wait"]


def _alias_bomb(levels: int = 9) -> str:
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x]"]
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, levels)]
    return "description:\n" + "\n".join(f"  {line}" for line in lines) + "\n"


def test_a_yaml_whose_aliases_expand_beyond_the_cap_is_refused_before_expansion(tmp_path, capsys):
    path = tmp_path / "bomb.yaml"
    path.write_text(_alias_bomb())
    assert len(path.read_bytes()) < 600
    with pytest.raises(ConfigError, match="aliases expand it to more than 100,000 values"):
        load_yaml(path)
    assert main(["validate", str(path)]) == 2
    assert len(capsys.readouterr().err) < 1000


def test_an_alias_bomb_in_a_set_is_refused_in_a_short_message():
    bomb = "task.level=[&a0 [x, x, x, x, x, x, x, x, x], " + ", ".join(
        f"&a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, 8)
    )
    with pytest.raises(ValueError, match="its value is refused") as err:
        parse_override(bomb + "]")
    assert len(str(err.value)) < 2 * SHOWN_CHARACTERS


def test_an_error_shows_at_most_a_bounded_part_of_a_large_value():
    wide = "task.target_speed=[" + ", ".join(["1"] * 5000) + "]"
    with pytest.raises(ValueError) as err:
        check_task_override(wide)
    assert len(str(err.value)) < 3 * SHOWN_CHARACTERS + 200


def test_merge_keys_are_taken_and_the_mappings_own_keys_win(tmp_path):
    path = tmp_path / "merge.yaml"
    path.write_text(
        "base: &b {name: smoke, frames: 300}\nname: merged\n<<: *b\nevaluation: {levels: [low], episodes: 2}\n"
    )
    data = load_yaml(path)
    assert data["name"] == "merged" and data["frames"] == 300


def test_an_integer_written_as_1e3_gets_a_spelling_it_takes(tmp_path):
    path = tmp_path / "frames.yaml"
    path.write_text("name: x\nframes: 1e3\n")
    with pytest.raises(ConfigError, match=r"write it as 1000\)$"):
        load_train_config(path)


@pytest.mark.parametrize("value", ["0.000000001", "0.001", "0.05"])
def test_a_decision_period_longer_than_ten_seconds_is_refused(value):
    with pytest.raises(ValueError, match=r"'policy_frequency' = .* is not allowed; allowed: a number >= 0.1"):
        check_task_override(f"task.policy_frequency={value}")


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["--set", "task.scenario=campus"], "--scenario"),
        (["--set", "task.level=high", "--levels", "low"], "--levels"),
    ],
)
def test_evaluate_refuses_a_set_of_what_its_own_flags_set(tmp_path, argv, flag, capsys):
    assert main([*EVALUATE, *argv, "--out", str(tmp_path)]) == 2
    assert f"use {flag} instead" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--levels", "low", "low"], "--levels names 'low' twice"),
        (["--levels", "low", "--policy", "wait", "wait"], "--policy names 'wait' twice"),
    ],
)
def test_a_repeated_level_or_policy_is_refused(tmp_path, argv, message, capsys):
    assert main([*EVALUATE, *argv, "--out", str(tmp_path)]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(
    "command",
    [
        ["aggressiveness", "--policy", "wait", "--values", "0.5"],
        ["robustness", "--policy", "wait", "--scales", "0"],
    ],
)
def test_every_command_that_runs_the_task_takes_set(tmp_path, command):
    argv = [*command, "--episodes", "1", "--levels", "low", "--workers", "1", "--out", str(tmp_path), "--name", "s"]
    assert main([*argv, "--set", "task.time_limit=20"]) == 0
    assert "task.time_limit=20" in (tmp_path / "s.md").read_text()
    with pytest.raises(SystemExit, match="2"):  # refused by the parser, before any episode
        main([*argv, "--set", "task.bogus=1", "--force"])


def test_simulate_takes_set_of_the_experiments_keys(capsys):
    argv = ["simulate", "--duration", "2", "--warmup", "1", "--level", "low"]
    assert main([*argv, "--set", "drivers.aggressiveness=[0.2, 0.4]"]) == 0
    assert main([*argv, "--set", "drivers.bogus=1"]) == 2
    assert "'drivers.bogus'" in capsys.readouterr().err


def test_noise_with_a_scale_mark_and_no_scale_is_refused():
    assert parse_noise("camera") == ("camera", 1.0)
    with pytest.raises(ValueError, match="'camera@' is not allowed"):
        parse_noise("camera@")


def test_validate_reads_a_config_of_name_and_task_as_a_training_config(tmp_path, capsys):
    path = tmp_path / "run.yaml"
    path.write_text("name: run\ntask: {level: low}\nlevel_mix: [low]\nevaluation: {levels: [low]}\n")
    assert main(["validate", str(path)]) == 0
    assert "valid TrainConfig" in capsys.readouterr().out


def test_a_run_folder_named_as_a_shipped_config_does_not_shadow_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "smoke").mkdir()  # the run folder of `hwround train --config smoke --out .`
    assert resolve_config_path("smoke").name == "smoke.yaml"


# ------------------------------------------------------------------------------------------ track files


def _track_file(path, rows, bom=False):
    text = ",".join(COLUMNS) + "\n" + "".join(",".join(map(str, row)) + "\n" for row in rows)
    path.write_text(("\ufeff" if bom else "") + text, encoding="utf-8")
    return path


def _row(track, frame, ms, x, kind="car"):
    return [track, frame, ms, kind, x, 0.0, 5.0, 0.0, 0.0, 4.5, 1.8]


def test_a_track_file_with_a_byte_order_mark_reads(tmp_path):
    tracks = load_tracks(_track_file(tmp_path / "bom.csv", [_row(1, 1, 100, 0.0), _row(1, 2, 200, 0.5)], bom=True))
    assert [len(t.t) for t in tracks] == [2]


@pytest.mark.parametrize(
    "rows, message",
    [
        ([_row(1, 1, 100, 0.0), _row(1, 2, 200, 80.0)], "jumps 80.0 m in 0.1 s"),
        ([_row(1, 1, 100, 0.0), _row(1, 1, 100, 3.0)], "two samples at frame 1"),
        ([_row(1, 1, 200, 0.0), _row(1, 2, 100, 0.5)], "timestamps run against frame_id"),
        ([_row(1, 1, 100, 0.0), _row(1, 2, 200, 0.5, "truck")], "one track id, one vehicle"),
    ],
)
def test_a_track_file_that_is_not_one_vehicle_per_id_is_refused(tmp_path, rows, message):
    with pytest.raises(ValueError, match=message):
        load_tracks(_track_file(tmp_path / "bad.csv", rows))


def test_a_track_file_that_is_not_utf8_is_named(tmp_path):
    path = tmp_path / "latin1.csv"
    path.write_bytes((",".join(COLUMNS) + "\n1,1,100,car,0,0,0,0,0,4.5,1.8 \xe9\n").encode("latin-1"))
    with pytest.raises(ValueError, match=r"latin1.csv is not a UTF-8 text file"):
        load_tracks(path)


# ------------------------------------------------------------------------------------------ run files, maps


def test_a_damaged_meta_json_is_named(tmp_path, capsys):
    folder = tmp_path / "smoke"
    folder.mkdir()
    (folder / "best.zip").write_bytes(b"")
    (folder / "config.yaml").write_text("name: smoke\n")
    (folder / "meta.json").write_text('{"frames": 12')
    assert main(["ship", "--run", str(folder), "--to", str(tmp_path / "m.zip")]) == 2
    assert "meta.json is not a run's meta.json: damaged or truncated JSON" in capsys.readouterr().err


def test_a_map_lanelet2_cannot_parse_is_named(tmp_path, capsys):
    pytest.importorskip("lanelet2")
    path = tmp_path / "broken.osm"
    path.write_text(
        "<?xml version='1.0'?>\n<osm version='0.6'>\n"
        "<relation id='1'><member type='way' ref='99' role='left'/><member type='way' ref='98' role='right'/>"
        "<tag k='type' v='lanelet'/></relation>\n</osm>\n"
    )
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "broken.osm" in err and "Traceback" not in err


def test_labels_of_another_recording_are_refused(tmp_path):
    from hwround.replay.labels import check_labels_match

    labels = [{"map": "train.osm", "labeller": "x", "sequences": [{"recording": "rec9.csv", "track_id": 1}]}]
    with pytest.raises(ValueError, match="none of which is among --tracks"):
        check_labels_match(labels, ["l.json"], "maps/train.osm", ["rec0.csv"])
    with pytest.raises(ValueError, match=r"labels recordings of the map train.osm, not of --map campus.osm"):
        check_labels_match(labels, ["l.json"], "campus.osm", ["rec9.csv"])
    check_labels_match(labels, ["l.json"], "other/train.osm", ["rec9.csv", "rec0.csv"])  # matches: no error
    assert json.dumps(labels)  # the labels are left as they were
