"""The report of learning from scratch: every recipe tried, its runs, curves and end policies.

A recipe is a training config (``hwround/configs/train/scratch_*.yaml``): D-A3C with no imitation, no
``init_from`` and no anchor, and the learner-side options it names (each a documented deviation from the paper:
held exploration, auxiliary targets, feature pre-training, critic warm-up, GAE). Its runs are those of
``python -m studies.training_from_scratch``, kept as small files under ``<data>/runs/<run>/`` (``evals.csv``: the
periodic evaluations; ``episodes.csv``: every training episode; ``meta.json``, ``config.yaml``,
``pretraining.json``, ``train_command.txt``), with the protocol evaluation of each run's end in
``<data>/evals/<run>.json``. Everything here reads those files only: the report is regenerated from committed
data.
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
from studies.algorithm_comparison.report import LEVELS, moving_average, outcome_cell, shares_cell

#: The study's folder (its report), its committed run data and the working copy that is unpacked from it (ignored
#: by git; relative to the project root, as the commands name it).
STUDY = Path(__file__).parent
ARCHIVE = STUDY / "data.tar.gz"
DATA = "out/studies/training_from_scratch"
#: The skill threshold of a from-scratch run: a deterministic evaluation at or above this reach (medium traffic).
SKILL = 0.95
#: A policy "reads traffic" when no output state makes more than this share of its greedy decisions (it agrees
#: with each constant policy on at most 90 % of them).
MAX_CONSTANT_SHARE = 0.9
#: Seeds of an ablation from which the report calls its effect measured rather than a sign.
MEASURED_SEEDS = 3
#: Episodes of the training curve's moving average.
WINDOW = 100


@dataclass
class ScratchRun:
    """One from-scratch run's data."""

    name: str
    recipe: str
    seed: int
    meta: dict
    config: dict
    command: str
    evals: list[dict[str, float]]  # the periodic evaluations (evals.csv)
    episodes: dict[str, np.ndarray]  # frames, wall_s, reach (one entry per training episode)
    pretraining: dict | None
    evaluation: dict | None  # the protocol's JSON of the run's end (``hwround evaluate``)

    def first_skilled(self) -> dict[str, float] | None:
        """The first periodic evaluation at or above :data:`SKILL`."""
        return next((e for e in self.evals if e["reach"] >= SKILL), None)

    def best(self) -> dict[str, float]:
        return max(self.evals, key=lambda e: e["reach"])

    def fall_after_best(self) -> float:
        """How far the periodic evaluations fell below the best one after it (0: never)."""
        k = max(range(len(self.evals)), key=lambda i: self.evals[i]["reach"])
        later = [e["reach"] for e in self.evals[k:]]
        return float(self.evals[k]["reach"] - min(later))

    def chance_of_the_fall(self) -> float | None:
        """How often a policy whose reach never changes would show this run's fall: :func:`chance_of_fall` with
        the mean reach of the evaluations from the first skilled one on, their number, and the episodes of each
        (the config's ``evaluation.episodes``); None before skill."""
        skilled = self.first_skilled()
        if skilled is None:
            return None
        later = [e["reach"] for e in self.evals[self.evals.index(skilled) :]]
        episodes = int(self.config.get("evaluation", {}).get("episodes", 50))
        return chance_of_fall(float(np.mean(later)), episodes, len(later), self.fall_after_best())

    def level(self, name: str) -> dict:
        assert self.evaluation is not None
        return next(s for s in self.evaluation["summary"] if s["level"] == name)

    def reads_traffic(self) -> bool | None:
        """The test of a policy that reads traffic, on the protocol evaluation: its Not Permitted share
        grows from low to high traffic, and no output state makes more than 90 % of its decisions."""
        if self.evaluation is None:
            return None
        shares = [self.level(level)["share_not_permitted"] for level in LEVELS]
        mean = self.level("mean")
        constant = max(mean["share_permitted"], mean["share_not_permitted"], mean["share_caution"])
        return bool(shares[0] < shares[1] < shares[2] and constant <= MAX_CONSTANT_SHARE)


def deviations(config: dict) -> list[str]:
    """The learner-side options a run's config uses (each a documented deviation from the paper)."""
    a, p = config.get("algorithm", {}), config.get("pretraining", {})
    out = []
    if p.get("decisions", 0) > 0:
        out.append(f"feature pre-training ({p['decisions']:,} decisions, {p['steps']:,} steps)")
    if a.get("aux_coef", 0) > 0:
        out.append(f"auxiliary targets (aux_coef {a['aux_coef']:g})")
    if list(a.get("hold", [1, 1])) != [1, 1]:
        out.append(f"held exploration {list(a['hold'])}")
    if a.get("policy_warmup", 0) > 0:
        out.append(f"critic warm-up ({a['policy_warmup']:,} frames)")
    if a.get("gae_lambda", 1.0) < 1.0:
        out.append(f"GAE lambda {a['gae_lambda']:g}")
    if a.get("linear_decay", False):
        out.append("learning rate decaying linearly to 0")
    return out or ["none (the paper's D-A3C)"]


def _read_csv(path: Path) -> list[dict[str, str]]:
    """The rows of a kept CSV (or of its compressed copy, ``<name>.gz``); none when neither exists."""
    if not (path.exists() or path.with_name(path.name + ".gz").exists()):
        return []
    with open_text(path) as fh:
        return list(csv.DictReader(fh))


def load_run(folder: Path, evals: Path) -> ScratchRun:
    meta = json.loads((folder / "meta.json").read_text())
    config = yaml.safe_load((folder / "config.yaml").read_text())
    rows = _read_csv(folder / "episodes.csv")
    command_file = folder / "train_command.txt"
    evaluation = evals / f"{folder.name}.json"
    pretraining = folder / "pretraining.json"
    return ScratchRun(
        name=folder.name,
        recipe=config["name"].removesuffix(f"_seed{meta['seed']}"),
        seed=int(meta["seed"]),
        meta=meta,
        config=config,
        command=command_file.read_text().strip() if command_file.exists() else meta["command"],
        evals=[{k: float(v) for k, v in r.items()} for r in _read_csv(folder / "evals.csv")],
        episodes={
            "frames": np.array([int(r["frames"]) for r in rows]),
            "wall_s": np.array([float(r["wall_s"]) for r in rows]),
            "reach": np.array([r["outcome"] == "reach" for r in rows], dtype=float),
        },
        pretraining=json.loads(pretraining.read_text()) if pretraining.exists() else None,
        evaluation=json.loads(evaluation.read_text()) if evaluation.exists() else None,
    )


def load_runs(data: Path) -> list[ScratchRun]:
    """The finished runs under ``data/runs``, by recipe then seed."""
    metas = sorted((data / "runs").glob("*/meta.json")) if (data / "runs").is_dir() else []
    runs = [load_run(m.parent, data / "evals") for m in metas if "finished" in json.loads(m.read_text())]
    return sorted(runs, key=lambda r: (r.recipe, r.seed))


@dataclass
class Probe:
    """A short run stopped early to test a hypothesis (``<data>/probes/<name>/``: its exact config and logs)."""

    name: str
    config: dict
    meta: dict
    evals: list[dict[str, float]]
    decisions: np.ndarray  # (episodes, 3) sampled decisions per output state

    def training_shares(self, last: float = 0.1) -> np.ndarray:
        tail = self.decisions[-max(1, int(round(last * len(self.decisions)))) :]
        return tail.sum(axis=0) / max(tail.sum(), 1)


def load_probes(data: Path) -> list[Probe]:
    probes = []
    for meta in sorted((data / "probes").glob("*/meta.json")) if (data / "probes").is_dir() else []:
        folder = meta.parent
        rows = _read_csv(folder / "episodes.csv")
        probes.append(
            Probe(
                name=folder.name,
                config=yaml.safe_load((folder / "config.yaml").read_text()),
                meta=json.loads(meta.read_text()),
                evals=[{k: float(v) for k, v in r.items()} for r in _read_csv(folder / "evals.csv")],
                decisions=np.array([[int(r["permitted"]), int(r["not_permitted"]), int(r["caution"])] for r in rows]),
            )
        )
    return probes


def probe_rows(probes: list[Probe], data_name: str) -> list[list[str]]:
    rows = []
    for p in probes:
        last = p.evals[-1] if p.evals else None
        greedy = (
            "-"
            if last is None
            else f"{last['probe_greedy_permitted']:.2f} / {last['probe_greedy_not_permitted']:.2f} / "
            f"{last['probe_greedy_caution']:.2f}"
        )
        shares = p.training_shares()
        rows.append(
            [
                p.name,
                "; ".join(deviations(p.config)) + f"; learning rate {p.config['algorithm']['learning_rate']:g}",
                f"{int(p.meta['frames']):,}",
                "-" if last is None else f"{last['reach']:.3f} / {last['crash']:.3f} / {last['time_over']:.3f}",
                greedy,
                f"{shares[0]:.2f} / {shares[1]:.2f} / {shares[2]:.2f}",
                f"`hwround train --config {DATA}/probes/{p.name}/config.yaml --out runs/probes`",
            ]
        )
    return rows


def _f(value: float | None, digits: int = 3) -> str:
    return "never" if value is None else f"{value:.{digits}f}"


def chance_of_fall(reach: float, episodes: int, evaluations: int, fall: float, draws: int = 20_000) -> float:
    """The probability that ``evaluations`` evaluations of ``episodes`` episodes each, of a policy whose reach
    is ``reach`` throughout, show a fall of at least ``fall`` below their best after it (as
    :meth:`ScratchRun.fall_after_best` measures it): each evaluation's reach is Binomial(episodes, reach) /
    episodes; the probability is estimated from ``draws`` runs of a fixed generator (so the report is
    reproducible). A large value says the fall is what evaluation noise alone gives."""
    rng = np.random.default_rng(0)
    reaches = rng.binomial(episodes, reach, size=(draws, evaluations)) / episodes
    best = reaches.argmax(axis=1)  # the first best, as fall_after_best takes it
    # The minimum over each evaluation and all after it: a reversed running minimum.
    later_min = np.minimum.accumulate(reaches[:, ::-1], axis=1)[:, ::-1]
    rows = np.arange(draws)
    falls = reaches[rows, best] - later_min[rows, best]
    return float(np.mean(falls >= fall - 1e-9))


def run_rows(runs: list[ScratchRun]) -> list[list[str]]:
    rows = []
    for r in runs:
        skilled = r.first_skilled()
        best, last = r.best(), r.evals[-1]
        pre = r.pretraining or {}
        rows.append(
            [
                r.recipe,
                r.seed,
                f"{int(r.meta['frames']):,}",
                f"{r.meta['wall_s'] / 60:.1f}",
                f"{pre.get('wall_s', 0.0) / 60:.1f}",
                _f(None if skilled is None else skilled["wall_s"] / 60, 1),
                f"{best['reach']:.3f} at {int(best['frames']):,}",
                f"{last['reach']:.3f} / {last['crash']:.3f} / {last['time_over']:.3f}",
                f"{r.fall_after_best():.3f}",
                "-" if r.chance_of_the_fall() is None else f"{r.chance_of_the_fall():.2f}",
            ]
        )
    return rows


def recipe_rows(recipes: dict[str, list[ScratchRun]]) -> list[list[str]]:
    """Per recipe, over its evaluated seeds: the mean of their protocol outcomes (mean of the 3 levels, and
    medium alone), the largest fall of their periodic evaluations, and how many read traffic."""
    rows = []
    for name, runs in recipes.items():
        evaluated = [r for r in runs if r.evaluation is not None]
        if not evaluated:
            continue
        keys = ("reaches", "crashes", "time_overs")
        mean = {k: float(np.mean([r.level("mean")[k] for r in evaluated])) for k in keys}
        medium = float(np.mean([r.level("medium")["reaches"] for r in evaluated]))
        falls = [r.fall_after_best() for r in evaluated]
        reading = sum(bool(r.reads_traffic()) for r in evaluated)
        budgets = sorted({int(r.config["frames"]) for r in evaluated})  # the budgets, not the frames overrun
        rows.append(
            [
                name,
                len(evaluated),
                " / ".join(f"{b:,}" for b in budgets),
                outcome_cell(mean),
                f"{medium:.3f}",
                f"{min(r.level('medium')['reaches'] for r in evaluated):.3f}",
                f"{max(falls):.3f}",
                f"{reading} of {len(evaluated)}",
            ]
        )
    return rows


def shared_frames(runs: list[ScratchRun]) -> list[int]:
    """The frame counts at which every run was evaluated (periodic evaluations), so that recipes of different
    budgets compare at equal frames."""
    common = set.intersection(*({int(e["frames"]) for e in r.evals} for r in runs)) if runs else set()
    return sorted(common)


def equal_frames_rows(recipes: dict[str, list[ScratchRun]], frames: list[int]) -> list[list[str]]:
    """Per recipe, at each of ``frames``: the mean reach of its seeds' periodic evaluations (with their range
    when it has several); the frames of each seed's first skilled evaluation within ``frames``; and the seeds'
    mean greedy shares on the probe observations at the last of ``frames``."""
    rows = []
    for name, runs in recipes.items():
        at = [{int(e["frames"]): e for e in r.evals} for r in runs]
        cells: list[object] = [name, len(runs)]
        for f in frames:
            reach = [a[f]["reach"] for a in at]
            spread = f" ({min(reach):.2f}-{max(reach):.2f})" if len(reach) > 1 else ""
            cells.append(f"{np.mean(reach):.3f}{spread}")
        first = [next((f for f in frames if a[f]["reach"] >= SKILL), None) for a in at]
        cells.append(", ".join("never" if f is None else f"{f:,}" for f in first))
        last = [a[frames[-1]] for a in at]
        keys = ("probe_greedy_permitted", "probe_greedy_not_permitted", "probe_greedy_caution")
        shares = [float(np.mean([e.get(k, np.nan) for e in last])) for k in keys]
        cells.append("-" if np.isnan(shares).any() else " / ".join(f"{v:.2f}" for v in shares))
        rows.append(cells)
    return rows


def _mean_reach(run: ScratchRun, frames: list[int]) -> float:
    at = {int(e["frames"]): e["reach"] for e in run.evals}
    return float(np.mean([at[f] for f in frames]))


def _wall_min(run: ScratchRun, frames: int) -> float:
    return next(e["wall_s"] for e in run.evals if int(e["frames"]) == frames) / 60


def _span(values: list[float], digits: int) -> str:
    """The values' range, or one value where they agree to ``digits`` decimals (or there is one)."""
    low, high = f"{min(values):.{digits}f}", f"{max(values):.{digits}f}"
    return low if low == high else f"{low}-{high}"


def ablation_findings(recipes: dict[str, list[ScratchRun]], frames: list[int]) -> list[str]:
    """One line per ablation (a recipe ``<recipe>_no_<option>`` beside ``<recipe>``): the options it lacks, the
    mean reach of each seed's periodic evaluations at ``frames`` against the recipe's seeds' (an effect is named
    only where the two ranges do not overlap), how many of its seeds reached skill there, the wall clock of both
    at the last of ``frames`` (pre-training included), whether its end policy reads traffic or is one constant,
    and what that says. Every evaluation at ``frames`` counts (not the last alone: one of 50 episodes is noisy)."""
    lines = []
    for name, runs in recipes.items():
        base = next((b for b in recipes if name.startswith(f"{b}_no_")), None)
        if base is None:
            continue
        removed = [d for d in deviations(recipes[base][0].config) if d not in deviations(runs[0].config)]
        ours = [_mean_reach(r, frames) for r in runs]
        theirs = [_mean_reach(r, frames) for r in recipes[base]]
        sure = len(runs) >= MEASURED_SEEDS  # fewer seeds of the ablation give a sign, not a measurement
        if max(ours) < min(theirs):
            verdict = "worse than every seed with it: " + ("the option helps" if sure else "a sign the option helps")
        elif min(ours) > max(theirs):
            verdict = "better than every seed with it: " + ("it hurts" if sure else "a sign it hurts") + " here"
        else:
            verdict = "overlapping the seeds with it: no effect these seeds can tell"
        wall = [_wall_min(r, frames[-1]) for r in runs], [_wall_min(r, frames[-1]) for r in recipes[base]]
        skilled = sum(any(e["reach"] >= SKILL for e in r.evals if int(e["frames"]) in frames) for r in runs)
        policy = ""
        evaluated = [r for r in runs if r.evaluation is not None]
        if evaluated:
            mean = [r.level("mean") for r in evaluated]
            largest = max(
                (float(np.mean([m[f"share_{k}"] for m in mean])), k.replace("_", " ").title())
                for k in ("permitted", "not_permitted", "caution")
            )
            reading = sum(bool(r.reads_traffic()) for r in evaluated)
            policy = (
                f"; its end policy reads traffic in {reading} of {len(evaluated)} seeds, its largest output state "
                f"{largest[1]} ({largest[0]:.2f} of the protocol's decisions)"
            )
        lines.append(
            f"- **without {'; '.join(removed) or '(no option)'}** (`{name}`, {len(runs)} seed"
            f"{'s' if len(runs) > 1 else ''}): mean reach {_span(ours, 3)} over the evaluations at "
            f"{frames[0]:,}-{frames[-1]:,} frames, against {min(theirs):.3f}-{max(theirs):.3f} for `{base}`'s "
            f"{len(theirs)} seeds, {verdict}; skilled (>= {SKILL}) there in {skilled} of {len(runs)}; "
            f"{frames[-1]:,} frames after {_span(wall[0], 1)} min against {_span(wall[1], 1)}{policy}."
        )
    return lines


def policy_rows(runs: list[ScratchRun]) -> list[list[str]]:
    """Per evaluated run: reach / crash / time-over and the greedy output-state shares at each level."""
    rows = []
    for r in runs:
        if r.evaluation is None:
            continue
        cells: list[object] = [r.recipe, r.seed]
        cells += [outcome_cell(r.level(level)) for level in (*LEVELS, "mean")]
        cells += [shares_cell(r.level(level), digits=2) for level in LEVELS]
        cells.append("yes" if r.reads_traffic() else "no")
        rows.append(cells)
    return rows


def plot(runs: list[ScratchRun], path: Path, window: int = WINDOW) -> Path:
    """Left: the periodic evaluations' reach against frames, one line per run (colour per recipe). Right: the
    training episodes' reach ratio (moving average of ``window``) against the run's wall clock."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    recipes = sorted({r.recipe for r in runs})
    colours = {name: plt.get_cmap("tab10")(k % 10) for k, name in enumerate(recipes)}
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), sharey=True)
    seen: set[str] = set()
    for r in runs:
        label = None if r.recipe in seen else r.recipe
        seen.add(r.recipe)
        frames = [e["frames"] for e in r.evals]
        axes[0].plot(frames, [e["reach"] for e in r.evals], "-o", ms=3, color=colours[r.recipe], label=label)
        curve = moving_average(r.episodes["reach"], window)
        if curve.size:
            axes[1].plot(r.episodes["wall_s"][window - 1 :] / 60, curve, color=colours[r.recipe], lw=1)
    for ax in axes:
        ax.axhline(SKILL, color="grey", ls="--", lw=1)
        ax.grid(alpha=0.3)
    axes[0].set(xlabel="frames", ylabel="reach", title="periodic evaluation (deterministic, medium traffic)")
    axes[1].set(xlabel="wall clock (min, 2 cores)", title=f"training episodes (moving average of {window})")
    axes[0].legend(fontsize=8, loc="lower right")
    fig.suptitle("D-A3C from scratch on train: one line per run")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def indecision_rows(measurements: list[dict]) -> list[list[str]]:
    """One row per mode of each ``benchmarks/reward_terms.py`` record (its JSON)."""
    return [
        [
            f"`{m['policy']}`",
            row["mode"],
            f"{row['r_indecision']:.3f}",
            f"{row['r_terminal']:.3f}",
            f"{row['reach']:.2f} / {row['crash']:.2f} / {row['time_over']:.2f}",
            f"{m['episodes']} at {m['level']}",
            f"`{m['command']}`",
        ]
        for m in measurements
        for row in m["rows"]
    ]


def _equal_frames_section(recipes: dict[str, list[ScratchRun]]) -> list[str]:
    """The recipes' periodic evaluations at the frames every run shares (none when there is one recipe: the
    Runs table says it all)."""
    frames = shared_frames([r for rs in recipes.values() for r in rs])
    frames = [f for f in frames if f > 0]
    if len(recipes) < 2 or not frames:
        return []
    lines = [
        "## Recipes at equal frames (periodic evaluations at medium; the ablations' budget)",
        "",
        "Reach of the deterministic policy at the frames every run was evaluated at (mean of the recipe's seeds, "
        "their range in brackets); 'first >= skill': each seed's first of these evaluations at reach >= "
        f"{SKILL}; the greedy output-state shares (P / NP / C) on the run's probe observations at "
        f"{frames[-1]:,} frames (seeds' mean). An ablation (scratch_da3c_no_*) is the recipe less one option.",
        "",
        table(
            ["recipe", "seeds", *(f"reach at {f:,}" for f in frames), "first >= skill", "greedy on probes"],
            equal_frames_rows(recipes, frames),
        ),
        "",
    ]
    findings = ablation_findings(recipes, frames)
    if findings:
        lines += [
            "What each option does (its ablation against the recipe at these frames; wall clocks of runs made on "
            "different days differ by up to +-50 % on these machines, so frames are the measure):",
            "",
            *findings,
            "",
        ]
    return lines


def write_report(
    runs: list[ScratchRun],
    out: Path,
    command: str,
    probes: list[Probe] | None = None,
    indecision: list[dict] | None = None,
) -> list[Path]:
    """Write ``<out>.md`` and ``<out>.png`` from ``runs`` (the early-stopped ``probes``, and the
    ``benchmarks/reward_terms.py`` records of ``indecision``); returns their paths."""
    png = plot(runs, out.with_suffix(".png"))
    recipes: dict[str, list[ScratchRun]] = {}
    for r in runs:
        recipes.setdefault(r.recipe, []).append(r)
    lines = [
        "# D-A3C from scratch",
        "",
        f"{made_by(command)} from the run data in `{ARCHIVE.name}` (every run's config, meta, periodic evaluations "
        f"and training episodes; the protocol evaluation of each run's end in `evals/`). Plot: "
        f"`{png.name}`. From scratch: no imitation, no `init_from`, no anchor; the paper's reward, observation "
        "and network. Periodic evaluations: deterministic policy, medium traffic, the evaluation seed of the "
        "config (not the tables' seed).",
        "",
        "## Recipes (each option is a documented deviation on the learner's side)",
        "",
        table(
            ["recipe", "deviations", "seeds", "command"],
            [
                [name, "; ".join(deviations(rs[0].config)), len(rs), f"`{rs[0].command}`"]
                for name, rs in recipes.items()
            ],
        ),
        "",
        "## Recipes compared (protocol on train at each run's end, mean over its seeds)",
        "",
        "Each cell of 'mean' is the seeds' mean of the 3 levels' mean; 'largest fall': of any seed's periodic "
        "evaluations below its best (see Runs); 'read traffic': seeds whose end policy does (see The end policies).",
        "",
        table(
            [
                "recipe",
                "seeds",
                "frames",
                "mean (reach / crash / time-over)",
                "medium reach",
                "worst seed at medium",
                "largest fall",
                "read traffic",
            ],
            recipe_rows(recipes),
        ),
        "",
        *_equal_frames_section(recipes),
        "## Runs",
        "",
        f"Wall clock on 2 cores, pre-training included. 'to skill': the first periodic evaluation at reach >= "
        f"{SKILL}. 'fall': how far a later evaluation fell below the run's best. 'fall by chance': how often a "
        "policy whose reach never changed (the mean of the run's evaluations from skill on) shows as large a fall "
        "over as many evaluations of as many episodes (binomial, 20,000 draws): evaluation noise alone.",
        "",
        table(
            [
                "recipe",
                "seed",
                "frames",
                "wall (min)",
                "of it pre-training (min)",
                "wall (min) to skill",
                "best evaluation",
                "last evaluation (reach / crash / time-over)",
                "fall",
                "fall by chance",
            ],
            run_rows(runs),
        ),
        "",
        "## The end policies (protocol on train, deterministic; reach / crash / time-over; greedy P / NP / C)",
        "",
        f"'reads traffic': its Not Permitted share grows from low to high traffic and no output state makes more "
        f"than {MAX_CONSTANT_SHARE:.0%} of its decisions (it disagrees with every constant policy on >= 10 %).",
        "",
        table(
            [
                "recipe",
                "seed",
                "low",
                "medium",
                "high",
                "mean",
                "shares low",
                "shares medium",
                "shares high",
                "reads traffic",
            ],
            policy_rows(runs),
        ),
        "",
    ]
    if probes:
        lines += [
            "## Probes stopped early (hypotheses tested; not results)",
            "",
            "Short runs killed once their trend was clear, kept with their exact config: the last periodic "
            "evaluation (medium), the greedy output-state shares on the run's probe observations at that "
            "evaluation, and the sampled shares of the last 10 % of training episodes.",
            "",
            table(
                [
                    "probe",
                    "options",
                    "frames",
                    "last evaluation (reach / crash / time-over)",
                    "greedy P / NP / C (probes)",
                    "sampled P / NP / C (training)",
                    "command",
                ],
                probe_rows(probes, out.name),
            ),
            "",
        ]
    if indecision:
        lines += [
            "## Held exploration: the indecision penalty a sampling policy pays per episode",
            "",
            "r_indecision charges every change from Permitted to another output state, and a learner samples its "
            "output states. Per mode, the mean sum of r_indecision and r_terminal per episode and the outcome "
            "shares (reach / crash / time-over), the same episodes for every mode; 'held [1, 8]': each sample "
            "kept for 1 to 8 decisions, as `algorithm.hold` does while training. `random` is the untrained "
            "agent's near-uniform policy (its greedy mode samples too).",
            "",
            table(
                ["policy", "mode", "r_indecision", "r_terminal", "outcomes", "episodes", "command"],
                indecision_rows(indecision),
            ),
            "",
        ]
    md = out.with_suffix(".md")
    md.write_text("\n".join(lines))
    return [md, png]
