"""Model files are data, not code: a file whose pickled attributes would run something is refused by name
before anything of it runs (``DA3C.load``, ``hwround evaluate --policy``, ``--passives``), unless trusted; a
damaged member is named; a typo'd path is not taken for a shipped model; results record the file that ran."""

import base64
import json
import os
import pickle
import zipfile

import pytest

from hwround.baselines.policies import load_model
from hwround.cli import main
from hwround.config.shipped import find_model
from sb3_dA3C import DA3C, ModelFileError, inspect_model_file
from sb3_dA3C.common.model_file import UntrustedModelError, restricted_loads, safe_objects

EVALUATE = ["evaluate", "--episodes", "1", "--levels", "low", "--workers", "1", "--name", "t"]


class _Payload:
    """Pickles as a call of ``exec`` that writes a marker file: what a hostile model file would carry."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return exec, (f"open({self.marker!r}, 'w').write('ran')",)


def _with_data(source, target, key, value):
    """A copy of the model zip ``source`` whose ``data`` attribute ``key`` is ``value`` pickled, as SB3 writes it."""
    with zipfile.ZipFile(source) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    data = json.loads(members["data"])
    data[key] = {":type:": "<class 'object'>", ":serialized:": base64.b64encode(pickle.dumps(value)).decode()}
    members["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(target, "w") as archive:
        for name, raw in members.items():
            archive.writestr(name, raw)
    return target


@pytest.fixture(scope="module")
def cartpole(tmp_path_factory):
    folder = tmp_path_factory.mktemp("models")
    path = folder / "cartpole.zip"
    DA3C("MlpPolicy", "CartPole-v1", n_workers=1, seed=0).save(path)
    return path


@pytest.fixture
def hostile(cartpole, tmp_path):
    marker = tmp_path / "ran.txt"
    path = _with_data(cartpole, tmp_path / "hostile.zip", "observation_space", _Payload(marker))
    return path, marker


def test_a_pickle_that_runs_code_is_refused_by_name_and_never_runs(hostile):
    path, marker = hostile
    with pytest.raises(UntrustedModelError, match=r"'observation_space' needs builtins.exec.*--trust-model"):
        DA3C.load(path)
    with pytest.raises(UntrustedModelError, match=r"builtins.exec"):
        safe_objects(path)
    with pytest.raises(UntrustedModelError, match=r"builtins.exec"):
        inspect_model_file(path).observation_space  # noqa: B018 - reading the space is what is tested
    assert not marker.exists()


def test_the_commands_refuse_a_model_file_that_would_run_code(hostile, tmp_path, capsys):
    path, marker = hostile
    assert main([*EVALUATE, "--policy", str(path), "--out", str(tmp_path / "a")]) == 2
    assert "builtins.exec" in capsys.readouterr().err
    assert main([*EVALUATE, "--policy", "wait", "--passives", str(path), "--out", str(tmp_path / "b")]) == 2
    assert "builtins.exec" in capsys.readouterr().err
    assert not marker.exists()
    assert not list(tmp_path.rglob("t.md"))


def test_the_shipped_models_read_through_the_restricted_unpickler():
    for name in ("train_da3c_scratch", "passives_learned"):
        objects = safe_objects(find_model(name))
        assert {"observation_space", "action_space", "policy_class"} <= set(objects)
    assert load_model("train_da3c_scratch", trust=False).name == "train_da3c_scratch.zip"


def test_the_restricted_unpickler_admits_spaces_and_refuses_functions():
    import gymnasium as gym
    import numpy as np

    space = gym.spaces.Box(0, 1, (2, 3), np.float32)
    assert restricted_loads(pickle.dumps(space)) == space
    with pytest.raises(pickle.UnpicklingError, match="system is not allowed in a model file"):
        restricted_loads(pickle.dumps(os.system))
    with pytest.raises(pickle.UnpicklingError, match=r"hwround.outputs.atomic_copy is not allowed"):
        from hwround.outputs import atomic_copy

        restricted_loads(pickle.dumps(atomic_copy))  # a project function is not a class a model needs


def test_a_policy_member_that_is_not_a_tensor_file_is_named(cartpole, tmp_path):
    with zipfile.ZipFile(cartpole) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    members["policy.pth"] = pickle.dumps({"weights": 1})
    bad = tmp_path / "bad_policy.zip"
    with zipfile.ZipFile(bad, "w") as archive:
        for name, raw in members.items():
            archive.writestr(name, raw)
    with pytest.raises(ModelFileError, match=r"member 'policy.pth' is not a tensor file"):
        DA3C.load(bad)


def test_a_model_cut_short_by_a_full_disk_is_named_damaged(cartpole, tmp_path):
    cut = tmp_path / "cut.zip"
    cut.write_bytes(cartpole.read_bytes()[:1500])  # the first member's header only, no central directory
    with pytest.raises(ModelFileError, match="damaged or truncated"):
        inspect_model_file(cut)


def test_a_typo_in_a_model_path_is_not_taken_for_the_shipped_model(tmp_path, capsys):
    assert find_model("models/train_da3c_scratch.zip") is not None  # as the docs spell it
    assert find_model("train_da3c_scratch") is not None
    assert find_model("mnie/train_da3c_scratch.zip") is None
    assert main([*EVALUATE, "--policy", "mnie/train_da3c_scratch.zip", "--out", str(tmp_path)]) == 2
    assert "mnie/train_da3c_scratch.zip" in capsys.readouterr().err


def test_an_evaluation_records_the_model_file_that_ran(tmp_path):
    from hwround.outputs import sha256

    assert main([*EVALUATE, "--policy", "models/train_da3c_scratch.zip", "wait", "--out", str(tmp_path)]) == 0
    recorded = json.loads((tmp_path / "t.json").read_text())["model_files"]
    path = find_model("models/train_da3c_scratch.zip")
    assert recorded == [{"spec": "models/train_da3c_scratch.zip", "path": str(path.resolve()), "sha256": sha256(path)}]


def test_saved_models_get_a_plain_files_mode(tmp_path):
    previous = os.umask(0o022)
    try:
        model = DA3C("MlpPolicy", "CartPole-v1", n_workers=1, seed=0)
        model.save(tmp_path / "m.zip")
        assert (tmp_path / "m.zip").stat().st_mode & 0o777 == 0o644
    finally:
        os.umask(previous)


def test_learn_refuses_a_runaway_budget():
    model = DA3C("MlpPolicy", "CartPole-v1", n_workers=1, seed=0)
    with pytest.raises(ValueError, match="total_timesteps = 100000000000 is not allowed"):
        model.learn(total_timesteps=10**11)


def test_a_run_with_a_decaying_learning_rate_saves_a_file_that_reads_safely(tmp_path):
    """linear_decay is SB3's LinearSchedule, a class a model file may hold (a function would be refused)."""
    from dataclasses import replace

    from hwround.training import load_train_config
    from hwround.training.algorithms import build_model

    cfg = load_train_config("smoke")
    cfg = replace(cfg, algorithm=replace(cfg.algorithm, linear_decay=True))
    build_model(cfg).save(tmp_path / "decay.zip")
    assert DA3C.load(tmp_path / "decay.zip").learning_rate(0.5) == pytest.approx(cfg.algorithm.learning_rate / 2)
