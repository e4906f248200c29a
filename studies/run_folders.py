"""What the studies that train runs share: the ``hwround`` command line, paths as commands name them, whether
a run folder is finished, keeping a run's small files beside its report, and the life of one run (train or
resume or skip, evaluate, keep: :func:`train_evaluate_keep`)."""

from __future__ import annotations

import json
import shlex
import shutil
import subprocess
import sys
from collections.abc import Iterable
from pathlib import Path

from hwround.outputs import write_gzip

ROOT = Path(__file__).resolve().parents[1]


def hwround_command(args: list[str]) -> list[str]:
    """``hwround <args>`` as this interpreter runs it."""
    return [sys.executable, "-m", "hwround", *args]


def relative(path: Path) -> str:
    """``path`` as the commands name it: relative to the project root (where they run) when inside it."""
    path = path.resolve()
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)


def finished(run: Path, frames: int | None) -> bool:
    """Whether the run is done: finished, and (with ``frames``) trained on at least that budget."""
    return (run / "model.zip").exists() and finished_meta(run / "meta.json", frames)


def kept_from_earlier(kept: Path, evaluation: Path, frames: int | None) -> bool:
    """Whether a run is already done in the study's kept data (``kept``: its small files; ``evaluation``: its
    summary) though its run folder is gone: run folders stay on the machine that trained them, the kept data is
    committed, so a study grown over several sessions trains each run once."""
    return evaluation.exists() and finished_meta(kept / "meta.json", frames)


def finished_meta(meta: Path, frames: int | None) -> bool:
    """Whether ``meta.json`` says its run finished (with ``frames``: on at least that budget)."""
    if not meta.exists():
        return False
    data = json.loads(meta.read_text())
    return "finished" in data and (frames is None or data["frames"] >= frames)


#: The kept run logs stored gzip-compressed (``<name>.gz``; the reports read either): the long per-episode ones.
COMPRESSED_LOGS = ("episodes.csv",)


def keep_small_files(run: Path, kept: Path, names: Iterable[str], train_args: list[str]) -> None:
    """Copy the run's files named ``names`` to ``kept`` (:data:`COMPRESSED_LOGS` compressed), with the command that
    trains it in ``train_command.txt`` (the rest of the run folder, its curve and logger output, that command
    makes again)."""
    names = set(names)
    kept.mkdir(parents=True, exist_ok=True)
    for path in sorted(run.iterdir()):
        if path.name in names and path.name in COMPRESSED_LOGS:
            write_gzip(path, kept / f"{path.name}.gz")
            (kept / path.name).unlink(missing_ok=True)  # an uncompressed copy kept before
        elif path.name in names:
            shutil.copyfile(path, kept / path.name)
    (kept / "train_command.txt").write_text("hwround " + shlex.join(train_args) + "\n")


#: What ``hwround evaluate`` writes beside ``<name>.json`` that a study's report does not read.
EVALUATION_EXTRAS = (".md", ".csv", "_episodes.csv")


def keep_evaluation_summary(evals: Path, name: str) -> None:
    """Delete the files of the evaluation ``evals/<name>`` other than its ``.json`` (the summary, with the command
    that made it, which the reports read): the command writes them again."""
    for suffix in EVALUATION_EXTRAS:
        (evals / f"{name}{suffix}").unlink(missing_ok=True)


def train_evaluate_keep(
    run: Path,
    train_args: list[str],
    evaluate_args: list[str],
    data: Path,
    frames: int | None,
    kept_files: Iterable[str],
) -> None:
    """Make one run of a study and keep it: train it (or resume it from its checkpoint, or skip it when finished
    here or in the study's kept data ``data``), evaluate its end (unless done), and keep its evaluation summary
    in ``data/evals`` and its small files (``kept_files``) in ``data/runs/<run>``.

    :param run: the run folder ``hwround train`` writes (its name names the run everywhere)
    :param train_args: the ``hwround train`` arguments that make the run (``--resume`` is added to go on)
    :param evaluate_args: the ``hwround evaluate`` arguments that write ``data/evals/<run>.json``
    :param data: the study's kept data beside its report
    :param frames: the frame budget asked for (None: the config's); a run trained on less goes on to it
    :param kept_files: the run's files kept in ``data/runs/<run>``
    """
    evals, name = data / "evals", run.name
    if not run.exists() and kept_from_earlier(data / "runs" / name, evals / f"{name}.json", frames):
        print(f"{name}: done in an earlier session (its kept data), not trained again", flush=True)
        return
    if not finished(run, frames):
        resume = ["--resume"] if (run / "checkpoint.zip").exists() else []
        if not resume and run.exists():
            shutil.rmtree(run)  # killed before its first checkpoint: nothing to keep
        print(f"training {name}: hwround {shlex.join(train_args + resume)}", flush=True)
        subprocess.run(hwround_command(train_args + resume), check=True, cwd=ROOT)
        for suffix in (".json", *EVALUATION_EXTRAS):
            (evals / f"{name}{suffix}").unlink(missing_ok=True)  # a shorter run's (a larger --frames goes on from it)
    if not (evals / f"{name}.json").exists():
        print(f"evaluating {name}: hwround {shlex.join(evaluate_args)}", flush=True)
        subprocess.run(hwround_command(evaluate_args), check=True, cwd=ROOT)
    keep_evaluation_summary(evals, name)
    keep_small_files(run, data / "runs" / name, kept_files, train_args)
