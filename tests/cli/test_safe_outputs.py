"""What a command writes stays inside the folder the user chose, is written whole or not at all, never replaces
another command's results unannounced (also when two commands run at once), and gets a plain file's mode; a
person's labels are kept sequence by sequence; Ctrl-C ends in one line."""

import json
import os
import zipfile

import pytest

from hwround.cli import main, resume_command
from hwround.outputs import atomic_file, atomic_write_text, default_file_mode
from hwround.training.run import ship
from sb3_dA3C import DA3C

EVALUATE = ["evaluate", "--episodes", "1", "--levels", "low", "--workers", "1", "--name", "t"]
TRAIN = ["train", "--config", "smoke", "--frames", "200", "--no-progress", "--force"]


@pytest.fixture
def sandbox(tmp_path):
    """``sandbox/`` with a file a user keeps beside the runs folder."""
    (tmp_path / "keep.txt").write_text("mine")
    (tmp_path / "runs" / "other_run").mkdir(parents=True)
    (tmp_path / "runs" / "other_run" / "model.zip").write_text("another run")
    return tmp_path


@pytest.mark.parametrize("name", ["..", "/abs/dir", '""', ".", "a/b", "a\\\\b"])
def test_a_run_name_that_is_a_path_is_refused_before_anything_is_deleted(sandbox, name, capsys):
    out = sandbox / "runs"
    assert main([*TRAIN, "--out", str(out), "--set", f"name={name}"]) == 2
    assert "'name'" in capsys.readouterr().err
    assert (sandbox / "keep.txt").read_text() == "mine"
    assert (out / "other_run" / "model.zip").read_text() == "another run"


def test_a_run_name_in_a_yaml_is_checked_as_a_set_is(sandbox, capsys):
    config = sandbox / "escape.yaml"
    config.write_text("name: ..\nframes: 200\n")
    assert main(["train", "--config", str(config), "--out", str(sandbox / "runs"), "--force"]) == 2
    assert "'name' = '..' is not allowed; allowed: a plain folder name" in capsys.readouterr().err
    assert (sandbox / "keep.txt").exists()


@pytest.mark.parametrize("name", ["../../escaped", "..", "", "sub/t"])
def test_evaluate_names_are_plain_file_names(tmp_path, name, capsys):
    out = tmp_path / "a" / "b"
    argv = [*EVALUATE[:-2], "--name", name, "--policy", "wait", "--out", str(out)]
    assert main(argv) == 2
    assert "--name" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file()) == []


def test_a_dangling_link_where_a_result_goes_is_refused(tmp_path, capsys):
    (tmp_path / "t.md").symlink_to(tmp_path / "elsewhere" / "planted.md")
    assert main([*EVALUATE, "--policy", "wait", "--out", str(tmp_path)]) == 2
    assert "symbolic link" in capsys.readouterr().err
    assert not (tmp_path / "elsewhere").exists()


def test_an_atomic_write_replaces_a_link_instead_of_writing_through_it(tmp_path):
    target = tmp_path / "target.txt"
    target.write_text("kept")
    (tmp_path / "out.md").symlink_to(target)
    atomic_write_text(tmp_path / "out.md", "new")
    assert target.read_text() == "kept" and not (tmp_path / "out.md").is_symlink()


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "table.md"
    path.write_text("old")
    with pytest.raises(OSError, match="disk full"):
        with atomic_file(path) as fh:
            fh.write("half of the new")
            raise OSError("disk full")
    assert path.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["table.md"]


def test_atomic_writes_get_the_mode_of_a_plain_write(tmp_path):
    previous = os.umask(0o022)
    try:
        assert default_file_mode() == 0o644
        assert atomic_write_text(tmp_path / "a.md", "x").stat().st_mode & 0o777 == 0o644
    finally:
        os.umask(previous)


def test_an_evaluation_that_another_command_overtook_refuses_to_replace_its_files(tmp_path, monkeypatch, capsys):
    """Two evaluations started together on one --out/--name: the one that finishes second is refused at writing
    (its finished episodes stay in the partial file) instead of silently replacing the first's four files."""
    import hwround.evaluation as evaluation

    real = evaluation.evaluate

    other = "hwround evaluate --policy permitted --name t"

    def overtaken(*args, **kwargs):
        result = real(*args, **kwargs)
        # Meanwhile the other command finished and wrote its results.
        (tmp_path / "t.md").write_text(f"# t\n\nMade by `{other}`.\n\n| permitted |\n")
        (tmp_path / "t.json").write_text(json.dumps({"command": other}))
        return result

    monkeypatch.setattr(evaluation, "evaluate", overtaken)
    assert main([*EVALUATE, "--policy", "wait", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "refusing to replace" in err and "t.partial.jsonl" in err and other in err
    assert "| permitted |" in (tmp_path / "t.md").read_text()


def test_ctrl_c_of_evaluate_says_how_to_resume_in_one_line(tmp_path, monkeypatch, capsys):
    import hwround.evaluation as evaluation

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(evaluation, "evaluate", interrupted)
    assert main([*EVALUATE, "--policy", "wait", "--out", str(tmp_path)]) == 130
    err = capsys.readouterr().err
    assert err.startswith("interrupted: the finished episodes are kept in") and "Traceback" not in err


def test_the_resume_command_keeps_every_option_that_shapes_the_run():
    from hwround.cli import build_parser

    args = build_parser().parse_args(
        ["train", "--config", "smoke", "--frames", "3000", "--seed", "4", "--set", "algorithm.ent_coef=0.03"]
    )
    assert resume_command(args) == (
        "hwround train --config smoke --seed 4 --frames 3000 --set algorithm.ent_coef=0.03 --out runs --resume"
    )


# ------------------------------------------------------------------------------------------ ship


@pytest.fixture
def run_folder(tmp_path):
    """A run folder as hwround train leaves it (a real model, no training)."""
    folder = tmp_path / "runs" / "smoke"
    folder.mkdir(parents=True)
    DA3C("MlpPolicy", "CartPole-v1", n_workers=1, seed=0).save(folder / "best.zip")
    (folder / "config.yaml").write_text("name: smoke\n")
    meta = {"command": "hwround train --config smoke", "seed": 0, "frames": 10, "wall_s": 1.0, "sessions": []}
    (folder / "meta.json").write_text(json.dumps({**meta, "best": {"frames": 10}, "finished": "now"}))
    return folder


def test_a_failed_ship_keeps_the_shipped_model_and_its_card(run_folder, tmp_path, monkeypatch):
    import sb3_dA3C.common.model_file as model_file

    target = tmp_path / "models" / "agent.zip"
    ship(run_folder, target)
    model, card = target.read_bytes(), target.with_suffix(".json").read_text()
    assert json.loads(card)["sha256"]

    def full_disk(source, out):
        with zipfile.ZipFile(out, "w") as archive:
            archive.writestr("data", "{")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(model_file, "write_slim_model", full_disk)
    with pytest.raises(OSError, match="No space left"):
        ship(run_folder, target, force=True)
    assert target.read_bytes() == model and target.with_suffix(".json").read_text() == card
    assert sorted(p.name for p in target.parent.iterdir()) == ["agent.json", "agent.zip"]


def test_ship_says_what_it_refuses_to_replace(run_folder, tmp_path, capsys):
    target = tmp_path / "models" / "agent.zip"
    target.parent.mkdir()
    target.write_bytes(b"PK\x03\x04" + bytes(26) + b"data")  # what a kill -9 mid-write left
    assert main(["ship", "--run", str(run_folder), "--to", str(target)]) == 2
    err = capsys.readouterr().err
    assert "damaged or truncated model file" in err and "--force" in err and "hwround train" not in err
    assert main(["ship", "--run", str(run_folder), "--to", str(target), "--force"]) == 0
    assert main(["ship", "--run", str(run_folder), "--to", str(target)]) == 2
    assert "the shipped model" in capsys.readouterr().err


@pytest.mark.parametrize("to", ["models/.zip", "models/..zip"])
def test_ship_targets_are_plain_names(run_folder, tmp_path, to, capsys):
    assert main(["ship", "--run", str(run_folder), "--to", str(tmp_path / to)]) == 2
    assert "is not allowed" in capsys.readouterr().err
