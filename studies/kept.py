"""A study whose data are the files the library's own commands wrote (``hwround evaluate``'s tables, the sweeps'
CSV and plots, the benchmarks' reports, training runs' small files), kept as one archive
(``studies/<study>/data.tar.gz``, :mod:`studies.archive`), and whose report is made from that archive alone.

The report (``studies/<study>/README.md``) has, in order: what the study is (its package's docstring), the paper's
claims beside the figures measured here with each verdict computed (:class:`Claim`), the list of files with the
command each names and the code that made it, then every kept Markdown report in the study's order, its own title
one heading down (so ``README.md#<file stem>`` links to it). The plots beside those reports are copied out of the
archive next to the README, so that the reports' image links show them.

    python -m studies.<study>              # the report from data.tar.gz
    python -m studies.<study> --unpack     # the archive into out/studies/<study>/ (the working copy)
    python -m studies.<study> --pack       # the working copy into data.tar.gz, then the report

A new result joins a study by its command with ``--out out/studies/<study>`` (then ``--pack``).
"""

from __future__ import annotations

import argparse
import json
import re
import tarfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from hwround.outputs import STAMP_PATTERN, atomic_write_text, made_by
from hwround.reporting import table
from studies.archive import pack, unpack, unpacked

ROOT = Path(__file__).resolve().parents[1]
#: The files of a kept archive that the report shows as text (their own reports) and as pictures.
TEXT_SUFFIXES = (".md", ".txt")
PICTURE_SUFFIXES = (".png",)


class Members:
    """The files of a study's archive, read in memory (member name -> bytes)."""

    def __init__(self, archive: Path) -> None:
        self.files: dict[str, bytes] = {}
        if archive.is_file():
            with tarfile.open(archive, "r:gz") as tar:
                for info in tar.getmembers():
                    handle = tar.extractfile(info) if info.isfile() else None
                    if handle is not None:
                        self.files[info.name] = handle.read()

    def names(self) -> list[str]:
        return sorted(self.files)

    def text(self, name: str) -> str:
        return self.files[name].decode()

    def json(self, name: str) -> dict:
        return json.loads(self.files[name])

    def mean_row(self, stem: str, policy: str, level: str = "mean") -> dict | None:
        """The row of ``policy`` at ``level`` in the protocol result ``<stem>.json`` (``hwround evaluate``)."""
        name = f"{stem}.json"
        if name not in self.files:
            return None
        rows = self.json(name).get("summary", [])
        return next((r for r in rows if r["policy"] == policy and r["level"] == level), None)


#: A measurement of a claim on a study's files: (the figure here, as text; whether the claim holds, None when
#: the files lack what it needs).
Measure = Callable[[Members], tuple[str, bool | None]]


@dataclass(frozen=True)
class Claim:
    """One claim of the paper, stated as the paper states it, and measured here on the study's files."""

    what: str
    paper: str
    measure: Measure

    def row(self, members: Members) -> list[str]:
        here, holds = self.measure(members)
        verdict = "no data" if holds is None else ("holds" if holds else "does not hold")
        return [self.what, self.paper, here, verdict]


def outcome(stem: str, policy: str, key: str, paper: float, higher: bool, level: str = "mean") -> Measure:
    """The measure of "``policy`` scores ``paper`` on ``key``" (``reaches``, ``crashes``, ``time_overs``): it holds
    here when the measured share is at least (``higher``) or at most the paper's."""

    def measure(members: Members) -> tuple[str, bool | None]:
        row = members.mean_row(stem, policy, level)
        if row is None:
            return "-", None
        value = float(row[key])
        return f"{value:.3f} (`{stem}`, {policy})", value >= paper if higher else value <= paper

    return measure


def above(first: tuple[str, str], second: tuple[str, str], key: str = "reaches") -> Measure:
    """The measure of "the first (stem, policy) scores above the second on ``key``" (a comparison the paper makes
    between two of its rows), on the mean over the levels."""

    def measure(members: Members) -> tuple[str, bool | None]:
        a, b = members.mean_row(*first), members.mean_row(*second)
        if a is None or b is None:
            return "-", None
        return f"{a[key]:.3f} against {b[key]:.3f} ({first[1]} / {second[1]})", float(a[key]) > float(b[key])

    return measure


@dataclass(frozen=True)
class KeptStudy:
    """A study kept as an archive of the library's own outputs.

    :param name: the package's name (``studies/<name>/``).
    :param title: the report's title.
    :param order: the Markdown reports (member names) first in the report, in this order; the others follow sorted.
    :param claims: the paper's claims this study measures (none for studies beyond the paper).
    """

    name: str
    title: str
    order: Sequence[str] = ()
    claims: Sequence[Claim] = field(default_factory=tuple)

    @property
    def folder(self) -> Path:
        return ROOT / "studies" / self.name

    @property
    def archive(self) -> Path:
        return self.folder / "data.tar.gz"

    @property
    def data(self) -> str:
        """The working copy (relative to the project's root, as the commands name it)."""
        return f"out/studies/{self.name}"

    def command(self) -> str:
        return f"python -m studies.{self.name}"

    def members(self) -> Members:
        return Members(self.archive)

    def result(self, name: str, *elsewhere: KeptStudy) -> Path:
        """The kept file ``name`` in this study's working copy, else in the first of ``elsewhere`` that keeps it
        (its working copy unpacked from its archive if need be); this study's path when none does."""
        own = ROOT / self.data / name
        for other in elsewhere if not own.exists() else ():
            path = unpacked(other.archive, ROOT / other.data) / name
            if path.exists():
                return path
        return own

    def intro(self) -> str:
        import importlib

        doc = importlib.import_module(f"studies.{self.name}").__doc__ or ""
        return " ".join(doc.split()).replace("``", "`")

    def reports(self, members: Members) -> list[str]:
        """The kept reports, in the study's order, then the rest by name (run data under ``runs/`` left out)."""
        texts = [n for n in members.names() if n.endswith(TEXT_SUFFIXES) and not n.startswith("runs/")]
        first = [n for n in self.order if n in texts]
        return first + [n for n in texts if n not in first]

    def report(self, members: Members | None = None) -> str:
        """The report's Markdown, from the archive's files only."""
        members = members or self.members()
        lines = [f"# {self.title}", "", f"{made_by(self.command())}. {self.intro()}", ""]
        lines += [
            f"The data: `data.tar.gz`, {len(members.files)} files (`{self.command()} --unpack` puts them in "
            f"`{self.data}/`). A result joins by its command with `--out {self.data}`, then `{self.command()} --pack` "
            "packs them and writes this report again.",
            "",
        ]
        if self.claims:
            rows = [c.row(members) for c in self.claims]
            lines += ["## The paper's claims, here", "", table(["claim", "paper", "here", "verdict"], rows), ""]
        lines += ["## Files", "", table(["file", "made by", "code"], file_rows(members, self.reports(members))), ""]
        for name in self.reports(members):
            lines += [f"## {anchor(name)}", "", demoted(members.text(name)), ""]
        return "\n".join(lines).rstrip() + "\n"

    def write(self) -> list[Path]:
        """The report and the pictures beside it (those of the archive's top level and report folders)."""
        members = self.members()
        written = [atomic_write_text(self.folder / "README.md", self.report(members))]
        for name in members.names():
            if name.endswith(PICTURE_SUFFIXES) and not name.startswith("runs/"):
                path = self.folder / name
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_bytes(members.files[name])
                written.append(path)
        return written

    def main(self, argv: list[str] | None = None) -> int:
        parser = argparse.ArgumentParser(prog=self.command(), description=self.title)
        group = parser.add_mutually_exclusive_group()
        group.add_argument("--unpack", action="store_true", help=f"the archive into {self.data}/ (replacing it)")
        group.add_argument("--pack", action="store_true", help=f"{self.data}/ into the archive, then the report")
        args = parser.parse_args(argv)
        data = ROOT / self.data
        if args.unpack:
            print(f"unpacked into {unpack(self.archive, data)}")
            return 0
        if args.pack:
            if not data.is_dir():
                parser.error(f"no working copy at {self.data}: run {self.command()} --unpack first")
            pack(data, self.archive)
        for path in self.write():
            print(f"wrote {path.relative_to(ROOT)}")
        return 0


def anchor(name: str) -> str:
    """A report's heading in the study's README: its member name without the suffix, folders joined by ``-``
    (``table1_train``, ``replay_own_map-replay``), which is also its link's fragment."""
    return re.sub(r"\.(md|txt)$", "", name).replace("/", "-")


def demoted(text: str) -> str:
    """A kept report inside the study's README: its title line dropped (the section heading names the file), every
    other heading one level down. A report that is a bare table (``.txt``) stays as it is."""
    lines = text.strip().split("\n")
    if lines and lines[0].startswith("# "):
        lines = lines[1:]
    out, fenced = [], False
    for line in lines:
        fenced ^= line.startswith("```")
        out.append(f"#{line}" if not fenced and re.match(r"#+ ", line) else line)
    return "\n".join(out).strip()


def made_by_of(text: str) -> tuple[str, str]:
    """(the command a report names, the code that made it) read from its first lines; ``-`` where it names none."""
    command = re.search(r"[Mm]ade by `([^`]+)`", text)
    stamp = STAMP_PATTERN.search(text)
    code = stamp.group(0).rstrip(").,_") if stamp else "before stamping"
    return (f"`{command.group(1)}`" if command else "-", code)


def file_rows(members: Members, reports: list[str]) -> list[list[str]]:
    rows = [[f"[{n}](#{anchor(n).lower()})", *made_by_of(members.text(n))] for n in reports]
    others = [n for n in members.names() if n not in reports]
    runs = sorted({n.split("/")[1] for n in others if n.startswith("runs/") and n.count("/") >= 2})
    rest = [n for n in others if not n.startswith("runs/")]
    if rest:
        kinds = sorted({Path(n).suffix.lstrip(".").upper() or "other" for n in rest})
        counts = ", ".join(f"{sum(Path(n).suffix.lstrip('.').upper() == k for n in rest)} {k}" for k in kinds)
        rows.append([f"{len(rest)} more ({counts}): the reports' data, plots and videos", "the same commands", "-"])
    if runs:
        rows.append([f"`runs/`: {', '.join(runs)}", "each run's `meta.json` names its command and commits", "-"])
    return rows


def stamped(name: str, data: bytes) -> bool:
    """Whether a kept file says which code made it (a report's stamp, a JSON record's ``made_by`` or commits)."""
    text = data.decode()
    if name.endswith(".json"):
        return "made_by" in json.loads(text) or '"git_commit"' in text
    return bool(STAMP_PATTERN.search(text))
