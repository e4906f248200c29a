"""The paper's noise experiment end to end: train Noised D-A3C from a shipped D-A3C agent by a noise curriculum,
ship it, and write the paper's Table 3 and a robustness curve.

    python -m studies.noise_curriculum.run             # the curriculum (resumable: run it again to go on), the ship
    python -m studies.noise_curriculum.run --evaluate  # then Table 3 (3 levels x 3,000 episodes, 4 cells), the curve

Two recipes (``--recipe``):
  rl         (default) the from-scratch D-A3C agent trained on by reinforcement learning alone, the noise drawn
             per episode up to twice the camera level (configs/train/noised_da3c_scratch.yaml): table3.md
  imitation  the anchored D-A3C agent, each stage a DAgger of gap:3 under the noise and anchored D-A3C
             (studies/noise_curriculum/configs/noised_da3c_train.yaml): table3_imitation.md

Every step is an ``hwround`` command (printed before it runs); a step whose output exists is skipped, so a killed run
goes on where it stopped. The schedule: :mod:`hwround.training.curriculum`; the noise is the evaluation preset of
``configs/noise.yaml``.
"""

from __future__ import annotations

import argparse
import json
import shlex
from dataclasses import dataclass
from pathlib import Path

from hwround.cli import main as hwround
from hwround.outputs import made_by
from hwround.reporting import table
from hwround.task.noise import noise_preset, noise_presets
from studies import study_config
from studies.archive import unpacked
from studies.noise_curriculum import STUDY
from studies.rule_comparison import STUDY as TABLE1

#: The study's working copy: every result is written there (then ``python -m studies.noise_curriculum --pack``).
RESULTS = Path(STUDY.data)


def result(name: str) -> Path:
    """``<name>.json`` of this study, or of Table 1's (where D-A3C's clean cell is kept)."""
    return STUDY.result(f"{name}.json", TABLE1)


@dataclass(frozen=True)
class Recipe:
    """One way to make Noised D-A3C, and where its results go."""

    config: str  # the curriculum's training config
    da3c: str  # the D-A3C agent it starts from
    noised: str  # where the Noised D-A3C agent is shipped
    clean_da3c: str  # D-A3C in the clean env: Table 1's results of that agent (the same command and seeds)
    prefix: str  # of the results of the other three cells
    table: str  # the Table 3 file (<data>/<table>.md)
    sweep: str  # the robustness sweep's results name


RECIPES = {
    "rl": Recipe(
        "noised_da3c_scratch",
        "models/train_da3c_scratch.zip",
        "models/noised_da3c_scratch.zip",
        "table1_train_scratch",
        "table3_rl",
        "table3",
        "robustness_noise_rl",
    ),
    "imitation": Recipe(
        "noised_da3c_train",
        "models/train_da3c_anchored.zip",
        "models/noised_da3c_train.zip",
        "table1_train_anchored",
        "table3",
        "table3_imitation",
        "robustness_noise",
    ),
}
#: The paper's Table 3 (noised env): reach, crash, time-over.
PAPER = {"D-A3C": (0.899, 0.043, 0.058), "Noised D-A3C": (0.967, 0.021, 0.012)}


def run(argv: list[str]) -> None:
    print("$ hwround " + shlex.join(argv), flush=True)
    if hwround(argv) != 0:
        raise SystemExit(f"failed: hwround {shlex.join(argv)}")


def cells(recipe: Recipe, noise: str, episodes: int, batch: int = 1) -> dict[tuple[str, str], tuple[str, list[str]]]:
    """(model, env) -> (results name, the evaluate command's arguments) of the four cells of Table 3."""
    out = {}
    for model, path in (("D-A3C", recipe.da3c), ("Noised D-A3C", recipe.noised)):
        stem = "da3c" if model == "D-A3C" else "noised_da3c"
        for env, extra in (("noised", ["--noise", noise]), ("clean", [])):
            # D-A3C in the clean env is Table 1's row of the shipped agent (the same command and seeds).
            clean_da3c = (model, env) == ("D-A3C", "clean")
            name = recipe.clean_da3c if clean_da3c else f"{recipe.prefix}_{env}_{stem}"
            args = ["evaluate", "--policy", path, "--scenario", "train", "--episodes", str(episodes), *extra]
            args += ["--batch", str(batch)] if batch > 1 else []
            out[(model, env)] = (name, [*args, "--out", str(RESULTS), "--name", name])
    return out


def write_table3(recipe: Recipe, noise: str, episodes: int, results: Path = RESULTS) -> Path:
    """``<results>/<recipe.table>.md``: both models in the noised and the clean env (mean of the 3 levels, and per
    level), beside the paper's Table 3, with the command of every cell."""
    rows, per_level, commands = [], [], []
    for (model, env), (name, _) in cells(recipe, noise, episodes).items():
        data = json.loads(result(name).read_text())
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
        f"D-A3C: `{recipe.da3c}`; Noised D-A3C: `{recipe.noised}` (curriculum `{recipe.config}`).\n\n"
        f"{made_by(f'python -m studies.noise_curriculum.run --recipe {name_of(recipe)} --evaluate')}, from these "
        "commands:\n\n" + "\n".join(commands) + f"\n\n{table(head, rows)}\n\nPer level:\n\n{table(head, per_level)}\n"
    )
    path = results / f"{recipe.table}.md"
    path.write_text(text)
    return path


def name_of(recipe: Recipe) -> str:
    return next(k for k, v in RECIPES.items() if v == recipe)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--recipe", choices=sorted(RECIPES), default="rl", help="how Noised D-A3C is made")
    parser.add_argument("--out", default="runs", help="folder of the curriculum's run")
    parser.add_argument("--evaluate", action="store_true", help="also Table 3 and the robustness curve")
    parser.add_argument("--episodes", type=int, default=3000, help="Table 3's episodes per level")
    parser.add_argument("--sweep-episodes", type=int, default=300, help="the robustness curve's per level and scale")
    parser.add_argument("--batch", type=int, default=8, help="hwround evaluate --batch: chunks side by side")
    args = parser.parse_args()
    recipe = RECIPES[args.recipe]
    unpacked(STUDY.archive, RESULTS)
    noise = noise_presets().evaluation
    folder = Path(args.out) / recipe.config
    meta = folder / "meta.json"
    if not Path(recipe.noised).exists():  # a shipped model is not trained again (its run data is in the study's runs/)
        if not (meta.exists() and "finished" in json.loads(meta.read_text())):
            config = study_config("noise_curriculum", recipe.config)
            run(["train", "--config", config, "--out", args.out, *(["--resume"] if folder.exists() else [])])
        note = f"D-A3C ({recipe.da3c}) trained on by a noise curriculum ({recipe.config}) (Noised D-A3C)"
        run(["ship", "--run", str(folder), "--to", recipe.noised, "--which", "best", "--note", note])
    if not args.evaluate:
        return
    for name, argv in cells(recipe, noise, args.episodes, args.batch).values():
        if not result(name).exists():
            run(argv)
    print(f"wrote {write_table3(recipe, noise, args.episodes)}")
    if not (RESULTS / f"{recipe.sweep}.md").exists():
        run(
            ["robustness", "--policy", recipe.da3c, recipe.noised, "--preset", noise]
            + ["--episodes", str(args.sweep_episodes), "--levels", "medium", "--batch", str(args.batch)]
            + ["--out", str(RESULTS), "--name", recipe.sweep]
        )


if __name__ == "__main__":
    main()
