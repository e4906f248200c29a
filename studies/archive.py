"""A study's run data as one archive in git (``studies/<study>/data.tar.gz``), worked on unpacked in a folder git
ignores: the kept small files of hundreds of runs are one tracked file, and a study grown over several sessions
packs what it added.

The archive is deterministic (members sorted, times and owners zeroed), so packing unchanged data gives the same
bytes; unpacking refuses members that would land outside the folder (tarfile's ``data`` filter).
"""

from __future__ import annotations

import gzip
import io
import shutil
import tarfile
from pathlib import Path

from hwround.outputs import atomic_file


def pack(folder: Path, archive: Path) -> Path:
    """Write every file under ``folder`` into the gzip tar ``archive`` (names relative to ``folder``), atomically."""
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w", format=tarfile.PAX_FORMAT) as tar:
        for path in sorted(p for p in folder.rglob("*") if p.is_file()):
            info = tarfile.TarInfo(path.relative_to(folder).as_posix())
            info.size, info.mtime, info.mode = path.stat().st_size, 0, 0o644
            with path.open("rb") as fh:
                tar.addfile(info, fh)
    with atomic_file(archive, "wb") as out:
        out.write(gzip.compress(buffer.getvalue(), mtime=0))
    return archive


def unpack(archive: Path, folder: Path) -> Path:
    """``archive``'s files into ``folder`` (made afresh: what was there is replaced)."""
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    with tarfile.open(archive, "r:gz") as tar:
        tar.extractall(folder, filter="data")
    return folder


def unpacked(archive: Path, folder: Path) -> Path:
    """``folder``, unpacked from ``archive`` unless it is there already (a study's working copy goes on from where
    it was; the archive is what is committed)."""
    if not folder.is_dir() and archive.is_file():
        unpack(archive, folder)
    folder.mkdir(parents=True, exist_ok=True)
    return folder
