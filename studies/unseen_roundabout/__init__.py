"""The paper's Table 2: the agent trained on `train` driven on a roundabout it never saw (`campus`, 10 / 15 / 20
passives), against the constant Permitted and random policies, with the procedural agent (trained on 1,000
generated roundabouts) and the oracle beside them (`python -m studies.unseen_roundabout`).
"""

from studies.kept import Claim, KeptStudy, above, outcome

ORDER = ("table2_campus_anchored.md", "table2_campus_random.md", "table2_campus.md", "table2_campus_oracle.md")
AGENT = ("table2_campus_anchored", "models/train_da3c_anchored.zip")
CLAIMS = (
    Claim(
        "D-A3C (trained on train) reaches on the unseen roundabout",
        "0.910",
        outcome(*AGENT, "reaches", 0.910, higher=True),
    ),
    Claim("its crashes there", "0.085", outcome(*AGENT, "crashes", 0.085, higher=False)),
    Claim(
        "it reaches more often than random actions", "0.910 against 0.684", above(AGENT, ("table2_campus", "random"))
    ),
    Claim(
        "it reaches more often than always Permitted",
        "0.910 against 0.676",
        above(AGENT, ("table2_campus", "permitted")),
    ),
)

STUDY = KeptStudy("unseen_roundabout", "Table 2: the unseen roundabout (campus)", order=ORDER, claims=CLAIMS)
