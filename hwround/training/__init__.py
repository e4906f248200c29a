"""Training runs: ``hwround train --config <name or path>`` (algorithm registry, run folders, curves)."""

from hwround.training.algorithms import ALGORITHMS, build_model
from hwround.training.run import load_train_config, train

__all__ = ["ALGORITHMS", "build_model", "load_train_config", "train"]
