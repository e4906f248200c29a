"""The paper's aggressiveness test: the agent on a busy roundabout with its aggressiveness input swept from -1 to
2 (outside the trained range [0, 1] too), its mean speed and outcomes per value (`hwround aggressiveness`; the
agent trained with aggressiveness drawn per episode, `aggressiveness_train_styled`, and the earlier agents
beside it; `python -m studies.aggressiveness_sweep`).
"""

import csv
import io

import numpy as np

from studies.kept import Claim, KeptStudy, Members

ORDER = ("aggressiveness_train_styled.md", "aggressiveness_train_anchored.md", "aggressiveness_train.md")
SWEEPS = ("aggressiveness_train_styled", "aggressiveness_train_anchored")


#: How many standard errors a fitted slope must lie from 0 for a trend to count (about 95 %).
SIGNIFICANT = 2.0


def slope(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """The least-squares slope of ``y`` on ``x`` and its standard error (ordinary least squares)."""
    b, a = np.polyfit(x, y, 1)
    residual = y - (a + b * x)
    se = np.sqrt(residual @ residual / max(len(x) - 2, 1) / ((x - x.mean()) @ (x - x.mean())))
    return float(b), float(se)


def _trend(sweep: str, column: str, rising: bool):
    """The claim that ``column`` rises (``rising``) or falls with the aggressiveness: the slope fitted over every
    value of the sweep lies at least :data:`SIGNIFICANT` standard errors from 0, on the claimed side."""

    def measure(members: Members) -> tuple[str, bool | None]:
        name = f"{sweep}.csv"
        if name not in members.files:
            return "-", None
        rows = list(csv.DictReader(io.StringIO(members.text(name))))
        x = np.array([float(r["aggressiveness"]) for r in rows])
        b, se = slope(x, np.array([float(r[column]) for r in rows]))
        z = b / se if se > 0 else np.inf * np.sign(b)
        text = f"slope {b:+.3f} per unit ({z:+.1f} standard errors; `{sweep}`, {len(rows)} values)"
        return text, bool(z >= SIGNIFICANT if rising else z <= -SIGNIFICANT)

    return measure


CLAIMS = tuple(
    claim
    for sweep in SWEEPS
    for claim in (
        Claim("higher aggressiveness, higher mean speed", "rises", _trend(sweep, "mean_speed", rising=True)),
        Claim("higher aggressiveness, more crashes", "rise", _trend(sweep, "crashes", rising=True)),
        Claim("higher aggressiveness, fewer reaches", "fall", _trend(sweep, "reaches", rising=False)),
    )
)

STUDY = KeptStudy("aggressiveness_sweep", "The aggressiveness sweep", order=ORDER, claims=CLAIMS)
