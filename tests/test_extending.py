"""The extension points of docs/extending.md: a registered baseline is a policy spec everywhere, a registered
algorithm an ``algorithm.name``."""

from __future__ import annotations

import pytest

from hwround.baselines import BASELINES, BaselinePolicy, baseline_specs, make_policy, register_baseline
from hwround.envs import RoundaboutInsertionEnv


class _AlwaysCaution(BaselinePolicy):
    uses_observation = False

    def __init__(self, env=None, seed: int = 0) -> None:
        super().__init__(env, seed)
        self.name = "test_caution"

    def act(self, active: int = 0) -> int:
        return 2


@pytest.fixture
def registered():
    register_baseline("test_caution", lambda arg, env, seed: _AlwaysCaution(env, seed), "test_caution")
    yield
    BASELINES.unregister("test_caution")


def test_a_registered_baseline_is_a_policy_spec(registered):
    env = RoundaboutInsertionEnv(config={"task": {"level": "low"}})
    env.reset(seed=0)
    policy = make_policy("test_caution", env)
    assert policy.act() == 2 and "test_caution" in baseline_specs()
    with pytest.raises(ValueError, match=r"unknown policy 'nothing'.*test_caution"):
        make_policy("nothing")


@pytest.mark.parametrize(
    "spec, message",
    [
        ("rule", "bad policy 'rule': it needs a number.*allowed: rule:<metres>"),
        ("random:3", r"bad policy 'random:3': probability 3.0 is not allowed; allowed: a number in \[0, 1\]"),
        ("wait:3", "bad policy 'wait:3': it takes no argument"),
        ("gap:4,2,1", "is not a pair"),
        ("oracle:x", "bad policy 'oracle:x'"),
    ],
)
def test_specs_a_baseline_does_not_take_are_named(spec, message):
    with pytest.raises(ValueError, match=message):
        make_policy(spec)


def test_registry_names_are_checked():
    for bad in ("", "a:b", "model.zip"):
        with pytest.raises(ValueError, match="baseline name"):
            register_baseline(bad, lambda arg, env, seed: None)


def test_a_registered_algorithm_is_an_algorithm_name():
    from stable_baselines3 import A2C

    from hwround.config import ConfigError
    from hwround.training import ALGORITHMS, Algorithm, build_model, load_train_config, register_algorithm

    options = lambda a, n_steps: {"n_steps": n_steps, "gae_lambda": a.gae_lambda}
    register_algorithm("a2c_long", Algorithm(A2C, "A2C, 20 steps", "tab:orange", False, 20, options))
    try:
        cfg = load_train_config("smoke", ["algorithm.name=a2c_long", "algorithm.learners=1"])
        model = build_model(cfg)
        assert type(model) is A2C and model.n_steps == 20
        with pytest.raises(ConfigError, match="0 for a2c_long"):
            load_train_config("smoke", ["algorithm.name=a2c_long", "algorithm.anchor_coef=1"])
        model.env.close()
    finally:
        ALGORITHMS.unregister("a2c_long")
    with pytest.raises(ConfigError, match=r"'algorithm.name' = 'a2c_long'"):
        load_train_config("smoke", ["algorithm.name=a2c_long"])
