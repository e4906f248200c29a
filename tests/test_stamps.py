"""Every kept result says which code made it: a report carries the version and commit (``hwround 0.1.0, commit
1a2b3c4``), a JSON result a ``made_by`` stamp, written by the helpers of :mod:`hwround.outputs`. The benchmark
reports made before results were stamped are listed in ``benchmarks/results/unstamped.txt`` (the studies' in
``studies/unstamped.txt``, checked by ``tests/studies/test_kept_studies.py``); a list only shrinks (a file remade
by its command gains its stamp and leaves it), and no new file may join it."""

import subprocess
from pathlib import Path

from hwround.outputs import stamp_markdown, stamp_record
from studies.kept import stamped

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
LEGACY = RESULTS / "unstamped.txt"
STAMP = {"hwround": "0.1.0", "git_commit": "1a2b3c4d5e6f7a8b", "git_dirty": False}


def listed(path: Path) -> set[str]:
    return {line for line in path.read_text().splitlines() if line and not line.startswith("#")}


def test_a_report_and_a_record_get_one_stamp():
    text = stamp_markdown("# Table\n\n| a |\n", STAMP)
    assert text == "# Table\n\n| a |\n\n_hwround 0.1.0, commit 1a2b3c4d5e6f_\n"
    assert stamp_markdown(text, STAMP) == text  # stamped once
    made = "# T\n\nMade by `hwround evaluate ...` (hwround 0.1.0, commit 1a2b3c4d5e6f).\n"
    assert stamp_markdown(made, STAMP) == made  # a made_by line is a stamp
    assert stamp_record({"x": 1}, STAMP) == {"x": 1, "made_by": STAMP}


def test_every_benchmark_report_is_stamped_or_listed_as_made_before_stamping():
    out = subprocess.run(["git", "ls-files", str(RESULTS)], cwd=ROOT, capture_output=True, text=True, check=True)
    files = [ROOT / p for p in out.stdout.split() if p.endswith((".md", ".json"))]
    assert len(files) >= 5, "git ls-files found the committed benchmark reports"
    unstamped = {p.name for p in files if not stamped(p.name, p.read_bytes())}
    legacy = listed(LEGACY)
    assert unstamped <= legacy, f"new reports without a stamp: {sorted(unstamped - legacy)}"
    assert legacy <= unstamped, f"remade or gone, so delete from {LEGACY.name}: {sorted(legacy - unstamped)}"
