"""Baseline policies: the paper's distance rule, critical-gap acceptance, random, always Permitted."""

from hwround.baselines.policies import (
    CriticalGapPolicy,
    PermittedPolicy,
    RandomPolicy,
    RuleBasedPolicy,
    load_model,
    make_policy,
)

__all__ = ["CriticalGapPolicy", "PermittedPolicy", "RandomPolicy", "RuleBasedPolicy", "load_model", "make_policy"]
