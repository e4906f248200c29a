"""The algorithm comparison: its configs differ only in what is each algorithm's own, the episode log survives a
resume, and the report's figures are the ones its run data gives (hand-made runs with known curves)."""

import csv
import json
from types import SimpleNamespace

import numpy as np
import pytest

from hwround.config.validation import to_mapping
from hwround.training import load_train_config
from hwround.training.callbacks import EpisodeLog

# The study's report lives beside its benchmark.
from studies.algorithm_comparison.report import (
    ALGORITHMS,
    WINDOW,
    first_reaching,
    load_runs,
    moving_average,
    write_report,
)

pytestmark = pytest.mark.processes

#: What each algorithm may set for itself; everything else must be the same in every compare_* config.
OWN = {"name", "n_steps", "batch_size", "n_epochs", "clip_range", "gae_lambda"}


def test_the_compared_configs_share_budget_network_task_learners_and_common_hyperparameters():
    configs = {
        a: to_mapping(load_train_config(f"studies/algorithm_comparison/configs/compare_{a}.yaml")) for a in ALGORITHMS
    }
    base = configs["da3c"]
    for algorithm, cfg in configs.items():
        assert cfg["algorithm"]["name"] == algorithm
        for key in ("network", "task", "level_mix", "frames", "seed", "evaluation", "init_from", "imitation"):
            assert cfg[key] == base[key], (algorithm, key)
        shared = {k: v for k, v in cfg["algorithm"].items() if k not in OWN}
        assert shared == {k: v for k, v in base["algorithm"].items() if k not in OWN}, algorithm
    # As the paper: from scratch, train at high traffic only (at most 8 passives), aggressiveness U[0, 1].
    assert base["init_from"] is None and base["imitation"]["teacher"] is None
    assert base["level_mix"] == ["high"] and base["task"]["aggressiveness"] == [0.0, 1.0]
    assert configs["a3c"]["algorithm"]["n_steps"] == 5 and configs["da3c"]["algorithm"]["n_steps"] is None


def test_moving_average_and_first_reaching_by_hand():
    np.testing.assert_allclose(moving_average(np.array([1, 0, 1, 1]), 2), [0.5, 0.5, 1.0])
    np.testing.assert_allclose(moving_average(np.array([1, 0, 1]), 3), [2 / 3])
    assert moving_average(np.array([1, 0]), 3).size == 0
    with pytest.raises(ValueError, match="window = 0"):
        moving_average(np.array([1.0]), 0)
    assert first_reaching(np.array([0.2, 0.9, 0.95]), np.array([10, 11, 12]), 0.9) == 11
    assert first_reaching(np.array([0.2, 0.5]), np.array([10, 11]), 0.9) is None


def _fake_model(frames: int):
    return SimpleNamespace(num_timesteps=frames, get_env=lambda: None, logger=None)


def _step(log: EpisodeLog, model, frames: int, outcome: str | None) -> None:
    model.num_timesteps = frames
    info = {"outcome": outcome, "state_counts": (3, 1, 0), "aggressiveness": 0.25}
    log.update_locals({"dones": np.array([outcome is not None]), "infos": [info]})
    log.on_step()


def test_the_episode_log_drops_episodes_after_the_checkpoint_it_resumes_from(tmp_path):
    path = tmp_path / "episodes.csv"
    model = _fake_model(0)
    log = EpisodeLog(path, clock=lambda: 1.5)
    log.init_callback(model)
    log.on_training_start({}, {})
    for frames, outcome in ((10, None), (20, "reach"), (35, "crash"), (50, "time_over")):
        _step(log, model, frames, outcome)
    # Killed at frame 50 after a checkpoint at frame 40: the run resumes from 40, the episode at 50 is dropped.
    model = _fake_model(40)
    log = EpisodeLog(path, clock=lambda: 2.0)
    log.init_callback(model)
    log.on_training_start({}, {})
    _step(log, model, 60, "reach")
    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["episode"], r["frames"], r["outcome"]) for r in rows] == [
        ("1", "20", "reach"),
        ("2", "35", "crash"),
        ("3", "60", "reach"),
    ]
    assert rows[0]["permitted"] == "3" and rows[0]["not_permitted"] == "1" and rows[-1]["wall_s"] == "2.0"


def _fake_run(data, algorithm: str, seed: int, reach: list[int], seconds_per_episode: float, permitted: float):
    """A finished run of ``reach`` outcomes, 100 frames an episode, and its protocol evaluation."""
    folder = data / "runs" / f"compare_{algorithm}_seed{seed}"
    folder.mkdir(parents=True)
    with (folder / "episodes.csv").open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(EpisodeLog.FIELDS)
        for k, r in enumerate(reach, start=1):
            outcome = "reach" if r else "crash"
            writer.writerow([k, 100 * k, round(seconds_per_episode * k, 2), outcome, 0.5, 8, 2, 0])
    meta = {
        "algorithm": algorithm,
        "seed": seed,
        "frames": 100 * len(reach),
        "wall_s": seconds_per_episode * len(reach),
    }
    (folder / "meta.json").write_text(json.dumps({**meta, "finished": "now", "command": "hwround train ..."}))
    (folder / "train_command.txt").write_text(f"hwround train --config compare_{algorithm} --seed {seed}\n")
    summary = [
        {
            "level": level,
            "reaches": 0.8,
            "crashes": 0.2,
            "time_overs": 0.0,
            "share_permitted": permitted,
            "share_not_permitted": 1 - permitted,
            "share_caution": 0.0,
        }
        for level in ("low", "medium", "high", "mean")
    ]
    (data / "evals").mkdir(exist_ok=True)
    (data / "evals" / f"{folder.name}.json").write_text(
        json.dumps({"command": "hwround evaluate ...", "episodes_per_level": 150, "summary": summary})
    )


def test_the_report_gives_the_figures_of_its_run_data(tmp_path):
    data = tmp_path / "algorithm_comparison"
    # D-A3C learns at episode 150 (its moving average reaches 0.9 at the episode where 90 of the last 100
    # reached); A3C never does; A2C ends always Permitted.
    learns = [0] * 100 + [1] * 150
    for seed in (0, 1):
        _fake_run(data, "da3c", seed, learns, 0.5, 0.8)
        _fake_run(data, "a3c", seed, [0, 1] * 125, 1.0, 0.7)
        _fake_run(data, "a2c", seed, [1, 0, 0] * 83, 1.0, 0.99)
    # An unfinished run is left out.
    (data / "runs" / "compare_ppo_seed0").mkdir()
    (data / "runs" / "compare_ppo_seed0" / "meta.json").write_text(json.dumps({"algorithm": "ppo", "seed": 0}))
    runs = load_runs(data)
    assert [(r.algorithm, r.seed) for r in runs] == [(a, s) for a in ("da3c", "a3c", "a2c") for s in (0, 1)]
    da3c = runs[0]
    assert da3c.episodes == 250 and da3c.frames_per_second() == pytest.approx(200.0)
    hit = first_reaching(da3c.curve(), np.arange(WINDOW, da3c.episodes + 1), 0.9)
    assert hit == 190  # episodes 91..190: 90 reaches
    md, png = write_report(runs, tmp_path / "algorithm_comparison", command="the command")
    text = md.read_text()
    assert png.stat().st_size > 10_000 and "Made by `the command`" in text
    assert "D-A3C: 2 of 2 seeds reach a moving average of 0.9 (episodes: [190, 190])" in text
    assert "A3C: 0 of 2 seeds" in text
    assert "2 of 2 seeds at or above 0.95: always Permitted" in text
    assert "D-A3C: mixed (2 of 2); A3C: mixed (2 of 2); A2C (SB3): always Permitted (2 of 2)" in text
    row = next(line for line in text.splitlines() if line.strip().startswith("|") and "D-A3C |    0 |" in line)
    assert "190" in row and "0.8" in row  # episodes to 0.9; the training Permitted share 8 / 10


def test_the_committed_comparison_regenerates_from_its_run_data(tmp_path):
    from studies.algorithm_comparison.report import ARCHIVE
    from studies.archive import pack, unpack

    data = unpack(ARCHIVE, tmp_path / "data")
    runs = load_runs(data / "compare")
    assert len(runs) == 12 and len(load_runs(data / "recipe")) == 12, "data.tar.gz holds both comparisons' runs"
    assert pack(data, tmp_path / "again.tar.gz").read_bytes() == ARCHIVE.read_bytes()  # packed deterministically
    from studies.algorithm_comparison import run as bench

    argv = ["--report", "--data", str(tmp_path / "work"), "--archive", str(ARCHIVE), "--out", str(tmp_path)]
    assert bench.main(argv) == 0
    text = (tmp_path / "README.md").read_text()
    for run in runs:
        assert f"--name {run.name}`" in text  # every run's row, with the commands that made it
    assert (tmp_path / "README.png").stat().st_size > 10_000
    assert text.split("\n")[4:] == (ARCHIVE.parent / "README.md").read_text().split("\n")[4:]  # the committed one


def test_the_recipe_comparison_has_its_own_configs_runs_and_report():
    from hwround.training.run import load_train_config
    from studies.algorithm_comparison.report import study_paths, train_command

    assert study_paths("compare") == ("runs/algorithm_comparison", "out/studies/algorithm_comparison/compare")
    assert study_paths("recipe") == ("runs/algorithm_comparison_recipe", "out/studies/algorithm_comparison/recipe")
    with pytest.raises(ValueError, match="configs 'mine' is not allowed; allowed: \\['compare', 'recipe'\\]"):
        study_paths("mine")
    assert train_command("a2c", 1, "runs/x", prefix="recipe")[:3] == [
        "train",
        "--config",
        "studies/algorithm_comparison/configs/recipe_a2c.yaml",
    ]
    configs = [
        load_train_config(f"studies/algorithm_comparison/configs/recipe_{a}.yaml")
        for a in ("da3c", "a3c", "a2c", "ppo")
    ]
    shared = {(c.frames, tuple(c.algorithm.hold), c.algorithm.gae_lambda, c.pretraining.decisions) for c in configs}
    assert shared == {(500_000, (1, 8), 0.95, 24_000)}  # one budget, one exploration, one pre-training
    assert [c.algorithm.aux_coef > 0 for c in configs] == [True, True, False, False]


def test_a_run_already_kept_is_not_trained_again(tmp_path, monkeypatch):
    """Run folders stay on the machine that trained them; the kept small files and evaluation are committed, so a
    study grown over several sessions skips what they show finished, and trains what they do not."""
    from studies import run_folders
    from studies.algorithm_comparison import run as bench
    from studies.run_folders import kept_from_earlier

    kept, evaluation = tmp_path / "results" / "runs" / "recipe_da3c_seed0", tmp_path / "results" / "evals"
    kept.mkdir(parents=True)
    evaluation.mkdir()
    (kept / "meta.json").write_text(json.dumps({"frames": 500_000, "finished": "x"}))
    assert not kept_from_earlier(kept, evaluation / "recipe_da3c_seed0.json", None)  # not evaluated yet
    (evaluation / "recipe_da3c_seed0.json").write_text("{}")
    assert kept_from_earlier(kept, evaluation / "recipe_da3c_seed0.json", 500_000)
    assert not kept_from_earlier(kept, evaluation / "recipe_da3c_seed0.json", 600_000)  # a larger budget
    trained = []
    monkeypatch.setattr(run_folders.subprocess, "run", lambda *a, **k: trained.append(a))
    bench.run_one("da3c", 0, tmp_path / "runs", tmp_path / "results", 500_000, 10, "recipe")
    assert trained == []
    with pytest.raises(FileNotFoundError):  # a larger budget trains (here: a stub that makes nothing)
        bench.run_one("da3c", 0, tmp_path / "runs", tmp_path / "results", 600_000, 10, "recipe")
    assert "studies/algorithm_comparison/configs/recipe_da3c.yaml" in trained[0][0]  # the study's own config


def test_a_kept_run_log_is_compressed_and_read_back_the_same(tmp_path):
    """The long per-episode log of a kept run is stored as episodes.csv.gz, the same bytes for the same content
    (no name or time in its header), and the reports read it as they read the plain file."""
    from hwround.outputs import open_text
    from studies.run_folders import keep_small_files

    run = tmp_path / "run"
    run.mkdir()
    (run / "episodes.csv").write_text("frames,wall_s,outcome\n100,1.5,reach\n")
    (run / "meta.json").write_text("{}")
    kept = tmp_path / "kept"
    keep_small_files(run, kept, ["episodes.csv", "meta.json"], ["train", "--config", "x"])
    assert sorted(p.name for p in kept.iterdir()) == ["episodes.csv.gz", "meta.json", "train_command.txt"]
    first = (kept / "episodes.csv.gz").read_bytes()
    keep_small_files(run, kept, ["episodes.csv"], ["train"])
    assert (kept / "episodes.csv.gz").read_bytes() == first
    with open_text(kept / "episodes.csv") as fh:
        assert fh.read() == "frames,wall_s,outcome\n100,1.5,reach\n"
    with pytest.raises(FileNotFoundError, match=r"nor evals.csv.gz"):
        open_text(kept / "evals.csv")


def test_the_reports_setting_is_read_from_the_runs_configs():
    from studies.algorithm_comparison.report import setting

    paper = SimpleNamespace(algorithm="da3c", config={"task": {"scenario": "train", "level": "high"}})
    assert setting([paper]) == (
        "train, high traffic, aggressiveness U[0, 1], from scratch, the paper's reward and network, 2 learner "
        "processes or 2 envs, the frame budget of its config"
    )
    recipe = {
        "task": {"scenario": "train", "aggressiveness": [0.0, 1.0]},
        "level_mix": ["low", "medium", "high"],
        "pretraining": {"decisions": 24000},
        "algorithm": {"hold": [1, 8], "aux_coef": 1.0},
    }
    runs = [
        SimpleNamespace(algorithm="da3c", config=recipe),
        SimpleNamespace(algorithm="a2c", config={**recipe, "algorithm": {"hold": [1, 8], "aux_coef": 0.0}}),
    ]
    text = setting(runs)
    assert text.startswith("train, traffic levels mixed (low, medium, high), aggressiveness U[0, 1]")
    assert "pre-training on simulator targets before RL (24,000 decisions)" in text
    assert "held exploration (a sampled output state kept 1 to 8 decisions)" in text
    assert text.endswith("the auxiliary loss during RL for D-A3C")


def test_a_recipe_runs_commands_name_its_own_configs_and_folders(tmp_path):
    from studies.algorithm_comparison.report import _evaluation_command, _run_command

    (tmp_path / "config.yaml").write_text("name: recipe_a2c_seed1\n")
    command = _run_command({"algorithm": "a2c", "seed": 1}, tmp_path)
    assert command == (
        "hwround train --config studies/algorithm_comparison/configs/recipe_a2c.yaml --seed 1 "
        "--out runs/algorithm_comparison_recipe --no-progress"
    )
    run = SimpleNamespace(
        name="recipe_a2c_seed1", config={"name": "recipe_a2c_seed1"}, evaluation={"episodes_per_level": 150}
    )
    assert _evaluation_command(run) == (
        "hwround evaluate --policy runs/algorithm_comparison_recipe/recipe_a2c_seed1/model.zip --scenario train "
        "--episodes 150 --out out/studies/algorithm_comparison/recipe/evals --name recipe_a2c_seed1"
    )
