"""Bad input to the env layer gets a clear error that names the value and what is allowed; registration works
from ``import hwround``; a config given to ``gym.make`` is merged over the registered one."""

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import hwround
from hwround.envs import MultiActiveVecEnv, RoundaboutInsertionEnv


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)


def test_import_hwround_registers_every_id():
    # A fresh interpreter: this test session has imported hwround.envs already.
    result = _run(
        "import gymnasium as gym, hwround\nprint(sorted(i for i in gym.registry if i.startswith('hwround/')))\n"
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == str(sorted(hwround.ENV_IDS.values()))


def test_sb3_da3c_imports_the_namespace_of_an_id_it_is_given():
    result = _run(
        "from sb3_dA3C import DA3C\n"
        "m = DA3C('CnnPolicy', 'hwround/RoundaboutInsertion-train-v0', n_workers=1)\n"
        "print(type(m.policy.features_extractor).__name__)\n"
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().endswith("InsertionExtractor")


def test_make_merges_the_given_config_over_the_registered_scenario():
    env = gym.make("hwround/RoundaboutInsertion-campus-v0", config={"task": {"level": "low"}}).unwrapped
    assert (env.task.scenario, env.task.level) == ("campus", "low")
    env.configure({"task": {"time_limit": 30.0}})  # a later configure merges too
    assert (env.task.scenario, env.task.level, env.task.time_limit) == ("campus", "low", 30.0)
    same = gym.make("hwround/RoundaboutInsertion-campus-v0", config={"task": {"scenario": "campus"}}).unwrapped
    assert same.task.scenario == "campus"
    # One precedence with the command line's: a config naming another scenario than the id's is refused, not
    # silently preferred to it.
    with pytest.raises(ValueError, match="contradicts the id's scenario 'campus'"):
        gym.make("hwround/RoundaboutInsertion-campus-v0", config={"task": {"scenario": "train"}})


@pytest.mark.parametrize("config", [[1, 2], "task", 3])
def test_make_refuses_a_config_that_is_not_a_mapping(config):
    with pytest.raises(ValueError, match="is not allowed; allowed: a mapping of config keys"):
        gym.make("hwround/RoundaboutInsertion-train-v0", config=config)


@pytest.fixture(scope="module")
def env():
    return RoundaboutInsertionEnv(config={"task": {"scenario": "train", "level": "low", "warmup": 2.0}})


@pytest.mark.parametrize(
    "options, message",
    [
        ({"target_speed": -5}, "'target_speed' = -5.0 is not allowed; allowed: a number > 0.0 and <= 40.0 m/s"),
        ({"target_speed": 0}, "'target_speed' = 0.0 is not allowed"),
        ({"target_speed": float("inf")}, "'target_speed' = inf is not allowed"),
        ({"target_speed": float("nan")}, "'target_speed' = nan is not allowed"),
        ({"aggressiveness": float("nan")}, "'aggressiveness' = nan is not allowed; allowed: a number >= -5.0"),
        ({"aggressiveness": float("-inf")}, "'aggressiveness' = -inf is not allowed"),
        ({"aggressiveness": "high"}, "'aggressiveness' = 'high' is not allowed"),
        ({"entry": 1.5}, "entry = 1.5 is not allowed; allowed: an integer leg index"),
        ({"exit": 2.0}, "exit = 2.0 is not allowed"),
        ({"entry": True}, "entry = True is not allowed"),
        ({"entry": 7}, "entry 7 does not exist (legs 0..2)"),
        ({"exit": -1}, "exit -1 does not exist (legs 0..2)"),
        ({"keep_traffic": "yes"}, "keep_traffic = 'yes' is not allowed; allowed: True, False"),
        ({"speed": 3}, "unknown reset option(s) ['speed']; allowed: aggressiveness, target_speed"),
    ],
)
def test_bad_reset_options(env, options, message):
    with pytest.raises(ValueError) as err:
        env.reset(seed=0, options=options)
    assert message in str(err.value)
    # The failed reset leaves an env that says what to do, not a traceback from deep inside.
    with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\)"):
        env.step(0)


def test_step_after_a_failed_reset_through_gym_make():
    env = gym.make("hwround/RoundaboutInsertion-train-v0", config={"task": {"level": "low", "warmup": 2.0}})
    with pytest.raises(ValueError):
        env.reset(seed=0, options={"target_speed": -5})
    with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\)"):
        env.step(0)
    env.reset(seed=0)
    with pytest.raises(ValueError):
        env.step(1.5)
    obs, reward, *_ = env.step(np.int64(2))  # gymnasium's env checker used to fail here ("cannot unpack")
    assert np.isfinite(reward) and env.observation_space.contains(obs)


@pytest.mark.parametrize("action", [1.5, 2.9, True, np.float64(1.0), np.array([0.0]), "0", None])
def test_actions_that_are_not_integers_are_refused(env, action):
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"is not allowed; allowed: an integer output state 0 .PERMITTED."):
        env.step(action)


@pytest.mark.parametrize("action", [3, -1, np.int64(5)])
def test_actions_out_of_range_are_refused(env, action):
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"is not an output state; allowed: 0..2"):
        env.step(action)


@pytest.mark.parametrize("action", [0, 1, 2, np.int64(1), np.array(2), np.array([0])])
def test_integer_actions_are_accepted(env, action):
    env.reset(seed=0)
    obs, reward, *_ = env.step(action)
    assert np.isfinite(reward) and env.observation_space.contains(obs)


def test_a_negative_target_speed_is_no_longer_a_reward_exploit(env):
    # It used to reverse the active off its route in one step, a "reach" worth +1.
    with pytest.raises(ValueError):
        env.reset(seed=0, options={"target_speed": -5.0})


def test_vec_env_refuses_float_actions():
    vec = MultiActiveVecEnv({"task": {"scenario": "train", "level": "low", "actives": 2, "warmup": 2.0}})
    vec.reset()
    with pytest.raises(ValueError, match="is not allowed"):
        vec.step(np.array([0.5, 1.0]))
    vec.step(np.array([0, 2]))
