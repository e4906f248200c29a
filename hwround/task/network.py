"""The network of the paper's agent as an SB3 features extractor, so every algorithm trains the same one.

A CNN over the stacked semantic image (the 2016 A3C network of Mnih et al.: 16@8x8/4, 32@4x4/2, FC 256), with
the non-visual vector joined after it (paper, Input Space: "a visual and a non-visual sensory channel"):

    features = ReLU(W [CNN(image / 255) ; vector] + b)

Use it with SB3 as ``policy_kwargs={"features_extractor_class": InsertionExtractor}`` and ``"MultiInputPolicy"``.
Importing this module (``hwround.envs`` does) registers it with sb3_dA3C as what ``"CnnPolicy"`` means on the
insertion task's ``Dict(image, vector)`` observation (:func:`sb3_dA3C.register_dict_extractor`), lets model files
name it, and reads older model files that name it by its former place (``sb3_dA3C.extractors``).
"""

from __future__ import annotations

import gymnasium as gym
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn


class InsertionExtractor(BaseFeaturesExtractor):
    """CNN on ``image`` (C, H, W uint8), the ``vector`` concatenated to its flattened output, one FC layer.

    :param observation_space: a ``Dict`` with ``image`` and ``vector`` boxes.
    :param features_dim: width of the output (and of the FC layer after the CNN).
    :param cnn_features: width of the FC layer on the CNN's output, before the vector joins.
    """

    def __init__(self, observation_space: gym.spaces.Dict, features_dim: int = 256, cnn_features: int = 256) -> None:
        if not isinstance(observation_space, gym.spaces.Dict) or set(observation_space.spaces) != {"image", "vector"}:
            raise ValueError(
                f"InsertionExtractor needs a Dict observation with keys 'image' and 'vector', got {observation_space}"
            )
        super().__init__(observation_space, features_dim)
        image_shape, vector_shape = observation_space["image"].shape, observation_space["vector"].shape
        assert image_shape is not None and vector_shape is not None, "Box spaces have shapes"
        channels = image_shape[0]
        self.cnn = nn.Sequential(
            nn.Conv2d(channels, 16, kernel_size=8, stride=4),
            nn.ReLU(),
            nn.Conv2d(16, 32, kernel_size=4, stride=2),
            nn.ReLU(),
            nn.Flatten(),
        )
        with torch.no_grad():
            flat = self.cnn(torch.zeros(1, *image_shape)).shape[1]
        self.image_fc = nn.Sequential(nn.Linear(flat, cnn_features), nn.ReLU())
        vector = vector_shape[0]
        self.joint = nn.Sequential(nn.Linear(cnn_features + vector, features_dim), nn.ReLU())

    def forward(self, observations: dict[str, torch.Tensor]) -> torch.Tensor:
        # SB3's preprocess_obs has already scaled uint8 images to [0, 1].
        image = self.image_fc(self.cnn(observations["image"].float()))
        return self.joint(torch.cat([image, observations["vector"].float()], dim=1))


def register_network() -> None:
    """Register :class:`InsertionExtractor` with sb3_dA3C (idempotent; done when this module is imported)."""
    from sb3_dA3C.common.model_file import allow_package, rename_class
    from sb3_dA3C.common.policies import register_dict_extractor

    register_dict_extractor(("image", "vector"), InsertionExtractor)
    allow_package("hwround")
    rename_class("sb3_dA3C.extractors.InsertionExtractor", f"{__name__}.InsertionExtractor")


register_network()
