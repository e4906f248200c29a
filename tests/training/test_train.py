"""``hwround train`` end to end, on a tiny budget: a run folder with everything in it, resume after a stop,
and the trained model evaluated by the protocol and loaded back."""

import csv
import json

import pytest
import yaml

from hwround.cli import main
from hwround.config import ConfigError
from hwround.evaluation import evaluate
from hwround.training import load_train_config
from hwround.training.run import CONFIG_DIR
from sb3_dA3C import DA3C

pytestmark = pytest.mark.processes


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
    episodes = _episodes(run)
    assert episodes and [int(e["episode"]) for e in episodes] == list(range(1, len(episodes) + 1))
    assert all(e["outcome"] in ("reach", "crash", "time_over") for e in episodes)
    # Each row's decisions are one whole episode's: at least one, and the frames between two ends cover them.
    frames = [int(e["frames"]) for e in episodes]
    assert frames == sorted(frames) and frames[-1] <= meta["frames"]
    assert all(sum(int(e[s]) for s in ("permitted", "not_permitted", "caution")) >= 1 for e in episodes)


def _episodes(run) -> list[dict]:
    with (run / "episodes.csv").open() as fh:
        return list(csv.DictReader(fh))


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
    first_log = (run / "progress.csv").read_text()
    assert first_log.count("\n") > 1  # a header and rows: something to lose
    assert (
        main(["train", "--config", "smoke", "--out", str(run.parent), "--resume", "--frames", "3000", "--no-progress"])
        == 0
    )
    meta = json.loads((run / "meta.json").read_text())
    assert meta["frames"] >= 3000 > before and len(meta["sessions"]) == 2
    assert (run / "progress.1.csv").read_text() == first_log  # the first session's log is kept whole
    # The episode log goes on from the checkpoint: consecutive numbers, no episode counted twice.
    episodes = _episodes(run)
    assert [int(e["episode"]) for e in episodes] == list(range(1, len(episodes) + 1))
    assert [int(e["frames"]) for e in episodes] == sorted(int(e["frames"]) for e in episodes)
    assert int(episodes[-1]["frames"]) > before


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
    path.write_text("name: x\nalgorithm: {name: sgd}\n")
    with pytest.raises(ConfigError, match=r"'algorithm.name' = 'sgd'.*da3c, a3c, a2c, ppo"):
        load_train_config(path)
    path.write_text("name: x\nalgorithm: {name: ppo, anchor_coef: 1.0}\n")
    with pytest.raises(ConfigError, match=r"0 for ppo \(sb3_dA3C's learners have it: da3c, a3c\)"):
        load_train_config(path)


def test_an_anchored_run_from_a_model_then_shipped_with_its_card(run, tmp_path, capsys, monkeypatch):
    """init_from + anchor_coef: the anchor is the network the run starts from, kept in the run's models; --seed
    gives the run its own folder; ``hwround ship`` copies its best model beside a card that says how to make it."""
    config = tmp_path / "anchored.yaml"
    config.write_text(
        yaml.safe_dump(
            {
                "name": "anchored",
                "algorithm": {"name": "da3c", "learners": 2, "anchor_coef": 0.5},
                "init_from": str(run / "model.zip"),
                "frames": 600,
                "checkpoint_every": 600,
                "evaluation": {"every": 600, "episodes": 2, "levels": ["low"]},
            }
        )
    )
    out = tmp_path / "runs"
    import hwround.training.callbacks as callbacks

    evaluated = []

    def recording_evaluate(policies, *args, **kwargs):
        evaluated.append(DA3C.load(policies[0]).policy.state_dict())
        return evaluate(policies, *args, **kwargs)

    monkeypatch.setattr(callbacks, "evaluate", recording_evaluate)
    assert main(["train", "--config", str(config), "--seed", "3", "--out", str(out), "--no-progress"]) == 0
    folder = out / "anchored_seed3"
    assert json.loads((folder / "meta.json").read_text())["seed"] == 3
    start, trained = DA3C.load(run / "model.zip"), DA3C.load(folder / "model.zip")
    assert trained.anchor_set and trained.anchor_coef == 0.5
    reference = start.policy.state_dict()
    for name, value in trained.anchor_policy.state_dict().items():
        assert value.equal(reference[name]), name
    with (folder / "evals.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    first = rows[0]
    # The drift on the probes is measured against the first evaluation's probabilities, kept intact (a view of
    # the tensor's memory was overwritten when the learners started: NaN or 1e32 values).
    assert len(rows) >= 2 and all(0.0 <= float(r["probe_kl"]) < 1.0 for r in rows[1:])
    # The network it starts from is evaluated first, before any learner could update it: the same episodes as
    # the protocol's evaluation of the init_from file.
    assert int(first["frames"]) == 0
    for name, value in evaluated[0].items():  # not a network a fast learner had already updated
        assert value.equal(reference[name]), name
    summaries, _records = evaluate([str(run / "model.zip")], "train", 2, levels=["low"], workers=1, seed=1_000_003)
    assert float(first["reach"]) == summaries[-1].reaches and float(first["crash"]) == summaries[-1].crashes
    target = tmp_path / "models" / "agent.zip"
    assert main(["ship", "--run", str(folder), "--to", str(target), "--note", "a test agent"]) == 0
    card = json.loads(target.with_suffix(".json").read_text())
    assert card["command"].startswith("hwround train --config") and "--seed 3" in card["command"]
    assert card["seed"] == 3 and card["config"]["algorithm"]["anchor_coef"] == 0.5 and card["what"] == "a test agent"
    assert card["run_frames"] >= 600 and card["evaluations_of_the_run"]
    # Shipped slim: the best policy exactly, without the optimizer's moments or the anchor's copy (the run's
    # checkpoint keeps those); a shipped model that learns on takes its own policy as its anchor.
    shipped, best = DA3C.load(target), DA3C.load(folder / "best.zip")
    assert card["slim"] and not shipped.anchor_set and shipped.anchor_coef == 0.5
    for name, value in shipped.policy.state_dict().items():
        assert value.equal(best.policy.state_dict()[name]), name
    assert main(["ship", "--run", str(tmp_path), "--to", str(target)]) == 2
    assert "not a finished run" in capsys.readouterr().err


@pytest.mark.parametrize("name", sorted(p.stem for p in CONFIG_DIR.joinpath("train").glob("*.yaml")))
def test_every_shipped_training_config_loads(name):
    cfg = load_train_config(name)
    assert cfg.name == name  # the run folder is named after the file a user typed


def test_the_curve_shows_output_states_or_for_a_passives_run_the_mean_return():
    from hwround.training.curves import bottom_series

    active = [{"rollout/share_permitted": "0.5", "rollout/share_not_permitted": "0.3", "rollout/share_caution": "0.2"}]
    label, series = bottom_series(active)
    assert label == "output-state share" and list(series) == ["permitted", "not permitted", "caution"]
    passives = [{"rollout/share_permitted": "0.0", "rollout/share_caution": "0.0", "rollout/ep_rew_mean": "1.5"}]
    label, series = bottom_series(passives)
    assert label == "mean return" and series["mean return (last 100)"].tolist() == [1.5]


def test_sb3s_a2c_trains_with_the_recipe_held_and_pretrained_counting_frames(tmp_path):
    """recipe_a2c through ``hwround train``: pre-training through a temporary head, output states held in the env
    (one transition each) and the budget, the episodes and the evaluations counted in frames."""
    args = [
        "train",
        "--config",
        "studies/algorithm_comparison/configs/recipe_a2c.yaml",
        "--out",
        str(tmp_path),
        "--frames",
        "300",
        "--no-progress",
    ]
    sets = ["pretraining.decisions=40", "pretraining.steps=2", "evaluation.every=300", "evaluation.episodes=1"]
    assert main([*args, "--set", *sets, "checkpoint_every=150"]) == 0
    folder = tmp_path / "recipe_a2c"
    meta = json.loads((folder / "meta.json").read_text())
    assert 300 <= meta["frames"] < 300 + 2 * 5 * 8  # one rollout of 2 envs x 5 transitions of <= 8 frames past it
    assert json.loads((folder / "pretraining.json").read_text())["decisions"] == 40
    with (folder / "episodes.csv").open() as fh:
        episodes = list(csv.DictReader(fh))
    frames = [int(e["frames"]) for e in episodes]
    decisions = [sum(int(e[k]) for k in ("permitted", "not_permitted", "caution")) for e in episodes]
    assert frames == sorted(frames) and all(0 < f <= meta["frames"] for f in frames)
    # An episode's decisions are frames of one env: SB3 counted transitions would stay below them.
    assert episodes and frames[0] >= decisions[0]
