"""The paper's Table 1: the rule-based entries (distance thresholds 25, 20, 15 and 10 m) against D-A3C on the
training roundabout (`train`), 3 traffic levels x 3,000 episodes, beside the benchmark's other baselines and its
ceiling, the privileged oracle (`python -m studies.rule_comparison`; each table's `hwround evaluate` command is in
it). `calibration` sets the paper's baseline rows beside ours (how the scenario's available time and traffic were
calibrated).
"""

from studies.kept import Claim, KeptStudy, Members, outcome

ORDER = (
    "table1_train_scratch.md",
    "table1_train.md",
    "table1_train_oracle.md",
    "table1_train_gap5.md",
    "calibration.md",
)
AGENT = ("table1_train_scratch", "models/train_da3c_scratch.zip")
RULES = {"rule:25": 0.456, "rule:20": 0.732, "rule:15": 0.831, "rule:10": 0.783}
#: How near the paper's reach a rule row must be to reproduce it (the calibration's tolerance).
TOLERANCE = 0.07


def _above_every_rule(members: Members) -> tuple[str, bool | None]:
    agent = members.mean_row(*AGENT)
    rules = [members.mean_row("table1_train", rule) for rule in RULES]
    if agent is None or None in rules:
        return "-", None
    best = max(rules, key=lambda r: r["reaches"])
    return f"{agent['reaches']:.3f} against {best['reaches']:.3f} ({best['policy']})", agent["reaches"] > best[
        "reaches"
    ]


def _near(policy: str, paper: float):
    def measure(members: Members) -> tuple[str, bool | None]:
        row = members.mean_row("table1_train", policy)
        if row is None:
            return "-", None
        return f"{row['reaches']:.3f} ({policy})", abs(row["reaches"] - paper) <= TOLERANCE

    return measure


CLAIMS = (
    Claim("D-A3C's reach on train", "0.989", outcome(*AGENT, "reaches", 0.989, higher=True)),
    Claim("D-A3C's crashes on train", "0.011", outcome(*AGENT, "crashes", 0.011, higher=False)),
    Claim("D-A3C's time-overs on train", "0.0", outcome(*AGENT, "time_overs", 0.0, higher=False)),
    Claim("D-A3C reaches more often than every distance rule", "0.989 against 0.831 (15 m)", _above_every_rule),
    *(
        Claim(f"the {p.split(':')[1]} m rule's reach (within {TOLERANCE} here)", f"{r:.3f}", _near(p, r))
        for p, r in RULES.items()
    ),
)

STUDY = KeptStudy(
    "rule_comparison",
    "Table 1: the rule-based approach against D-A3C on the training roundabout",
    order=ORDER,
    claims=CLAIMS,
)
