"""sb3_dA3C: Delayed A3C and A3C with the Stable-Baselines3 interface.

    from sb3_dA3C import DA3C, A3C
    model = DA3C("MlpPolicy", "CartPole-v1", n_workers=2).learn(total_timesteps=100_000)

``"CnnPolicy"`` on a Dict observation means ``MultiInputPolicy`` with the features extractor registered for its
keys (:func:`register_dict_extractor`): an env package registers its network there, as hwround does for the
insertion task (``hwround.task.network.InsertionExtractor``).
"""

from sb3_dA3C.a3c import A3C
from sb3_dA3C.common.model_file import ModelFile, ModelFileError, inspect_model_file
from sb3_dA3C.common.policies import register_dict_extractor
from sb3_dA3C.da3c import DA3C

__all__ = ["A3C", "DA3C", "ModelFile", "ModelFileError", "inspect_model_file", "register_dict_extractor"]
