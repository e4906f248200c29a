"""Robustness to perception and path noise: policies evaluated by the protocol at a range of noise scales of one
preset (``configs/noise.yaml``; scale 0 is the clean task), reach and crash against the scale, as a table and a
plot.

Each scale runs the protocol's own episodes (same seeds, same traffic), so the scales differ only in the noise
the policies see and the path they drive.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from hwround.config.validation import deep_merge
from hwround.evaluation.protocol import evaluate
from hwround.outputs import atomic_target
from hwround.reporting import table, write_rows
from hwround.task.noise import noise_preset, noise_task

#: The robustness sweep of docs/noise.md: clean to twice the evaluation level.
DEFAULT_SCALES = (0.0, 0.5, 1.0, 1.5, 2.0)


@dataclass(frozen=True)
class RobustnessRow:
    policy: str
    scale: float
    position_sigma: float
    episodes: int
    reaches: float
    crashes: float
    time_overs: float
    share_permitted: float


def sweep(
    policies: list[str],
    preset: str,
    scales: tuple[float, ...] = DEFAULT_SCALES,
    scenario: str = "train",
    episodes: int = 300,
    levels: list[str] | None = None,
    workers: int = 2,
    seed: int = 0,
    progress: bool = True,
    batch: int = 1,
    task: dict | None = None,
) -> list[RobustnessRow]:
    """Evaluate each policy at each noise scale of ``preset``; one row each (the mean over ``levels``;
    ``batch``: chunks side by side, see :func:`~hwround.evaluation.protocol.evaluate`; ``task``: task keys
    merged over each scale's noise, as ``--set``)."""
    level = noise_preset(preset)
    rows = []
    for scale in tqdm(scales, desc=f"noise {preset}", disable=not progress, unit="scale"):
        scaled = deep_merge(noise_task(preset, scale), task or {})
        summaries, _ = evaluate(
            policies,
            scenario=scenario,
            episodes=episodes,
            levels=levels,
            workers=workers,
            seed=seed,
            progress=False,
            task=scaled,
            batch=batch,
        )
        for s in summaries:
            if s.level == "mean":
                rows.append(
                    RobustnessRow(
                        s.policy,
                        scale,
                        level.position_sigma * scale,
                        s.episodes,
                        s.reaches,
                        s.crashes,
                        s.time_overs,
                        s.share_permitted,
                    )
                )
    return rows


def markdown(rows: list[RobustnessRow]) -> str:
    return table(
        ["policy", "noise scale", "position sigma (m)", "episodes", "reaches", "crashes", "time-overs", "Permitted"],
        [
            [
                r.policy,
                f"{r.scale:g}",
                f"{r.position_sigma:.2f}",
                r.episodes,
                f"{r.reaches:.3f}",
                f"{r.crashes:.3f}",
                f"{r.time_overs:.3f}",
                f"{r.share_permitted:.2f}",
            ]
            for r in rows
        ],
    )


def plot(rows: list[RobustnessRow], path: Path, title: str, preset: str) -> Path:
    """Reach (solid) and crash (dashed) of each policy against the noise scale."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    for k, policy in enumerate(dict.fromkeys(r.policy for r in rows)):
        mine = [r for r in rows if r.policy == policy]
        scales = [r.scale for r in mine]
        color = f"C{k}"
        left.plot(scales, [r.reaches for r in mine], "o-", color=color, label=Path(policy).stem)
        right.plot(scales, [r.crashes for r in mine], "s--", color=color, label=Path(policy).stem)
    left.set(xlabel=f"noise scale (x the {preset} preset)", ylabel="reach", title="reaches")
    right.set(xlabel=f"noise scale (x the {preset} preset)", ylabel="crash", title="crashes", ylim=(0, None))
    for ax in (left, right):
        ax.axvline(1.0, color="0.6", lw=0.8, ls=":")  # the evaluation level
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    with atomic_target(path) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)
    return path


def write_sweep(
    rows: list[RobustnessRow], out: Path, name: str, command: str, preset: str, note: str = ""
) -> list[Path]:
    """Write ``<name>.md`` (the command, the table and ``note``, e.g. the model files that ran), ``<name>.csv``
    and ``<name>.png``."""
    text = markdown(rows) + (f"\n\n{note}" if note else "")
    return [*write_rows(rows, out, name, command, text), plot(rows, out / f"{name}.png", name, preset)]
