"""What drivers do at a roundabout, measured the same way on recorded and on simulated tracks, so that the
passives can be compared with (and calibrated to) real drivers on the same map.

Every measure reads tracks put on routes (:func:`~hwround.replay.replay.match_tracks`): a recording's, or the
simulator's own passives recorded as tracks (:func:`~hwround.replay.replay.record_tracks`), so one definition
serves both sides. The measures (seconds, m/s):

* **follow-up headway**: at each entry, the time between two vehicles crossing the yield line one after the other
  where the second was queued (within :data:`QUEUE_DISTANCE` of the line at under :data:`QUEUE_SPEED`) when the
  first crossed — the HCM's follow-up headway;
* **approach speed**: a vehicle's speed when its front is :data:`APPROACH_AT` before its line, with no vehicle of
  its recording ahead on its approach within :data:`FREE_AHEAD` (free, not queued);
* **ring speed**: its speed :data:`RING_AT` past its merge point (it circulates there on every route that does
  not leave at once);
* **entry time**: the time from its front :data:`APPROACH_AT` before its line until it crosses it (the delay of
  the entry with the drive of those metres).

:func:`ks_two_sample` is the distance between two samples' distributions (two-sample Kolmogorov-Smirnov).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hwround.replay.replay import RecordedVehicle
from hwround.scenarios import Roundabout

#: A vehicle is queued behind one crossing its line when it is this close (m, front to line) and this slow (m/s).
QUEUE_DISTANCE, QUEUE_SPEED = 15.0, 3.0
#: Follow-up headways longer than this (s) are two arrivals, not a queue discharging.
MAX_HEADWAY = 10.0
#: Where an approach speed is read (m before the line) and how far ahead (m) the approach must be free.
APPROACH_AT, FREE_AHEAD = 30.0, 40.0
#: Where a ring speed is read (m past the merge point).
RING_AT = 10.0
#: The measures, in the order a table lists them.
MEASURES = ("follow-up headway (s)", "approach speed (m/s)", "ring speed (m/s)", "entry time (s)")


def _front(rv: RecordedVehicle) -> np.ndarray:
    return rv.s + rv.track.length / 2


def _time_at(rv: RecordedVehicle, s_front: float) -> float | None:
    """When the front of ``rv`` passes arc length ``s_front`` of its route (None: not while recorded)."""
    front = _front(rv)
    if not front[0] <= s_front <= front[-1]:
        return None
    k = int(np.searchsorted(np.maximum.accumulate(front), s_front))
    k = min(max(k, 1), len(front) - 1)
    span = front[k] - front[k - 1]
    w = 0.0 if span <= 0 else (s_front - front[k - 1]) / span
    return float(rv.track.t[k - 1] + w * (rv.track.t[k] - rv.track.t[k - 1]))


def follow_up_headways(roundabout: Roundabout, recorded: Sequence[RecordedVehicle]) -> np.ndarray:
    """Every follow-up headway of the recordings (see the module's docstring)."""
    crossings: dict[tuple[str, int], list[tuple[float, int]]] = {}
    for k, rv in enumerate(recorded):
        route = roundabout.routes[rv.route]
        t = _time_at(rv, route.stop_s)
        if t is not None:
            crossings.setdefault((rv.track.recording, route.entry), []).append((t, k))
    out = []
    for events in crossings.values():
        events.sort()
        for (t0, _), (t1, k1) in itertools.pairwise(events):
            follower = recorded[k1]
            if not follower.track.present(t0) or t1 - t0 > MAX_HEADWAY:
                continue
            s, v = follower.progress_at(t0)
            to_line = roundabout.routes[follower.route].stop_s - (s + follower.track.length / 2)
            if 0 < to_line <= QUEUE_DISTANCE and v <= QUEUE_SPEED:
                out.append(t1 - t0)
    return np.array(out)


def approach_speeds(roundabout: Roundabout, recorded: Sequence[RecordedVehicle]) -> np.ndarray:
    """Every free approach speed of the recordings (see the module's docstring)."""
    by_entry: dict[tuple[str, int], list[int]] = {}
    for k, rv in enumerate(recorded):
        by_entry.setdefault((rv.track.recording, roundabout.routes[rv.route].entry), []).append(k)
    out = []
    for k, rv in enumerate(recorded):
        route = roundabout.routes[rv.route]
        at = route.stop_s - APPROACH_AT
        t = _time_at(rv, at)
        if t is None:
            continue
        free = True
        for j in by_entry[rv.track.recording, route.entry]:
            other = recorded[j]
            if j != k and other.track.present(t):
                rear = other.progress_at(t)[0] - other.track.length / 2
                free &= not (at < rear <= at + FREE_AHEAD)
        if free:
            out.append(rv.progress_at(t)[1])
    return np.array(out)


def ring_speeds(roundabout: Roundabout, recorded: Sequence[RecordedVehicle]) -> np.ndarray:
    """Every vehicle's speed :data:`RING_AT` past its merge point (see the module's docstring)."""
    out = []
    for rv in recorded:
        t = _time_at(rv, roundabout.routes[rv.route].merge_s + RING_AT)
        if t is not None:
            out.append(rv.progress_at(t)[1])
    return np.array(out)


def entry_times(roundabout: Roundabout, recorded: Sequence[RecordedVehicle]) -> np.ndarray:
    """Every vehicle's time from :data:`APPROACH_AT` before its line to the line (see the module's docstring)."""
    out = []
    for rv in recorded:
        route = roundabout.routes[rv.route]
        start, end = _time_at(rv, route.stop_s - APPROACH_AT), _time_at(rv, route.stop_s)
        if start is not None and end is not None:
            out.append(end - start)
    return np.array(out)


def measure(roundabout: Roundabout, recorded: Sequence[RecordedVehicle]) -> dict[str, np.ndarray]:
    """Every measure of :data:`MEASURES` on ``recorded``."""
    return dict(
        zip(
            MEASURES,
            (
                follow_up_headways(roundabout, recorded),
                approach_speeds(roundabout, recorded),
                ring_speeds(roundabout, recorded),
                entry_times(roundabout, recorded),
            ),
        )
    )


@dataclass(frozen=True)
class KSResult:
    """Two samples' Kolmogorov-Smirnov distance and its asymptotic p-value."""

    distance: float  # the largest gap between the two empirical distribution functions, in [0, 1]
    p_value: float
    n: int
    m: int


def ks_two_sample(a: np.ndarray, b: np.ndarray) -> KSResult:
    """The two-sample Kolmogorov-Smirnov statistic D = sup |F_a - F_b| and its asymptotic p-value
    (Kolmogorov's series at sqrt(n m / (n + m)) D, with Stephens' small-sample correction).

    :raises ValueError: an empty sample.
    """
    a, b = np.sort(np.asarray(a, float)), np.sort(np.asarray(b, float))
    if not len(a) or not len(b):
        raise ValueError("a two-sample KS test needs two non-empty samples")
    grid = np.concatenate([a, b])
    d = float(np.abs(np.searchsorted(a, grid, "right") / len(a) - np.searchsorted(b, grid, "right") / len(b)).max())
    en = math.sqrt(len(a) * len(b) / (len(a) + len(b)))
    lam = (en + 0.12 + 0.11 / en) * d
    p = 2.0 * sum((-1) ** (k - 1) * math.exp(-2.0 * k * k * lam * lam) for k in range(1, 101)) if lam > 0 else 1.0
    return KSResult(d, float(min(1.0, max(0.0, p))), len(a), len(b))
