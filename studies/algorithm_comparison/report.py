"""The algorithm comparison's report: learning curves, protocol evaluations and the paper's claims, from run data.

The runs are those of :mod:`studies.algorithm_comparison.run` (``hwround train --config compare_<algorithm>``), kept
as small files under ``<data>/runs/<run>/`` (``episodes.csv``: every training episode; ``meta.json``,
``config.yaml``, ``train_command.txt``) with their protocol evaluations in ``<data>/evals/<run>.json``. Everything
here reads those files only, so the report is regenerated from committed data (``data.tar.gz`` beside this
module, unpacked to ``<data>``: :mod:`studies.archive`).

The learning curve is the paper's (its Figure "algorithm comparison"): the moving average of the positive-episode
ratio (reaches) over the last ``window`` training episodes, against episodes and against wall clock.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from hwround.outputs import made_by, open_text
from hwround.reporting import table
from hwround.training.algorithms import ALGORITHMS as REGISTERED
from studies import study_config

#: The compared algorithms, in the order of the report (every registered one), with their labels and colours.
ALGORITHMS = tuple(REGISTERED)
LABELS = {name: algorithm.label for name, algorithm in REGISTERED.items()}
COLOURS = {name: algorithm.colour for name, algorithm in REGISTERED.items()}
#: A run's files the comparison keeps (what its report reads).
KEPT_FILES = ("episodes.csv", "evals.csv", "meta.json", "config.yaml")
#: Episodes of the moving average (SB3's success-rate window).
WINDOW = 100
#: The positive-episode ratio that counts as having learned the task (0.9).
TARGET = 0.9
#: Greedy share of Permitted decisions at and above which a policy is "always Permitted".
ALWAYS_SHARE = 0.95
LEVELS = ("low", "medium", "high")


#: Where the study keeps the run folders and its working copy of the comparison's data (both ignored by git: the
#: data is committed as :data:`ARCHIVE`), relative to the project root.
RUNS = "runs/algorithm_comparison"
DATA = "out/studies/algorithm_comparison"
#: The study's folder (its reports) and its committed data: the kept files of every run of both comparisons.
STUDY = Path(__file__).parent
ARCHIVE = STUDY / "data.tar.gz"
#: The report of each comparison in the study's folder.
REPORTS = {"compare": "README", "recipe": "recipe"}
#: The configs of a comparison are ``<prefix>_<algorithm>``: ``compare`` (the paper's setting) or ``recipe``
#: (the from-scratch recipe: pre-training, held exploration, GAE for all four).
PREFIXES = ("compare", "recipe")


def study_paths(prefix: str) -> tuple[str, str]:
    """(run folders, data folder) of the comparison of the ``prefix`` configs, relative to the project root."""
    if prefix not in PREFIXES:
        raise ValueError(f"configs {prefix!r} is not allowed; allowed: {list(PREFIXES)}")
    return (RUNS, f"{DATA}/{prefix}") if prefix == "compare" else (f"{RUNS}_{prefix}", f"{DATA}/{prefix}")


def train_command(
    algorithm: str, seed: int, runs: str = RUNS, frames: int | None = None, prefix: str = "compare"
) -> list[str]:
    """``hwround train`` arguments of one run of the comparison (config ``<prefix>_<algorithm>``, the study's own)."""
    config = study_config("algorithm_comparison", f"{prefix}_{algorithm}")
    args = ["train", "--config", config, "--seed", str(seed), "--out", runs, "--no-progress"]
    return args + (["--frames", str(frames)] if frames is not None else [])


def evaluate_command(run: str, episodes: int, runs: str = RUNS, out: str = f"{DATA}/evals") -> list[str]:
    """``hwround evaluate`` arguments of the protocol evaluation of run ``run`` (its folder name)."""
    return [
        "evaluate",
        "--policy",
        f"{runs}/{run}/model.zip",
        "--scenario",
        "train",
        "--episodes",
        str(episodes),
        "--out",
        out,
        "--name",
        run,
    ]


@dataclass
class ComparisonRun:
    """One run's data: its training episodes (arrays, one entry per episode) and its protocol evaluation."""

    name: str
    algorithm: str
    seed: int
    frames: np.ndarray  # frame count at the end of each episode
    wall_s: np.ndarray  # the run's wall clock at the end of each episode
    reach: np.ndarray  # 1.0 if the episode reached its goal
    decisions: np.ndarray  # (episodes, 3): decisions per output state (Permitted, Not Permitted, Caution)
    meta: dict
    config: dict  # the run's exact config (config.yaml)
    command: str
    evaluation: dict | None  # the protocol's JSON (``hwround evaluate``), None until evaluated

    @property
    def episodes(self) -> int:
        return len(self.reach)

    def curve(self, window: int = WINDOW) -> np.ndarray:
        return moving_average(self.reach, window)

    def frames_per_second(self) -> float:
        """Training throughput between the first and the last episode's end (no set-up, no final evaluation)."""
        if self.episodes < 2 or self.wall_s[-1] <= self.wall_s[0]:
            return float("nan")
        return float((self.frames[-1] - self.frames[0]) / (self.wall_s[-1] - self.wall_s[0]))

    def training_permitted_share(self, last: float = 0.1) -> float:
        """Share of Permitted among the sampled decisions of the last ``last`` fraction of training episodes."""
        tail = self.decisions[-max(1, int(round(last * self.episodes))) :]
        return float(tail[:, 0].sum() / max(tail.sum(), 1))

    def level(self, name: str) -> dict:
        assert self.evaluation is not None
        return next(s for s in self.evaluation["summary"] if s["level"] == name)


def moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean of the last ``window`` values, from the ``window``-th value on (``len - window + 1``
    entries; entry ``i`` averages values ``i .. i + window - 1``)."""
    values = np.asarray(values, dtype=float)
    if window < 1:
        raise ValueError(f"window = {window} is not allowed; allowed: >= 1")
    if len(values) < window:
        return np.empty(0)
    sums = np.cumsum(np.concatenate([[0.0], values]))
    return (sums[window:] - sums[:-window]) / window


def first_reaching(curve: np.ndarray, axis: np.ndarray, target: float) -> float | None:
    """The ``axis`` value at the first point where ``curve`` is at or above ``target`` (None if never)."""
    hits = np.flatnonzero(np.asarray(curve) >= target)
    return float(axis[hits[0]]) if hits.size else None


def load_run(folder: Path, evals: Path) -> ComparisonRun:
    meta = json.loads((folder / "meta.json").read_text())
    with open_text(folder / "episodes.csv") as fh:  # kept compressed: episodes.csv.gz
        rows = list(csv.DictReader(fh))
    if not rows:
        raise ValueError(f"{folder}/episodes.csv holds no episode")
    evaluation = evals / f"{folder.name}.json"
    return ComparisonRun(
        name=folder.name,
        algorithm=meta["algorithm"],
        seed=int(meta["seed"]),
        frames=np.array([int(r["frames"]) for r in rows]),
        wall_s=np.array([float(r["wall_s"]) for r in rows]),
        reach=np.array([r["outcome"] == "reach" for r in rows], dtype=float),
        decisions=np.array([[int(r["permitted"]), int(r["not_permitted"]), int(r["caution"])] for r in rows]),
        meta=meta,
        config=yaml.safe_load((folder / "config.yaml").read_text()) if (folder / "config.yaml").exists() else {},
        command=_run_command(meta, folder),
        evaluation=json.loads(evaluation.read_text()) if evaluation.exists() else None,
    )


def _study_prefix(config: dict) -> str:
    """The study a run belongs to, from its config's name (``recipe_da3c_seed0``: ``recipe``)."""
    prefix = str(config.get("name", "compare")).split("_", 1)[0]
    return prefix if prefix in PREFIXES else "compare"


def _run_command(meta: dict, folder: Path) -> str:
    """The command that trains the run as its study's benchmark runs it from the project root (the run's
    ``train_command.txt`` keeps the exact one it ran, paths as given)."""
    config = yaml.safe_load((folder / "config.yaml").read_text()) if (folder / "config.yaml").exists() else {}
    prefix = _study_prefix(config)
    args = train_command(meta["algorithm"], int(meta["seed"]), study_paths(prefix)[0], prefix=prefix)
    return "hwround " + " ".join(args)


def load_runs(data: Path) -> list[ComparisonRun]:
    """The finished runs under ``data/runs`` (those with ``finished`` in their meta), by algorithm then seed."""
    folders = sorted((data / "runs").glob("*/meta.json")) if (data / "runs").is_dir() else []
    runs = []
    for meta in folders:
        if "finished" in json.loads(meta.read_text()):
            runs.append(load_run(meta.parent, data / "evals"))
    order = {a: k for k, a in enumerate(ALGORITHMS)}
    return sorted(runs, key=lambda r: (order.get(r.algorithm, len(order)), r.seed))


def constant_references(table1: Path | None = None, level: str = "high") -> dict[str, float]:
    """Reach of the blind constant policies (always Permitted / Caution) at ``level`` from Table 1's summary
    (``table1_train.json``, as ``hwround evaluate`` writes it: the file given, else the one kept by the rule
    comparison study)."""
    if table1 is None:
        from studies.rule_comparison import STUDY as RULE_COMPARISON

        kept = RULE_COMPARISON.members()
        data = kept.json(TABLE1) if TABLE1 in kept.files else {"summary": []}
    elif table1.exists():
        data = json.loads(table1.read_text())
    else:
        return {}
    rows = data["summary"]
    return {
        r["policy"]: float(r["reaches"])
        for r in rows
        if r["level"] == level and r["policy"] in ("permitted", "caution")
    }


# ------------------------------------------------------------------------------------------------ the report


def _fmt(value: float | None, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return "never"
    return f"{value:.{digits}f}" if isinstance(value, float) else str(value)


def _mean_sd(values: list[float]) -> str:
    v = np.array(values, dtype=float)
    return f"{v.mean():.3f} ± {v.std(ddof=1):.3f}" if len(v) > 1 else f"{v.mean():.3f}"


def learning_rows(runs: list[ComparisonRun], target: float, reference: float | None) -> list[list[str]]:
    rows = []
    for r in runs:
        curve = r.curve()
        episodes = np.arange(WINDOW, r.episodes + 1)
        wall = r.wall_s[WINDOW - 1 :]
        to_target = first_reaching(curve, episodes, target)
        to_ref = first_reaching(curve, episodes, reference) if reference is not None else None
        rows.append(
            [
                LABELS.get(r.algorithm, r.algorithm),
                r.seed,
                f"{int(r.meta['frames']):,}",
                f"{r.episodes:,}",
                f"{r.meta['wall_s'] / 60:.1f}",
                f"{r.frames_per_second():.0f}",
                _fmt(float(curve.max()) if curve.size else None),
                _fmt(float(curve[-1]) if curve.size else None),
                _fmt(None if to_target is None else int(to_target)),
                _fmt(None if to_target is None else float(wall[int(to_target) - WINDOW] / 60), 1),
                _fmt(None if to_ref is None else int(to_ref)),
                _fmt(r.training_permitted_share()),
            ]
        )
    return rows


def outcome_cell(summary: dict) -> str:
    """One protocol summary row (a level, or the mean) as ``reach / crash / time-over``."""
    return f"{summary['reaches']:.3f} / {summary['crashes']:.3f} / {summary['time_overs']:.3f}"


def shares_cell(summary: dict, digits: int = 3) -> str:
    """One protocol summary row's greedy output-state shares as ``P / NP / C``."""
    shares = (summary["share_permitted"], summary["share_not_permitted"], summary["share_caution"])
    return " / ".join(f"{share:.{digits}f}" for share in shares)


def evaluation_rows(runs: list[ComparisonRun]) -> list[list[str]]:
    rows = []
    for r in runs:
        if r.evaluation is None:
            continue
        cells = [LABELS.get(r.algorithm, r.algorithm), r.seed]
        cells += [outcome_cell(r.level(level)) for level in (*LEVELS, "mean")]
        cells += [shares_cell(r.level("mean")), f"`{r.command}` then `{_evaluation_command(r)}`"]
        rows.append(cells)
    return rows


def _evaluation_command(run: ComparisonRun) -> str:
    """The command of the run's protocol evaluation as its study's benchmark runs it (the evaluation's JSON keeps
    the exact one)."""
    runs, data = study_paths(_study_prefix(run.config))
    args = evaluate_command(run.name, run.evaluation["episodes_per_level"], runs, f"{data}/evals")
    return "hwround " + " ".join(args)


def ranking_rows(runs: list[ComparisonRun]) -> list[list[str]]:
    """Per algorithm over its evaluated seeds: mean ± sd of the protocol's mean reach, crash, time-over."""
    rows = []
    for algorithm in ALGORITHMS:
        done = [r for r in runs if r.algorithm == algorithm and r.evaluation is not None]
        if not done:
            continue
        means = [r.level("mean") for r in done]
        rows.append(
            [
                LABELS[algorithm],
                len(done),
                _mean_sd([m["reaches"] for m in means]),
                _mean_sd([m["crashes"] for m in means]),
                _mean_sd([m["time_overs"] for m in means]),
                _mean_sd([m["share_permitted"] for m in means]),
                _mean_sd([float(r.curve()[-1]) for r in done if r.curve().size]),
            ]
        )
    rows.sort(key=lambda row: -float(row[2].split(" ")[0]))
    return rows


def traffic_of(runs: list[ComparisonRun]) -> str:
    """The study's training traffic, from the first run's config: one level, or the levels it mixes."""
    cfg = runs[0].config
    mix = cfg.get("level_mix") or [cfg.get("task", {}).get("level", "high")]
    return f"{mix[0]} traffic" if len(mix) == 1 else f"traffic levels mixed ({', '.join(mix)})"


def setting(runs: list[ComparisonRun]) -> str:
    """What every run of the study shares, read from the first run's config (the configs differ only in what is
    an algorithm's own, as tests/studies/test_algorithm_comparison.py checks): scenario, traffic, aggressiveness,
    and the from-scratch recipe's learner options where the configs set them."""
    cfg = runs[0].config
    task = cfg.get("task", {})
    traffic = traffic_of(runs)
    low, high = task.get("aggressiveness", [0.0, 1.0])
    parts = [
        f"{task.get('scenario', 'train')}, {traffic}, aggressiveness U[{low:g}, {high:g}], from scratch, the "
        "paper's reward and network, 2 learner processes or 2 envs, the frame budget of its config"
    ]
    decisions = (cfg.get("pretraining") or {}).get("decisions", 0)
    if decisions:
        parts.append(f"feature pre-training on simulator targets before RL ({decisions:,} decisions)")
    hold = list((cfg.get("algorithm") or {}).get("hold", [1, 1]))
    if hold != [1, 1]:
        parts.append(f"held exploration (a sampled output state kept {hold[0]} to {hold[1]} decisions)")
    auxiliary = sorted({LABELS[r.algorithm] for r in runs if r.config.get("algorithm", {}).get("aux_coef", 0) > 0})
    if auxiliary:
        parts.append(f"the auxiliary loss during RL for {', '.join(auxiliary)}")
    return "; ".join(parts)


def hyperparameter_rows(runs: list[ComparisonRun]) -> tuple[list[str], list[list[str]]]:
    """Per algorithm, the ``algorithm`` block of its runs' config (the first seed's; seeds differ in nothing else)."""
    configs = {}
    for r in runs:
        configs.setdefault(r.algorithm, r.config.get("algorithm", {}))
    keys = [k for k in next(iter(configs.values()), {}) if k not in ("name", "anchor_coef", "linear_decay")]
    rows = [
        [LABELS[a], *("-" if k in PPO_ONLY and a != "ppo" else str(c.get(k)) for k in keys)] for a, c in configs.items()
    ]
    return ["algorithm", *keys], rows


#: Settings only PPO reads (the others' configs carry the schema's defaults, unused).
PPO_ONLY = ("batch_size", "n_epochs", "clip_range")


def greedy_policy(run: ComparisonRun) -> str:
    """What the run's deterministic policy does in the protocol: ``always <state>`` when one output state makes
    at least :data:`ALWAYS_SHARE` of its decisions, else ``mixed``."""
    mean = run.level("mean")
    for key, name in (("share_permitted", "Permitted"), ("share_not_permitted", "Not Permitted")):
        if mean[key] >= ALWAYS_SHARE:
            return f"always {name}"
    return "always Caution" if mean["share_caution"] >= ALWAYS_SHARE else "mixed"


def claims(runs: list[ComparisonRun], target: float) -> list[str]:
    """The paper's two claims, each checked against the data (sentences with the numbers), and what every
    algorithm's greedy policy converged to."""
    out = []
    converged = []
    for algorithm in ALGORITHMS:
        done = [r for r in runs if r.algorithm == algorithm and r.evaluation is not None]
        if done:
            kinds = [greedy_policy(r) for r in done]
            summary = ", ".join(f"{k} ({kinds.count(k)} of {len(kinds)})" for k in dict.fromkeys(kinds))
            converged.append(f"{LABELS[algorithm]}: {summary}")
    if converged:
        out.append("**What each greedy policy is at the end** (protocol decisions): " + "; ".join(converged) + ".")
    by = {a: [r for r in runs if r.algorithm == a] for a in ALGORITHMS}
    if by["da3c"] and by["a3c"]:
        parts, needed = [], {}
        for a in ("da3c", "a3c"):
            hits = [first_reaching(r.curve(), np.arange(WINDOW, r.episodes + 1), target) for r in by[a]]
            reached = [int(h) for h in hits if h is not None]
            finals = [float(r.curve()[-1]) for r in by[a] if r.curve().size]
            # A seed that never reaches the target needs more than it trained: counted as infinitely many.
            needed[a] = float(np.mean([np.inf if h is None else h for h in hits]))
            parts.append(
                f"{LABELS[a]}: {len(reached)} of {len(hits)} seeds reach a moving average of {target} "
                f"(episodes: {reached or 'none'}); final moving average {_mean_sd(finals)} after "
                f"{int(np.mean([r.episodes for r in by[a]])):,} episodes on average"
            )
        if np.isinf(needed["a3c"]) and np.isinf(needed["da3c"]):
            verdict = "none (a seed of each never reaches the target)"
        else:
            verdict = "seen" if needed["a3c"] > needed["da3c"] else "not seen"
        out.append(
            "**Paper: A3C needs more episodes than D-A3C to learn the task.** Here: " + "; ".join(parts) + f". "
            f"Verdict (mean episodes to the target, a seed that never reaches it counted as infinite): {verdict}."
        )
    if by["a2c"]:
        evaluated = [r for r in by["a2c"] if r.evaluation is not None]
        shares = [r.level("mean")["share_permitted"] for r in evaluated]
        stuck = sum(s >= ALWAYS_SHARE for s in shares)
        verdict = "seen" if shares and stuck == len(shares) else "not seen" if stuck == 0 else "seen in some seeds"
        out.append(
            f"**Paper: A2C converges on always Permitted.** Here: A2C's greedy policy chooses Permitted in "
            f"{', '.join(f'{s:.3f}' for s in shares)} of its decisions at the end ({stuck} of {len(shares)} seeds "
            f"at or above {ALWAYS_SHARE}: always Permitted); sampled in the last 10 % of training: "
            f"{', '.join(f'{r.training_permitted_share():.3f}' for r in by['a2c'])}. Verdict: {verdict} "
            f"({stuck} of {len(shares)} seeds)."
        )
    return out


def plot(runs: list[ComparisonRun], path: Path, references: dict[str, float], window: int = WINDOW) -> Path:
    """Moving average of the positive-episode ratio against episodes and against wall clock: per algorithm the
    mean over seeds (line) and the seeds' min-max (band), on the span every seed covers."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), sharey=True)
    for algorithm in ALGORITHMS:
        mine = [r for r in runs if r.algorithm == algorithm and r.episodes >= window]
        if not mine:
            continue
        colour, label = COLOURS[algorithm], f"{LABELS[algorithm]} ({len(mine)} seeds)"
        span = min(r.episodes for r in mine)
        grid = np.arange(window, span + 1)
        curves = np.array([r.curve(window)[: len(grid)] for r in mine])
        _band(axes[0], grid, curves, colour, label)
        t_end = min(r.wall_s[-1] for r in mine) / 60
        t_grid = np.linspace(max(r.wall_s[window - 1] for r in mine) / 60, t_end, 300)
        on_t = np.array([np.interp(t_grid, r.wall_s[window - 1 :] / 60, r.curve(window)) for r in mine])
        _band(axes[1], t_grid, on_t, colour, label)
    for ax in axes:
        for name, value in references.items():
            ax.axhline(value, color="grey", ls=":" if name == "caution" else "--", lw=1)
            ax.text(ax.get_xlim()[0], value + 0.005, f"always {name.capitalize()} (protocol, high)", fontsize=7)
        ax.grid(alpha=0.3)
    axes[0].set(xlabel="training episodes", ylabel=f"positive-episode ratio (moving average of {window})")
    axes[1].set(xlabel="wall clock (min, 2 cores)")
    axes[0].legend(loc="lower right", fontsize=8)
    scenario = runs[0].config.get("task", {}).get("scenario", "train")
    fig.suptitle(
        f"Algorithm comparison on {scenario}, {traffic_of(runs)}, from scratch: mean over seeds, band = min-max"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _band(ax, x: np.ndarray, curves: np.ndarray, colour: str, label: str) -> None:
    ax.plot(x, curves.mean(axis=0), color=colour, label=label)
    ax.fill_between(x, curves.min(axis=0), curves.max(axis=0), color=colour, alpha=0.2, lw=0)


#: Table 1's protocol results (the constant policies' reach beside the curves), kept by the rule comparison study.
TABLE1 = "table1_train.json"


def write_report(
    runs: list[ComparisonRun],
    out: Path,
    command: str,
    target: float = TARGET,
    table1: Path | None = None,
) -> list[Path]:
    """Write ``<out>.md`` and ``<out>.png`` (``out`` without suffix) from ``runs``; returns their paths."""
    references = constant_references(table1)
    reference = max(references.values()) if references else None
    png = plot(runs, out.with_suffix(".png"), references)
    lines = [
        "# Algorithm comparison: D-A3C, A3C, A2C and PPO",
        "",
        f"{made_by(command)} from the run data in `{ARCHIVE.name}` (training episodes, meta, config of every run; "
        f"protocol evaluations in `evals/`). Plot: `{png.name}`. Every run: {setting(runs)}.",
        "",
        "## Ranking (protocol evaluation at the end, mean over the 3 levels; mean ± sd over seeds)",
        "",
        table(
            ["algorithm", "seeds", "reach", "crash", "time-over", "greedy Permitted share", "final training MA"],
            ranking_rows(runs),
        ),
        "",
        f"## Learning (training episodes, moving average of {WINDOW})",
        "",
        "Frames/s: training throughput between the first and the last episode (the run's wall time includes "
        "set-up and the end evaluation). Permitted share: of the sampled decisions in the last 10 % of the "
        "training episodes. "
        + (
            f"'beats blind': first episode whose moving average reaches {reference:.3f}, the best constant "
            "policy's reach at high traffic (Table 1's protocol)."
            if reference is not None
            else ""
        ),
        "",
        table(
            [
                "algorithm",
                "seed",
                "frames",
                "episodes",
                "wall (min)",
                "frames/s",
                "best MA",
                "final MA",
                f"episodes to {target}",
                f"wall (min) to {target}",
                "episodes to beat blind",
                "Permitted share (training)",
            ],
            learning_rows(runs, target, reference),
        ),
        "",
        "## Protocol evaluation at the end (deterministic policy; reach / crash / time-over)",
        "",
        table(
            [
                "algorithm",
                "seed",
                "low",
                "medium",
                "high",
                "mean",
                "greedy P / NP / C",
                "commands",
            ],
            evaluation_rows(runs),
        ),
        "",
        "## Hyperparameters (each run's config.yaml)",
        "",
        "No search: the hyperparameters every algorithm has (learning rate, gamma, entropy and value weights, "
        "gradient clipping) are one shared set; what is an algorithm's own is its paper's or its library's "
        "default (A3C's t_max 5, SB3 A2C's n_steps 5 with RMSprop, PPO's Atari horizon of 128 with 4 epochs, "
        "minibatches of 64, clip 0.2). n_steps None is D-A3C's whole episode.",
        "",
        table(*hyperparameter_rows(runs)),
        "",
        "## The paper's claims against the data",
        "",
        *[f"- {c}" for c in claims(runs, target)],
        "",
    ]
    md = out.with_suffix(".md")
    md.write_text("\n".join(lines))
    return [md, png]
