"""A stronger teacher? The imitation of the privileged oracle (DAgger) against the imitation of gap:3, on Table 1's
protocol (`python -m studies.teacher_comparison`).
"""

from studies.kept import KeptStudy

ORDER = ("teacher_comparison.md", "table1_train_dagger_oracle.md")
CLAIMS = ()

STUDY = KeptStudy(
    "teacher_comparison", "A stronger teacher: the oracle's student against gap:3's", order=ORDER, claims=CLAIMS
)
