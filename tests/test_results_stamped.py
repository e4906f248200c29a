"""Every result file says which code made it: a report carries the version and commit (``hwround 0.1.0, commit
1a2b3c4``), a JSON result a ``made_by`` stamp, written by the helpers of :mod:`hwround.outputs`. The files made
before results were stamped are listed in ``results/unstamped.txt``; the list only shrinks (a file remade by its
command gains its stamp and leaves it), and no new file may join it."""

import json
import subprocess
from pathlib import Path

from hwround.outputs import STAMP_PATTERN, stamp_markdown, stamp_record

ROOT = Path(__file__).resolve().parents[1]
LEGACY = ROOT / "results" / "unstamped.txt"
STAMP = {"hwround": "0.1.0", "git_commit": "1a2b3c4d5e6f7a8b", "git_dirty": False}


def is_stamped(path: Path) -> bool:
    text = path.read_text()
    if path.suffix == ".json":
        return "made_by" in json.loads(text) or '"git_commit"' in text  # a run's own record names its commits
    return bool(STAMP_PATTERN.search(text))


def result_files() -> list[Path]:
    """The committed reports and JSON results (not the kept run data under ``runs/``, whose ``meta.json`` records
    the commits that trained it)."""
    listed = subprocess.run(["git", "ls-files", "results"], cwd=ROOT, capture_output=True, text=True, check=True)
    paths = [Path(p) for p in listed.stdout.split()]
    return [p for p in paths if p.suffix in (".md", ".json") and "runs" not in p.parts]


def test_a_report_and_a_record_get_one_stamp():
    text = stamp_markdown("# Table\n\n| a |\n", STAMP)
    assert text == "# Table\n\n| a |\n\n_hwround 0.1.0, commit 1a2b3c4d5e6f_\n"
    assert stamp_markdown(text, STAMP) == text  # stamped once
    made = "# T\n\nMade by `hwround evaluate ...` (hwround 0.1.0, commit 1a2b3c4d5e6f).\n"
    assert stamp_markdown(made, STAMP) == made  # a made_by line is a stamp
    assert stamp_record({"x": 1}, STAMP) == {"x": 1, "made_by": STAMP}


def test_every_result_file_is_stamped_or_listed_as_made_before_stamping():
    files = result_files()
    assert len(files) > 50, "git ls-files found the committed results"
    legacy = {line for line in LEGACY.read_text().splitlines() if line and not line.startswith("#")}
    unstamped = {str(p) for p in files if not is_stamped(ROOT / p)}
    assert unstamped <= legacy, f"new result files without a stamp: {sorted(unstamped - legacy)}"
    assert legacy <= unstamped, f"remade or gone, so delete from {LEGACY.name}: {sorted(legacy - unstamped)}"
