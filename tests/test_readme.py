"""The README's and the docs' Python examples run as written: each ```python block is a script, run from an
empty folder; the README stays short."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PAGES = [README, *sorted((ROOT / "docs").glob("*.md"))]
BLOCKS = [
    (page.relative_to(ROOT).as_posix(), k, block)
    for page in PAGES
    for k, block in enumerate(re.findall(r"```python\n(.*?)```", page.read_text(), flags=re.S))
]


def test_the_readme_is_short_and_has_python_examples():
    assert len(README.read_text().splitlines()) <= 200
    assert sum(1 for page, _, _ in BLOCKS if page == "README.md") >= 2 and len(BLOCKS) >= 4


def test_every_docs_page_is_linked_from_the_readme():
    text = README.read_text()
    assert [p.name for p in PAGES[1:] if f"(docs/{p.name})" not in text] == []


def _marks(block: str) -> list:
    # An example that starts Ray runs in the suite's Ray tier (its workers are niced: they starve beside busy tests).
    return [pytest.mark.ray] if 'backend="ray"' in block else []


@pytest.mark.parametrize(
    "page, index, block",
    [pytest.param(p, k, b, marks=_marks(b), id=f"{p}-{k}") for p, k, b in BLOCKS],
)
def test_readme_example_runs(tmp_path, page, index, block):
    script = tmp_path / f"example_{index}.py"
    script.write_text(block)
    result = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, f"{page} example {index} failed:\n{block}\n{result.stderr[-3000:]}"
