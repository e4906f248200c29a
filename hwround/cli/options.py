"""What every ``hwround`` command shares: argument types that refuse bad values at parsing, the traffic options
(``--passives``, ``--set``), the protocol's options, overwrite and repeat checks, and the model files a result
records."""

from __future__ import annotations

import argparse
import math
import os
import tempfile
from pathlib import Path

from hwround.baselines.policies import BASELINES, FREE_HORIZON, STOP_DISTANCE, STOP_SPEED, UNEXPLAINED_WAIT
from hwround.config.overrides import task_overrides
from hwround.config.schema import DriverConfig
from hwround.config.shipped import find_model, resolve_model
from hwround.config.validation import parse_override
from hwround.evaluation.protocol import MAX_BATCH, MAX_EPISODES
from hwround.outputs import FORCE_FLAG


def bounded(kind: type, low: float, strict: bool = False, high: float | None = None):
    """An argparse type: a finite ``kind`` (int or float) >= ``low`` (> ``low`` when ``strict``), <= ``high``."""
    symbol = ">" if strict else ">="
    noun = "an integer" if kind is int else "a number"
    upper = "" if high is None else f" and <= {high:,g}"

    def convert(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {noun}") from None
        too_low = value <= low if strict else value < low
        if not math.isfinite(value) or too_low or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"{text} is not allowed; allowed: {noun} {symbol} {low:g}{upper}")
        return value

    convert.__name__ = kind.__name__  # argparse names the type in its messages
    return convert


def _aggressiveness_bounds() -> tuple[float, float]:
    """The active's aggressiveness the env accepts (``TaskConfig.aggressiveness``'s bounds: one source)."""
    from dataclasses import fields

    from hwround.config.schema import TaskConfig

    meta = {f.name: f for f in fields(TaskConfig)}["aggressiveness"].metadata
    return meta["ge"], meta["le"]


AGGRESSIVENESS_LOW, AGGRESSIVENESS_HIGH = _aggressiveness_bounds()
#: An argparse type for a fixed aggressiveness, refused at parsing (before any worker) outside the env's range.
aggressiveness_value = bounded(float, AGGRESSIVENESS_LOW, high=AGGRESSIVENESS_HIGH)
AGGRESSIVENESS_RANGE = f"from {AGGRESSIVENESS_LOW:g} to {AGGRESSIVENESS_HIGH:g}; the paper trains in [0, 1]"
#: Most videos one render writes (each is an episode rendered at every simulated frame: ~1 s of work each).
MAX_VIDEOS = 1000
FORCE_HELP = "replace results that another command made (without it, they are kept and the command refuses)"


def force_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(FORCE_FLAG, action="store_true", help=FORCE_HELP)


def writable_dir(path: str | Path, _named: Path | None = None) -> Path:
    """``path`` as a folder that exists or can be made and written to; raises before any work is done."""
    path = Path(path)
    named = _named or path
    probe = path
    while not probe.exists() and probe.parent != probe:
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise ValueError(f"cannot write to {named}: {probe} is a file, not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise ValueError(f"cannot write to {named}: {probe} is not writable")
    try:  # os.access says yes to root even where the file system says no (/proc, a read-only mount)
        os.rmdir(tempfile.mkdtemp(dir=probe, prefix=".hwround-write-probe-"))
    except OSError as err:
        raise ValueError(f"cannot write to {named}: {probe} refuses new files ({err.strerror or err})") from None
    return path


def writable_file(path: str | Path) -> Path:
    """``path`` as a file that can be written (its folder exists or can be made); raises before any work."""
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"cannot write to {path}: it is a folder")
    writable_dir(path.parent, _named=path)
    return path


NOISE_HELP = "perception and path noise: a preset of configs/noise.yaml, optionally scaled (camera, camera@0.5)"


def noise_spec(text: str) -> str:
    """An argparse type: a noise spec that :func:`hwround.task.noise.parse_noise` accepts."""
    from hwround.task.noise import parse_noise

    try:
        parse_noise(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    return text


def noise_preset_names() -> list[str]:
    from hwround.task.noise import noise_presets

    return sorted(noise_presets().presets)


def passives_spec(text: str) -> str:
    """``rule`` or the path of a learned-driver model (checked here, so a typo fails before any episode)."""
    from hwround.traffic.drivers.learned import check_passives_spec

    try:
        return check_passives_spec(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


PASSIVES_HELP = "the passives' driver: rule, or a learned-driver model (.zip) (default: the scenario's, rule)"
SET_HELP = (
    "override task keys, dotted as in a training YAML, e.g. task.time_limit=60 or the learned passives' shield "
    "task.drivers.learned.shield.gap=3 (docs/config_reference.md lists every key); checked by the schema; "
    "merged last"
)


def override(text: str) -> str:
    """An argparse type: ``KEY=VALUE`` with a dotted key (its value read as YAML); the schema checks it later."""
    try:
        parse_override(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    return text


def task_override(text: str) -> str:
    """An argparse type: ``task.KEY=VALUE`` (dotted as in a training YAML's ``task:``), checked by the schema here
    so that a typo or a value out of range fails before any episode."""
    from hwround.config.overrides import check_task_override

    try:
        return check_task_override(override(text))
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def add_traffic_options(parser: argparse.ArgumentParser, passives_help: str = PASSIVES_HELP) -> None:
    """The traffic options every command and benchmark shares: ``--passives SPEC`` (rule, or a learned-driver
    model) and ``--set task.KEY=VALUE ...`` (any task key; the learned passives' shield is
    ``task.drivers.learned.shield.*``). :func:`traffic_overrides` turns them into the task override.
    """
    parser.add_argument("--passives", type=passives_spec, help=passives_help)
    parser.add_argument(
        "--set", nargs="+", action="extend", type=task_override, metavar="task.KEY=VALUE", help=SET_HELP
    )


def learned_drivers(args: argparse.Namespace) -> DriverConfig | None:
    """The learned drivers :func:`add_traffic_options`' options ask for; None when the passives stay rule-based.

    :raises SystemExit: ``--set`` sets learned-driver options without a learned-driver model (the error names them).
    """
    from hwround.config.overrides import task_config

    try:
        drivers = task_config(traffic_overrides(args)).drivers
    except ValueError as err:
        raise SystemExit(f"error: {err}") from None
    return drivers if drivers.policy == "learned" else None


TRUST_HELP = (
    "let model files run code when loaded (a model file's pickled attributes can; by default they are read by a "
    "restricted unpickler and a file naming anything a model does not need is refused): only for files whose "
    "maker you trust"
)


def trust_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--trust-model", action="store_true", help=TRUST_HELP)


def refuse_flag_keys(overrides: list[str] | None, flags: dict[str, str]) -> None:
    """Refuse a ``--set`` of a task key that the command sets by a flag of its own (``task.scenario`` by
    ``--scenario``): one precedence, the flag's, and never a ``--set`` silently ignored.

    :param flags: dotted key -> the flag to use instead.
    """
    from hwround.config.validation import parse_override

    for text in overrides or ():
        key = text.partition("=")[0].strip()
        if key in flags:
            raise ValueError(f"--set {text}: this command sets {key} with {flags[key]}; use {flags[key]} instead")
        parse_override(text)


def refuse_repeats(values: list[str] | None, flag: str) -> None:
    """Refuse a value given twice to ``flag`` (``--levels low low`` would count the level twice in the mean)."""
    seen: set[str] = set()
    for value in values or ():
        if value in seen:
            raise ValueError(f"{flag} names {value!r} twice; allowed: each once")
        seen.add(value)


def model_files(specs: list[str]) -> list[dict[str, str]]:
    """The model file each spec that names one resolves to, with its SHA-256: what a result records of the
    files that ran (a baseline names no file)."""
    from hwround.outputs import sha256

    out = []
    for spec in specs:
        if spec.endswith(".zip"):
            path = resolve_model(spec)
            out.append({"spec": spec, "path": str(path.resolve()), "sha256": sha256(path)})
    return out


def model_files_markdown(files: list[dict[str, str]]) -> str:
    """:func:`model_files` as a Markdown paragraph ("" when no model file ran)."""
    if not files:
        return ""
    return "Model files: " + "; ".join(f"`{f['spec']}` = `{f['path']}` (SHA-256 `{f['sha256']}`)" for f in files)


def traffic_overrides(args: argparse.Namespace) -> dict:
    """The task override of :func:`add_traffic_options`' ``--passives`` and ``--set`` (``--set`` wins).

    :raises ValueError: ``--set`` sets options of learned passives while the passives are not learned ones.
    """
    from hwround.traffic.drivers.learned import traffic_task

    return traffic_task(args.passives, task_overrides(args.set))


def evaluation_noise() -> str:
    from hwround.task.noise import noise_presets

    return noise_presets().evaluation


def stop_arguments(parser: argparse.ArgumentParser) -> None:
    """What counts as a recorded driver's stop at the line (the decision sequences start there)."""
    parser.add_argument(
        "--stop-speed",
        type=bounded(float, 0.0, strict=True),
        default=STOP_SPEED,
        help=f"highest speed (m/s) that counts as stopping or nearly stopping at the line (default {STOP_SPEED:g})",
    )
    parser.add_argument(
        "--unexplained-wait",
        type=bounded(float, 0.0),
        default=UNEXPLAINED_WAIT,
        help=f"leave out (and count) drivers who stay this long (s) while no recorded vehicle is in their conflict "
        f"zone or due there within {FREE_HORIZON:g} s: they wait for what the recording lacks (pedestrians, "
        f"cyclists); 0 keeps every one (default {UNEXPLAINED_WAIT:g})",
    )
    parser.add_argument(
        "--stop-distance",
        type=bounded(float, 0.0, strict=True),
        default=STOP_DISTANCE,
        help=f"a stop counts when the front is within this (m) before the line (default {STOP_DISTANCE:g})",
    )


def policy_spec(value: str) -> str:
    """A ``--policy`` value as the policies read it: a baseline's spec and a model file stay as given; a shipped
    model's name (``train_da3c_scratch``, as ``--passives passives_learned``) becomes its file,
    ``models/<name>.zip`` (found in the shipped places, :func:`hwround.config.shipped.find_model`). Anything else
    stays, to be refused with the allowed specs."""
    if value.endswith(".zip") or value.partition(":")[0] in BASELINES:
        return value
    if "/" not in value and find_model(value) is not None:
        return f"models/{value}.zip"
    return value


def protocol_arguments(parser: argparse.ArgumentParser, episodes: int, per: str, name: str) -> None:
    """The protocol's options every evaluating command shares: scenario, episodes, levels, workers, seed, output."""
    parser.add_argument("--scenario", default="train")
    parser.add_argument(
        "--episodes",
        type=bounded(int, 1, high=MAX_EPISODES),
        default=episodes,
        help=f"episodes per {per} (at most {MAX_EPISODES:,})",
    )
    parser.add_argument("--levels", nargs="+", help="traffic levels (default: all of the scenario's)")
    parser.add_argument("--workers", type=bounded(int, 1), default=2)
    parser.add_argument(
        "--batch",
        type=bounded(int, 1, high=MAX_BATCH),
        default=1,
        help="chunks each worker runs side by side, a saved model deciding for all in one forward pass (faster; "
        "equal to 1 but for near-ties of two logits, so a table records its batch)",
    )
    parser.add_argument("--seed", type=bounded(int, 0), default=0)
    parser.add_argument("--out", default="out")
    parser.add_argument("--name", help=f"file name stem of the results (default: {name})")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    force_argument(parser)
