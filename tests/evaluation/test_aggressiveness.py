"""The aggressiveness experiment (hwround aggressiveness): the paper's values, one row per value, files."""

import csv

from hwround.cli import main
from hwround.evaluation.aggressiveness import PAPER_VALUES


def test_the_papers_values():
    assert PAPER_VALUES[0] == -1.0 and PAPER_VALUES[-1] == 2.0 and len(PAPER_VALUES) == 13
    assert PAPER_VALUES[5] == 0.25


def test_a_sweep_writes_a_table_a_csv_and_a_plot(tmp_path, capsys):
    args = ["aggressiveness", "--policy", "permitted", "--values", "-1", "1.5", "--episodes", "2"]
    args += ["--levels", "low", "--workers", "1", "--out", str(tmp_path), "--name", "sweep"]
    assert main(args) == 0
    with (tmp_path / "sweep.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["aggressiveness"]) for r in rows] == [-1.0, 1.5]
    assert all(int(r["episodes"]) == 2 and float(r["share_permitted"]) == 1.0 for r in rows)
    assert (tmp_path / "sweep.png").stat().st_size > 1000
    assert "Made by `hwround aggressiveness --policy permitted" in (tmp_path / "sweep.md").read_text()
    assert "wrote" in capsys.readouterr().out
