"""D-A3C and A3C: update counts, the frozen copy, SB3 compatibility, learning CartPole."""

import numpy as np
import pytest
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.evaluation import evaluate_policy

from sb3_dA3C import A3C, DA3C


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
    model.learn(3000, callback=counter)
    # Exactly one optimizer step per finished episode, learner by learner (counted in the learners).
    assert model.updates.tolist() == model.worker_episodes.tolist()
    assert model.updates.min() > 0
    assert counter.steps == model.num_timesteps >= 3000  # every step of every learner seen once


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
    import gymnasium as gym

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
    with pytest.raises(RuntimeError, match="(?s)learner 0 failed.*no such road"):
        model.learn(100)


class _Broken:
    def __call__(self):
        raise OSError("no such road")


@pytest.mark.parametrize("algo", [DA3C, A3C])
def test_learns_cartpole(algo):
    torch.manual_seed(0)
    model = algo("MlpPolicy", "CartPole-v1", n_workers=2, seed=0, learning_rate=1e-3)
    best = 0.0
    for _ in range(8):  # budget: 8 x 10k = 80k steps
        model.learn(10_000, reset_num_timesteps=False)
        mean, _ = evaluate_policy(model, model.get_env(), n_eval_episodes=10, deterministic=True)
        best = max(best, mean)
        if best >= 475:
            break
    assert best >= 475, f"{algo.__name__} reached only {best:.0f} in {model.num_timesteps} steps"


def test_sb3_callbacks_and_progress_bar(tmp_path):
    import gymnasium as gym
    from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback

    model = DA3C("MlpPolicy", "CartPole-v1", n_workers=2, seed=0)
    evaluation = EvalCallback(gym.make("CartPole-v1"), eval_freq=500, n_eval_episodes=2, log_path=str(tmp_path))
    checkpoints = CheckpointCallback(save_freq=1000, save_path=str(tmp_path), name_prefix="da3c")
    model.learn(2000, callback=[evaluation, checkpoints], progress_bar=True)
    assert len(evaluation.evaluations_timesteps) >= 3
    assert sorted(p.name for p in tmp_path.glob("da3c_*_steps.zip")) == ["da3c_1000_steps.zip", "da3c_2000_steps.zip"]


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
