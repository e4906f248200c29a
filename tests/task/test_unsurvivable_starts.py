"""No start that no policy survives: over the first 300 of the protocol's episodes per level, an active that
always waits never crashes, and critical-gap acceptance never crashes in the first 2 s of an episode.

The episodes are cut short (a 4 s or 2 s available time): what an unsurvivable start does (an overlap, a
follower too close or too fast, a start too fast to stop at the line) happens in the first seconds. Before the
fairness fixes it happened in about 2 % of the episodes at high traffic, about 6 of the 300 checked here.
``benchmarks/unsurvivable_starts.py`` checks the protocol's full 3,000 per level;
``studies/rule_comparison/README.md#table1_train`` holds ``wait`` over the full available time (0 crashes in 9,000
episodes).
"""

import pytest

from hwround.evaluation import evaluate

pytestmark = pytest.mark.slow

#: The first episodes of each level's protocol seeds.
EPISODES = 300


@pytest.mark.parametrize("scenario", ["train", "campus"])
def test_an_active_that_always_waits_never_crashes(scenario):
    _summaries, records = evaluate(["wait"], scenario, EPISODES, progress=False, task={"time_limit": 4.0})
    assert len(records) == 3 * EPISODES
    crashes = [(r.level, r.episode) for r in records if r.outcome == "crash"]
    assert crashes == []


@pytest.mark.parametrize("scenario", ["train", "campus"])
def test_critical_gap_acceptance_never_crashes_in_the_first_two_seconds(scenario):
    _, records = evaluate(["gap:5"], scenario, EPISODES, progress=False, task={"time_limit": 2.0})
    assert len(records) == 3 * EPISODES
    assert [(r.level, r.episode) for r in records if r.outcome == "crash"] == []
