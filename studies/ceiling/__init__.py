"""The benchmark's ceiling: the privileged oracle's rows on train and campus, why the from-scratch agent crashes and
times out per level (the crash taxonomy) and how long it takes to skill (`python -m studies.ceiling`).
"""

from studies.kept import KeptStudy

ORDER = (
    "oracle_ceiling_train.md",
    "oracle_ceiling_campus.md",
    "crash_taxonomy_train.md",
    "time_to_skill_from_scratch.md",
)
CLAIMS = ()

STUDY = KeptStudy(
    "ceiling", "The benchmark's ceiling: the oracle, the crash taxonomy, the time to skill", order=ORDER, claims=CLAIMS
)
