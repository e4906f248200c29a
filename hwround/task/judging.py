"""What the reward reads from the traffic (paper, section Reward): the active's leader, d_s and c_f, the outcome.

The reward terms themselves are pure functions of these (:mod:`hwround.task.reward`); this module turns the
simulator's state into their inputs, through its query API (:class:`~hwround.traffic.TrafficSimulator`).
"""

from __future__ import annotations

from hwround.config.schema import RewardConfig
from hwround.task.reward import cuts_in_front, safety_distance_violated
from hwround.traffic import TrafficSimulator

#: An active whose front is this close (m) to its route's end has reached it (the route ends at the map's edge).
REACH_MARGIN = 0.5


def active_leader(sim: TrafficSimulator, vehicle_id: int) -> tuple[int, float]:
    """The row of the vehicle ahead of the active and the bumper-to-bumper gap (-1, inf: none).

    Until it enters (its front ``simulation.commit_distance`` past its yield line, as the passives judge it),
    only a vehicle physically ahead on its own lane (a queue): a circulating vehicle near its merge point is a
    conflict there, not a leader. Once it enters, the simulator's leader, which includes a vehicle it merges
    behind.
    """
    if sim.has_committed(vehicle_id):
        return sim.leader_of(vehicle_id)
    return sim.queue_leader_of(vehicle_id)


def danger_flags(sim: TrafficSimulator, vehicle_id: int, route: int, cfg: RewardConfig) -> tuple[bool, bool]:
    """d_s and c_f of the paper's r_danger (see docs/task.md, Reward).

    d_s: the gap to the active's leader is shorter than the distance it travels in ``cfg.safety_time``.
    c_f: while the active merges (front past its yield line, rear not yet a length past the merge point), a
    passive already in the ring has it as its leader within ``cfg.cut_in_time`` of its own travel.
    """
    leader, gap = active_leader(sim, vehicle_id)
    d_s = bool(leader >= 0 and safety_distance_violated(gap, sim.speed_of(vehicle_id), cfg))
    t, front = sim.table, sim.front_of(vehicle_id)
    c_f = False
    if t.stop_s[route] <= front <= t.merge_s[route] + 2 * sim.length_of(vehicle_id):
        gaps, speeds = sim.ring_followers_of(vehicle_id)
        c_f = any(cuts_in_front(g, v, cfg) for g, v in zip(gaps, speeds))
    return d_s, c_f


def outcome(
    sim: TrafficSimulator, vehicle_id: int, route: int, crashed: set[int], elapsed: float, time_limit: float
) -> str | None:
    """How the active's episode ends this decision: ``"crash"`` (in a collision), ``"reach"`` (at its route's end,
    or gone from the road there), ``"time_over"`` (``elapsed`` s reached ``time_limit``), or None (it goes on)."""
    if vehicle_id in crashed:
        return "crash"
    if not sim.has_vehicle(vehicle_id) or sim.front_of(vehicle_id) >= sim.table.length[route] - REACH_MARGIN:
        return "reach"
    if elapsed >= time_limit - 1e-9:
        return "time_over"
    return None
