"""The paper's noise experiment end to end: train Noised D-A3C from the shipped D-A3C agent by a noise
curriculum, ship it, and write the paper's Table 3 and a robustness curve.

    python examples/noise_curriculum.py             # the curriculum (resumable: run it again to go on), the ship
    python examples/noise_curriculum.py --evaluate  # then Table 3 (3 levels x 3,000 episodes, 4 cells), the curve

Every step is an ``hwround`` command (printed before it runs); a step whose output exists is skipped, so a killed run
goes on where it stopped. The curriculum is ``configs/train/noised_da3c_train.yaml`` (its schedule:
:mod:`hwround.training.curriculum`); the noise is the evaluation preset of ``configs/noise.yaml``.
"""

from __future__ import annotations

import argparse
import json
import shlex
from pathlib import Path

from hwround.cli import main as hwround
from hwround.reporting import table
from hwround.task.noise import noise_preset, noise_presets

CONFIG = "noised_da3c_train"
DA3C = "models/train_da3c_anchored.zip"
NOISED = "models/noised_da3c_train.zip"
#: The paper's Table 3 (noised env): reach, crash, time-over.
PAPER = {"D-A3C": (0.899, 0.043, 0.058), "Noised D-A3C": (0.967, 0.021, 0.012)}


def run(argv: list[str]) -> None:
    print("$ hwround " + shlex.join(argv), flush=True)
    if hwround(argv) != 0:
        raise SystemExit(f"failed: hwround {shlex.join(argv)}")


def cells(noise: str, episodes: int) -> dict[tuple[str, str], tuple[str, list[str]]]:
    """(model, env) -> (results name, the evaluate command's arguments) of the four cells of Table 3."""
    out = {}
    for model, path in (("D-A3C", DA3C), ("Noised D-A3C", NOISED)):
        stem = "da3c" if model == "D-A3C" else "noised_da3c"
        for env, extra in (("noised", ["--noise", noise]), ("clean", [])):
            # D-A3C in the clean env is Table 1's row of the shipped agent (the same command and seeds).
            name = "table1_train_anchored" if (model, env) == ("D-A3C", "clean") else f"table3_{env}_{stem}"
            args = ["evaluate", "--policy", path, "--scenario", "train", "--episodes", str(episodes), *extra]
            out[(model, env)] = (name, [*args, "--out", "results", "--name", name])
    return out


def write_table3(noise: str, episodes: int, results: Path = Path("results")) -> Path:
    """``results/table3.md``: both models in the noised and the clean env (mean of the 3 levels, and per level),
    beside the paper's Table 3, with the command of every cell."""
    rows, per_level, commands = [], [], []
    for (model, env), (name, _) in cells(noise, episodes).items():
        data = json.loads((results / f"{name}.json").read_text())
        commands.append(f"- {model}, {env} env: `{data['command']}`")
        for s in data["summary"]:
            line = [model, env, s["level"], s["episodes"], f"{s['reaches']:.3f}", f"{s['crashes']:.3f}"]
            line.append(f"{s['time_overs']:.3f}")
            (rows if s["level"] == "mean" else per_level).append(line)
        if env == "noised":
            paper = PAPER[model]
            rows.append([f"{model} (paper)", "noised", "mean", "", *(f"{v:.3f}" for v in paper)])
    head = ["model", "env", "level", "episodes", "reach", "crash", "time-over"]
    level = noise_preset(noise.partition("@")[0])
    text = (
        "# Table 3: D-A3C and Noised D-A3C in the noised and the clean env\n\n"
        f"Noise: `{noise}` of `configs/noise.yaml` ({level.description}): position sigma {level.position_sigma} m, "
        f"size sigma {level.size_sigma} m, heading sigma {level.heading_sigma} rad, Bezier anchor sigma "
        f"{level.path_sigma} m. Protocol: `train`, {episodes} episodes per level, seed 0.\n\n"
        f"Made by `python examples/noise_curriculum.py --evaluate`, from these commands:\n\n"
        + "\n".join(commands)
        + f"\n\n{table(head, rows)}\n\nPer level:\n\n{table(head, per_level)}\n"
    )
    path = results / "table3.md"
    path.write_text(text)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="runs", help="folder of the curriculum's run")
    parser.add_argument("--evaluate", action="store_true", help="also Table 3 and the robustness curve")
    parser.add_argument("--episodes", type=int, default=3000, help="Table 3's episodes per level")
    parser.add_argument("--sweep-episodes", type=int, default=300, help="the robustness curve's per level and scale")
    args = parser.parse_args()
    noise = noise_presets().evaluation
    folder = Path(args.out) / CONFIG
    meta = folder / "meta.json"
    if not (meta.exists() and "finished" in json.loads(meta.read_text())):
        run(["train", "--config", CONFIG, "--out", args.out, *(["--resume"] if folder.exists() else [])])
    if not Path(NOISED).exists():
        note = f"D-A3C trained on by a noise curriculum to the {noise} noise (Noised D-A3C)"
        run(["ship", "--run", str(folder), "--to", NOISED, "--which", "best", "--note", note])
    if not args.evaluate:
        return
    for name, argv in cells(noise, args.episodes).values():
        if not Path(f"results/{name}.json").exists():
            run(argv)
    print(f"wrote {write_table3(noise, args.episodes)}")
    if not Path("results/robustness_noise.md").exists():
        run(
            ["robustness", "--policy", DA3C, NOISED, "--preset", noise, "--episodes", str(args.sweep_episodes)]
            + ["--levels", "medium", "--out", "results", "--name", "robustness_noise"]
        )


if __name__ == "__main__":
    main()
