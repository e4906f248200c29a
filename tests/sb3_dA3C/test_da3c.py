"""D-A3C and A3C: update counts, the frozen copy, SB3 compatibility. Learning: tests/sb3_dA3C/test_convergence.py (one
learner, deterministic) and benchmarks/cartpole_budget.py (several asynchronous learners, over seeds)."""

import functools
import os

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.callbacks import BaseCallback

from sb3_dA3C import A3C, DA3C

pytestmark = pytest.mark.processes


class CountSteps(BaseCallback):
    def __init__(self):
        super().__init__()
        self.steps = 0

    def _on_step(self) -> bool:
        self.steps += 1
        return True


def test_one_update_per_finished_episode_per_learner():
    model = DA3C("MlpPolicy", "CartPole-v1", n_workers=2, seed=1)
    counter = CountSteps()
    # Learners start one after the other with no barrier: on a busy machine the first alone once ran 3,000
    # frames (117 episodes) before the second began, so the budget leaves the second time to join.
    model.learn(10_000, callback=counter)
    # Exactly one optimizer step per finished episode, learner by learner (counted in the learners).
    assert model.updates.tolist() == model.worker_episodes.tolist()
    assert model.updates.min() > 0
    assert counter.steps == model.num_timesteps >= 10_000  # every step of every learner seen once


def test_a3c_updates_every_n_steps():
    model = A3C("MlpPolicy", "CartPole-v1", n_workers=2, n_steps=5, seed=1)
    model.learn(2000)
    # Segments of 5 steps, cut short only where episodes end: at least steps / 5 updates, at most that plus
    # one per episode.
    total = int(model.updates.sum())
    assert model.num_timesteps / 5 - 2 <= total <= model.num_timesteps / 5 + model.worker_episodes.sum() + 2


def test_bad_arguments():
    with pytest.raises(ValueError, match="n_workers"):
        DA3C("MlpPolicy", "CartPole-v1", n_workers=0)
    with pytest.raises(Exception, match="NoSuchEnv"):
        DA3C("MlpPolicy", "NoSuchEnv-v9")
    with pytest.raises(ValueError, match="MlpPolicy needs a flat observation"):
        DA3C("MlpPolicy", _image_env)
    with pytest.raises(ValueError, match="without a spec"):
        DA3C("MlpPolicy", _image_env())


def _image_env():
    class Img(gym.Env):
        observation_space = gym.spaces.Box(0, 255, (3, 40, 40), np.uint8)
        action_space = gym.spaces.Discrete(2)

    return Img()


def test_save_load_identical_predictions(tmp_path):
    model = DA3C("MlpPolicy", "CartPole-v1", n_workers=1, seed=0)
    model.learn(500)
    model.save(tmp_path / "m.zip")
    loaded = DA3C.load(tmp_path / "m.zip", env="CartPole-v1")
    obs = np.random.default_rng(0).normal(size=(20, 4)).astype(np.float32)
    a, _ = model.predict(obs, deterministic=True)
    b, _ = loaded.predict(obs, deterministic=True)
    assert np.array_equal(a, b)
    loaded.learn(300, reset_num_timesteps=False)  # goes on learning, optimizer shared again
    assert loaded.num_timesteps >= 800


def test_worker_failure_is_reported():
    model = DA3C("MlpPolicy", "CartPole-v1", n_workers=1, seed=0)
    model.env_factory = _Broken()
    with pytest.raises(RuntimeError, match=r"(?s)learner 0 failed.*no such road"):
        model.learn(100)


class _Broken:
    def __call__(self):
        raise OSError("no such road")


def test_sb3_callbacks_and_progress_bar(tmp_path):
    from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback

    model = DA3C("MlpPolicy", "CartPole-v1", n_workers=2, seed=0)
    evaluation = EvalCallback(gym.make("CartPole-v1"), eval_freq=500, n_eval_episodes=2, log_path=str(tmp_path))
    checkpoints = CheckpointCallback(save_freq=1000, save_path=str(tmp_path), name_prefix="da3c")
    model.learn(2000, callback=[evaluation, checkpoints], progress_bar=True)
    assert len(evaluation.evaluations_timesteps) >= 3
    assert sorted(p.name for p in tmp_path.glob("da3c_*_steps.zip")) == ["da3c_1000_steps.zip", "da3c_2000_steps.zip"]
    for saved in tmp_path.glob("da3c_*_steps.zip"):  # written while the learners update: still consistent
        DA3C.load(saved, env="CartPole-v1")


def test_saving_while_learning_writes_consistent_files(tmp_path):
    from stable_baselines3.common.callbacks import CheckpointCallback

    # Hogwild updates change the shared tensors at any time: a save must hold them still to be readable.
    model = DA3C("MlpPolicy", "CartPole-v1", n_workers=2, seed=0)
    checkpoints = CheckpointCallback(save_freq=100, save_path=str(tmp_path), name_prefix="m")
    model.learn(4000, callback=checkpoints, log_interval=0)
    files = sorted(tmp_path.glob("m_*_steps.zip"))
    assert len(files) >= 30
    for saved in files:
        DA3C.load(saved, env="CartPole-v1")


def test_checkpoints_and_resume(tmp_path):
    path = tmp_path / "ckpt.zip"
    model = DA3C("MlpPolicy", "CartPole-v1", n_workers=2, seed=0)
    model.learn(1500, checkpoint_every=10, checkpoint_path=str(path))
    assert path.exists()
    resumed = DA3C.load(path, env="CartPole-v1")
    assert 0 < resumed.num_timesteps <= model.num_timesteps
    resumed.learn(500, reset_num_timesteps=False)
    assert resumed.num_timesteps >= 500
    with pytest.raises(ValueError, match="checkpoint_path"):
        model.learn(10, checkpoint_every=5)


class FirstProgress(BaseCallback):
    """The share of the budget left when the first step of a learn() call arrives."""

    def __init__(self):
        super().__init__()
        self.first: float | None = None

    def _on_step(self) -> bool:
        if self.first is None:
            self.first = self.model._current_progress_remaining
        return True


def _linear(progress_remaining: float) -> float:
    return 1e-3 * progress_remaining


def test_a_resumed_schedule_goes_on_where_it_stopped(tmp_path):
    # SB3's rule: learn(n, reset_num_timesteps=False) counts the budget on top of the frames already done, and
    # the schedule reads num_timesteps / total; a resumed linear decay must not start again from the top.
    model = DA3C("MlpPolicy", "CartPole-v1", n_workers=2, seed=0, learning_rate=_linear)
    model.learn(1000)
    model.save(tmp_path / "half.zip")
    # A schedule given as a function is pickled as code: only a trusted file may bring it back.
    resumed = DA3C.load(tmp_path / "half.zip", env="CartPole-v1", trust=True)
    done = resumed.num_timesteps
    first = FirstProgress()
    resumed.learn(1000, callback=first, reset_num_timesteps=False)
    assert first.first == pytest.approx(1.0 - done / (done + 1000), abs=0.05)
    assert resumed._current_progress_remaining <= 0.0 + 1e-9


class _Starts(gym.Wrapper):
    """CartPole that says in each step's info where its episode started (its first observation)."""

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.start = tuple(np.round(obs, 6))
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["start"] = self.start
        return obs, reward, terminated, truncated, info


def _cartpole_with_starts():
    return _Starts(gym.make("CartPole-v1"))


class EpisodeStarts(BaseCallback):
    def __init__(self):
        super().__init__()
        self.starts: list[tuple] = []

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            if not self.starts or self.starts[-1] != info["start"]:
                self.starts.append(info["start"])
        return True


def _starts(model, frames, **learn_kwargs) -> list[tuple]:
    starts = EpisodeStarts()
    model.learn(frames, callback=starts, **learn_kwargs)
    return starts.starts


def test_a_resumed_run_draws_new_episodes(tmp_path):
    # A fresh model of a seed starts from the same episodes every time; a learn() that goes on from earlier
    # frames (a resume) must not replay the traffic its first session began with.
    first = DA3C("MlpPolicy", _cartpole_with_starts, n_workers=1, seed=3)
    began = _starts(first, 300)
    assert _starts(DA3C("MlpPolicy", _cartpole_with_starts, n_workers=1, seed=3), 300)[:3] == began[:3]
    first.save(tmp_path / "first.zip")
    resumed = DA3C.load(tmp_path / "first.zip", env=_cartpole_with_starts)
    assert not set(_starts(resumed, 300, reset_num_timesteps=False)[:3]) & set(began)


class _DiesAfter(gym.Wrapper):
    """CartPole whose process exits (as a segfault or an OOM kill would end it) after a few steps."""

    def step(self, action):
        self.steps = getattr(self, "steps", 0) + 1
        if self.steps > 50:
            os._exit(3)
        return self.env.step(action)


def _dying_cartpole():
    return _DiesAfter(gym.make("CartPole-v1"))


def test_dead_learner_is_named_with_its_exit_code():
    model = DA3C("MlpPolicy", "CartPole-v1", n_workers=2, seed=0)
    model.env_factory = _dying_cartpole
    with pytest.raises(RuntimeError, match=r"learner \d \(learner-\d\) died with exit code 3"):
        model.learn(100_000)


class _Success(gym.Wrapper):
    """CartPole that says ``is_success`` at the end of an episode (as the insertion env does)."""

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if terminated or truncated:
            info["is_success"] = truncated
        return obs, reward, terminated, truncated, info


def _cartpole_with_success():
    return _Success(gym.make("CartPole-v1"))


def test_logger_writes_csv_and_tensorboard(tmp_path):
    from stable_baselines3.common.logger import configure
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    model = DA3C("MlpPolicy", _cartpole_with_success, n_workers=2, seed=0, tensorboard_log=str(tmp_path / "tb"))
    model.learn(2000, log_interval=10, tb_log_name="run")
    (run,) = (tmp_path / "tb").iterdir()
    events = EventAccumulator(str(run)).Reload()
    expected = {
        "rollout/ep_rew_mean",
        "rollout/ep_len_mean",
        "rollout/success_rate",
        "time/fps",
        "train/updates",
        "train/policy_loss",
        "train/value_loss",
        "train/entropy_loss",
    }
    assert expected <= set(events.Tags()["scalars"])
    updates = [e.value for e in events.Scalars("train/updates")]
    assert updates == sorted(updates) and updates[-1] == model.updates.sum()

    model.set_logger(configure(str(tmp_path / "csv"), ["csv"]))
    model.learn(1000, log_interval=10, reset_num_timesteps=False)
    import csv

    with open(tmp_path / "csv" / "progress.csv") as f:
        rows = list(csv.DictReader(f))
    assert rows and expected <= set(rows[0])
    assert float(rows[-1]["time/total_timesteps"]) == model.num_timesteps >= 3000


def test_set_parameters_then_learn(tmp_path):
    trained = DA3C("MlpPolicy", "CartPole-v1", n_workers=1, seed=0)
    trained.learn(500)
    trained.save(tmp_path / "m.zip")
    fresh = DA3C("MlpPolicy", "CartPole-v1", n_workers=1, seed=1)
    fresh.set_parameters(str(tmp_path / "m.zip"))
    obs = np.random.default_rng(1).normal(size=(20, 4)).astype(np.float32)
    assert np.array_equal(fresh.predict(obs, deterministic=True)[0], trained.predict(obs, deterministic=True)[0])
    before = [p.detach().clone() for p in fresh.policy.parameters()]
    fresh.learn(300)  # the learners' updates reach this model's (re-shared) parameters
    assert any(not torch.equal(a, b) for a, b in zip(before, fresh.policy.parameters()))


def test_unknown_backend_and_kwargs():
    with pytest.raises(ValueError, match="backend must be one of"):
        DA3C("MlpPolicy", "CartPole-v1", backend="mpi")
    with pytest.raises(ValueError, match=r"backend_kwargs \['cpus_per_learner'\] unknown for backend 'local'"):
        DA3C("MlpPolicy", "CartPole-v1", backend_kwargs={"cpus_per_learner": 1})


def test_multi_active_env_each_active_learns():
    """Two actives in one roundabout, one learner process: every active's episode is one update."""
    from hwround.envs import MultiActiveVecEnv

    factory = functools.partial(MultiActiveVecEnv, {"task": {"scenario": "train", "level": "low", "actives": 2}})
    model = DA3C("CnnPolicy", factory, n_workers=1, seed=0)
    assert model.n_envs == 2
    counter = CountSteps()
    # 1200 slot-steps = 600 decisions of each active; an episode lasts at most 200 (the 40 s time limit), so
    # each active has finished at least two episodes.
    model.learn(1200, callback=counter, log_interval=0)
    assert model.updates.tolist() == model.worker_episodes.tolist()
    assert model.updates.sum() >= 4
    assert counter.steps == model.num_timesteps >= 1200


def test_anchor_is_the_warm_start_and_survives_save_and_resume(tmp_path):
    warm = DA3C("MlpPolicy", "CartPole-v1", n_workers=1, seed=0)
    warm.learn(400)
    warm.save(tmp_path / "warm.zip")
    model = DA3C("MlpPolicy", "CartPole-v1", n_workers=1, seed=1, anchor_coef=0.5)
    model.set_parameters(str(tmp_path / "warm.zip"), exact_match=False)  # a warm start has no anchor
    model.learn(300)  # the anchor is taken when learning first starts: the warm start
    assert model.anchor_set
    reference = dict(warm.policy.state_dict())
    for name, value in model.anchor_policy.state_dict().items():
        assert torch.equal(value, reference[name]), name
    assert any(not torch.equal(a, b) for a, b in zip(model.policy.parameters(), warm.policy.parameters()))
    model.save(tmp_path / "anchored.zip")
    resumed = DA3C.load(tmp_path / "anchored.zip", env="CartPole-v1")
    assert resumed.anchor_coef == 0.5 and resumed.anchor_set
    resumed.learn(200, reset_num_timesteps=False)  # keeps pulling towards the warm start, not the checkpoint
    for name, value in resumed.anchor_policy.state_dict().items():
        assert torch.equal(value, reference[name]), name


def test_bad_anchor():
    with pytest.raises(ValueError, match="anchor_coef = -1"):
        DA3C("MlpPolicy", "CartPole-v1", anchor_coef=-1)
    with pytest.raises(ValueError, match="anchor_coef > 0 needs a Discrete"):
        DA3C("MlpPolicy", "Pendulum-v1", anchor_coef=0.1)
    with pytest.raises(ValueError, match="no anchor to set"):
        DA3C("MlpPolicy", "CartPole-v1").set_anchor()


_KILLED_MAIN = """
import json, sys, time
from stable_baselines3.common.callbacks import BaseCallback
from sb3_dA3C import DA3C

class WritePids(BaseCallback):
    def _on_step(self):
        if self.n_calls == 1:
            pids = [p.pid for p in self.model._backend.processes]
            open(sys.argv[1], "w").write(json.dumps(pids))
            time.sleep(60)  # stop reading the learners' reports: their pipe fills before the kill
        return True

if __name__ == "__main__":
    DA3C("MlpPolicy", "CartPole-v1", n_workers=2, seed=0).learn(10**9, callback=WritePids())
"""


def _running(pid: int) -> bool:
    try:
        state = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state not in ("Z", "X")


def test_learners_stop_when_the_main_process_is_killed(tmp_path):
    """SIGKILL (or an unhandled SIGTERM) of the process that called learn() leaves no learner spinning."""
    import json
    import signal
    import subprocess
    import sys
    import time

    script, pids_file = tmp_path / "killed.py", tmp_path / "pids.json"
    script.write_text(_KILLED_MAIN)
    main = subprocess.Popen([sys.executable, str(script), str(pids_file)], cwd=tmp_path)
    try:
        deadline = time.time() + 120
        while not pids_file.exists() or not pids_file.read_text():
            assert time.time() < deadline and main.poll() is None, "the learners did not start"
            time.sleep(0.2)
        learners = json.loads(pids_file.read_text())
        assert all(_running(pid) for pid in learners)
        time.sleep(3)  # the learners' reports fill the pipe nobody reads (a learner then had to be killed)
        main.send_signal(signal.SIGKILL)
        main.wait()
        deadline = time.time() + 20
        while any(_running(pid) for pid in learners) and time.time() < deadline:
            time.sleep(0.2)
        assert not any(_running(pid) for pid in learners), "learners kept running after their main process died"
    finally:
        for pid in json.loads(pids_file.read_text()) if pids_file.exists() and pids_file.read_text() else []:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def test_every_committed_cartpole_budget_run_reached_the_target():
    """The asynchronous runs' convergence lives in a benchmark (a seed does not fix them); its output is checked."""
    from pathlib import Path

    table = (Path(__file__).resolve().parents[2] / "benchmarks" / "results" / "cartpole_budget.md").read_text()
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in table.splitlines() if line.startswith("| ")]
    runs = [r for r in rows[1:] if r[0] in ("DA3C", "A3C")]
    by_kind = {(r[0], r[1]): sum(1 for q in runs if (q[0], q[1]) == (r[0], r[1])) for r in runs}
    assert by_kind == {("DA3C", "local"): 6, ("A3C", "local"): 6, ("DA3C", "ray"): 6}
    assert [r for r in runs if r[3].startswith("not within")] == []
    assert all(int(r[3].replace(",", "")) <= 100_000 for r in runs)
