"""Baseline policies: the paper's distance rule, a conflict-aware rule, critical-gap acceptance, random and
constant policies (always Permitted, always Caution, always wait), and the oracle (perfect foresight on env
snapshots: the benchmark's ceiling)."""

from hwround.baselines.oracle import OraclePolicy
from hwround.baselines.policies import (
    BASELINE_SPECS,
    CONSTANT_POLICIES,
    SPECS,
    CautionPolicy,
    ConflictRulePolicy,
    ConstantPolicy,
    CriticalGapPolicy,
    PermittedPolicy,
    RandomPolicy,
    RuleBasedPolicy,
    WaitPolicy,
    load_model,
    make_policy,
)

__all__ = [
    "BASELINE_SPECS",
    "CONSTANT_POLICIES",
    "SPECS",
    "CautionPolicy",
    "ConflictRulePolicy",
    "ConstantPolicy",
    "CriticalGapPolicy",
    "PermittedPolicy",
    "RandomPolicy",
    "RuleBasedPolicy",
    "WaitPolicy",
    "OraclePolicy",
    "load_model",
    "make_policy",
]
