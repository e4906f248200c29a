"""The from-scratch report: computed from run folders (synthetic here), every figure traceable to the files."""

from __future__ import annotations

import json

import yaml

# The study's report lives beside its benchmark.
from studies.training_from_scratch.report import (
    ablation_findings,
    chance_of_fall,
    deviations,
    equal_frames_rows,
    load_runs,
    recipe_rows,
    shared_frames,
    write_report,
)


def _level(level, reach, shares):
    p, n, c = shares
    return {
        "level": level,
        "reaches": reach,
        "crashes": 1 - reach,
        "time_overs": 0.0,
        "share_permitted": p,
        "share_not_permitted": n,
        "share_caution": c,
    }


def _write_run(root, name, seed, evals, shares_by_level, config):
    folder = root / "training_from_scratch" / "runs" / name
    folder.mkdir(parents=True)
    (folder / "meta.json").write_text(
        json.dumps({"seed": seed, "frames": 2000, "wall_s": 120.0, "finished": "x", "command": "hwround train"})
    )
    (folder / "config.yaml").write_text(yaml.safe_dump({"name": name, "frames": 2000, **config}))
    (folder / "evals.csv").write_text(
        "frames,wall_s,reach,crash,time_over\n" + "".join(f"{f},{w},{r},{1 - r},0\n" for f, w, r in evals)
    )
    (folder / "episodes.csv").write_text(
        "episode,frames,wall_s,outcome,aggressiveness,permitted,not_permitted,caution\n"
        + "".join(f"{k},{10 * k},{k},{'reach' if k % 2 else 'crash'},0.5,5,3,2\n" for k in range(1, 201))
    )
    summary = [_level(level, 0.9, s) for level, s in shares_by_level.items()]
    evals_dir = root / "training_from_scratch" / "evals"
    evals_dir.mkdir(exist_ok=True)
    (evals_dir / f"{name}.json").write_text(json.dumps({"summary": summary}))


def test_the_report_reads_runs_and_judges_their_policies(tmp_path):
    recipe = {
        "algorithm": {"aux_coef": 1.0, "hold": [1, 8], "gae_lambda": 0.95},
        "pretraining": {"decisions": 100, "steps": 5},
    }
    reads = {"low": (0.8, 0.1, 0.1), "medium": (0.7, 0.2, 0.1), "high": (0.6, 0.3, 0.1), "mean": (0.7, 0.2, 0.1)}
    constant = {level: (1.0, 0.0, 0.0) for level in ("low", "medium", "high", "mean")}
    _write_run(tmp_path, "scratch_x_seed0", 0, [(0, 10, 0.5), (1000, 60, 0.96), (2000, 120, 0.9)], reads, recipe)
    _write_run(tmp_path, "scratch_x_seed1", 1, [(0, 10, 0.5), (2000, 120, 0.8)], constant, recipe)
    runs = load_runs(tmp_path / "training_from_scratch")
    assert [(r.recipe, r.seed) for r in runs] == [("scratch_x", 0), ("scratch_x", 1)]
    first, second = runs
    assert first.first_skilled()["frames"] == 1000 and second.first_skilled() is None
    assert abs(first.fall_after_best() - 0.06) < 1e-9 and second.fall_after_best() == 0.0
    assert first.reads_traffic() and not second.reads_traffic()
    # One row per recipe: its seeds' mean outcome, mean and worst medium reach, largest fall, seeds reading traffic.
    assert recipe_rows({"scratch_x": runs}) == [
        ["scratch_x", 2, "2,000", "0.900 / 0.100 / 0.000", "0.900", "0.900", "0.060", "1 of 2"]
    ]
    md, png = write_report(runs, tmp_path / "training_from_scratch", command="the command")
    text = md.read_text()
    assert "feature pre-training (100 decisions, 5 steps)" in text and "GAE lambda 0.95" in text
    policy_rows = [
        line for line in text.splitlines() if line.startswith("|") and line.rstrip().endswith(("yes |", "no |"))
    ]
    assert [row.rstrip(" |").split()[-1] for row in policy_rows] == ["yes", "no"]
    assert "0.960 at 1,000" in text  # the best periodic evaluation and its frames
    assert png.stat().st_size > 0 and "Made by `the command`" in text


def test_recipes_of_different_budgets_compare_at_the_frames_all_their_runs_share(tmp_path):
    """An ablation of a shorter budget is set beside the full recipe at the frames every run was evaluated at:
    the seeds' mean reach (and range) there, each seed's first skilled one, the probe shares at the last."""
    full = {"algorithm": {"hold": [1, 8]}}
    shares = {level: (0.8, 0.1, 0.1) for level in ("low", "medium", "high", "mean")}
    _write_run(
        tmp_path, "scratch_x_seed0", 0, [(0, 1, 0.1), (1000, 2, 0.96), (2000, 3, 0.98), (3000, 4, 0.9)], shares, full
    )
    _write_run(
        tmp_path, "scratch_x_seed1", 1, [(0, 1, 0.3), (1000, 2, 0.90), (2000, 3, 0.94), (3000, 4, 1.0)], shares, full
    )
    _write_run(tmp_path, "scratch_x_no_hold_seed0", 0, [(0, 1, 0.2), (1000, 2, 0.5), (2000, 3, 0.7)], shares, {})
    runs = load_runs(tmp_path / "training_from_scratch")
    assert shared_frames(runs) == [0, 1000, 2000]
    recipes = {}
    for r in runs:
        recipes.setdefault(r.recipe, []).append(r)
    # _write_run's evals.csv has no probe columns: no shares
    assert equal_frames_rows(recipes, [1000, 2000]) == [
        ["scratch_x", 2, "0.930 (0.90-0.96)", "0.960 (0.94-0.98)", "1,000, never", "-"],
        ["scratch_x_no_hold", 1, "0.500", "0.700", "never", "-"],
    ]
    # The ablation against its recipe: the option it lacks, its mean reach over those evaluations against the
    # range of the recipe's seeds' means (0.92 and 0.97), and what its end policy is.
    assert ablation_findings(recipes, [1000, 2000]) == [
        "- **without held exploration [1, 8]** (`scratch_x_no_hold`, 1 seed): mean reach 0.600 over the "
        "evaluations at 1,000-2,000 frames, against 0.920-0.970 for `scratch_x`'s 2 seeds, worse than every seed "
        "with it: a sign the option helps; skilled (>= 0.95) there in 0 of 1; 2,000 frames after 0.1 min against "
        "0.1; its end policy reads traffic in 0 of 1 seeds, its largest output state Permitted (0.80 of the "
        "protocol's decisions)."
    ]
    md, _ = write_report(runs, tmp_path / "training_from_scratch", command="c")
    assert "## Recipes at equal frames" in md.read_text() and "reach at 2,000" in md.read_text()
    assert "without held exploration [1, 8]" in md.read_text()


def test_an_ablation_whose_seeds_overlap_its_recipes_is_called_no_measurable_effect(tmp_path):
    full = {"algorithm": {"hold": [1, 8], "aux_coef": 1.0}}
    shares = {level: (0.8, 0.1, 0.1) for level in ("low", "medium", "high", "mean")}
    _write_run(tmp_path, "scratch_x_seed0", 0, [(1000, 2, 0.90)], shares, full)
    _write_run(tmp_path, "scratch_x_seed1", 1, [(1000, 2, 0.98)], shares, full)
    # The ablation's mean (0.885) is below both seeds with it, but one of its seeds is not: the ranges overlap.
    without = {"algorithm": {"hold": [1, 8]}}
    _write_run(tmp_path, "scratch_x_no_aux_seed0", 0, [(1000, 2, 0.85)], shares, without)
    _write_run(tmp_path, "scratch_x_no_aux_seed1", 1, [(1000, 2, 0.96)], shares, without)
    recipes = {}
    for r in load_runs(tmp_path / "training_from_scratch"):
        recipes.setdefault(r.recipe, []).append(r)
    (line,) = ablation_findings(recipes, [1000])
    assert line.startswith(
        "- **without auxiliary targets (aux_coef 1)** (`scratch_x_no_aux`, 2 seeds): mean reach 0.850-0.960 over "
        "the evaluations at 1,000-1,000 frames, against 0.900-0.980"
    )
    assert "overlapping the seeds with it: no effect these seeds can tell; skilled (>= 0.95) there in 1 of 2" in line


def test_deviations_of_the_papers_d_a3c_are_none():
    assert deviations({"algorithm": {"hold": [1, 1]}}) == ["none (the paper's D-A3C)"]
    assert deviations({"algorithm": {"policy_warmup": 5000}}) == ["critic warm-up (5,000 frames)"]
    assert deviations({"algorithm": {"linear_decay": True}}) == ["learning rate decaying linearly to 0"]


def test_the_report_shows_the_indecision_penalty_of_each_measured_mode(tmp_path):
    recipe = {"algorithm": {"hold": [1, 8]}}
    shares = {level: (0.8, 0.1, 0.1) for level in ("low", "medium", "high", "mean")}
    _write_run(tmp_path, "scratch_x_seed0", 0, [(0, 10, 0.5), (1000, 60, 0.96)], shares, recipe)
    row = {"r_danger": 0.0, "r_terminal": -0.5, "r_speed": 0.1, "reach": 0.1, "crash": 0.2, "time_over": 0.7}
    measured = {
        "command": "python -m benchmarks.reward_terms --policy random --hold 1 8",
        "policy": "random",
        "episodes": 100,
        "level": "medium",
        "rows": [{**row, "mode": "sampled", "r_indecision": -2.5}, {**row, "mode": "held", "r_indecision": -0.6}],
    }
    runs = load_runs(tmp_path / "training_from_scratch")
    md, _ = write_report(runs, tmp_path / "training_from_scratch", command="c", indecision=[measured])
    lines = [line for line in md.read_text().splitlines() if line.startswith("|") and "`random`" in line]
    assert [[c.strip() for c in line.strip("|").split("|")][1:3] for line in lines] == [
        ["sampled", "-2.500"],
        ["held", "-0.600"],
    ]
    assert all("`python -m benchmarks.reward_terms --policy random --hold 1 8`" in line for line in lines)


def test_the_chance_of_a_fall_is_what_evaluation_noise_alone_gives():
    # A policy that always reaches never falls; any fall is impossible for it.
    assert chance_of_fall(1.0, 50, 10, 0.0) == 1.0 and chance_of_fall(1.0, 50, 10, 0.02) == 0.0
    # Two evaluations of one episode at reach 0.5: of (0, 0), (0, 1), (1, 0), (1, 1) only (1, 0) falls, by 1.
    assert abs(chance_of_fall(0.5, 1, 2, 1.0) - 0.25) < 0.01
    # More evaluations of a noisy policy: a fall of 0.08 on 50-episode evaluations is common at reach 0.97.
    assert chance_of_fall(0.97, 50, 15, 0.08) > chance_of_fall(0.97, 50, 3, 0.08) > 0.0


def test_a_run_is_trained_then_evaluated_then_kept_and_a_resumed_one_goes_on(tmp_path, monkeypatch):
    """The study's life of one run (run_folders.train_evaluate_keep): a new run is trained, then evaluated, and
    its small files kept beside the report; one killed after a checkpoint is resumed, not started again."""
    from studies import run_folders
    from studies.training_from_scratch import run as bench

    runs, data = tmp_path / "runs", tmp_path / "data"
    calls = []

    def fake_hwround(command, cwd, **_):
        calls.append(command[3:])  # past "<python> -m hwround"
        if command[3] == "train":
            run = runs / "scratch_da3c_seed3"
            run.mkdir(parents=True, exist_ok=True)
            (run / "model.zip").write_bytes(b"m")
            (run / "meta.json").write_text(json.dumps({"frames": 1000, "finished": "x"}))
            (run / "episodes.csv").write_text("episode,outcome\n1,reach\n")
        else:
            evals = cwd / command[command.index("--out") + 1]
            evals.mkdir(parents=True, exist_ok=True)
            (evals / "scratch_da3c_seed3.json").write_text("{}")
            (evals / "scratch_da3c_seed3.md").write_text("table")

    monkeypatch.setattr(run_folders.subprocess, "run", fake_hwround)
    monkeypatch.setattr(run_folders, "ROOT", tmp_path)
    bench.run_one("scratch_da3c", 3, runs, data, None, 7)
    assert [c[0] for c in calls] == ["train", "evaluate"]
    assert "--resume" not in calls[0] and calls[1][calls[1].index("--episodes") + 1] == "7"
    kept = data / "runs" / "scratch_da3c_seed3"
    assert sorted(p.name for p in kept.iterdir()) == ["episodes.csv.gz", "meta.json", "train_command.txt"]
    assert sorted(p.name for p in (data / "evals").iterdir()) == ["scratch_da3c_seed3.json"]
    # killed midway through a larger budget, after a checkpoint: it goes on, and its old evaluation goes
    calls.clear()
    (runs / "scratch_da3c_seed3" / "checkpoint.zip").write_bytes(b"c")
    (runs / "scratch_da3c_seed3" / "meta.json").write_text(json.dumps({"frames": 1000}))
    bench.run_one("scratch_da3c", 3, runs, data, 2000, 7)
    assert [c[0] for c in calls] == ["train", "evaluate"] and calls[0][-1] == "--resume"


def test_the_committed_report_regenerates_from_its_archive(tmp_path):
    from studies.training_from_scratch import run as bench
    from studies.training_from_scratch.report import ARCHIVE

    argv = ["--report", "--data", str(tmp_path / "work"), "--archive", str(ARCHIVE), "--out", str(tmp_path)]
    assert bench.main(argv) == 0
    text = (tmp_path / "README.md").read_text()
    assert text.split("\n")[4:] == (ARCHIVE.parent / "README.md").read_text().split("\n")[4:]
    assert (tmp_path / "README.png").stat().st_size > 10_000
