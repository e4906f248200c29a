"""The earlier recipe: D-A3C from an imitation warm start of gap:3 and anchored to it (the agents of the first
tables: `train_da3c_anchored`, the procedural `random_da3c_anchored`, the styled agent), its training curves over
seeds, the reward terms of the warm start and its time to skill (`python -m studies.imitation_warm_start`).
"""

from studies.kept import KeptStudy

ORDER = (
    "training_anchored.md",
    "training_random.md",
    "training_styled.md",
    "training_warm_start.md",
    "reward_terms.md",
    "time_to_skill.md",
)
CLAIMS = ()

STUDY = KeptStudy("imitation_warm_start", "The imitation warm start and the anchored D-A3C", order=ORDER, claims=CLAIMS)
