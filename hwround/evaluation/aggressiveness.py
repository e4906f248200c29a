"""The paper's aggressiveness experiment: one policy with the active's aggressiveness fixed at each of a range
of values (the paper uses values outside [0, 1] too), the protocol's episodes at each; mean speed, reaches,
crashes and time-overs per value, as a table and a plot.

Each value runs the protocol's own episodes (same seeds, same traffic), so the values differ only in what the
policy is told (the vector's aggressiveness entry) and in what the task makes of it (the reward's alpha).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from hwround.evaluation.protocol import evaluate
from hwround.outputs import atomic_target
from hwround.reporting import table, write_rows

#: The paper's sweep: -1 ... 2 in steps of 0.25.
PAPER_VALUES = tuple(float(v) for v in np.round(np.arange(-1.0, 2.0 + 1e-9, 0.25), 2))


@dataclass(frozen=True)
class AggressivenessRow:
    aggressiveness: float
    episodes: int
    reaches: float
    crashes: float
    time_overs: float
    mean_speed: float
    share_permitted: float
    share_not_permitted: float
    share_caution: float


def sweep(
    policy: str,
    scenario: str = "train",
    values: tuple[float, ...] = PAPER_VALUES,
    episodes: int = 300,
    levels: list[str] | None = None,
    workers: int = 2,
    seed: int = 0,
    progress: bool = True,
    batch: int = 1,
    task: dict | None = None,
) -> list[AggressivenessRow]:
    """Evaluate ``policy`` at each aggressiveness of ``values``; one row each (the mean over ``levels``;
    ``batch``: chunks side by side, see :func:`~hwround.evaluation.protocol.evaluate`; ``task``: task keys
    merged over the scenario's, as ``--set``)."""
    rows = []
    for value in tqdm(values, desc=f"aggressiveness of {Path(policy).name}", disable=not progress, unit="value"):
        summaries, _ = evaluate(
            [policy],
            scenario=scenario,
            episodes=episodes,
            levels=levels,
            workers=workers,
            seed=seed,
            aggressiveness=value,
            progress=False,
            task=task,
            batch=batch,
        )
        m = next(s for s in summaries if s.level == "mean")
        rows.append(
            AggressivenessRow(
                value,
                m.episodes,
                m.reaches,
                m.crashes,
                m.time_overs,
                m.mean_speed,
                m.share_permitted,
                m.share_not_permitted,
                m.share_caution,
            )
        )
    return rows


def markdown(rows: list[AggressivenessRow]) -> str:
    return table(
        ["aggressiveness", "episodes", "reaches", "crashes", "time-overs", "mean speed (m/s)", "decisions P / NP / C"],
        [
            [
                f"{r.aggressiveness:g}",
                r.episodes,
                f"{r.reaches:.3f}",
                f"{r.crashes:.3f}",
                f"{r.time_overs:.3f}",
                f"{r.mean_speed:.2f}",
                f"{r.share_permitted:.2f} / {r.share_not_permitted:.2f} / {r.share_caution:.2f}",
            ]
            for r in rows
        ],
    )


def plot(rows: list[AggressivenessRow], path: Path, title: str) -> Path:
    """Two panels against aggressiveness: mean speed; reaches, crashes and time-overs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a = [r.aggressiveness for r in rows]
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    left.plot(a, [r.mean_speed for r in rows], "o-")
    left.set(xlabel="aggressiveness", ylabel="mean speed (m/s)", title="speed")
    for key, label in (("reaches", "reach"), ("crashes", "crash"), ("time_overs", "time-over")):
        right.plot(a, [getattr(r, key) for r in rows], "o-", label=label)
    right.set(xlabel="aggressiveness", ylabel="share of episodes", ylim=(0, 1), title="outcomes")
    right.legend()
    fig.suptitle(title)
    fig.tight_layout()
    with atomic_target(path) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)
    return path


def write_sweep(rows: list[AggressivenessRow], out: Path, name: str, command: str, note: str = "") -> list[Path]:
    """Write ``<name>.md`` (the command, the table and ``note``, e.g. the model file that ran), ``<name>.csv``
    and ``<name>.png``."""
    text = markdown(rows) + (f"\n\n{note}" if note else "")
    return [*write_rows(rows, out, name, command, text), plot(rows, out / f"{name}.png", name)]
