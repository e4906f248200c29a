"""The studies' index (``python -m studies.summary``): every study package with its report, and the committed
index is what the command makes now."""

from pathlib import Path

from studies.summary import STUDIES, index, study_rows


def test_the_index_lists_every_study_package_with_its_report():
    packages = sorted(p.name for p in STUDIES.iterdir() if (p / "__init__.py").is_file())
    rows = study_rows()
    assert [r[0] for r in rows] == [f"`{name}/`" for name in packages]
    assert all(r[2] == f"[{name}/README.md]({name}/README.md)" for r, name in zip(rows, packages, strict=True))


def test_the_committed_index_is_current():
    committed = (Path(STUDIES) / "README.md").read_text().split("\n")
    made = index().split("\n")
    assert made[:2] == committed[:2] and made[3:] == committed[3:]  # all but the Made-by line's commit
