"""Baseline policies: the paper's distance rule, a conflict-aware rule, critical-gap acceptance, random and
constant policies (always Permitted, always Caution, always wait), a clock that enters after a fixed wait, and
the oracle (perfect foresight on env snapshots: the benchmark's ceiling)."""

from hwround.baselines.base import BaselinePolicy
from hwround.baselines.oracle import OraclePolicy
from hwround.baselines.policies import (
    BASELINE_SPECS,
    BASELINES,
    CONSTANT_POLICIES,
    SPECS,
    CautionPolicy,
    ClearancePolicy,
    ClockPolicy,
    ConflictRulePolicy,
    ConstantPolicy,
    CriticalGapPolicy,
    PermittedPolicy,
    RandomPolicy,
    RuleBasedPolicy,
    WaitPolicy,
    baseline_specs,
    load_model,
    make_policy,
    register_baseline,
)

__all__ = [
    "BASELINES",
    "BASELINE_SPECS",
    "CONSTANT_POLICIES",
    "SPECS",
    "BaselinePolicy",
    "CautionPolicy",
    "ClearancePolicy",
    "ClockPolicy",
    "ConflictRulePolicy",
    "ConstantPolicy",
    "CriticalGapPolicy",
    "OraclePolicy",
    "PermittedPolicy",
    "RandomPolicy",
    "RuleBasedPolicy",
    "WaitPolicy",
    "baseline_specs",
    "load_model",
    "make_policy",
    "register_baseline",
]
