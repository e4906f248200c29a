"""sb3_dA3C: Delayed A3C and A3C with the Stable-Baselines3 interface.

    from sb3_dA3C import DA3C, A3C
    model = DA3C("MlpPolicy", "CartPole-v1", n_workers=2).learn(total_timesteps=100_000)

:class:`InsertionExtractor` is the paper's network as an SB3 features extractor, so SB3's A2C and PPO can
train the very same network (``policy_kwargs={"features_extractor_class": InsertionExtractor}``).
"""

from sb3_dA3C.a3c import A3C
from sb3_dA3C.common.model_file import ModelFile, ModelFileError, inspect_model_file
from sb3_dA3C.da3c import DA3C
from sb3_dA3C.extractors import InsertionExtractor

__all__ = ["A3C", "DA3C", "InsertionExtractor", "ModelFile", "ModelFileError", "inspect_model_file"]
