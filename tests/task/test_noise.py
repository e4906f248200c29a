"""Noise presets and specs (configs/noise.yaml, hwround.task.noise), the noise curriculum's schedule and folder
(hwround.training.curriculum), and the robustness sweep."""

import csv
import json
from dataclasses import replace

import numpy as np
import pytest
import yaml

from hwround.cli import main
from hwround.config import ConfigError
from hwround.config.schema import CurriculumConfig, NoisePresets, TaskConfig
from hwround.config.validation import from_mapping
from hwround.envs import RoundaboutInsertionEnv
from hwround.task.noise import noise_preset, noise_presets, noise_task, parse_noise
from hwround.training import curriculum, load_train_config
from hwround.training.curriculum import noised_task, stage_config, train_curriculum


def test_specs_name_a_preset_and_an_optional_scale():
    assert parse_noise("camera") == ("camera", 1.0)
    assert parse_noise("lidar@0.25") == ("lidar", 0.25)
    for bad, named in (("cam", "'cam'"), ("camera@x", "'x'"), ("camera@-1", "'-1'"), ("camera@11", "'11'")):
        with pytest.raises(ValueError, match=named):
            parse_noise(bad)


def test_noise_task_scales_every_sigma_of_the_preset():
    # camera: 1.5 m, 0.4 m, 0.15 rad, 0.5 m (configs/noise.yaml); half of each.
    task = noise_task("camera@0.5")
    assert task["perception_noise"] == pytest.approx(
        {"enabled": True, "position_sigma": 0.75, "size_sigma": 0.2, "heading_sigma": 0.075}
    )
    assert task["path_noise"] == pytest.approx({"enabled": True, "control_sigma": 0.25})
    assert noise_task("camera@0.5", 2.0)["perception_noise"]["position_sigma"] == pytest.approx(1.5)
    assert noise_task("camera", 0.0)["perception_noise"]["enabled"] is False
    assert noise_task("camera", 0.0)["path_noise"]["enabled"] is False
    assert noise_task(None) == {}


def test_the_shipped_presets_are_what_their_comments_say():
    presets = noise_presets()
    assert presets.evaluation in presets.presets
    camera, severe = noise_preset("camera"), noise_preset("severe")
    for key in ("position_sigma", "size_sigma", "heading_sigma", "path_sigma"):
        assert getattr(severe, key) == pytest.approx(2 * getattr(camera, key)), key
    assert all(p.description for p in presets.presets.values())
    # The lidar preset is the noise the task used before the presets (TaskConfig's defaults).
    task = TaskConfig()
    assert noise_preset("lidar").position_sigma == task.perception_noise.position_sigma
    assert noise_preset("lidar").path_sigma == task.path_noise.control_sigma


def test_an_evaluation_preset_that_is_not_listed_is_refused():
    data = {
        "evaluation": "fog",
        "presets": {
            "camera": {
                "description": "x",
                **dict.fromkeys(("position_sigma", "size_sigma", "heading_sigma", "path_sigma"), 1.0),
            }
        },
    }
    with pytest.raises(ConfigError, match="fog"):
        from_mapping(NoisePresets, data)


def test_the_noised_task_perturbs_what_the_active_sees():
    clean = RoundaboutInsertionEnv(config={"task": {"level": "high"}})
    noised_cfg = noised_task(TaskConfig(level="high"), "camera", 1.0)
    assert noised_cfg.perception_noise.enabled and noised_cfg.path_noise.enabled
    assert noised_cfg.path_noise.max_offset == TaskConfig().path_noise.max_offset  # only the sigmas change
    noised = RoundaboutInsertionEnv(config={"task": {"level": "high", **noise_task("camera")}})
    a, _ = clean.reset(seed=3)
    b, _ = noised.reset(seed=3)
    for _ in range(10):
        a, *_ = clean.step(2)
        b, *_ = noised.step(2)
    assert (a["image"] != b["image"]).any()


def _episode(env, seed, steps=12):
    env.reset(seed=seed)
    images = []
    for _ in range(steps):
        obs, *_ = env.step(2)
        images.append(obs["image"])
    return env.unwrapped.actives[0], np.stack(images)


def test_a_noise_scale_of_one_value_is_the_sigmas_as_given_and_zero_is_clean():
    noised = {"level": "high", **noise_task("camera")}
    fixed = RoundaboutInsertionEnv(config={"task": noised})
    one = RoundaboutInsertionEnv(config={"task": {**noised, "noise_scale": [1.0, 1.0]}})
    doubled = RoundaboutInsertionEnv(config={"task": {"level": "high", **noise_task("camera@2")}})
    twice = RoundaboutInsertionEnv(config={"task": {**noised, "noise_scale": [2.0, 2.0]}})
    off = RoundaboutInsertionEnv(config={"task": {**noised, "noise_scale": [0.0, 0.0]}})
    clean = RoundaboutInsertionEnv(config={"task": {"level": "high"}})
    _a, img_a = _episode(fixed, 5)
    b, img_b = _episode(one, 5)
    assert b.noise_scale == 1.0 and (img_a == img_b).all()  # the default draws nothing: the same episode
    c, img_c = _episode(doubled, 5)
    d, img_d = _episode(twice, 5)
    assert (img_c == img_d).all()  # a factor of 2 on every sigma is the preset at scale 2
    assert (c.path == d.path).all()
    e, img_e = _episode(off, 5)
    f, img_f = _episode(clean, 5)
    assert e.noise_scale == 0.0 and (img_e == img_f).all() and (e.path == f.path).all()


def test_each_episode_draws_its_noise_scale_from_the_range():
    task = {"level": "low", **noise_task("camera"), "noise_scale": [0.25, 0.75]}
    env = RoundaboutInsertionEnv(config={"task": task})
    scales = []
    for seed in range(40):
        env.reset(seed=seed)
        scales.append(env.unwrapped.actives[0].noise_scale)
    assert all(0.25 <= s <= 0.75 for s in scales)
    assert len(set(scales)) == 40 and min(scales) < 0.35 and max(scales) > 0.65  # uniform over the range
    env.reset(seed=7)
    first = env.unwrapped.actives[0].noise_scale
    env.reset(seed=7)
    assert env.unwrapped.actives[0].noise_scale == first  # seeded
    with pytest.raises(ConfigError, match="noise_scale"):
        RoundaboutInsertionEnv(config={"task": {"noise_scale": [0.75, 0.25]}})


def test_a_stage_with_an_episode_floor_draws_from_floor_to_its_scale_and_is_evaluated_at_its_top():
    from hwround.training.run import evaluated_task

    cfg = load_train_config("studies/noise_curriculum/configs/noised_da3c_train.yaml")
    cfg = replace(cfg, curriculum=replace(cfg.curriculum, episode_floor=0.0))
    stage = stage_config(cfg, 1, 0.5, None)
    camera = noise_preset("camera")
    assert stage.task.noise_scale == (0.0, 0.5)
    assert stage.task.perception_noise.position_sigma == pytest.approx(camera.position_sigma)  # times the draw
    assert stage.task.path_noise.control_sigma == pytest.approx(camera.path_sigma)
    assert evaluated_task(stage)["noise_scale"] == [0.5, 0.5]
    assert not stage_config(cfg, 0, 0.0, None).task.perception_noise.enabled  # a clean stage stays clean
    with pytest.raises(ConfigError, match="episode_floor"):
        from_mapping(CurriculumConfig, {"noise": "camera", "scales": [0.5, 1.0], "episode_floor": 0.75})


def test_a_curriculum_needs_rising_scales_and_a_known_preset(tmp_path):
    with pytest.raises(ConfigError, match="non-decreasing"):
        from_mapping(CurriculumConfig, {"noise": "camera", "scales": [1.0, 0.5]})
    with pytest.raises(ConfigError, match="at least one"):
        from_mapping(CurriculumConfig, {"noise": "camera"})
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({"name": "bad", "frames": 10, "curriculum": {"noise": "fog", "scales": [1.0]}}))
    with pytest.raises(ConfigError, match=r"curriculum.noise"):
        load_train_config(path)


def test_the_shipped_curriculum_starts_from_the_shipped_agent_and_ends_at_the_evaluation_level():
    cfg = load_train_config("studies/noise_curriculum/configs/noised_da3c_train.yaml")
    assert cfg.curriculum.noise == noise_presets().evaluation and cfg.curriculum.scales[-1] == 1.0
    stage = stage_config(cfg, 2, 0.5, "runs/x/stage1/model.zip")
    assert stage.name == "stage2_x0.5" and stage.init_from == "runs/x/stage1/model.zip"
    assert stage.frames == cfg.curriculum.stage_frames and stage.seed == cfg.seed + 2
    assert stage.task.perception_noise.position_sigma == pytest.approx(0.5 * noise_preset("camera").position_sigma)
    assert stage.curriculum.noise is None  # a stage is an ordinary run


def _fake_stages(monkeypatch, reaches):
    """Replace training by stage folders whose last evaluation reaches ``reaches`` in turn."""
    calls = []

    def fake_run_stage(stage, out, progress, command):
        folder = out / stage.name
        folder.mkdir(parents=True)
        reach = reaches[len(calls)]
        calls.append((stage.name, stage.init_from))
        with (folder / "evals.csv").open("w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=["frames", "wall_s", "reach", "crash", "time_over"])
            writer.writeheader()
            writer.writerow({"frames": 0, "wall_s": 1, "reach": 0.5, "crash": 0.5, "time_over": 0})
            writer.writerow({"frames": 100, "wall_s": 2, "reach": reach, "crash": round(1 - reach, 2), "time_over": 0})
        (folder / "meta.json").write_text(json.dumps({"frames": 100, "wall_s": 2.0, "finished": "now"}))
        for name in ("model.zip", "best.zip"):
            (folder / name).write_text(stage.name)
        return folder

    monkeypatch.setattr(curriculum, "run_stage", fake_run_stage)
    return calls


def test_a_stage_below_the_bar_is_repeated_once_then_the_curriculum_moves_on(monkeypatch, tmp_path):
    cfg = replace(
        load_train_config("studies/noise_curriculum/configs/noised_da3c_train.yaml"),
        curriculum=CurriculumConfig(noise="camera", scales=(0.5, 1.0), stage_frames=100, advance_reach=0.9),
    )
    # Stage 0.5: 0.8 (repeat), 0.85 (the one repeat is spent: on); stage 1.0: 0.95 (passes at once).
    calls = _fake_stages(monkeypatch, [0.8, 0.85, 0.95])
    root = train_curriculum(cfg, tmp_path, progress=False, command="test")
    assert [c[0] for c in calls] == ["stage0_x0.5", "stage1_x0.5", "stage2_x1"]
    assert calls[0][1] == cfg.init_from and calls[1][1] == str(root / "stage0_x0.5" / "model.zip")
    with (root / "curriculum.csv").open() as fh:
        stages = list(csv.DictReader(fh))
    assert [s["advanced"] for s in stages] == ["False", "False", "True"]
    with (root / "evals.csv").open() as fh:
        evals = list(csv.DictReader(fh))
    assert [int(e["frames"]) for e in evals] == [0, 100, 100, 200, 200, 300]  # one axis over the stages
    assert [float(e["scale"]) for e in evals] == [0.5, 0.5, 0.5, 0.5, 1.0, 1.0]
    meta = json.loads((root / "meta.json").read_text())
    assert meta["frames"] == 300 and meta["best"] == {"frames": 300, "reach": 0.95, "crash": 0.05, "time_over": 0.0}
    assert (root / "model.zip").read_text() == "stage2_x1" and (root / "curve.png").is_file()


@pytest.mark.processes
def test_a_curriculum_trains_end_to_end_and_resumes_without_training_again(tmp_path):
    smoke = load_train_config("smoke")
    cfg = replace(
        smoke,
        algorithm=replace(smoke.algorithm, anchor_coef=1.0),  # as the shipped agent, whose file has its anchor
        init_from="models/random_da3c_anchored.zip",
        level_mix=("low",),
        curriculum=CurriculumConfig(noise="camera", scales=(1.0,), stage_frames=300, advance_reach=0.0),
    )
    cfg = replace(cfg, evaluation=replace(cfg.evaluation, every=300, episodes=1))
    root = train_curriculum(cfg, tmp_path, progress=False, command="test")
    stage = json.loads((root / "stage0_x1" / "meta.json").read_text())
    assert stage["frames"] >= 300 and (root / "model.zip").is_file()
    assert yaml.safe_load((root / "stage0_x1" / "config.yaml").read_text())["task"]["perception_noise"]["enabled"]
    train_curriculum(cfg, tmp_path, resume=True, progress=False, command="test")
    assert json.loads((root / "stage0_x1" / "meta.json").read_text()) == stage  # finished: not run again
    # A finished curriculum's resume trains nothing and records no session.
    assert len(json.loads((root / "meta.json").read_text())["sessions"]) == 1


def test_cli_noise_and_robustness(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["evaluate", "--policy", "caution", "--noise", "fog", "--out", str(tmp_path)])
    assert "'fog' is not allowed" in capsys.readouterr().err
    args = ["robustness", "--policy", "caution", "--scales", "0", "1", "--episodes", "1", "--levels", "low"]
    assert main([*args, "--workers", "1", "--out", str(tmp_path), "--name", "rb"]) == 0
    with (tmp_path / "rb.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["position_sigma"]) for r in rows] == [0.0, noise_preset("camera").position_sigma]
    assert (tmp_path / "rb.png").is_file() and "hwround robustness" in (tmp_path / "rb.md").read_text()
