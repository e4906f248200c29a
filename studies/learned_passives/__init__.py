"""Learned passives: the passives' shared driving policy trained in a multi-agent fashion (one policy, every
passive), as the paper's are; its training runs and their variants (cut-in, hard brake, safe, shielded), the
traffic, soak and negotiation benchmarks against it, and the cross table of actives trained against each kind of
passives (`python -m studies.learned_passives.run --help`, then `python -m studies.learned_passives`).
"""

from studies.kept import KeptStudy

ORDER = ("cross_table.md", "negotiation.md", "shield_decisions.md", "traffic_learned.md", "passive_observation.md")
CLAIMS = ()

STUDY = KeptStudy(
    "learned_passives", "Learned passives: one shared policy for every passive", order=ORDER, claims=CLAIMS
)
