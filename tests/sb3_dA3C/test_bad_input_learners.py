"""Bad input to sb3_dA3C gets a clear error; files of another algorithm are refused; saves are atomic;
checkpoints count per learner; Ctrl-C and a missing ``__main__`` guard end with one clear message."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest
from stable_baselines3 import PPO
from stable_baselines3.common.base_class import BaseAlgorithm

from sb3_dA3C import A3C, DA3C


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"gamma": 2}, "gamma = 2 is not allowed; allowed: a number in [0, 1]"),
        ({"gamma": -0.5}, "gamma = -0.5 is not allowed"),
        ({"gamma": float("nan")}, "gamma = nan is not allowed"),
        ({"ent_coef": -1}, "ent_coef = -1 is not allowed; allowed: a finite number >= 0"),
        ({"vf_coef": -0.1}, "vf_coef = -0.1 is not allowed"),
        ({"max_grad_norm": -1}, "max_grad_norm = -1 is not allowed; allowed: a number > 0"),
        ({"learning_rate": 0.0}, "learning_rate = 0.0 is not allowed; allowed: a number > 0 or a schedule"),
        ({"learning_rate": "fast"}, "learning_rate = 'fast' is not allowed"),
        ({"n_workers": 1.5}, "n_workers = 1.5 is not allowed; allowed: an integer >= 1"),
        ({"n_workers": "2"}, "n_workers = '2' is not allowed"),
        ({"n_workers": True}, "n_workers = True is not allowed"),
        ({"n_workers": 0}, "n_workers = 0 is not allowed"),
    ],
)
def test_bad_hyperparameters(kwargs, message):
    with pytest.raises(ValueError) as err:
        DA3C("MlpPolicy", "CartPole-v1", **kwargs)
    assert message in str(err.value)


@pytest.mark.parametrize("n_steps", [0, 2.5, "5"])
def test_bad_n_steps(n_steps):
    with pytest.raises(ValueError, match=r"n_steps = .* is not allowed; allowed: an integer >= 1"):
        A3C("MlpPolicy", "CartPole-v1", n_steps=n_steps)


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    folder = tmp_path_factory.mktemp("models")
    DA3C("MlpPolicy", "CartPole-v1", n_workers=1, seed=0).save(folder / "da3c.zip")
    A3C("MlpPolicy", "CartPole-v1", n_workers=1, seed=0).save(folder / "a3c")  # SB3 adds .zip
    PPO("MlpPolicy", "CartPole-v1", n_steps=64).save(folder / "ppo.zip")
    return folder


def test_each_algorithm_loads_only_its_own_files(saved):
    assert DA3C.load(saved / "da3c.zip").n_steps is None
    assert A3C.load(saved / "a3c.zip").n_steps == 5
    assert DA3C.load(saved / "da3c").n_steps is None  # the path without .zip, as SB3 accepts
    with pytest.raises(ValueError, match=r"holds a DA3C model; A3C.load cannot load it: use DA3C.load"):
        A3C.load(saved / "da3c.zip")
    with pytest.raises(ValueError, match=r"holds an? A3C model; DA3C.load cannot load it: use A3C.load"):
        DA3C.load(saved / "a3c.zip")
    with pytest.raises(ValueError, match=r"holds a model of another library .* DA3C.load cannot load it"):
        DA3C.load(saved / "ppo.zip")


def test_hwround_loads_any_model_with_the_class_that_saved_it(saved):
    from hwround.baselines import load_model

    assert type(load_model(str(saved / "da3c.zip"))).__name__ == "DA3C"
    assert type(load_model(str(saved / "a3c.zip"))).__name__ == "A3C"
    assert type(load_model(str(saved / "ppo.zip"))).__name__ == "PPO"


def test_a_missing_file_is_named_as_given(tmp_path):
    with pytest.raises(FileNotFoundError) as err:
        DA3C.load(tmp_path / "missing.zip")
    assert str(err.value) == f"no model file at {tmp_path / 'missing.zip'}"


@pytest.mark.parametrize("target", ["/proc/x.zip", "{tmp}/afile/model.zip"])
def test_unwritable_save_paths_fail_at_once(tmp_path, target):
    (tmp_path / "afile").write_text("x")
    path = target.format(tmp=tmp_path)
    model = DA3C("MlpPolicy", "CartPole-v1", n_workers=1)
    with pytest.raises(OSError, match=f"cannot write a model to {path}"):
        model.save(path)


def test_a_save_that_fails_midway_keeps_the_previous_file(tmp_path, monkeypatch):
    path = tmp_path / "ckpt.zip"
    model = DA3C("MlpPolicy", "CartPole-v1", n_workers=1, seed=0)
    model.save(path)
    good = path.read_bytes()

    def broken_save(self, file, exclude=None, include=None):
        file.write(b"PK half an archive")
        raise OSError("disk full")

    monkeypatch.setattr(BaseAlgorithm, "save", broken_save)
    with pytest.raises(OSError, match="disk full"):
        model.save(path)
    assert path.read_bytes() == good
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ckpt.zip"]  # no temporary file left behind


def test_checkpoints_count_updates_and_episodes_per_learner(tmp_path):
    path = tmp_path / "ckpt.zip"
    model = DA3C("MlpPolicy", "CartPole-v1", n_workers=2, seed=0)
    model.learn(3000, checkpoint_every=10, checkpoint_path=str(path))
    checkpoint = DA3C.load(path)
    # D-A3C: one update per finished episode, learner by learner; never more than the run did in the end.
    assert checkpoint.updates.tolist() == checkpoint.worker_episodes.tolist()
    assert checkpoint.updates.sum() >= 10
    assert (checkpoint.updates <= model.updates).all()


def _script(tmp_path, body: str) -> str:
    path = tmp_path / "script.py"
    path.write_text(textwrap.dedent(body))
    return str(path)


@pytest.mark.processes
def test_ctrl_c_stops_learn_with_one_message(tmp_path):
    marker = tmp_path / "started"
    script = _script(
        tmp_path,
        f"""
        import pathlib
        import signal
        from stable_baselines3.common.callbacks import BaseCallback
        from sb3_dA3C import DA3C

        # As in a terminal: a test runner started in the background of a script inherits SIGINT ignored.
        signal.signal(signal.SIGINT, signal.default_int_handler)

        class Started(BaseCallback):
            def _on_step(self):
                pathlib.Path({str(marker)!r}).touch()
                return True

        if __name__ == "__main__":
            DA3C("MlpPolicy", "CartPole-v1", n_workers=2).learn(10_000_000, callback=Started())
        """,
    )
    # Its own session, so that the signal reaches the whole process group, as Ctrl-C in a terminal does.
    proc = subprocess.Popen(
        [sys.executable, script], stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        deadline = time.monotonic() + 60
        while not marker.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert marker.exists(), proc.stderr.read() if proc.poll() is not None else "no learner step in 60 s"
        time.sleep(0.5)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:  # a failing test must not leave learners running
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode != 0
    assert "learn() interrupted after" in err
    assert err.count("Traceback") <= 1 and err.count("KeyboardInterrupt") <= 1, err


def test_a_missing_main_guard_is_one_clear_error(tmp_path):
    script = _script(
        tmp_path,
        """
        from sb3_dA3C import DA3C

        model = DA3C("MlpPolicy", "CartPole-v1", n_workers=2)
        model.learn(total_timesteps=2000)
        """,
    )
    result = subprocess.run([sys.executable, script], capture_output=True, text=True, timeout=120)
    assert result.returncode != 0
    assert f"{script}, line 5: learn() with the local backend" in result.stderr
    assert 'under `if __name__ == "__main__":`' in result.stderr
    assert "BrokenPipeError" not in result.stderr and result.stderr.count("Traceback") == 1
