"""What a model file is, read from the file itself before anything loads it, and read without running code.

A Stable-Baselines3 model file is a zip archive whose ``data`` member is JSON: the algorithm's attributes,
some of them (spaces, the policy class, schedules) serialized by cloudpickle. :func:`inspect_model_file` opens
only that member, so a text file, a truncated download, an archive of something else and a model of another
algorithm are each named as what they are (SB3's own ``load`` reports most of them as unrelated tracebacks).

**A pickle can run any code when it is read**, and SB3's ``load`` unpickles those attributes. So nothing here
unpickles with pickle's defaults: :func:`safe_objects` reads every serialized attribute with
:class:`RestrictedUnpickler`, which admits only what SB3 models hold (gymnasium spaces, numpy arrays, dtypes
and random generators, SB3's schedules, and classes of policies, features extractors, torch layers and
optimizers), and refuses anything else with the class named (:class:`UntrustedModelError`). The algorithms'
``load`` passes what it read to SB3 as ``custom_objects``, so SB3 unpickles nothing; the tensors
(``policy.pth``) are read by ``torch.load(weights_only=True)``. A model that needs more loads only with
``trust=True``, for a file whose maker the user trusts.
"""

from __future__ import annotations

import base64
import binascii
import importlib
import io
import json
import os
import pickle
import struct
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: Keys of ``data`` that tell the algorithms apart (sb3_dA3C writes ``n_workers``; PPO, ``clip_range``).
_SB3_KEYS = ("policy_class", "observation_space", "action_space")


class ModelFileError(ValueError):
    """A file that is not a model the caller can use; the message names the file and what it is."""


class UntrustedModelError(ModelFileError):
    """A model file whose serialized attributes name something a model does not need (it could run code when
    read); the message names the attribute and the class, and how to load it anyway."""


#: Functions and classes a pickled space, array or generator is rebuilt with (numpy moved ``core`` to ``_core``).
SAFE_NAMES = frozenset(
    f"{core}.{name}"
    for core in ("numpy.core", "numpy._core")
    for name in ("multiarray._reconstruct", "multiarray.scalar", "numeric._frombuffer")
) | frozenset(
    {
        "numpy.dtype",
        "numpy.ndarray",
        "numpy.random._pickle.__bit_generator_ctor",
        "numpy.random._pickle.__generator_ctor",
        "numpy.random._pickle.__randomstate_ctor",
        "numpy.random._pcg64.PCG64",
        "numpy.random._pcg64.PCG64DXSM",
        "numpy.random._mt19937.MT19937",
        "numpy.random._philox.Philox",
        "numpy.random._sfc64.SFC64",
        "numpy.random._generator.Generator",
        "numpy.random.mtrand.RandomState",
        "numpy.random.bit_generator.SeedSequence",
        "numpy.random.bit_generator.__pyx_unpickle_SeedSequence",
        "collections.deque",
        "collections.OrderedDict",
        "builtins.set",
        "builtins.frozenset",
        "builtins.slice",
        "builtins.range",
        "builtins.complex",
        "stable_baselines3.common.utils.ConstantSchedule",
        "stable_baselines3.common.utils.FloatSchedule",
        "stable_baselines3.common.utils.LinearSchedule",
    }
)
#: Packages whose classes of the kinds in :func:`_safe_class` a model file may name (``allow_package`` adds one).
SAFE_PACKAGES = {"gymnasium", "numpy", "stable_baselines3", "sb3_dA3C", "torch"}


def allow_package(name: str) -> None:
    """Let model files name classes of the package ``name`` (its policies, extractors, spaces, layers): a
    project whose models use its own features extractor registers its package once, as hwround does."""
    SAFE_PACKAGES.add(name.split(".")[0])


#: Classes that moved: a model file naming the old place (``module.Name``) reads the class at the new one.
RENAMED: dict[str, str] = {}


def rename_class(old: str, new: str) -> None:
    """Read a model file's ``old`` (``package.module.Name``) as ``new``: a package that moves a class its models
    name (a features extractor) keeps its older model files readable."""
    RENAMED[old] = new


def _safe_class(obj: Any) -> bool:
    """Whether ``obj`` is a class a model's attributes may hold: a space, a policy, a features extractor, a rollout
    buffer (``rollout_buffer_class``), a torch layer (``activation_fn``) or optimizer (``optimizer_class``), a
    numpy dtype class."""
    if not isinstance(obj, type):
        return False
    import gymnasium as gym
    import numpy as np
    import torch
    from stable_baselines3.common.buffers import BaseBuffer
    from stable_baselines3.common.policies import BasePolicy
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

    kinds: tuple[type, ...] = (gym.spaces.Space, BasePolicy, BaseFeaturesExtractor, BaseBuffer, torch.nn.Module)
    kinds += (torch.optim.Optimizer, np.dtype)
    return issubclass(obj, kinds)


class RestrictedUnpickler(pickle.Unpickler):
    """An unpickler that rebuilds only what SB3 model attributes hold (see the module's docstring); any other
    global raises :class:`pickle.UnpicklingError` naming it, before it is called."""

    def find_class(self, module: str, name: str) -> Any:
        qualified = f"{module}.{name}"
        if qualified in RENAMED:
            qualified = RENAMED[qualified]
            module, name = qualified.rsplit(".", 1)
        if qualified in SAFE_NAMES:
            return super().find_class(module, name)
        if module.split(".")[0] in SAFE_PACKAGES and "." not in name:
            try:
                obj = getattr(importlib.import_module(module), name)
            except (ImportError, AttributeError):
                obj = None
            if _safe_class(obj):
                return obj
        raise pickle.UnpicklingError(f"{qualified} is not allowed in a model file")


def restricted_loads(raw: bytes) -> Any:
    """``raw`` unpickled by :class:`RestrictedUnpickler`."""
    return RestrictedUnpickler(io.BytesIO(raw)).load()


def safe_objects(path: str | os.PathLike, data: dict[str, Any] | None = None) -> dict[str, Any]:
    """Every serialized attribute of the model file at ``path`` (its ``data`` member, or ``data`` when given),
    read by :class:`RestrictedUnpickler`: pass it as SB3's ``custom_objects`` and SB3 unpickles nothing.

    :raises UntrustedModelError: an attribute names a class or function a model does not need, naming both.
    :raises ModelFileError: an attribute that is not a readable pickle.
    """
    if data is None:
        data = inspect_model_file(path).data
    out: dict[str, Any] = {}
    for key, entry in data.items():
        if not isinstance(entry, dict) or ":serialized:" not in entry:
            continue
        try:
            raw = base64.b64decode(str(entry[":serialized:"]).encode(), validate=False)
            out[key] = restricted_loads(raw)
        except pickle.UnpicklingError as err:
            if "is not allowed in a model file" not in str(err):
                raise ModelFileError(f"{path}: its attribute {key!r} is not a readable pickle ({err})") from None
            raise UntrustedModelError(
                f"{path}: its attribute {key!r} needs {str(err).split(' is not allowed')[0]}, which is not a class a "
                "model needs (a pickle may run code when it is read): load it with trust=True (hwround: "
                "--trust-model) only if you trust who made the file"
            ) from None
        except (binascii.Error, EOFError, ValueError, TypeError, AttributeError, IndexError, KeyError) as err:
            raise ModelFileError(f"{path}: its attribute {key!r} is not a readable pickle ({err})") from None
    return out


def load_custom_objects(
    path: str | os.PathLike, custom_objects: dict[str, Any] | None = None, trust: bool = False
) -> dict[str, Any] | None:
    """The ``custom_objects`` to give SB3's ``load`` / ``load_from_zip_file`` for the file at ``path``: every
    serialized attribute read safely (:func:`safe_objects`), the caller's ``custom_objects`` over them, after the
    tensor members are checked (:func:`check_tensor_members`). With ``trust``, the caller's alone: SB3 then
    unpickles the rest with cloudpickle, which runs whatever the file says.

    :raises UntrustedModelError: without ``trust``, an attribute that names what a model does not need.
    :raises ModelFileError: the file is no model, or a damaged one.
    """
    if trust:
        return custom_objects
    check_tensor_members(path)
    return {**safe_objects(path), **(custom_objects or {})}


def check_tensor_members(path: str | os.PathLike) -> None:
    """Refuse a model whose ``.pth`` members are not tensor files ``torch.load(weights_only=True)`` reads, naming
    the member (SB3 would raise a bare ``UnpicklingError``).

    :raises ModelFileError: a member that is not a tensor file.
    """
    import torch

    with zipfile.ZipFile(path) as archive:
        for name in archive.namelist():
            if not name.endswith(".pth"):
                continue
            try:
                torch.load(io.BytesIO(archive.read(name)), map_location="cpu", weights_only=True)
            except (pickle.UnpicklingError, RuntimeError, EOFError, ValueError, zipfile.BadZipFile) as err:
                first = str(err).splitlines()[0][:200] if str(err) else type(err).__name__
                raise ModelFileError(
                    f"{path} is a damaged model file: its member {name!r} is not a tensor file torch reads with "
                    f"weights_only ({first})"
                ) from None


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
    """A serialized space, read by :class:`RestrictedUnpickler` (None: not recorded, or pickled by other library
    versions; a space that names what a space does not need raises)."""
    if not isinstance(entry, dict) or ":serialized:" not in entry:
        return None
    try:
        return restricted_loads(base64.b64decode(str(entry[":serialized:"]).encode()))
    except pickle.UnpicklingError as err:
        if "is not allowed in a model file" in str(err):
            raise UntrustedModelError(
                f"a model file's space needs {str(err).split(' is not allowed')[0]}, which is not part of a space "
                "(a pickle may run code when it is read)"
            ) from None
        return None
    except Exception:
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
        if _first_member(path) is not None:  # a zip's first bytes without its end: cut short while written
            raise ModelFileError(
                f"{path} is a damaged or truncated model file: it starts as a zip archive, its end is missing"
            )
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
