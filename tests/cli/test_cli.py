"""The command line: demo, simulate, validate, scenarios, and clean failures on bad input."""

import argparse
from pathlib import Path

import pytest

from hwround.cli import main

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_demo_writes_a_picture_and_prints_figures(tmp_path, capsys):
    cfg = tmp_path / "demo.yaml"
    cfg.write_text("scenario: train\nlevel: high\nseed: 0\nduration: 30.0\n")
    assert main(["demo", "--config", str(cfg), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "veh/h per entry" in out and "HCM 2010" in out and "low" in out and "high" in out
    assert (tmp_path / "demo_train_high.png").stat().st_size > 1000


def test_simulate_with_png(tmp_path, capsys):
    png = tmp_path / "x.png"
    assert (
        main(
            [
                "simulate",
                "--scenario",
                "campus",
                "--level",
                "low",
                "--duration",
                "20",
                "--warmup",
                "10",
                "--png",
                str(png),
            ]
        )
        == 0
    )
    assert png.exists() and "campus" in capsys.readouterr().out


def test_validate_and_scenarios(capsys):
    files = [str(p) for p in sorted((ROOT / "hwround" / "configs").rglob("*.yaml"))]
    assert main(["validate", *files]) == 0
    assert capsys.readouterr().out.count("valid") == len(files)
    assert main(["scenarios"]) == 0
    assert "campus" in capsys.readouterr().out


def test_bad_config_fails_with_a_message(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("scenario: train\nduration: -5\n")
    assert main(["simulate", "--config", str(bad)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "'duration' = -5.0" in err and "> 0.0" in err


def test_evaluate_sets_task_keys_checked_by_the_schema(tmp_path, capsys):
    import csv
    import json

    import pytest

    args = ["evaluate", "--policy", "wait", "--episodes", "2", "--levels", "low", "--workers", "1"]
    assert main([*args, "--set", "task.time_limit=4", "--out", str(tmp_path), "--name", "short"]) == 0
    with (tmp_path / "short_episodes.csv").open() as fh:
        assert [int(r["decisions"]) for r in csv.DictReader(fh)] == [20, 20]  # 4 s at 5 decisions/s
    record = json.loads((tmp_path / "short.json").read_text())
    assert record["set"] == ["task.time_limit=4"]
    # Stamped with the code that made it.
    assert record["made_by"]["hwround"] == "0.1.0" and len(record["made_by"]["git_commit"]) in (40, 7)
    assert f"commit {record['made_by']['git_commit'][:12]}" in (tmp_path / "short.md").read_text()
    capsys.readouterr()
    for bad, named in (
        ("task.nope=1", "one of the keys scenario, "),
        ("time_limit=4", "allowed: task.KEY=VALUE"),
        ("task.time_limit=-3", "a number > 1.0"),
    ):
        with pytest.raises(SystemExit) as exit_:
            main([*args, "--set", bad, "--out", str(tmp_path), "--name", "bad"])
        assert exit_.value.code == 2 and named in capsys.readouterr().err
    assert not (tmp_path / "bad.md").exists()


def test_a_shipped_model_is_a_policy_by_its_name_and_every_evaluating_command_has_the_same_vocabulary():
    from hwround.cli import build_parser
    from hwround.cli.options import policy_spec

    assert policy_spec("train_da3c_scratch") == "models/train_da3c_scratch.zip"  # as --passives passives_learned
    assert policy_spec("gap:3") == "gap:3" and policy_spec("mine.zip") == "mine.zip"
    assert policy_spec("nope") == "nope"  # refused later, with the allowed specs
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    for command in ("evaluate", "aggressiveness", "robustness", "replay", "train"):
        flags = {o for a in sub.choices[command]._actions for o in a.option_strings}
        assert {"--set", "--no-progress", "--force"} <= flags, command
