"""The studies kept as archives of the library's outputs (:mod:`studies.kept`): each committed report is what its
command makes from the committed archive, the paper's claims are measured from the files (a verdict follows the
figure, none is written by hand), and every kept report and record is stamped or listed as made before stamping."""

import csv
import io
import json

import numpy as np
import pytest

from studies.aggressiveness_sweep import slope
from studies.kept import Claim, KeptStudy, Members, above, anchor, demoted, outcome, stamped
from studies.summary import ROOT, kept_studies

STUDIES = kept_studies()


def test_the_kept_studies_are_found():
    names = {s.name for s in STUDIES}
    assert {"rule_comparison", "unseen_roundabout", "noise_curriculum", "human_decisions"} <= names


@pytest.mark.parametrize("study", STUDIES, ids=lambda s: s.name)
def test_the_committed_report_is_what_the_archive_makes(study: KeptStudy):
    made = study.report().split("\n")
    committed = (study.folder / "README.md").read_text().split("\n")
    assert made[:2] == committed[:2] and made[3:] == committed[3:]  # all but the Made-by line's commit
    members = study.members()
    for name in members.names():
        if name.endswith(".png") and not name.startswith("runs/"):
            assert (study.folder / name).read_bytes() == members.files[name], name


def test_every_kept_report_is_stamped_or_listed_as_made_before_stamping():
    legacy = {line for line in (ROOT / "studies" / "unstamped.txt").read_text().splitlines() if line[:1] != "#"}
    unstamped = {
        f"{study.name}/{name}"
        for study in STUDIES
        for name, data in study.members().files.items()
        if name.endswith((".md", ".json")) and not name.startswith("runs/") and not stamped(name, data)
    }
    assert unstamped <= legacy, f"new kept files without a stamp: {sorted(unstamped - legacy)}"
    assert legacy <= unstamped, f"remade or gone, so delete from unstamped.txt: {sorted(legacy - unstamped)}"


def members_of(files: dict[str, str]) -> Members:
    members = Members(ROOT / "no such archive")
    members.files = {k: v.encode() for k, v in files.items()}
    return members


def protocol(policy: str, reaches: float, crashes: float) -> str:
    row = {"policy": policy, "level": "mean", "reaches": reaches, "crashes": crashes, "time_overs": 0.0}
    return json.dumps({"summary": [row]})


def test_a_claim_is_judged_from_the_figure_measured():
    members = members_of({"t.json": protocol("agent", 0.95, 0.02) + "", "u.json": protocol("rule", 0.9, 0.1)})
    at_least = Claim("reach", "0.989", outcome("t", "agent", "reaches", 0.989, higher=True))
    assert at_least.row(members) == ["reach", "0.989", "0.950 (`t`, agent)", "does not hold"]
    at_most = Claim("crashes", "0.05", outcome("t", "agent", "crashes", 0.05, higher=False))
    assert at_most.row(members)[-1] == "holds"
    assert Claim("x", "-", above(("t", "agent"), ("u", "rule"))).row(members)[-1] == "holds"
    assert Claim("x", "-", above(("u", "rule"), ("t", "agent"))).row(members)[-1] == "does not hold"
    assert Claim("x", "-", outcome("missing", "agent", "reaches", 0.5, higher=True)).row(members)[-1] == "no data"


def test_a_trend_counts_only_beyond_two_standard_errors():
    x = [-1.0, 0.0, 1.0, 2.0]
    b, se = slope(np.array(x), np.array([1.0, 2.0, 3.0, 4.01]))
    assert b == pytest.approx(1.0, abs=0.01) and se < 0.01
    from studies.aggressiveness_sweep import _trend

    rows = [{"aggressiveness": a, "mean_speed": 5 + 0.01 * (-1) ** k} for k, a in enumerate(x)]  # flat, noisy
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=["aggressiveness", "mean_speed"])
    writer.writeheader()
    writer.writerows(rows)
    members = members_of({"s.csv": buffer.getvalue()})
    assert _trend("s", "mean_speed", rising=True)(members)[1] is False


def test_a_kept_report_sits_one_heading_down_under_its_file_name():
    assert anchor("replay_own_map/replay.md") == "replay_own_map-replay"
    text = "# Title\n\nMade by `x`.\n\n## Per level\n\n```\n# not a heading\n```\n"
    assert demoted(text) == "Made by `x`.\n\n### Per level\n\n```\n# not a heading\n```"


def test_a_kept_file_is_found_in_the_study_then_in_the_studies_that_keep_it(tmp_path, monkeypatch):
    import studies.kept as kept
    from studies.archive import pack

    monkeypatch.setattr(kept, "ROOT", tmp_path)
    own, other = KeptStudy("own", "Own"), KeptStudy("other", "Other")
    source = tmp_path / "source"
    source.mkdir()
    (source / "t.json").write_text("{}")
    (tmp_path / "studies" / "other").mkdir(parents=True)
    pack(source, other.archive)  # kept only in the other study's archive
    assert own.result("t.json", other) == tmp_path / "out" / "studies" / "other" / "t.json"  # unpacked there
    assert own.result("t.json", other).read_text() == "{}"
    assert own.result("none.json", other) == tmp_path / "out" / "studies" / "own" / "none.json"  # nowhere: its own
    (tmp_path / "out" / "studies" / "own").mkdir(parents=True)
    (tmp_path / "out" / "studies" / "own" / "t.json").write_text("[]")
    assert own.result("t.json", other).read_text() == "[]"  # the study's own first
