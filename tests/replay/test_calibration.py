"""The measures of what drivers do (hwround.replay.calibration) on hand-made tracks, and the two-sample KS
distance on hand values."""

import numpy as np
import pytest

from hwround.replay import Track, match_tracks
from hwround.replay.calibration import (
    APPROACH_AT,
    approach_speeds,
    entry_times,
    follow_up_headways,
    ks_two_sample,
    ring_speeds,
)
from hwround.scenarios import make_scenario


@pytest.fixture(scope="module")
def train():
    return make_scenario("train")


def _track(roundabout, tid, s, t, length=4.5):
    route = roundabout.route(0, 1)
    xy, heading = route.path.points(s), route.path.headings(s)
    v = np.gradient(s, t)
    return Track(tid, "car", t, xy, np.stack([v * np.cos(heading), v * np.sin(heading)], axis=1), heading, length, 1.8)


def test_a_queue_discharging_gives_its_follow_up_headway(train):
    """The first stands 0.5 m before the line until 5 s, the second queued 7.5 m before it; both go at 1.5 m/s^2,
    the second at 7.5 s: the headway is between their crossings of the line."""
    route = train.route(0, 1)
    t = np.round(np.arange(0.0, 20.0, 0.1), 1)
    line = route.stop_s - 2.25 - 0.5  # front 0.5 m before the line
    first = np.where(t < 5.0, line, line + 0.75 * (t - 5.0) ** 2)
    second = np.where(t < 7.5, line - 7.0, line - 7.0 + 0.75 * (t - 7.5) ** 2)
    recorded = match_tracks(train, [_track(train, 1, first, t), _track(train, 2, second, t)])
    gaps = follow_up_headways(train, recorded)
    crossings = (5.0 + np.sqrt(0.5 / 0.75), 7.5 + np.sqrt(7.5 / 0.75))
    assert len(gaps) == 1 and gaps[0] == pytest.approx(crossings[1] - crossings[0], abs=0.05)


def test_free_speeds_and_the_entry_time_on_a_car_that_never_stops(train):
    route = train.route(0, 1)
    t = np.round(np.arange(0.0, 30.0, 0.1), 1)
    s = 5.0 + 8.0 * t  # 8 m/s all along
    s = s[s < route.length - 5.0]
    t = t[: len(s)]
    recorded = match_tracks(train, [_track(train, 1, s, t)])
    assert approach_speeds(train, recorded) == pytest.approx([8.0], abs=0.05)
    assert ring_speeds(train, recorded) == pytest.approx([8.0], abs=0.05)
    assert entry_times(train, recorded) == pytest.approx([APPROACH_AT / 8.0], abs=0.02)
    assert follow_up_headways(train, recorded).size == 0


def test_ks_distance_hand_values():
    same = ks_two_sample([1, 2, 3, 4], [1, 2, 3, 4])
    assert (same.distance, same.p_value) == (0.0, 1.0)
    assert ks_two_sample([1, 2, 3, 4], [3, 4, 5, 6]).distance == 0.5
    apart = ks_two_sample(np.arange(50), np.arange(50) + 100)
    assert apart.distance == 1.0 and apart.p_value < 1e-6
    # The same shift is more surely a difference with more samples.
    small, large = ks_two_sample(np.arange(20), np.arange(20) + 5), ks_two_sample(np.arange(200), np.arange(200) + 50)
    assert small.distance == pytest.approx(0.25) and large.distance == pytest.approx(0.25)
    assert large.p_value < small.p_value
    with pytest.raises(ValueError, match="non-empty"):
        ks_two_sample([], [1.0])
