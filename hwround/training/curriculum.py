"""A noise curriculum (paper, section Perception-noise Injection: "Starting from the D-A3C model, we used
Curriculum Learning to train the system in the noisy environment obtaining a new model which we call Noised
D-A3C").

The schedule (``TrainConfig.curriculum``): stages at the noise of one preset (``configs/noise.yaml``) times each
scale of ``scales`` in turn. A stage is one ordinary run of :func:`hwround.training.run.train` in its own folder
``<out>/<name>/stage<k>_x<scale>``, its episodes at that scale or, with ``episode_floor``, each at a scale
drawn from [episode_floor, scale] (noise drawn per episode; the stage is evaluated at its top, ``scale``). It
starts from the previous stage's last network (the first stage from ``init_from``, the shipped D-A3C model),
imitates the config's teacher under the stage's noise if the config has one (the teacher reads the true state,
the network the noised observation: DAgger under noise), then trains ``stage_frames`` frames of RL, and is
evaluated. The curriculum moves to the next scale when that evaluation's reach is at least ``advance_reach``;
otherwise the stage is repeated, at most ``max_repeats`` times.

The curriculum folder reads like a run folder, so ``hwround ship`` takes it: ``config.yaml``, ``meta.json`` (frames
and wall time summed over the stages), ``evals.csv`` (every stage's evaluations on one frame axis, with its
scale), ``curriculum.csv`` (one row per stage), ``model.zip`` and ``best.zip`` (the last stage's) and
``curve.png``. A killed curriculum resumes where it stopped: finished stages are kept, a stage with a checkpoint
goes on from it, a stage killed before its first checkpoint starts again.
"""

from __future__ import annotations

import csv
import shutil
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import yaml

from hwround.config.schema import CurriculumConfig, TaskConfig, TrainConfig
from hwround.config.validation import from_mapping, to_mapping
from hwround.outputs import atomic_copy, read_json
from hwround.task.noise import noise_task
from hwround.training.run import Run, prepare_run_folder, train

#: The columns of ``curriculum.csv``.
STAGE_FIELDS = ("stage", "repeat", "scale", "folder", "frames", "wall_s", "reach", "crash", "time_over", "advanced")


def noised_task(task: TaskConfig, preset: str, scale: float, floor: float | None = None) -> TaskConfig:
    """``task`` with the noise of ``preset`` times ``scale`` (scale 0: both noises off); with a ``floor``, the
    preset's sigmas times a factor each episode draws from [floor, scale] instead (``task.noise_scale``)."""
    data = to_mapping(task)
    fixed = floor is None or scale == 0.0
    for key, value in noise_task(preset, scale if fixed else 1.0).items():
        data[key] = {**data[key], **value}
    data["noise_scale"] = [1.0, 1.0] if fixed else [floor, scale]
    what = f"x {scale:g}" if fixed else f"x U[{floor:g}, {scale:g}] per episode"
    return from_mapping(TaskConfig, data, source=f"noise {preset} {what}")


def stage_config(cfg: TrainConfig, index: int, scale: float, init_from: str | None) -> TrainConfig:
    """The run of the ``index``-th stage (counting repeats): ``cfg`` at ``scale`` of its noise preset, for
    ``stage_frames`` frames, from ``init_from``, with its own seed (so each stage meets other traffic)."""
    cur = cfg.curriculum
    assert cur.noise is not None, "a curriculum's stages need its noise preset (checked with the config)"
    return replace(
        cfg,
        name=f"stage{index}_x{scale:g}",
        task=noised_task(cfg.task, cur.noise, scale, cur.episode_floor),
        frames=cur.stage_frames,
        init_from=init_from,
        seed=cfg.seed + index,
        imitation=replace(cfg.imitation, seed=cfg.imitation.seed + index),
        curriculum=CurriculumConfig(),
    )


def _read_rows(path: Path) -> list[dict[str, str]]:
    if not path.exists():
        return []
    with path.open() as fh:
        return list(csv.DictReader(fh))


def _last_eval(folder: Path) -> dict[str, float]:
    rows = _read_rows(folder / "evals.csv")
    return {k: float(v) for k, v in rows[-1].items()}


def _finished(folder: Path) -> bool:
    meta = folder / "meta.json"
    return meta.exists() and "finished" in read_json(meta, "a run's meta.json")


def run_stage(stage: TrainConfig, out: Path, progress: bool, command: str) -> Path:
    """Train one stage in ``out/<stage.name>``, resuming it if it was killed after a checkpoint."""
    folder = out / stage.name
    if _finished(folder):
        return folder
    resume = (folder / "checkpoint.zip").exists()
    if folder.exists() and not resume:
        shutil.rmtree(folder)  # killed before its first checkpoint (e.g. while imitating): start it again
    return train(stage, out, resume=resume, progress=progress, command=command)


def train_curriculum(
    cfg: TrainConfig,
    out: str | Path = "runs",
    resume: bool = False,
    progress: bool = True,
    command: str = "",
    force: bool = False,
) -> Path:
    """Run (or resume) the curriculum ``cfg.curriculum`` describes in ``out/<cfg.name>``; returns that folder.

    ``resume`` continues the same curriculum only (its config compared with the saved one); a finished one
    trains nothing. ``force`` deletes an existing folder before a new curriculum."""
    cur = cfg.curriculum
    if cur.noise is None:
        raise ValueError(f"{cfg.name}: curriculum.noise is not set; allowed: a noise preset of configs/noise.yaml")
    root = Path(out) / cfg.name
    if prepare_run_folder(cfg, root, resume, force):
        print(f"{root}: the curriculum already finished; nothing to train")
        return root
    run = Run(cfg, root)
    run.start(command)
    run.meta["frames_budget"] = cur.stage_frames * len(cur.scales)  # without repeats
    stages: list[dict[str, Any]] = []
    init_from, index = cfg.init_from, 0
    for scale in cur.scales:
        for repeat in range(cur.max_repeats + 1):
            stage = stage_config(cfg, index, scale, init_from)
            folder = run_stage(stage, root, progress, command)
            last = _last_eval(folder)
            advanced = last["reach"] >= cur.advance_reach or repeat == cur.max_repeats
            stages.append(
                {
                    "stage": index,
                    "repeat": repeat,
                    "scale": scale,
                    "folder": folder.name,
                    "frames": int(read_json(folder / "meta.json", "a run's meta.json")["frames"]),
                    "wall_s": float(read_json(folder / "meta.json", "a run's meta.json")["wall_s"]),
                    "reach": last["reach"],
                    "crash": last["crash"],
                    "time_over": last["time_over"],
                    "advanced": last["reach"] >= cur.advance_reach,
                }
            )
            _write_summary(run, stages)
            init_from, index = str(folder / "model.zip"), index + 1
            if advanced:
                break
    final = root / stages[-1]["folder"]
    for name in ("model.zip", "best.zip"):
        atomic_copy(final / name, root / name)
    # best.zip is the last stage's best: its frames on the curriculum's axis (evals.csv of the folder).
    last_stage = [r for r in _read_rows(root / "evals.csv") if int(r["stage"]) == stages[-1]["stage"]]
    top = max(last_stage, key=lambda r: float(r["reach"]))
    best = {"frames": int(top["frames"]), **{k: float(top[k]) for k in ("reach", "crash", "time_over")}}
    run.meta.update({"finished": time.strftime("%Y-%m-%d %H:%M:%S"), "best": best})
    run.write_meta()
    plot_curriculum(root)
    return root


def _write_summary(run: Run, stages: list[dict[str, Any]]) -> None:
    """``curriculum.csv``, the joined ``evals.csv`` (frames counted over all stages) and ``meta.json``."""
    root = run.folder
    with (root / "curriculum.csv").open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=STAGE_FIELDS)
        writer.writeheader()
        writer.writerows(stages)
    rows, offset, wall = [], 0, 0.0
    for s in stages:
        for r in _read_rows(root / str(s["folder"]) / "evals.csv"):
            rows.append(
                {
                    **r,
                    "frames": offset + int(float(r["frames"])),
                    "wall_s": round(wall + float(r["wall_s"]), 1),
                    "scale": s["scale"],
                    "stage": s["stage"],
                }
            )
        offset += int(s["frames"])
        wall += float(s["wall_s"])
    with (root / "evals.csv").open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    run.meta.update({"frames": offset, "wall_s": round(wall, 1), "stages": stages})
    run.write_meta()
    (root / "config.yaml").write_text(yaml.safe_dump(to_mapping(run.cfg), sort_keys=False))


def plot_curriculum(folder: str | Path, out: str | Path | None = None) -> Path:
    """``curve.png`` of a curriculum: each evaluation's reach, crash and time-over at its stage's noise scale
    against frames over all stages, the scale beside them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    out = Path(out) if out else folder / "curve.png"
    rows = _read_rows(folder / "evals.csv")
    frames = [float(r["frames"]) for r in rows]
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for key, color in (("reach", "tab:blue"), ("crash", "tab:red"), ("time_over", "tab:purple")):
        ax.plot(frames, [float(r[key]) for r in rows], "o-", color=color, label=key.replace("_", "-"))
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("RL frames over all stages")
    ax.set_ylabel("evaluation at the stage's noise")
    ax.grid(alpha=0.3)
    scale_ax = ax.twinx()
    scale_ax.step(frames, [float(r["scale"]) for r in rows], where="post", color="0.4", ls="--", label="noise scale")
    scale_ax.set_ylabel("noise scale (x the preset)")
    scale_ax.set_ylim(bottom=0)
    lines = ax.get_legend_handles_labels(), scale_ax.get_legend_handles_labels()
    ax.legend(lines[0][0] + lines[1][0], lines[0][1] + lines[1][1], loc="center right", fontsize=8)
    ax.set_title(folder.name)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
