"""The active's output states and the accelerations they command (paper, section Output).

Deviation from the paper, for a physically drivable active: the speeds Permitted and Caution aim for are also
capped by the curve speed ``sqrt(a_lat / kappa)`` of the sharpest curve just ahead, as the passives' are. The
paper's target speeds (7-12 m/s here) on a ring of 14.5 m radius would mean up to 10 m/s^2 of lateral
acceleration, and an active that kept them rear-ended the ring traffic ahead (rule 25 m: 37 of 39 crashes at
high traffic). Above its cap a state brakes at ``d_max / 2``, as Caution does above half the target speed.
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np


class OutputState(IntEnum):
    """The maneuver planner's three predictions, as ``Discrete(3)`` actions."""

    PERMITTED = 0
    NOT_PERMITTED = 1
    CAUTION = 2


def curve_speed(curvature: float, lateral_acceleration: float) -> float:
    """The speed at which a curve of ``curvature`` (1/m) gives ``lateral_acceleration``: sqrt(a_lat / |kappa|)."""
    return math.sqrt(lateral_acceleration / abs(curvature)) if curvature else math.inf


def permitted_acceleration(
    speed: float,
    target_speed: float,
    a_max: float,
    d_max: float = 0.0,
    hysteresis: float = 0.0,
    speed_cap: float = math.inf,
) -> float:
    """Permitted: ``a_max`` until the target speed (or the curve's cap) is reached, then hold it; brake at
    ``d_max / 2`` when the cap is ``hysteresis`` or more below the speed."""
    limit = min(target_speed, speed_cap)
    if speed < limit:
        return a_max
    if speed > limit + hysteresis and limit < target_speed:
        return -d_max / 2.0
    return 0.0


def not_permitted_acceleration(speed: float, distance_to_stop_line: float, d_max: float) -> float:
    """Not Permitted: brake by ``min(d_max, d_stop_line)`` before the stop line, ``d_max`` beyond it.

    ``d_stop_line = v^2 / (2 d)`` is the constant deceleration that stops the car exactly at the line
    ``d`` metres ahead; a negative ``distance_to_stop_line`` means the line is behind.
    """
    if distance_to_stop_line <= 0.0:
        return -d_max if speed > 0.0 else 0.0
    d_stop_line = speed * speed / (2.0 * distance_to_stop_line)
    return -min(d_max, d_stop_line)


def caution_acceleration(
    speed: float, target_speed: float, a_max: float, d_max: float, hysteresis: float, speed_cap: float = math.inf
) -> float:
    """Caution: approach at no more than half the target speed (or the curve's cap), with the paper's
    hysteresis band h.

    a = a_max / 2 if v < limit;  -d_max / 2 if v > limit + h;  0 otherwise, with limit = min(target / 2, cap).
    """
    limit = min(target_speed / 2.0, speed_cap)
    if speed < limit:
        return a_max / 2.0
    if speed > limit + hysteresis:
        return -d_max / 2.0
    return 0.0


def command_acceleration(
    state: int,
    speed: float,
    target_speed: float,
    distance_to_stop_line: float,
    a_max: float,
    d_max: float,
    hysteresis: float,
    speed_cap: float = math.inf,
) -> float:
    """Acceleration (m/s^2) commanded by an output state; ``speed_cap`` is the curve speed just ahead."""
    state = OutputState(int(np.asarray(state)))
    if state is OutputState.PERMITTED:
        return permitted_acceleration(speed, target_speed, a_max, d_max, hysteresis, speed_cap)
    if state is OutputState.NOT_PERMITTED:
        return not_permitted_acceleration(speed, distance_to_stop_line, d_max)
    return caution_acceleration(speed, target_speed, a_max, d_max, hysteresis, speed_cap)
