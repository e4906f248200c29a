"""Nothing a user keeps is lost or silently wrong: one test per fault found by probing the commands that write
runs, models and tables (resume, ship, evaluate, sweeps, videos, labels), bounded inputs, a reward that never
pays for a crash, strict configs and JSON, and model files named as what they are."""

import json
import pickle
import warnings
import zipfile

import numpy as np
import pytest
import yaml

from hwround.cli import main
from hwround.config import ConfigError
from hwround.config.schema import RewardConfig
from hwround.envs.insertion import RoundaboutInsertionEnv
from hwround.outputs import OverwriteRefused, refuse_overwrite, strict_json
from hwround.task.reward import alpha, r_danger, r_terminal
from hwround.training import load_train_config
from hwround.training.run import prepare_run_folder
from sb3_dA3C import DA3C, ModelFileError, inspect_model_file


def strict_load(text: str):
    """json.loads that refuses NaN and infinities, as JavaScript's JSON.parse does."""
    return json.loads(text, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(f"{c} is not JSON")))


# ------------------------------------------------------------------------------------------ train: resume


@pytest.fixture(scope="module")
def killed_run(tmp_path_factory):
    """A smoke run whose checkpoint holds 1,000 frames, as a run killed -9 after its first checkpoint."""
    out = tmp_path_factory.mktemp("runs")
    argv = ["train", "--config", "smoke", "--out", str(out), "--frames", "1000", "--no-progress"]
    assert main(argv) == 0
    folder = out / "smoke"
    meta = json.loads((folder / "meta.json").read_text())
    del meta["finished"]
    (folder / "meta.json").write_text(json.dumps(meta))
    (folder / "model.zip").unlink()
    return folder, meta["frames"]


@pytest.mark.processes  # trains a run (killed_run)
def test_a_resumed_run_trains_only_what_its_budget_lacks(killed_run):
    folder, at_kill = killed_run
    argv = ["train", "--config", "smoke", "--out", str(folder.parent), "--frames", "1500", "--resume", "--no-progress"]
    assert main(argv) == 0
    meta = json.loads((folder / "meta.json").read_text())
    # SB3 adds the checkpoint's frames to learn()'s budget: without the fix this ends at >= 2,500.
    assert 1500 <= meta["frames"] < 2000 and at_kill < 1500
    assert DA3C.load(folder / "model.zip").num_timesteps == meta["frames"]


@pytest.mark.processes  # trains a run (killed_run)
def test_resuming_a_finished_run_trains_nothing(killed_run, capsys):
    folder, _ = killed_run
    argv = ["train", "--config", "smoke", "--out", str(folder.parent), "--frames", "1500", "--resume", "--no-progress"]
    if not (folder / "model.zip").exists():  # run alone: finish the killed run first
        assert main(argv) == 0
    capsys.readouterr()
    model, meta = (folder / "model.zip").read_bytes(), (folder / "meta.json").read_text()
    assert main(argv) == 0
    assert "already finished" in capsys.readouterr().out
    assert (folder / "model.zip").read_bytes() == model and (folder / "meta.json").read_text() == meta


@pytest.mark.processes  # trains a run (killed_run)
def test_a_resume_with_another_config_is_refused_before_anything_is_written(killed_run, tmp_path, capsys):
    folder, _ = killed_run
    edited = yaml.safe_load((folder / "config.yaml").read_text())
    edited["algorithm"]["ent_coef"] = 0.05
    edited["evaluation"]["episodes"] = 4
    path = tmp_path / "smoke.yaml"
    path.write_text(yaml.safe_dump(edited))
    before = {name: (folder / name).read_bytes() for name in ("config.yaml", "meta.json")}
    assert main(["train", "--config", str(path), "--out", str(folder.parent), "--resume", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "differs in: algorithm.ent_coef, evaluation.episodes" in err
    assert {name: (folder / name).read_bytes() for name in before} == before


def test_a_new_run_refuses_a_used_folder_unless_forced(tmp_path):
    cfg = load_train_config("smoke")
    folder = tmp_path / "smoke"
    folder.mkdir()
    (folder / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="--force to delete it"):
        prepare_run_folder(cfg, folder, resume=False)
    assert prepare_run_folder(cfg, folder, resume=False, force=True) is False and not folder.exists()
    with pytest.raises(FileNotFoundError, match="nothing to resume"):
        prepare_run_folder(cfg, folder, resume=True)


# ------------------------------------------------------------------------------------------ ship


@pytest.mark.processes  # trains a run (killed_run)
def test_ship_refuses_to_replace_a_model_and_says_when_a_run_is_unfinished(killed_run, tmp_path, capsys):
    folder, _ = killed_run
    runs = {}
    for state in ("unfinished", "finished"):
        copy = runs[state] = tmp_path / state
        copy.mkdir()
        for name in ("best.zip", "config.yaml", "evals.csv"):
            (copy / name).write_bytes((folder / name).read_bytes())
        meta = json.loads((folder / "meta.json").read_text())
        meta.pop("finished", None)
        if state == "finished":
            meta["finished"] = "2026-12-21 12:00:00"
        (copy / "meta.json").write_text(json.dumps(meta))
    target = tmp_path / "models" / "agent.zip"
    assert main(["ship", "--run", str(runs["unfinished"]), "--to", str(target)]) == 0
    card = strict_load(target.with_suffix(".json").read_text())
    assert card["run_finished"] is False
    kept = target.read_bytes()
    assert main(["ship", "--run", str(runs["finished"]), "--to", str(target)]) == 2
    assert "refusing to replace" in capsys.readouterr().err and target.read_bytes() == kept
    assert main(["ship", "--run", str(runs["finished"]), "--to", str(target), "--force"]) == 0
    assert strict_load(target.with_suffix(".json").read_text())["run_finished"] is True


def test_every_shipped_card_is_strict_json():
    from hwround.config.shipped import model_dirs

    cards = sorted(p for d in model_dirs() for p in d.glob("*.json"))
    assert {"train_da3c_scratch", "passives_learned"} <= {p.stem for p in cards}
    for card in cards:
        strict_load(card.read_text())
    assert strict_json({"kl": float("nan"), "x": [np.float64("inf"), np.int64(3)]}) == strict_json(
        {"kl": None, "x": [None, 3]}
    )


# ------------------------------------------------------------------------------------------ evaluate and sweeps

EVALUATE = ["evaluate", "--episodes", "1", "--levels", "low", "--workers", "1", "--name", "t"]


def test_evaluate_replaces_only_its_own_results(tmp_path, capsys):
    out = ["--out", str(tmp_path)]
    assert main([*EVALUATE, "--policy", "wait", *out]) == 0
    first = (tmp_path / "t.md").read_text()
    assert main([*EVALUATE, "--policy", "wait", *out]) == 0  # the same command: the same table again
    assert main([*EVALUATE, "--policy", "permitted", *out]) == 2
    err = capsys.readouterr().err
    assert "refusing to replace" in err and "made by `hwround evaluate" in err and "--force" in err
    assert (tmp_path / "t.md").read_text() == first
    assert main([*EVALUATE, "--policy", "permitted", *out, "--force"]) == 0
    assert "| permitted |" in (tmp_path / "t.md").read_text()


def test_a_failed_evaluation_leaves_nothing_that_blocks_the_corrected_one(tmp_path, capsys):
    bad = tmp_path / "notes.zip"
    bad.write_text("not a model")
    out = ["--out", str(tmp_path)]
    assert main([*EVALUATE, "--policy", str(bad), *out]) == 2
    assert "not a zip archive" in capsys.readouterr().err
    assert not list(tmp_path.glob("*.partial.jsonl"))
    assert main([*EVALUATE, "--policy", "wait", *out]) == 0


def test_a_header_without_chunks_holds_nothing_to_keep(tmp_path):
    from hwround.evaluation.protocol import ChunkLog

    path = tmp_path / "t.partial.jsonl"
    path.write_text(json.dumps({"evaluation": {"policies": ["other"]}}) + "\n")
    log = ChunkLog(path, {"policies": ["wait"]})
    assert log.done == {}


def test_a_runaway_episode_count_is_refused_at_once(capsys):
    with pytest.raises(SystemExit):
        main(["evaluate", "--policy", "wait", "--episodes", "10000000000000"])
    assert "allowed: an integer >= 1 and <= 100,000" in capsys.readouterr().err
    from hwround.evaluation import evaluate

    with pytest.raises(ValueError, match="1 <= episodes <= 100,000"):
        evaluate(["wait"], episodes=10**13)


@pytest.mark.parametrize(
    "argv, made",
    [
        (["aggressiveness", "--policy", "wait", "--name", "s"], ["s.md"]),
        (["robustness", "--policy", "wait", "--name", "s"], ["s.md", "s.png"]),
        (["replay", "--map", "m.osm", "--tracks", "t.csv", "--policy", "wait"], ["replay.md"]),
        (["render", "--policy", "wait", "--level", "low"], ["train_low_wait_seed0.mp4"]),
    ],
)
def test_sweeps_replays_and_videos_refuse_what_another_command_made(tmp_path, capsys, argv, made):
    for name in made:
        (tmp_path / name).write_text("# s\n\nMade by `hwround something else`.\n")
    assert main([*argv, "--out", str(tmp_path)]) == 2
    assert "refusing to replace" in capsys.readouterr().err


def test_a_labels_file_is_never_replaced_without_force(tmp_path, capsys):
    labels = tmp_path / "labels.json"
    labels.write_text('{"labeller": "ann"}')
    argv = ["label", "--map", "m.osm", "--tracks", "t.csv", "--labeller", "bob", "--out", str(labels)]
    assert main(argv) == 2
    assert "a labels file holds a person's work" in capsys.readouterr().err
    assert labels.read_text() == '{"labeller": "ann"}'


def test_refuse_overwrite_rules(tmp_path):
    md = tmp_path / "x.md"
    refuse_overwrite([md], "hwround a")  # nothing there yet
    md.write_text("Made by `hwround a --force`.")
    refuse_overwrite([md], "hwround a")  # the same command (a forced run is the same command)
    with pytest.raises(OverwriteRefused, match="made by `hwround a --force`"):
        refuse_overwrite([md], "hwround b")
    refuse_overwrite([md], "hwround b", force=True)
    with pytest.raises(OverwriteRefused):
        refuse_overwrite([md], None)  # no command may replace it


# ------------------------------------------------------------------------------------------ the reward


@pytest.mark.parametrize(
    "aggressiveness, a, crash, danger",
    [
        (-1.0, 2.0, -0.2 - 1.8 * 2.0, -(0.002 + 0.005) * 2.0),
        (0.0, 1.0, -2.0, -0.007),
        (1.0, 0.0, -0.2, 0.0),
        (2.0, 0.0, -0.2, 0.0),  # 1 - 2 = -1 would make a crash pay +1.6 and tailgating earn +0.007
    ],
)
def test_the_reward_keeps_its_sign_at_any_aggressiveness(aggressiveness, a, crash, danger):
    cfg = RewardConfig()
    assert alpha(aggressiveness) == a
    assert r_terminal("crash", aggressiveness, cfg) == pytest.approx(crash)
    assert r_danger(aggressiveness, True, True, cfg) == pytest.approx(danger)
    assert r_terminal("crash", aggressiveness, cfg) < r_terminal("reach", aggressiveness, cfg)
    assert r_danger(aggressiveness, True, True, cfg) <= 0.0


def test_training_configs_keep_aggressiveness_in_the_training_range(tmp_path):
    path = tmp_path / "x.yaml"
    path.write_text("name: x\ntask: {aggressiveness: [0, 2]}\n")
    with pytest.raises(ConfigError, match=r"'task.aggressiveness' = \[0.0, 2.0\] is not allowed.*inside \[0, 1\]"):
        load_train_config(path)
    path.write_text("name: x\nextrapolated_aggressiveness: true\ntask: {aggressiveness: [0, 2]}\n")
    assert load_train_config(path).task.aggressiveness == (0.0, 2.0)


# ------------------------------------------------------------------------------------------ the env


@pytest.mark.parametrize(
    "config, message",
    [
        ({"taks": {"level": "low"}}, r"unknown config key\(s\) \['taks'\]"),
        ({"task": "low"}, r"config\['task'\] = 'low' is not allowed; allowed: a mapping"),
    ],
)
def test_a_bad_env_config_is_named(config, message):
    import gymnasium as gym

    import hwround  # noqa: F401 - registers the ids

    with pytest.raises(ValueError, match=message):
        RoundaboutInsertionEnv(config=config)
    with pytest.raises(ValueError, match=message):
        gym.make("hwround/RoundaboutInsertion-train-v0", config=config)


def test_an_env_pickles_and_its_copy_goes_on_exactly():
    env = RoundaboutInsertionEnv(config={"task": {"level": "high"}}, render_mode="rgb_array")
    env.reset(seed=3)
    env.render()  # a renderer and pygame surfaces to leave out
    for _ in range(10):
        env.step(2)
    copy = pickle.loads(pickle.dumps(env))
    for t in range(60):
        a, b = env.step(t % 3), copy.step(t % 3)
        assert a[1] == b[1] and (a[0]["image"] == b[0]["image"]).all() and a[4]["outcome"] == b[4]["outcome"]
        if a[2] or a[3]:
            break
    assert copy.render().shape == env.render().shape


def test_render_without_a_render_mode_warns_as_gymnasium_does():
    env = RoundaboutInsertionEnv()
    env.reset(seed=0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert env.render() is None
    assert any("without specifying any render mode" in str(w.message) for w in caught)


# ------------------------------------------------------------------------------------------ model files


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("files")
    DA3C("MlpPolicy", "CartPole-v1", n_workers=1, seed=0).save(folder / "cartpole.zip")
    (folder / "text.zip").write_text("hello")
    whole = (folder / "cartpole.zip").read_bytes()
    (folder / "truncated.zip").write_bytes(whole[: len(whole) // 2])
    with zipfile.ZipFile(folder / "other.zip", "w") as archive:
        archive.writestr("readme.txt", "not a model")
    return folder


@pytest.mark.parametrize(
    "name, message",
    [
        ("text.zip", "not a model file: not a zip archive"),
        ("truncated.zip", "damaged or truncated model file"),
        ("other.zip", "a zip archive but not a Stable-Baselines3 model"),
    ],
)
def test_a_file_that_is_no_model_is_named_as_what_it_is(files, name, message, capsys):
    with pytest.raises(ModelFileError, match=message):
        inspect_model_file(files / name)
    with pytest.raises(ModelFileError, match=message):
        DA3C.load(files / name)
    assert main(["render", "--policy", str(files / name), "--out", str(files / "videos")]) == 2
    err = capsys.readouterr().err
    assert "another library" not in err and name in err


def test_a_model_of_another_observation_space_is_refused_by_name(files, tmp_path, capsys):
    assert inspect_model_file(files / "cartpole.zip").algorithm == "DA3C"
    policy = ["--policy", str(files / "cartpole.zip")]
    assert main([*EVALUATE, *policy, "--out", str(tmp_path)]) == 2
    assert "was trained on observations Box(" in capsys.readouterr().err
    assert main(["render", *policy, "--level", "low", "--out", str(tmp_path)]) == 2
    assert "was trained on observations Box(" in capsys.readouterr().err


@pytest.mark.processes  # trains a run (killed_run)
def test_a_resume_checkpoint_that_is_no_model_is_named(killed_run, tmp_path, capsys):
    folder, _ = killed_run
    copy = tmp_path / "smoke"
    copy.mkdir()
    for name in ("config.yaml", "meta.json"):
        (copy / name).write_bytes((folder / name).read_bytes())
    (copy / "checkpoint.zip").write_text("garbage")
    argv = ["train", "--config", "smoke", "--out", str(tmp_path), "--frames", "1500", "--resume", "--no-progress"]
    assert main(argv) == 2
    assert "checkpoint.zip is not a model file: not a zip archive" in capsys.readouterr().err
    meta = json.loads((copy / "meta.json").read_text())
    assert meta == json.loads((folder / "meta.json").read_bytes())  # no session added by the failed resume


@pytest.mark.processes  # trains a run (killed_run)
def test_a_resume_whose_checkpoint_holds_the_budget_evaluates_and_finishes(killed_run, tmp_path):
    """The natural path: Ctrl-C of ``--frames 3000`` after a checkpoint, resumed with a budget the checkpoint
    already holds and no evaluation of it yet: the run is evaluated and finished (it raised AttributeError)."""
    folder, at_kill = killed_run
    copy = tmp_path / "smoke"
    copy.mkdir()
    for name in ("config.yaml", "meta.json", "checkpoint.zip"):
        (copy / name).write_bytes((folder / name).read_bytes())
    argv = ["train", "--config", "smoke", "--out", str(tmp_path), "--frames", str(at_kill), "--resume", "--no-progress"]
    assert main(argv) == 0
    assert (copy / "model.zip").exists() and (copy / "evals.csv").read_text().count("\n") == 2
    assert "finished" in json.loads((copy / "meta.json").read_text())


@pytest.mark.parametrize("total", [-5, 0, 1.5, "100"])
def test_learn_refuses_a_budget_that_is_no_positive_integer(total):
    with pytest.raises(ValueError, match=f"total_timesteps = {total!r} is not allowed"):
        DA3C("MlpPolicy", "CartPole-v1", n_workers=1).learn(total)


# ------------------------------------------------------------------------------------------ other inputs


@pytest.mark.parametrize("content", ["", "not xml at all", "<?xml version='1.0'?><gpx></gpx>"])
def test_replay_names_a_map_that_is_no_osm_document(tmp_path, capsys, content):
    osm = tmp_path / "map.osm"
    osm.write_text(content)
    tracks = tmp_path / "t.csv"
    tracks.write_text("track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width\n")
    assert main(["replay", "--map", str(osm), "--tracks", str(tracks), "--policy", "wait", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert str(osm) in err and ("is empty" in err or "is not an OSM XML map" in err)


def test_an_unwritable_out_is_refused_before_any_work(capsys):
    assert main([*EVALUATE, "--policy", "wait", "--out", "/proc/hwround-results"]) == 2
    assert "cannot write to /proc/hwround-results" in capsys.readouterr().err


def test_aggressiveness_options_name_both_bounds_and_refuse_at_parsing(capsys):
    with pytest.raises(SystemExit):
        main(["aggressiveness", "--policy", "wait", "--values", "99"])
    assert "99 is not allowed; allowed: a number >= -5 and <= 5" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["evaluate", "--help"])
    assert "from -5 to 5" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["train", "--config", "smoke", "--frames", "100000000000"], "'frames' = 100000000000 is not allowed"),
        (["render", "--episodes", "10000000000000"], "allowed: an integer >= 1 and <= 1,000"),
    ],
)
def test_runaway_budgets_of_train_and_render_are_refused(tmp_path, capsys, argv, message):
    try:
        code = main([*argv, "--out", str(tmp_path)])
    except SystemExit as exit_:
        code = exit_.code
    assert code == 2 and message in capsys.readouterr().err
    assert not any(tmp_path.iterdir())  # refused before anything is written


def test_an_evaluation_worker_exits_once_its_main_process_is_gone():
    """A SIGTERM'd ``hwround evaluate`` leaves no pool worker evaluating for nobody: each exits with its main."""
    import subprocess
    import sys

    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()  # a process number that no longer runs
    script = (
        "import time\n"
        "from hwround.evaluation.protocol import exit_with_main\n"
        f"exit_with_main({gone.pid})\n"
        "time.sleep(30)\n"
    )
    worker = subprocess.run([sys.executable, "-c", script], timeout=20)
    assert worker.returncode == 1


def test_the_provenance_line_names_version_commit_and_uncommitted_changes():
    from hwround.outputs import provenance_line

    stamp = {"hwround": "0.1.0", "git_commit": "0123456789abcdef0123", "git_dirty": False}
    assert provenance_line(stamp) == "hwround 0.1.0, commit 0123456789ab"
    assert provenance_line({**stamp, "git_dirty": True}).endswith("commit 0123456789ab (uncommitted changes)")
    assert provenance_line({"hwround": "unknown", "git_commit": "unknown", "git_dirty": None}) == (
        "hwround unknown, commit unknown"
    )


def test_a_report_stamped_by_made_by_names_its_command_and_code(tmp_path):
    from hwround.outputs import made_by, recorded_command

    stamp = {"hwround": "0.1.0", "git_commit": "0123456789abcdef0123", "git_dirty": False}
    line = made_by("python -m benchmarks.x --seed 1", stamp)
    assert line == "Made by `python -m benchmarks.x --seed 1` (hwround 0.1.0, commit 0123456789ab)"
    (tmp_path / "r.md").write_text(f"# r\n\n{line}; 3 levels.\n")
    assert recorded_command(tmp_path / "r.md") == "python -m benchmarks.x --seed 1"  # the overwrite check reads it
