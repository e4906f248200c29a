"""What a driver sees of the traffic: poses and leaders (recomputed every step) and the vehicles' state."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hwround.traffic.routes import RouteTable
from hwround.traffic.state import VehicleState

#: Below this speed (m/s) a vehicle counts as stopped: it is not about to reach a conflict point.
STOPPED_SPEED = 0.3


def arrival_times(distance: np.ndarray, speed: np.ndarray) -> np.ndarray:
    """Seconds for vehicles at ``speed`` to cover ``distance`` (broadcast): how drivers and gap-acceptance
    baselines judge when a circulating vehicle reaches a merge point; inf for a stopped vehicle."""
    speed = np.asarray(speed, dtype=float)
    return np.where(speed > STOPPED_SPEED, distance / np.maximum(speed, STOPPED_SPEED), np.inf)


@dataclass
class TrafficView:
    """Per-step quantities shared by drivers, observations and renderers (rows ``0..n-1``; read, never write)."""

    xy: np.ndarray
    cos_sin: np.ndarray
    front: np.ndarray  # arc length of the front bumper along the route (m)
    leader: np.ndarray  # row of the leader, -1 for none
    leader_gap: np.ndarray  # bumper to bumper (m), inf for none
    leader_speed: np.ndarray


@dataclass(slots=True)
class DriverView:
    """The read-only input of a driver at one simulation step (made anew each step; its arrays refuse writes).

    :param time: simulation time (s).
    :param decide: whether drivers take their decisions (who enters, who yields) at this step; they do so at
        ``simulation.decision_frequency``, and follow their car at every step.
    :param vehicles: the live rows ``0..n-1`` of the vehicle state; the arrays refuse writes.
    :param traffic: poses and leaders of the same rows.
    :param table: the route table (geometry, yield lines, conflict spans).
    :param rng: the simulator's generator: a driver draws randomness only from it, so runs replay exactly.
    """

    time: float
    decide: bool
    vehicles: VehicleState
    traffic: TrafficView
    table: RouteTable
    rng: np.random.Generator

    @property
    def n(self) -> int:
        return len(self.vehicles.v)
