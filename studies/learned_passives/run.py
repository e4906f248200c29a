"""Learned passives end to end: train the shared driving policy in a multi-agent fashion, ship it, measure its
traffic against the rule-based one, and (``--cross``) the cross table of the active agent.

    python -m studies.learned_passives.run            # train (resumable), ship, benchmarks, the video
    python -m studies.learned_passives.run --cross    # then D-A3C against learned passives and the 4-cell cross table

Every step is a command (printed before it runs); a step whose output exists is skipped, so a killed run goes on
where it stopped. The passives' training is ``configs/train/passives_train.yaml``; the active trained against
learned passives is ``studies/learned_passives/configs/da3c_train_learned_passives.yaml``.
"""

from __future__ import annotations

import argparse
import json
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

from hwround.cli import main as hwround
from hwround.outputs import made_by, write_gzip
from hwround.reporting import table
from studies import study_config
from studies.archive import unpacked
from studies.learned_passives import STUDY
from studies.rule_comparison import STUDY as TABLE1

ROOT = Path(__file__).resolve().parents[2]
#: The study's working copy: every result is written there (then ``python -m studies.learned_passives --pack``).
RESULTS = Path(STUDY.data)
CONFIG = "passives_train"
#: The shared policy ships inside the package (the learned drivers' default names it; see hwround.config.shipped).
PASSIVES = "hwround/models/passives_learned.zip"
ACTIVE_RULE = "models/train_da3c_anchored.zip"
ACTIVE_LEARNED = "models/train_da3c_learned_passives.zip"
PYTHON = sys.executable


def run(argv: list[str]) -> None:
    print("$ hwround " + shlex.join(argv), flush=True)
    if hwround(argv) != 0:
        raise SystemExit(f"failed: hwround {shlex.join(argv)}")


def script(args: list[str], out: Path, capture: bool = False) -> None:
    """A benchmark script, skipped when ``out`` exists; ``capture``: its stdout is ``out`` (else it writes ``out``)."""
    if out.exists():
        print(f"skip (done): {out}")
        return
    command = [PYTHON, *args]
    print("$ " + shlex.join(command), flush=True)
    result = subprocess.run(command, cwd=ROOT, capture_output=capture, text=True, check=True)
    if capture:
        print(result.stdout)
        out.write_text(f"{made_by(shlex.join(['python', *args]))}.\n\n" + result.stdout)


def finished(run_dir: Path) -> bool:
    meta = run_dir / "meta.json"
    return meta.exists() and "finished" in json.loads(meta.read_text())


def train_and_ship_run(config: str, model: str, note: str) -> Path:
    """``hwround train --config config`` (resumed if killed, skipped if finished), its last network shipped to
    ``model`` (skipped if there); returns the run folder."""
    run_dir = Path("runs") / config
    if not Path(model).exists():
        if not finished(run_dir):
            resume = ["--resume"] if (run_dir / "checkpoint.zip").exists() else []
            run(["train", "--config", study_config("learned_passives", config), "--out", "runs", *resume])
        run(["ship", "--run", str(run_dir), "--to", model, "--which", "model", "--note", note])
    return run_dir


#: A run's small files kept in the study's runs/ (its curve and the data the curve is drawn from).
KEPT = ("config.yaml", "meta.json", "evals.csv", "episodes.csv", "curve.png")


def keep_run_files(run_dir: Path) -> None:
    """Copy a run's small files to ``<results>/runs/<run>/`` (committed: the curve and its data)."""
    kept = RESULTS / "runs" / run_dir.name
    if run_dir.is_dir():
        kept.mkdir(parents=True, exist_ok=True)
        for name in KEPT:
            if (run_dir / name).exists() and name == "episodes.csv":  # the long log, kept compressed
                write_gzip(run_dir / name, kept / f"{name}.gz")
            elif (run_dir / name).exists():
                shutil.copyfile(run_dir / name, kept / name)


#: The shield's crossing protocol with entry gaps from 3 s (timid) to 1.5 s (aggressive): the options measured
#: beside the default shield (``drivers.learned.shield`` in a config: gap, aggressive_gap, yield_to_entrants), in
#: the ``--set`` syntax every command and benchmark shares.
PROTOCOL = [
    "--set",
    "task.drivers.learned.shield.gap=3",
    "task.drivers.learned.shield.aggressive_gap=1.5",
    "task.drivers.learned.shield.yield_to_entrants=true",
]
#: The learned passives without their shield.
NO_SHIELD = ["--set", "task.drivers.learned.shield.enabled=false"]


def benchmarks() -> None:
    results = RESULTS
    script(["-m", "benchmarks.soak", "--passives", PASSIVES], results / "soak_learned.txt", capture=True)
    bare = ["--passives", PASSIVES, *NO_SHIELD]
    script(["-m", "benchmarks.soak", *bare], results / "soak_learned_bare.txt", capture=True)
    script(["-m", "benchmarks.sim_speed", "--passives", PASSIVES], results / "sim_speed_learned.txt", capture=True)
    out = results / "passive_observation.md"
    script(["-m", "benchmarks.passive_observation", "--out", str(out)], out)
    out = results / "traffic_learned.md"
    script(["-m", "benchmarks.traffic", "--passives", PASSIVES, "--out", str(out)], out)
    script(["-m", "benchmarks.negotiation", "--passives", PASSIVES], RESULTS / "negotiation.md")
    out = results / "shield_decisions.md"
    script(["-m", "benchmarks.shield_decisions", "--passives", PASSIVES, "--out", str(out)], out)
    # The same model under the shield's crossing protocol, entry gaps graded by aggressiveness (an option).
    protocol = ["--passives", PASSIVES, *PROTOCOL]
    script(["-m", "benchmarks.soak", *protocol], results / "soak_learned_protocol.txt", capture=True)
    out = results / "traffic_learned_protocol.md"
    script(["-m", "benchmarks.traffic", *protocol, "--out", str(out)], out)
    script(
        ["-m", "benchmarks.negotiation", *protocol, "--name", "negotiation_protocol"],
        RESULTS / "negotiation_protocol.md",
    )
    out = results / "shield_decisions_protocol.md"
    script(["-m", "benchmarks.shield_decisions", *protocol, "--out", str(out)], out)
    script(["-m", "benchmarks.sim_speed", *protocol], results / "sim_speed_learned_protocol.txt", capture=True)
    video = RESULTS / "videos" / "train_high_gap3_seed1.mp4"
    if not video.exists():
        args = ["--passives", PASSIVES, "--level", "high", "--seed", "1", "--out", str(video.parent)]
        run(["render", "--policy", "gap:3", *args])
    video = RESULTS / "videos" / "protocol" / "train_high_gap3_seed1.mp4"
    if not video.exists():
        args = ["--passives", PASSIVES, *PROTOCOL, "--level", "high", "--seed", "1"]
        run(["render", "--policy", "gap:3", *args, "--out", str(video.parent)])


#: Cells of the cross table that an earlier command made with at least as many episodes (Table 1's row of the
#: shipped agent, 3,000 per level): (model, passives) -> (episodes per level, the name of its evaluation).
DONE = {(ACTIVE_RULE, "rule"): (3000, "table1_train_anchored")}


#: The cross table's traffics: (its name, the ``--passives`` spec).
TRAFFICS = (("rule-based", "rule"), ("learned", PASSIVES))


def result(name: str) -> Path:
    """``<name>.json`` of this study, or of Table 1's (where the shipped agent's row against rule passives is)."""
    return STUDY.result(f"{name}.json", TABLE1)


def evaluated_episodes(name: str) -> int:
    """Episodes per level of the evaluation ``<results>/<name>.json`` (0: none yet)."""
    path = result(name)
    return int(json.loads(path.read_text()).get("episodes_per_level", 0)) if path.exists() else 0


def cross_table(episodes: int) -> Path:
    """The active trained against rule-based passives and the one trained against learned passives, each
    evaluated against both kinds of traffic."""
    train_and_ship_run("da3c_train_learned_passives", ACTIVE_LEARNED, "D-A3C trained against learned passives")
    rows, commands = [], []
    cells: dict[str, list[tuple[str, dict]]] = {}
    agents = (("D-A3C (rule-based passives)", ACTIVE_RULE), ("D-A3C (learned passives)", ACTIVE_LEARNED))
    # The four cells, and a fifth: the shipped agent against learned passives under the crossing protocol.
    wanted = [(model, path, traffic, spec, []) for model, path in agents for traffic, spec in TRAFFICS]
    wanted.append((*agents[0], "learned, crossing protocol", PASSIVES, [*PROTOCOL]))
    for model, path, traffic, spec, shield in wanted:
        name = f"cross_{Path(path).stem}_{'rule' if spec == 'rule' else 'learned'}{'_protocol' if shield else ''}"
        done = DONE.get((path, spec))
        if done is not None and done[0] >= episodes and not shield:  # the same protocol, already kept
            name = done[1]
        if evaluated_episodes(name) < episodes:  # missing, or made with fewer episodes: (re)made
            args = ["--policy", path, "--scenario", "train", "--episodes", str(episodes), "--passives", spec, *shield]
            remake = ["--force"] if evaluated_episodes(name) else []  # replaces the smaller evaluation on purpose
            run(["evaluate", *args, "--out", str(RESULTS), "--name", name, *remake])
        data = json.loads(result(name).read_text())
        for summary in data["summary"]:
            cells.setdefault(summary["level"], []).append((f"{model} vs {traffic}", summary))
            rows.append(
                [
                    model,
                    traffic,
                    summary["level"],
                    summary["episodes"],
                    f"{summary['reaches']:.3f}",
                    f"{summary['crashes']:.3f}",
                    f"{summary['time_overs']:.3f}",
                ]
            )
        commands.append(f"- {model} against {traffic} passives: `{data['command']}`")
    text = (
        "# The cross table: the active trained against each kind of passives, evaluated against both\n\n"
        f"{made_by(f'python -m studies.learned_passives.run --cross --episodes {episodes}')}; train, 3 levels x "
        f"{episodes} episodes or more; "
        "learned passives with their shield, the default, and in the last cell with its crossing protocol:\n\n"
        + "\n".join(commands)
        + "\n\n"
        + table(["agent", "passives", "level", "episodes", "reach", "crash", "time-over"], rows)
        + "\n\n![the cross table](cross_table.png)\n"
    )
    out = RESULTS / "cross_table.md"
    out.write_text(text)
    plot_cross_table(cells, out.with_suffix(".png"))
    return out


def plot_cross_table(cells: dict[str, list[tuple[str, dict]]], out: Path) -> None:
    """Reach and crash rates of the cells by traffic level, as grouped bars."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    levels = list(cells)
    names = [name for name, _ in cells[levels[0]]]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8))
    width = 0.8 / len(names)
    for ax, key, title in zip(axes, ("reaches", "crashes"), ("reach rate", "crash rate")):
        for k, name in enumerate(names):
            values = [dict(cells[level])[name][key] for level in levels]
            ax.bar([i + k * width for i in range(len(levels))], values, width, label=name)
        ax.set_xticks([i + width * (len(names) - 1) / 2 for i in range(len(levels))], levels)
        ax.set_title(title)
        ax.grid(axis="y", alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, loc="lower center", ncol=3)  # below the bars, hiding none
    fig.suptitle("D-A3C trained against rule-based or learned passives, evaluated against both (train)")
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    fig.savefig(out, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cross", action="store_true", help="also the active against learned passives")
    parser.add_argument("--episodes", type=int, default=3000, help="protocol episodes per level of the cross table")
    args = parser.parse_args()
    unpacked(STUDY.archive, RESULTS)
    note = "learned passives: one shared driving policy, D-A3C, every passive of train a learner slot"
    keep_run_files(train_and_ship_run(CONFIG, PASSIVES, note))
    benchmarks()
    if args.cross:
        print(f"wrote {cross_table(args.episodes)}")


if __name__ == "__main__":
    main()
