"""Training runs: ``hwround train --config <name or path>`` (algorithm registry, run folders, curves)."""

from hwround.training.algorithms import ALGORITHMS, Algorithm, build_model, register_algorithm
from hwround.training.run import load_train_config, train

__all__ = ["ALGORITHMS", "Algorithm", "build_model", "load_train_config", "register_algorithm", "train"]
