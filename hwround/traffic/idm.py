"""Car-following, curve-speed and integration rules: small pure functions (vectorized numpy, or compiled with
numba where the simulator's kernels call them vehicle by vehicle: :func:`ballistic_rule`).

IDM: Treiber, Hennecke & Helbing (2000), "Congested traffic states in empirical observations and microscopic
simulations", Phys. Rev. E 62, eq. (1)-(2).
"""

from __future__ import annotations

import numpy as np
from numba import njit


def idm_acceleration(
    speed: np.ndarray,
    desired_speed: np.ndarray,
    gap: np.ndarray,
    approach_rate: np.ndarray,
    max_acceleration: np.ndarray,
    comfort_deceleration: np.ndarray,
    time_headway: np.ndarray,
    min_gap: np.ndarray,
    delta: float,
) -> np.ndarray:
    """Intelligent Driver Model acceleration (m/s^2).

    a = a_max * [1 - (v / v0)^delta - (s* / s)^2],   s* = s0 + max(0, v*T + v*dv / (2*sqrt(a_max*b)))

    ``gap`` is the bumper-to-bumper distance ``s`` to the leader (``inf`` when there is none),
    ``approach_rate`` is ``dv = v - v_leader``. A gap at or below zero yields ``-inf`` (brake as hard as possible);
    the caller clips to the physical limit.
    """
    free = (speed / desired_speed) ** delta
    dynamic = speed * time_headway + speed * approach_rate / (2.0 * np.sqrt(max_acceleration * comfort_deceleration))
    s_star = min_gap + np.maximum(dynamic, 0.0)
    interaction = np.where(gap > 0.0, (s_star / np.maximum(gap, 1e-12)) ** 2, np.inf)
    return max_acceleration * (1.0 - free - interaction)


def curve_speed(curvature: np.ndarray, lateral_acceleration: np.ndarray) -> np.ndarray:
    """Highest speed whose lateral acceleration v^2 * |kappa| stays at ``lateral_acceleration`` (inf on straights)."""
    # Curvatures under 1e-12 (straights) give speeds above 1e6 m/s: no limit in practice.
    return np.sqrt(lateral_acceleration / np.maximum(np.abs(curvature), 1e-12))


@njit(cache=True)
def ballistic_rule(speed: float, acceleration: float, dt: float) -> tuple[float, float]:
    """One vehicle's ``(new_speed, distance)`` after ``dt`` at constant acceleration (see :func:`ballistic_step`)."""
    new_speed = speed + acceleration * dt
    if new_speed < 0.0:
        return 0.0, speed * speed / (-2.0 * min(acceleration, -1e-9))
    return new_speed, (speed + new_speed) * 0.5 * dt


@njit(cache=True)
def ballistic_step(speed: np.ndarray, acceleration: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Advance speed and travelled distance by ``dt`` at constant acceleration, never reversing.

    Returns ``(new_speed, distance)``. A vehicle that would stop within the step stops where it stops:
    distance ``v^2 / (2|a|)``, so a stop-line target is never overshot.
    """
    new_speed = np.empty(len(speed))
    distance = np.empty(len(speed))
    for q in range(len(speed)):
        new_speed[q], distance[q] = ballistic_rule(speed[q], acceleration[q], dt)
    return new_speed, distance


def stopping_speed(distance: float, deceleration: float, reaction: float = 0.0) -> float:
    """The highest speed from which a vehicle that keeps its speed for ``reaction`` s and then brakes at
    ``deceleration`` stops within ``distance``: the root of ``v T + v^2 / 2b = D``,
    ``v = -b T + sqrt((b T)^2 + 2 b D)`` (0 for ``D <= 0``; ``sqrt(2 b D)`` without a reaction time)."""
    b, d = float(deceleration), max(0.0, float(distance))
    return float(-b * reaction + np.sqrt((b * reaction) ** 2 + 2.0 * b * d))
