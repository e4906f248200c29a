"""SB3's actor-critic policies with an auxiliary head: a linear map from the shared features to the auxiliary
targets a learner trains them to predict (``aux_coef`` of :class:`~sb3_dA3C.common.async_algorithm.AsyncActorCritic`).

The head reads the features only; acting, the value and the saved policy's outputs are SB3's, unchanged. With
``auxiliary_targets=0`` a policy is its SB3 parent exactly.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import torch
from stable_baselines3.common.policies import ActorCriticCnnPolicy, ActorCriticPolicy, MultiInputActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

#: What ``"CnnPolicy"`` means on a Dict observation, by its keys: SB3's CnnPolicy refuses Dict observations, so a
#: package whose envs observe images beside other inputs registers the features extractor of that observation
#: (:func:`register_dict_extractor`); the algorithm then builds SB3's ``MultiInputPolicy`` with it.
DICT_EXTRACTORS: dict[frozenset[str], type[BaseFeaturesExtractor]] = {}


def register_dict_extractor(keys: Iterable[str], extractor: type[BaseFeaturesExtractor]) -> None:
    """Make ``"CnnPolicy"`` on a Dict observation with exactly ``keys`` mean ``MultiInputPolicy`` with
    ``features_extractor_class=extractor`` (a ``policy_kwargs`` given by the caller still wins)."""
    if not (isinstance(extractor, type) and issubclass(extractor, BaseFeaturesExtractor)):
        raise ValueError(f"extractor = {extractor!r} is not allowed; allowed: a BaseFeaturesExtractor subclass")
    DICT_EXTRACTORS[frozenset(keys)] = extractor


def dict_cnn_policy(space: gym.spaces.Dict, policy_kwargs: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """``"CnnPolicy"`` on the Dict ``space``: ``("MultiInputPolicy", policy_kwargs)`` with the extractor registered
    for its keys as the default.

    :raises ValueError: no extractor is registered for its keys (naming them and what to do).
    """
    keys = frozenset(space.spaces)
    if "features_extractor_class" not in policy_kwargs:
        if keys not in DICT_EXTRACTORS:
            raise ValueError(
                f"CnnPolicy on a Dict observation with keys {sorted(keys)}: no features extractor is registered for "
                f"them (registered: {[sorted(k) for k in DICT_EXTRACTORS]}); use MultiInputPolicy, give "
                "policy_kwargs={'features_extractor_class': ...}, or sb3_dA3C.register_dict_extractor"
            )
        policy_kwargs = {**policy_kwargs, "features_extractor_class": DICT_EXTRACTORS[keys]}
    return "MultiInputPolicy", policy_kwargs


if TYPE_CHECKING:  # the mixin is only ever mixed into SB3's ActorCriticPolicy (and its subclasses)
    _PolicyBase = ActorCriticPolicy
else:
    _PolicyBase = object


class AuxiliaryHeadMixin(_PolicyBase):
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
