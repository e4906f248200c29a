"""The paper's network as an SB3 features extractor: SB3's A2C and PPO train it on the insertion env."""

import numpy as np
import pytest
import torch
from stable_baselines3 import A2C, PPO

from hwround.envs import RoundaboutInsertionEnv
from hwround.task.network import InsertionExtractor


def test_extractor_shapes_and_bad_space():
    env = RoundaboutInsertionEnv(config={"task": {"scenario": "train", "level": "low"}})
    ex = InsertionExtractor(env.observation_space, features_dim=64)
    obs, _ = env.reset(seed=0)
    batch = {k: torch.as_tensor(np.stack([v, v])) for k, v in obs.items()}
    batch["image"] = batch["image"].float() / 255.0
    assert ex(batch).shape == (2, 64)
    import gymnasium as gym

    with pytest.raises(ValueError, match="'image' and 'vector'"):
        InsertionExtractor(gym.spaces.Dict({"x": gym.spaces.Box(0, 1, (3,))}))


@pytest.mark.parametrize("algo", [A2C, PPO])
def test_sb3_trains_the_same_network(algo, tmp_path):
    torch.set_num_threads(1)
    env = RoundaboutInsertionEnv(config={"task": {"scenario": "train", "level": "low"}})
    kwargs = {"n_steps": 8} if algo is A2C else {"n_steps": 16, "batch_size": 8, "n_epochs": 1}
    model = algo(
        "MultiInputPolicy",
        env,
        policy_kwargs={"features_extractor_class": InsertionExtractor},
        seed=0,
        device="cpu",
        **kwargs,
    )
    assert isinstance(model.policy.features_extractor, InsertionExtractor)
    model.learn(16)
    path = tmp_path / "m.zip"
    model.save(path)
    from hwround.baselines import make_policy

    loaded = make_policy(str(path))
    obs, _ = env.reset(seed=1)
    assert np.array_equal(loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])


def test_cnn_policy_on_a_dict_uses_the_extractor_registered_for_its_keys_and_names_missing_ones():
    import gymnasium as gym

    from sb3_dA3C.common.policies import DICT_EXTRACTORS, dict_cnn_policy, register_dict_extractor

    space = RoundaboutInsertionEnv(config={"task": {"level": "low"}}).observation_space
    assert dict_cnn_policy(space, {}) == ("MultiInputPolicy", {"features_extractor_class": InsertionExtractor})
    mine = {"features_extractor_class": object}  # the caller's own wins
    assert dict_cnn_policy(space, mine)[1] == mine
    other = gym.spaces.Dict(
        {"camera": gym.spaces.Box(0, 255, (3, 8, 8), np.uint8), "speed": gym.spaces.Box(0, 1, (1,))}
    )
    with pytest.raises(ValueError, match=r"keys \['camera', 'speed'\]: no features extractor is registered"):
        dict_cnn_policy(other, {})
    with pytest.raises(ValueError, match="BaseFeaturesExtractor subclass"):
        register_dict_extractor(("camera", "speed"), dict)
    assert frozenset(("camera", "speed")) not in DICT_EXTRACTORS


def test_a_model_file_naming_the_network_by_its_former_place_is_read_as_naming_it():
    import pickle

    from sb3_dA3C.common.model_file import restricted_loads

    # Protocol 0 spells a class as "module\nname\n": the file an older version wrote, naming sb3_dA3C.extractors.
    raw = pickle.dumps({"features_extractor_class": InsertionExtractor}, protocol=0)
    old = raw.replace(b"hwround.task.network", b"sb3_dA3C.extractors")
    assert old != raw
    assert restricted_loads(old) == {"features_extractor_class": InsertionExtractor}
