"""What a model file is, read from the file itself before anything loads it.

A Stable-Baselines3 model file is a zip archive whose ``data`` member is JSON: the algorithm's attributes,
spaces serialized by cloudpickle. :func:`inspect_model_file` opens only that member, so a text file, a
truncated download, an archive of something else and a model of another algorithm are each named as what
they are (SB3's own ``load`` reports most of them as unrelated tracebacks).
"""

from __future__ import annotations

import json
import os
import struct
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: Keys of ``data`` that tell the algorithms apart (sb3_dA3C writes ``n_workers``; PPO, ``clip_range``).
_SB3_KEYS = ("policy_class", "observation_space", "action_space")


class ModelFileError(ValueError):
    """A file that is not a model the caller can use; the message names the file and what it is."""


@dataclass(frozen=True)
class ModelFile:
    """A model file's algorithm and spaces, as saved.

    :param path: the file.
    :param algorithm: ``"DA3C"``, ``"A3C"`` (sb3_dA3C), ``"PPO"``, ``"A2C"``, or ``"SB3"`` for another SB3
        algorithm.
    :param data: the saved attributes (``data`` member), spaces still serialized.
    """

    path: Path
    algorithm: str
    data: dict[str, Any]

    @property
    def observation_space(self):
        """The observation space the model was trained on (None when the file does not record one)."""
        return _space(self.data.get("observation_space"))

    @property
    def action_space(self):
        return _space(self.data.get("action_space"))


def _space(entry: Any):
    if not isinstance(entry, dict) or ":serialized:" not in entry:
        return None
    from stable_baselines3.common.save_util import json_to_data

    try:
        return json_to_data(json.dumps({"space": entry}))["space"]
    except Exception:  # noqa: BLE001 - a space pickled by other library versions: not recorded for us
        return None


def inspect_model_file(path: str | os.PathLike) -> ModelFile:
    """Read what the model file at ``path`` holds, without loading its network.

    :raises FileNotFoundError: nothing at ``path``.
    :raises ModelFileError: ``path`` is not a zip archive (e.g. a text file), a damaged or truncated one,
        an archive without a Stable-Baselines3 model in it.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no model file at {path}")
    if not zipfile.is_zipfile(path):
        raise ModelFileError(f"{path} is not a model file: not a zip archive (a model is the .zip SB3's save() writes)")
    try:
        with zipfile.ZipFile(path) as archive:
            names = archive.namelist()
            if "data" not in names and _first_member(path) == "data":
                # SB3 writes 'data' first; the directory read is then that of a zip inside (torch's .pth files).
                raise ModelFileError(f"{path} is a damaged or truncated model file: its end is missing")
            if "data" not in names:
                raise ModelFileError(
                    f"{path} is a zip archive but not a Stable-Baselines3 model: it has no 'data' member"
                )
            damaged = archive.testzip()
            if damaged is not None:
                raise ModelFileError(f"{path} is a damaged model file: its member {damaged!r} fails its checksum")
            data = json.loads(archive.read("data"))
    except (zipfile.BadZipFile, EOFError, OSError) as err:
        raise ModelFileError(f"{path} is a damaged or truncated model file ({err})") from None
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise ModelFileError(f"{path} is not a Stable-Baselines3 model: its 'data' member is not JSON") from None
    if not isinstance(data, dict) or not all(key in data for key in _SB3_KEYS):
        raise ModelFileError(f"{path} is not a Stable-Baselines3 model: its 'data' lacks {list(_SB3_KEYS)}")
    return ModelFile(path, _algorithm(data), data)


def _first_member(path: Path) -> str | None:
    """The name in the archive's first local file header (read from its first bytes, not its directory)."""
    with path.open("rb") as fh:
        head = fh.read(30 + 256)
    if len(head) < 30 or head[:4] != b"PK\x03\x04":
        return None
    length = struct.unpack("<H", head[26:28])[0]
    return head[30 : 30 + length].decode("utf-8", "replace")


def _algorithm(data: dict[str, Any]) -> str:
    if "n_workers" in data:
        return "DA3C" if data.get("n_steps") is None else "A3C"
    if "clip_range" in data and "n_epochs" in data:
        return "PPO"
    if "n_steps" in data and "gae_lambda" in data and "normalize_advantage" in data:
        return "A2C"
    return "SB3"


def check_observation_space(model_file: ModelFile, space, what: str = "this env") -> None:
    """Refuse a model trained on another observation space than ``space``, naming both."""
    saved = model_file.observation_space
    if saved is not None and space is not None and saved != space:
        raise ModelFileError(
            f"{model_file.path} was trained on observations {saved}, but {what} gives {space}: "
            "use a model trained on this task"
        )


#: The members of a model file that inference reads. What :func:`write_slim_model` leaves out is training state:
#: the optimizer's moments (``policy.optimizer.pth``) and an anchored run's reference copy (``anchor_policy.pth``).
INFERENCE_MEMBERS = ("data", "pytorch_variables.pth", "policy.pth", "_stable_baselines3_version", "system_info.txt")
#: Attributes of ``data`` that only a running learn() needs (the last observation is ~150 kB on the insertion env).
_TRAINING_ONLY_DATA = ("_last_obs", "_last_original_obs", "_last_episode_starts")


def write_slim_model(source: str | os.PathLike, target: str | os.PathLike) -> Path:
    """Write a copy of the sb3_dA3C model file ``source`` that holds what inference needs only (about a quarter
    of a training checkpoint): its attributes and the policy's parameters. ``DA3C.load`` / ``A3C.load`` read it
    as any model file; ``learn()`` on it starts a fresh optimizer, and an anchored model takes the loaded policy
    as its anchor. Returns ``target``.

    :raises ModelFileError: ``source`` is not a model of sb3_dA3C (SB3's own algorithms need every member).
    """
    model = inspect_model_file(source)
    if model.algorithm not in ("DA3C", "A3C"):
        raise ModelFileError(f"{source} holds a {model.algorithm} model: only sb3_dA3C's (DA3C, A3C) are slimmed")
    target = Path(target)
    data = dict(model.data)
    for key in _TRAINING_ONLY_DATA:
        if key in data:
            data[key] = None
    with zipfile.ZipFile(source) as archive, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as out:
        for name in archive.namelist():
            if name == "data":
                out.writestr("data", json.dumps(data, indent=4))
            elif name in INFERENCE_MEMBERS:
                out.writestr(name, archive.read(name))
    return target


def is_slim(path: str | os.PathLike) -> bool:
    """Whether a model file lacks the training state (written by :func:`write_slim_model`)."""
    with zipfile.ZipFile(path) as archive:
        return "policy.optimizer.pth" not in archive.namelist()
