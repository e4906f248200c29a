"""``hwround train`` end to end, on a tiny budget: a run folder with everything in it, resume after a stop,
and the trained model evaluated by the protocol and loaded back."""

import csv
import json

import pytest
import yaml

from hwround.cli import main
from hwround.config import ConfigError
from hwround.training import load_train_config
from sb3_dA3C import DA3C


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs")
    assert main(["train", "--config", "smoke", "--out", str(out), "--no-progress"]) == 0
    return out / "smoke"


def test_a_run_folder_holds_model_config_metadata_and_curve(run):
    for name in ("model.zip", "best.zip", "checkpoint.zip", "config.yaml", "meta.json", "evals.csv", "curve.png"):
        assert (run / name).is_file(), name
    meta = json.loads((run / "meta.json").read_text())
    assert meta["frames"] >= 2000 and meta["wall_s"] > 0 and meta["seed"] == 0
    assert len(meta["sessions"][0]["git_commit"]) in (40, 7) and meta["command"].startswith("hwround train")
    config = yaml.safe_load((run / "config.yaml").read_text())
    assert config["algorithm"]["name"] == "da3c" and config["task"]["scenario"] == "train"
    with (run / "evals.csv").open() as fh:
        evals = list(csv.DictReader(fh))
    assert evals and all(int(e["frames"]) >= 1000 for e in evals) and 0.0 <= float(evals[-1]["reach"]) <= 1.0


def test_the_trained_model_is_evaluated_by_the_protocol_and_loads(run, tmp_path, capsys):
    assert (
        main(
            [
                "evaluate",
                "--policy",
                str(run / "model.zip"),
                "--episodes",
                "2",
                "--levels",
                "low",
                "--workers",
                "1",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    assert "model.zip" in capsys.readouterr().out
    assert DA3C.load(run / "best.zip").n_workers == 2


def test_resume_goes_on_to_a_larger_budget(run):
    before = json.loads((run / "meta.json").read_text())["frames"]
    assert (
        main(["train", "--config", "smoke", "--out", str(run.parent), "--resume", "--frames", "3000", "--no-progress"])
        == 0
    )
    meta = json.loads((run / "meta.json").read_text())
    assert meta["frames"] >= 3000 > before and len(meta["sessions"]) == 2
    assert (run / "progress.1.csv").exists()  # the first session's log is kept


def test_a_fresh_run_refuses_to_overwrite_a_folder(run, capsys):
    assert main(["train", "--config", "smoke", "--out", str(run.parent), "--no-progress"]) == 2
    assert "pass --resume" in capsys.readouterr().err


def test_bad_training_configs(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("name: x\nlevel_mix: [rush_hour]\n")
    with pytest.raises(ConfigError, match="'level_mix' = 'rush_hour' is not allowed"):
        load_train_config(path)
    path.write_text("name: x\nalgorithm: {name: da3c, n_steps: 5}\n")
    with pytest.raises(ConfigError, match="null for da3c"):
        load_train_config(path)
    with pytest.raises(ConfigError, match="one of"):
        load_train_config("no_such_config")
