"""What users keep is never replaced without a word: the checks every writing command makes first.

A results file names the command that made it (a JSON's ``"command"``, a Markdown's ``Made by `...```
line) and the code that made it (:func:`provenance`: the package version and the git commit). Running that
same command again rewrites the same results, so it may replace them; any other command (other arguments,
another policy) is refused unless it passes ``--force``. A file that records no command (a video, a model, a
labels file) is refused whenever it exists.
"""

from __future__ import annotations

import contextlib
import gzip
import hashlib
import json
import math
import os
import re
import shlex
import shutil
import subprocess
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, Any

from hwround.config.validation import plain_name, shown

__all__ = ["plain_name", "shown"]

#: The flag that lets a command replace what another command made.
FORCE_FLAG = "--force"
_MADE_BY = re.compile(r"Made by `(?P<command>[^`]+)`")


class OverwriteRefused(FileExistsError):
    """A command would replace files another command made; the message names them and the way out."""


def inside(folder: str | Path, path: str | Path) -> Path:
    """``path`` when it lies inside ``folder`` once both are resolved (links followed); raises ValueError."""
    root, target = Path(folder).resolve(), Path(path).resolve()
    if target != root and root not in target.parents:
        raise ValueError(f"{path} is not allowed: it lies outside {folder}")
    return Path(path)


def default_file_mode() -> int:
    """The mode a plain ``open(path, "w")`` gives a new file (0666 less the umask): what an atomic write, whose
    temporary file :func:`tempfile.mkstemp` makes 0600, gives its target."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


@contextlib.contextmanager
def atomic_target(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` for a writer that wants a file name (``savefig``, a zip writer, a model's
    ``save``); renamed onto ``path``, with the mode a plain write gives, when the block ends without an error,
    deleted otherwise (see :func:`atomic_file`)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp" + path.suffix)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, default_file_mode())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_file(path: str | Path, mode: str = "w", **open_kwargs: Any) -> Iterator[IO[Any]]:
    """Write ``path`` through a temporary file in its folder, renamed onto it when the block ends without an
    error: a full disk, a crash or a kill leaves the old file (or none), never a half-written one. The file
    gets the mode a plain write would give it (:func:`default_file_mode`). A symbolic link at ``path`` is
    replaced by the file, never written through.

    :param mode: ``"w"`` (text; ``open_kwargs`` such as ``newline`` apply) or ``"wb"``.
    """
    with atomic_target(path) as tmp, tmp.open(mode, **open_kwargs) as fh:
        yield fh
        fh.flush()
        os.fsync(fh.fileno())


def atomic_write_text(path: str | Path, text: str) -> Path:
    """``path`` written with ``text`` (UTF-8) by :func:`atomic_file`; returns ``path``."""
    with atomic_file(path, "w", encoding="utf-8") as fh:
        fh.write(text)
    return Path(path)


def atomic_copy(source: str | Path, target: str | Path) -> Path:
    """``source`` copied to ``target`` by :func:`atomic_file`; returns ``target``."""
    with Path(source).open("rb") as src, atomic_file(target, "wb") as out:
        shutil.copyfileobj(src, out)
    return Path(target)


def read_json(path: str | Path, what: str = "a JSON file") -> Any:
    """The JSON value in ``path``; a file that is not JSON (truncated by a kill, edited by hand) raises a
    ValueError naming the file and what it should be, not a bare decoder error.

    :param what: what the file is, for the message (``"a run's meta.json"``).
    """
    path = Path(path)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as err:
        raise ValueError(f"{path} is not {what}: not UTF-8 text (byte {err.start})") from None
    except json.JSONDecodeError as err:
        raise ValueError(f"{path} is not {what}: damaged or truncated JSON ({err.msg} at line {err.lineno})") from None


def sha256(path: str | Path) -> str:
    """The SHA-256 of a file's bytes, in hex (what a result records of the model file that ran)."""
    digest = hashlib.sha256()
    with Path(path).open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def recorded_command(path: str | Path) -> str | None:
    """The command a results file says made it, or None (no such record, or not a results file)."""
    path = Path(path)
    try:
        if path.suffix == ".json":
            data = json.loads(path.read_text())
            command = data.get("command") if isinstance(data, dict) else None
            return command if isinstance(command, str) else None
        if path.suffix == ".md":
            match = _MADE_BY.search(path.read_text()[:4000])
            return match["command"] if match else None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    return None


def without_force(command: str) -> list[str]:
    """``command``'s words without ``--force`` (a forced run and a plain rerun are the same command)."""
    try:
        words = shlex.split(command)
    except ValueError:
        words = command.split()
    return [w for w in words if w != FORCE_FLAG]


def refuse_overwrite(
    targets: Iterable[str | Path],
    command: str | None,
    force: bool = False,
    instead: str = "choose another --out",
    records: Iterable[str | Path] = (),
) -> None:
    """Raise :class:`OverwriteRefused` when a target exists that another command made, unless ``force``.

    :param targets: the files (or folders) the command is about to write.
    :param command: the command line about to write them (None: nothing may be replaced).
    :param force: the user passed ``--force``.
    :param instead: what else the user can do, for the message.
    :param records: the files that record who made the targets (default: each target records itself);
        a target is this command's own when every existing record names this command.
    """
    paths = [Path(t) for t in targets]
    dangling = [t for t in paths if t.is_symlink() and not t.exists()]
    if dangling:  # a link planted where a result goes would send the write elsewhere
        raise OverwriteRefused(
            f"refusing to write {dangling[0]}: it is a symbolic link to {os.readlink(dangling[0])}, which does not "
            f"exist; remove the link, or {instead}"
        )
    existing = [t for t in paths if t.exists()]
    if force or not existing:
        return
    makers = {recorded_command(r) for r in (records or existing) if Path(r).exists()}
    known = {m for m in makers if m is not None}
    if command is not None and makers and known == makers:
        if all(without_force(m) == without_force(command) for m in known):
            return  # the same command again: it writes the same results
    named = ", ".join(str(p) for p in existing[:4]) + (f" and {len(existing) - 4} more" if len(existing) > 4 else "")
    made = sorted(m for m in makers if m)
    by = f" (made by `{made[0]}`)" if len(made) == 1 else ""
    raise OverwriteRefused(f"refusing to replace {named}{by}: pass {FORCE_FLAG} to replace it, or {instead}")


def strict_json(value: Any, indent: int | None = 2) -> str:
    """``value`` as strict JSON (indented; ``indent=None``: on one line, for per-frame data): NaN and infinities
    become null, which every JSON reader takes."""
    return json.dumps(json_safe(value), indent=indent, allow_nan=False)


def json_safe(value: Any) -> Any:
    """``value`` with every non-finite float replaced by None (JSON has no NaN)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if hasattr(value, "item") and callable(value.item) and getattr(value, "shape", None) == ():
        return json_safe(value.item())  # a numpy scalar
    return value


#: What counts as the code that runs, for a stamp's "uncommitted changes" (results being written do not).
CODE_PATHS = ("hwround", "sb3_dA3C", "benchmarks", "examples", "studies", "pyproject.toml")


def git_commit() -> dict[str, Any]:
    """The commit of the code that runs, and whether the checkout's code (:data:`CODE_PATHS`) had uncommitted
    changes ("unknown" / None outside a git checkout, e.g. from an installed wheel)."""
    root = Path(__file__).resolve().parents[1]
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True)
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no", "--", *CODE_PATHS],
            cwd=root,
            capture_output=True,
            text=True,
            check=True,
        )
    except (OSError, subprocess.CalledProcessError):
        return {"git_commit": "unknown", "git_dirty": None}
    return {"git_commit": commit.stdout.strip(), "git_dirty": bool(dirty.stdout.strip())}


def provenance() -> dict[str, Any]:
    """The version and commit stamp of a results file: ``{"hwround": version, "git_commit": ..., "git_dirty": ...}``."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        installed = version("hwround")
    except PackageNotFoundError:
        installed = "unknown"
    return {"hwround": installed, **git_commit()}


def made_by(command: str, stamp: dict[str, Any] | None = None) -> str:
    """A Markdown report's first words: ``Made by `command` (hwround 0.1.0, commit 1a2b3c4)`` (what
    :func:`recorded_command` reads back, and the code that ran it)."""
    return f"Made by `{command}` ({provenance_line(stamp)})"


def provenance_line(stamp: dict[str, Any] | None = None) -> str:
    """The stamp as a Markdown line: ``hwround 0.1.0, commit 1a2b3c4 (uncommitted changes)``."""
    stamp = stamp if stamp is not None else provenance()
    commit = str(stamp["git_commit"])[:12]
    dirty = " (uncommitted changes)" if stamp["git_dirty"] else ""
    return f"hwround {stamp['hwround']}, commit {commit}{dirty}"


#: How a stamp reads in a report (what :func:`provenance_line` writes), to tell a stamped report from one without.
STAMP_PATTERN = re.compile(r"hwround \S+, commit \S+")


def stamp_markdown(text: str, stamp: dict[str, Any] | None = None) -> str:
    """``text`` (a Markdown report) with the version and commit that made it: as it is when it already carries a
    stamp (a :func:`made_by` line), else with one appended."""
    if STAMP_PATTERN.search(text):
        return text
    return f"{text.rstrip()}\n\n_{provenance_line(stamp)}_\n"


def stamp_record(record: dict[str, Any], stamp: dict[str, Any] | None = None) -> dict[str, Any]:
    """``record`` (a JSON result) with the version and commit that made it under ``made_by``, as
    the protocol's evaluation summaries carry it."""
    return {**record, "made_by": stamp if stamp is not None else provenance()}


def write_gzip(source: Path, target: Path) -> None:
    """Copy the file ``source`` to ``target`` gzip-compressed, byte for byte the same for the same content (no
    file name or time in the header), so a kept log that did not change leaves git's tree unchanged."""
    with Path(source).open("rb") as src, Path(target).open("wb") as raw:
        with gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0) as out:
            shutil.copyfileobj(src, out)


def open_text(path: Path) -> IO[str]:
    """Open ``path`` for reading text, or its compressed copy ``<path>.gz`` when only that exists (a kept run
    log: :func:`write_gzip`)."""
    path = Path(path)
    if path.exists():
        return path.open()
    compressed = path.with_name(path.name + ".gz")
    if compressed.exists():
        return gzip.open(compressed, "rt")
    raise FileNotFoundError(f"no file {path} (nor {compressed.name} beside it)")
