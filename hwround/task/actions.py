"""The active's output states and the accelerations they command (paper, section Output)."""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class OutputState(IntEnum):
    """The maneuver planner's three predictions, as ``Discrete(3)`` actions."""

    PERMITTED = 0
    NOT_PERMITTED = 1
    CAUTION = 2


def permitted_acceleration(speed: float, target_speed: float, a_max: float) -> float:
    """Permitted: ``a_max`` until the target speed is reached, then hold it."""
    return a_max if speed < target_speed else 0.0


def not_permitted_acceleration(speed: float, distance_to_stop_line: float, d_max: float) -> float:
    """Not Permitted: brake by ``min(d_max, d_stop_line)`` before the stop line, ``d_max`` beyond it.

    ``d_stop_line = v^2 / (2 d)`` is the constant deceleration that stops the car exactly at the line
    ``d`` metres ahead; a negative ``distance_to_stop_line`` means the line is behind.
    """
    if distance_to_stop_line <= 0.0:
        return -d_max if speed > 0.0 else 0.0
    d_stop_line = speed * speed / (2.0 * distance_to_stop_line)
    return -min(d_max, d_stop_line)


def caution_acceleration(speed: float, target_speed: float, a_max: float, d_max: float, hysteresis: float) -> float:
    """Caution: approach at no more than half the target speed, with the paper's hysteresis band h.

    a = a_max / 2 if v < target / 2;  -d_max / 2 if v > target / 2 + h;  0 otherwise.
    """
    half = target_speed / 2.0
    if speed < half:
        return a_max / 2.0
    if speed > half + hysteresis:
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
) -> float:
    """Acceleration (m/s^2) commanded by an output state."""
    state = OutputState(int(np.asarray(state)))
    if state is OutputState.PERMITTED:
        return permitted_acceleration(speed, target_speed, a_max)
    if state is OutputState.NOT_PERMITTED:
        return not_permitted_acceleration(speed, distance_to_stop_line, d_max)
    return caution_acceleration(speed, target_speed, a_max, d_max, hysteresis)
