"""SB3's actor-critic policies with an auxiliary head: a linear map from the shared features to the auxiliary
targets a learner trains them to predict (``aux_coef`` of :class:`~sb3_dA3C.common.async_algorithm.AsyncActorCritic`).

The head reads the features only; acting, the value and the saved policy's outputs are SB3's, unchanged. With
``auxiliary_targets=0`` a policy is its SB3 parent exactly.
"""

from __future__ import annotations

from typing import Any

import torch
from stable_baselines3.common.policies import ActorCriticCnnPolicy, ActorCriticPolicy, MultiInputActorCriticPolicy
from torch import nn


class AuxiliaryHeadMixin:
    """Adds ``aux_net: Linear(features_dim, auxiliary_targets)`` before SB3 builds the optimizer over every
    parameter (so the shared optimizer and the saved file hold it too)."""

    def __init__(self, *args: Any, auxiliary_targets: int = 0, **kwargs: Any) -> None:
        if not isinstance(auxiliary_targets, int) or auxiliary_targets < 0:
            raise ValueError(f"auxiliary_targets = {auxiliary_targets!r} is not allowed; allowed: an integer >= 0")
        self.auxiliary_targets = auxiliary_targets
        super().__init__(*args, **kwargs)

    def _build(self, lr_schedule) -> None:
        if self.auxiliary_targets:
            if not self.share_features_extractor:
                raise ValueError("an auxiliary head needs share_features_extractor=True (one set of features)")
            self.aux_net = nn.Linear(self.features_dim, self.auxiliary_targets)
        super()._build(lr_schedule)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {**super()._get_constructor_parameters(), "auxiliary_targets": self.auxiliary_targets}

    def predict_auxiliary(self, features: torch.Tensor) -> torch.Tensor:
        """The head's predictions of the auxiliary targets from the shared features."""
        return self.aux_net(features)


class AuxiliaryMlpPolicy(AuxiliaryHeadMixin, ActorCriticPolicy):
    """SB3's ``MlpPolicy`` with an auxiliary head."""


class AuxiliaryCnnPolicy(AuxiliaryHeadMixin, ActorCriticCnnPolicy):
    """SB3's ``CnnPolicy`` with an auxiliary head."""


class AuxiliaryMultiInputPolicy(AuxiliaryHeadMixin, MultiInputActorCriticPolicy):
    """SB3's ``MultiInputPolicy`` with an auxiliary head (the paper's network on the insertion env)."""


#: The policy alias of each SB3 policy, when an auxiliary head is asked for.
AUXILIARY_POLICIES: dict[str, type[ActorCriticPolicy]] = {
    "MlpPolicy": AuxiliaryMlpPolicy,
    "CnnPolicy": AuxiliaryCnnPolicy,
    "MultiInputPolicy": AuxiliaryMultiInputPolicy,
}
