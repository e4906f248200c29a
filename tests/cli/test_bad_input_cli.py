"""Bad input to the command line and to config files: one clear message, exit status 2, and no work done
before an output that cannot be written is refused."""

import time

import pytest

from hwround.cli import main
from hwround.config import ConfigError, load_yaml


def test_an_unknown_flag_is_named(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--bogus"])
    assert exit_.value.code == 2
    assert "unrecognized arguments: --bogus" in capsys.readouterr().err


def test_a_missing_command_is_named(capsys):
    with pytest.raises(SystemExit):
        main([])
    assert "a command is required: one of simulate" in capsys.readouterr().err


@pytest.fixture
def a_file(tmp_path):
    path = tmp_path / "afile"
    path.write_text("x")
    return path


@pytest.mark.parametrize(
    "argv",
    [
        ["evaluate", "--policy", "gap:5", "--episodes", "3000", "--out", "{file}/results"],
        ["render", "--policy", "gap:5", "--out", "{file}/videos"],
        ["demo", "--out", "{file}/out"],
        ["simulate", "--duration", "1000", "--png", "{file}/x.png"],
    ],
)
def test_outputs_are_checked_before_any_work(a_file, capsys, argv):
    start = time.perf_counter()
    assert main([a.format(file=a_file) for a in argv]) == 2
    assert time.perf_counter() - start < 5.0  # refused at once, not after the evaluation / video / simulation
    err = capsys.readouterr().err
    assert f"cannot write to {a_file}/" in err and f"{a_file} is a file, not a folder" in err


@pytest.mark.parametrize(
    "argv, message",
    [
        (["evaluate", "--policy", "gap:nan"], "critical gap nan is not allowed"),
        (["evaluate", "--policy", "rule:inf"], "rule threshold inf is not allowed"),
        (["evaluate", "--policy", "rule:0"], "rule threshold 0.0 is not allowed"),
    ],
)
def test_bad_policy_specs(capsys, argv, message):
    assert main(argv) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv, message",
    [
        (["simulate", "--warmup", "-3"], "argument --warmup: -3 is not allowed; allowed: a number >= 0"),
        (["simulate", "--duration", "0"], "argument --duration: 0 is not allowed; allowed: a number > 0"),
        (["simulate", "--warmup", "nan"], "argument --warmup: nan is not allowed"),
        (["render", "--episodes", "0"], "argument --episodes: 0 is not allowed; allowed: an integer >= 1"),
        (["render", "--episodes", "-1"], "argument --episodes: -1 is not allowed"),
        (["render", "--actives", "0"], "argument --actives: 0 is not allowed"),
        (["evaluate", "--policy", "gap:5", "--workers", "0"], "argument --workers: 0 is not allowed"),
        (["evaluate", "--policy", "gap:5", "--episodes", "2.5"], "argument --episodes: '2.5' is not an integer"),
    ],
)
def test_bad_numbers_are_refused_by_the_parser(capsys, argv, message):
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    assert message in capsys.readouterr().err


BAD_FILES = {
    "empty.yaml": ("", "no settings (the file is empty or holds only comments)"),
    "comments.yaml": ("# nothing here\n", "no settings"),
    "scenario.yaml": ("scenario: nosuch\n", "'scenario' = 'nosuch' is not allowed; allowed: one of ['campus'"),
    "level.yaml": ("level: extreme\n", "'level' = 'extreme' is not allowed; allowed: one of ['low', 'medium', 'high']"),
    "twice.yaml": ("seed: 1\nseed: 2\n", "'seed' = 'given twice (lines 1 and 2)' is not allowed"),
    "text.yaml": ("duration: 1e3\n", "(YAML reads '1e3' as text, not a number: write it as 1000.0)"),
    "nested.yaml": ("drivers:\n  min_gap: [1.0, 1.0]\n  min_gap: [2.0, 2.0]\n", "'min_gap' = 'given twice"),
}


@pytest.mark.parametrize("name", sorted(BAD_FILES))
def test_validate_refuses_bad_files(tmp_path, capsys, name):
    text, message = BAD_FILES[name]
    path = tmp_path / name
    path.write_text(text)
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and message in err


def test_validate_names_a_binary_file(tmp_path, capsys):
    path = tmp_path / "binary.yaml"
    path.write_bytes(b"seed: 1\n\xff\xfe\x00\x81 garbage")
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "bytes that are not UTF-8" in err


def test_validate_checks_every_file_and_reports_each(tmp_path, capsys):
    good, bad = tmp_path / "good.yaml", tmp_path / "bad.yaml"
    good.write_text("scenario: campus\nlevel: low\n")
    bad.write_text("level: extreme\n")
    assert main(["validate", str(bad), str(good)]) == 2
    captured = capsys.readouterr()
    assert f"{good}: valid TrafficExperimentConfig" in captured.out and str(bad) in captured.err


def test_load_yaml_errors_are_config_errors(tmp_path):
    path = tmp_path / "x.yaml"
    path.write_text("a: 1\na: 2\n")
    with pytest.raises(ConfigError, match="given twice"):
        load_yaml(path)
