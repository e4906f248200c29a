"""The learning curve of a run folder as a PNG: what a reader of the run looks at first."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from hwround.outputs import atomic_target

#: The active's output states, as the learners log their shares (``rollout/share_<state>``).
STATES = ("permitted", "not_permitted", "caution")
SHARES = "output-state share"


def _read_csv(path: Path) -> list[dict[str, str]]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


def _column(rows: list[dict[str, str]], key: str) -> np.ndarray:
    return np.array([float(r[key]) if r.get(key) not in (None, "") else np.nan for r in rows])


def training_log(folder: Path) -> list[dict[str, str]]:
    """The learner's log rows of every session of the run, in order of frames."""
    paths = sorted(folder.glob("progress.*.csv"), key=lambda p: int(p.suffixes[0][1:])) + [folder / "progress.csv"]
    rows: list[dict[str, str]] = []
    for path in paths:
        if path.exists() and path.stat().st_size:
            rows += _read_csv(path)
    return sorted(rows, key=lambda r: float(r.get("time/total_timesteps") or 0))


def bottom_series(log: list[dict[str, str]]) -> tuple[str, dict[str, np.ndarray]]:
    """What the lower panel shows: the share of each output state the learners chose, or, for a run without output
    states (the passives': their shares stay 0), the mean return of the last 100 episodes."""
    states = {s: _column(log, f"rollout/share_{s}") for s in STATES if f"rollout/share_{s}" in log[0]}
    if any(np.nansum(v) > 0 for v in states.values()):
        return SHARES, {state.replace("_", " "): share for state, share in states.items()}
    if "rollout/ep_rew_mean" in log[0]:
        return "mean return", {"mean return (last 100)": _column(log, "rollout/ep_rew_mean")}
    return SHARES, {}


def plot_run(folder: str | Path, out: str | Path | None = None) -> Path:
    """Write ``curve.png``: the training success rate and the periodic evaluations against frames (top), the
    share of each output state the learners chose (bottom; a run without output states, the passives': the mean
    return)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    out = Path(out) if out else folder / "curve.png"
    log = training_log(folder)
    evals = _read_csv(folder / "evals.csv") if (folder / "evals.csv").exists() else []
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True, height_ratios=(2, 1))
    ylabel = SHARES
    if log:
        frames = _column(log, "time/total_timesteps")
        if "rollout/success_rate" in log[0]:
            top.plot(
                frames,
                _column(log, "rollout/success_rate"),
                ".-",
                color="0.6",
                label="training success (last 100 episodes)",
            )
        ylabel, series = bottom_series(log)
        for (label, values), color in zip(series.items(), ("tab:green", "tab:red", "tab:orange")):
            bottom.plot(frames, values, color=color if ylabel == SHARES else "0.3", label=label)
    if evals:
        frames = _column(evals, "frames")
        for key, color in (("reach", "tab:blue"), ("crash", "tab:red"), ("time_over", "tab:purple")):
            top.plot(frames, _column(evals, key), "o-", color=color, label=f"evaluation: {key.replace('_', '-')}")
    top.set_ylim(-0.02, 1.02)
    top.set_ylabel("rate")
    top.grid(alpha=0.3)
    top.legend(loc="center right", fontsize=8)
    top.set_title(folder.name)
    if ylabel == SHARES:
        bottom.set_ylim(-0.02, 1.02)
    bottom.set_ylabel(ylabel)
    bottom.set_xlabel("frames (decisions, all learners)")
    bottom.grid(alpha=0.3)
    if bottom.lines:
        bottom.legend(loc="center right", fontsize=8)
    fig.tight_layout()
    with atomic_target(out) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return out
