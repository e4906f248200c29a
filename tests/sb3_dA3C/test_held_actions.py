"""Held exploration for SB3's algorithms (sb3_dA3C.common.held): one transition per held action, the rewards
it spans summed, and num_timesteps counting env steps."""

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import A2C, PPO
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_dA3C.common.held import CountFrames, HeldActions


class Counter(gym.Env):
    """Reward = the step's index (1, 2, ...); the episode ends after ``length`` steps; counts every step."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    action_space = gym.spaces.Discrete(2)

    def __init__(self, length: int = 10) -> None:
        self.length, self.t, self.steps, self.actions = length, 0, 0, []

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(1, np.float32), {}

    def step(self, action):
        self.t += 1
        self.steps += 1
        self.actions.append(int(action))
        return np.zeros(1, np.float32), float(self.t), self.t >= self.length, False, {}


def test_a_held_action_spans_its_steps_and_sums_their_rewards():
    env = HeldActions(Counter(length=10), hold=(3, 3))
    env.reset(seed=0)
    _, reward, terminated, _, info = env.step(1)
    assert (reward, terminated, info["frames"]) == (1.0 + 2.0 + 3.0, False, 3)
    assert env.unwrapped.actions == [1, 1, 1]
    env.step(0), env.step(1)
    _, reward, terminated, _, info = env.step(0)  # steps 10 only: the episode ends inside the option
    assert (reward, terminated, info["frames"]) == (10.0, True, 1)


def test_hold_lengths_are_drawn_uniformly_and_reseeded_by_reset():
    def lengths(seed):
        env = HeldActions(Counter(length=10**6), hold=(2, 5))
        env.reset(seed=seed)
        return [env.step(0)[4]["frames"] for _ in range(4000)]

    drawn = lengths(1)
    assert sorted(set(drawn)) == [2, 3, 4, 5]
    assert np.bincount(drawn)[2:] == pytest.approx([1000] * 4, rel=0.1)
    assert lengths(1) == drawn and lengths(2) != drawn


@pytest.mark.parametrize("hold", [(1, 0), (0, 3), (4, 2)])
def test_a_hold_outside_1_min_max_is_refused_naming_it(hold):
    with pytest.raises(ValueError, match=rf"hold = \({hold[0]}, {hold[1]}\)"):
        HeldActions(Counter(), hold)


@pytest.mark.parametrize("algo", [A2C, PPO])
def test_num_timesteps_counts_the_env_steps_of_held_transitions(algo):
    envs = [Counter(length=50) for _ in range(2)]
    venv = DummyVecEnv([lambda e=e: HeldActions(e, (4, 4), seed=0) for e in envs])
    model = algo("MlpPolicy", venv, n_steps=8, seed=0, **({"batch_size": 16} if algo is PPO else {}))
    model.learn(200, callback=[CountFrames()])
    steps = sum(e.steps for e in envs)
    assert model.num_timesteps == steps  # every env step counted once, none twice
    assert 200 <= steps < 200 + 2 * 8 * 4  # the budget in env steps (SB3 stops after a whole rollout)
    # without the callback SB3 counts transitions: a quarter of the steps (52: no option cut short)
    bare = [Counter(length=52) for _ in range(2)]
    model = algo(
        "MlpPolicy",
        DummyVecEnv([lambda e=e: HeldActions(e, (4, 4), seed=0) for e in bare]),
        n_steps=8,
        seed=0,
        **({"batch_size": 16} if algo is PPO else {}),
    )
    model.learn(200)
    assert sum(e.steps for e in bare) == 4 * model.num_timesteps


def test_hwround_train_holds_sb3s_output_states_in_the_env_and_counts_frames(tmp_path):
    import yaml

    from hwround.training.algorithms import build_model, frame_callbacks
    from hwround.training.run import load_train_config

    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump({"name": "c", "algorithm": {"name": "a2c", "hold": [2, 6], "learners": 2}}))
    cfg = load_train_config(path)
    model = build_model(cfg)
    assert [type(e).__name__ for e in model.get_env().envs] == ["HeldActions"] * 2
    assert model.get_env().envs[0].hold == (2, 6)
    assert [type(c) for c in frame_callbacks(cfg)] == [CountFrames]
    path.write_text(yaml.safe_dump({"name": "c", "algorithm": {"name": "a2c", "learners": 2}}))
    bare = load_train_config(path)
    assert frame_callbacks(bare) == [] and not isinstance(build_model(bare).get_env().envs[0], HeldActions)
