"""The crash and time-over classes of benchmarks/crash_taxonomy.py on hand values, and its watcher on a few of the
protocol's episodes (the outcomes it counts are the protocol's)."""

import pytest

from benchmarks.crash_taxonomy import (
    CRASH_CLASSES,
    TIME_OVER_CLASSES,
    FailureWatcher,
    StepState,
    crash_class,
    time_over_class,
)
from hwround.evaluation.protocol import run_chunk

MOVING_PAST = StepState(time=10.0, speed=4.0, to_line=-3.0, leader_id=7)


@pytest.mark.parametrize(
    "before, partner, crossed_at, lag, crosses, expected",
    [
        (MOVING_PAST, 7, 9.0, 5.0, True, "rear-ended its leader past the line"),  # its leader, whatever else holds
        (StepState(5.0, 3.0, 4.0, 7), 7, None, None, False, "rear-ended its leader before the line"),
        (StepState(10.0, 0.2, -1.0, -1), 3, 9.0, 5.0, True, "hit while stopped past the line"),
        (MOVING_PAST, 3, 20.0, 1.0, True, "stuck, then forced"),  # crossed after half of the 28 s
        (MOVING_PAST, 3, 9.0, 3.5, True, "a passive's fault"),  # the circulating car was 3.5 s away
        (MOVING_PAST, 3, 9.0, 1.0, True, "entered ahead of a closing circulating vehicle"),
        (MOVING_PAST, 3, 9.0, 1.0, False, "other"),
    ],
)
def test_a_crash_is_classed_first_match_first(before, partner, crossed_at, lag, crosses, expected):
    assert crash_class(before, partner, crossed_at, lag, crosses, limit=28.0) == expected
    assert expected in CRASH_CLASSES


@pytest.mark.parametrize(
    "last, queued, expected",
    [
        (StepState(28.0, 0.0, 12.0, 4), True, "never reached its line, behind a queue"),
        (StepState(28.0, 0.0, 2.0, -1), False, "waited at the line"),
        (StepState(28.0, 6.0, -40.0, -1), False, "entered, moving at the end"),
        (StepState(28.0, 0.1, -20.0, 5), False, "entered, standing at the end"),
        (StepState(28.0, 6.0, 30.0, -1), False, "other"),
    ],
)
def test_a_time_over_is_classed_by_where_the_active_was(last, queued, expected):
    assert time_over_class(last, queued) == expected
    assert expected in TIME_OVER_CLASSES


def test_the_watcher_counts_the_protocols_outcomes_and_classes_every_failure():
    job = ("permitted", {"scenario": "train"}, "high", 2, 0, 6, 0, None)
    plain = run_chunk(job)
    watcher = FailureWatcher()
    watched = run_chunk(job, watcher)
    assert [r.outcome for r in watched] == [r.outcome for r in plain]  # watching changes nothing
    failed = [r for r in watched if r.outcome != "reach"]
    assert any(r.outcome == "crash" for r in failed)  # always Permitted crashes at high traffic
    assert sum(watcher.outcomes.values()) == 6 and len(watcher.failures) == len(failed)
    assert all(f.kind in CRASH_CLASSES + TIME_OVER_CLASSES for f in watcher.failures)


def test_the_report_names_its_command_and_counts_every_episode(tmp_path):
    from benchmarks.crash_taxonomy import main

    out = tmp_path / "taxonomy.md"
    main(["--policy", "permitted", "--episodes", "3", "--levels", "high", "--workers", "1", "--out", str(out)])
    text = out.read_text()
    assert "Made by `python -m benchmarks.crash_taxonomy --policy permitted" in text
    assert "|   all |        3 |" in text  # both tables count the 3 episodes
