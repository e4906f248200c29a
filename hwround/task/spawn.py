"""Where and how fast the active may appear (the benchmark's starts): only where it fits.

A start is a distance before the yield line and a speed. It fits when (all gaps bumper to bumper, along the
active's lane, ``margin`` metres of clearance kept):

* it overlaps no vehicle;
* Not Permitted can stop it both before the yield line and behind the vehicle ahead, braking at ``d_max``:
  ``v^2 / (2 d_max) <= min(distance to the line, gap ahead - margin)``;
* every vehicle behind it on its lane can stop behind it if it brakes at ``d_max`` to a standstill, reacting
  after ``t_r`` and braking at ``b``: ``v_f t_r + v_f^2 / (2 b) <= gap - margin + v^2 / (2 d_max)``.

The last two bound the start speed from above and below; a drawn speed is clipped into that interval, and a
start whose interval is empty is drawn again.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hwround.config.schema import StartConfig
from hwround.scenarios.roundabout import Route
from hwround.traffic import TrafficSimulator


@dataclass(frozen=True)
class Start:
    """A start that fits: the active's centre at arc length ``s`` of its route, at ``speed`` m/s."""

    s: float
    speed: float


def max_start_speed(distance_to_line: float, gap_ahead: float, d_max: float, margin: float) -> float:
    """Fastest start from which braking at ``d_max`` stops before the line and ``margin`` behind the car ahead
    (NaN when the car ahead is already closer than ``margin``)."""
    room = min(distance_to_line, gap_ahead - margin)
    return float(np.sqrt(2.0 * d_max * room)) if room >= 0.0 else float("nan")


def min_start_speed(
    follower_gap: float, follower_speed: float, d_max: float, reaction_time: float, braking: float, margin: float
) -> float:
    """Slowest start at which a follower ``follower_gap`` metres behind at ``follower_speed`` can still stop
    behind the active braking at ``d_max`` (it reacts after ``reaction_time``, then brakes at ``braking``)."""
    follower_stop = follower_speed * reaction_time + follower_speed**2 / (2.0 * braking)
    need = follower_stop - (follower_gap - margin)
    return float(np.sqrt(2.0 * d_max * need)) if need > 0.0 else 0.0


def find_start(
    stop_s: float,
    length: float,
    target_speed: float,
    lane_fronts: np.ndarray,
    lane_rears: np.ndarray,
    lane_speeds: np.ndarray,
    rng: np.random.Generator,
    cfg: StartConfig,
    d_max: float,
    scan: np.ndarray | None = None,
) -> Start | None:
    """Draw starts until one fits (at most ``cfg.attempts``); None when none did.

    With ``scan`` (distances before the line), try those in order instead, each at the slowest speed that fits:
    the fallback that finds any free place on a busy approach.

    :param stop_s: arc length of the yield line on the active's route.
    :param length: the active's length.
    :param target_speed: the active's target speed (the drawn speed is a share of it).
    :param lane_fronts, lane_rears, lane_speeds: the vehicles on the active's lane (its entry's approach), as arc
        lengths of their fronts and rears along the active's route, and their speeds.
    :param rng: draws, two per attempt (distance, speed share), so a seed fixes the start.
    :param cfg: the start distance and speed ranges, clearance, followers' reaction and braking.
    :param d_max: Not Permitted's deceleration.
    """
    tries = ((float(d), 0.0) for d in scan) if scan is not None else _draws(rng, cfg)
    for distance, share in tries:
        front = stop_s - distance
        rear = front - length
        if rear < cfg.margin:  # on the passives' spawn point, or off the route
            continue
        ahead = lane_rears > front
        behind = lane_fronts < rear
        if not (ahead | behind).all() or (ahead & (lane_rears - front < cfg.margin)).any():
            continue  # overlaps a vehicle, or is closer than the clearance to the one ahead
        if (behind & (rear - lane_fronts < cfg.margin)).any():
            continue
        gap_ahead = float((lane_rears[ahead] - front).min()) if ahead.any() else np.inf
        v_max = max_start_speed(distance, gap_ahead, d_max, cfg.margin)
        v_min = max(
            (
                min_start_speed(
                    rear - f,
                    follower_speed=v,
                    d_max=d_max,
                    reaction_time=cfg.follower_reaction_time,
                    braking=cfg.follower_braking,
                    margin=cfg.margin,
                )
                for f, v in zip(lane_fronts[behind], lane_speeds[behind])
            ),
            default=0.0,
        )
        if not v_min <= v_max:
            continue
        return Start(front - length / 2, float(np.clip(target_speed * share, v_min, v_max)))
    return None


def fit_start(
    sim: TrafficSimulator,
    route: Route,
    length: float,
    target_speed: float,
    rng: np.random.Generator,
    cfg: StartConfig,
    d_max: float,
    scan: np.ndarray | None = None,
) -> Start | None:
    """:func:`find_start` for an active of ``length`` on ``route``, among the vehicles on its entry's approach now
    (every route from that entry shares it)."""
    fronts, rears, speeds = sim.approach(route.entry)
    return find_start(
        route.stop_s,
        length=length,
        target_speed=target_speed,
        lane_fronts=fronts,
        lane_rears=rears,
        lane_speeds=speeds,
        rng=rng,
        cfg=cfg,
        d_max=d_max,
        scan=scan,
    )


def check_room_to_start(route: Route, length: float, cfg: StartConfig) -> None:
    """Refuse an approach too short for any start (a map's stub of a road before its yield line), rather than
    wait for room that never comes: it must hold the active (``length``), the clearance behind it
    (``cfg.margin``) and the nearest start distance of ``cfg.distance``."""
    room = route.stop_s - length - cfg.margin  # the farthest start distance that fits
    where = f"entry {route.entry}'s approach is {route.stop_s:.1f} m from where its road begins to its yield line"
    if room <= 0:
        raise ValueError(
            f"{where}; an active starts on it only if it is longer than the active ({length:g} m, "
            f"task.length) and the clearance behind it ({cfg.margin:g} m, task.start.margin): extend "
            "the approach (a map's road before the yield line) or lower those"
        )
    if room < cfg.distance[0]:
        raise ValueError(
            f"{where}; the nearest start of task.start.distance {list(cfg.distance)} m needs "
            f"{cfg.distance[0] + length + cfg.margin:g} m (with the active's length and "
            f"task.start.margin): lower task.start.distance to at most {room:.1f} m there, or extend the approach"
        )


def _draws(rng: np.random.Generator, cfg: StartConfig):
    for _ in range(cfg.attempts):
        yield float(rng.uniform(*cfg.distance)), float(rng.uniform(*cfg.speed_fraction))
