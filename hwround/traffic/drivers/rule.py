"""The rule-based passive driver: IDM car following, gap acceptance at the yield line, and courtesy.

Three rules, each shaped by the driver's aggressiveness (style pairs in :class:`~hwround.config.DriverConfig`):

* **car following** (IDM) towards the desired speed ``min(target speed, sqrt(a_lat / kappa_ahead))``, behind
  the leader, or stopped at the yield line (nosing ``creep_distance`` past it) until it commits;
* **gap acceptance**: the first driver of a queue, within ``decision_distance`` of the yield line, commits when
  the next circulating vehicle reaches the merge point (the conflict point) later than its ``critical_gap``
  (plus the time the driver needs to reach the line) and the ring just past the merge has room;
* **courtesy**: a circulating driver nearing a conflict zone where an entrant creeps (first in its queue,
  slower than ``creep_speed`` within ``courtesy_trigger`` of the yield line or past it) yields with probability
  ``courtesy_probability`` (timid drivers more often) if it can stop comfortably, stopping short of the zone
  until the entrant commits, leaves, or ``max_yield_time`` passes.

Drivers read each other only through motion: an entrant sees a yielding driver slow down and stop (its
arrival time grows without bound) — the implicit negotiation the active agent must learn to read.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from hwround.config.schema import DriverConfig
from hwround.traffic.drivers.base import DriverDecision
from hwround.traffic.idm import idm_acceleration
from hwround.traffic.kernels import car_following_targets
from hwround.traffic.state import PackedRows
from hwround.traffic.view import DriverView, arrival_times

#: A vehicle braking harder than this (m/s^2) that would stop short of the zone is yielding.
YIELD_DECELERATION = 0.3
#: Where a courteous driver stops: this far before the start of the conflict zone (m).
YIELD_SETBACK = 0.5


@dataclass
class RuleMemory(PackedRows):
    """What each rule-based driver remembers between steps (rows as the simulator's)."""

    yield_leg: np.ndarray  # int: the leg whose creeping entrant this driver yields to, -1 for none
    yield_target: np.ndarray  # int: that entrant's id
    yield_until: np.ndarray  # s: when the driver gives up yielding
    courtesy_seen: np.ndarray  # int: id of the last entrant it decided about (it decides once per entrant)
    known_intruder: np.ndarray  # int: id of the last external leader seen; FIRST_LOOK before its first look
    intruder_since: np.ndarray  # s: when that external leader appeared

    INT_FIELDS: ClassVar[tuple[str, ...]] = ("yield_leg", "yield_target", "courtesy_seen", "known_intruder")


class RuleBasedDriver:
    """The default :class:`~hwround.traffic.drivers.Driver` of passives (``drivers.policy: rule``)."""

    #: ``known_intruder`` of a vehicle that has not looked ahead yet: an external leader it has then is no surprise.
    FIRST_LOOK = -2

    def __init__(self, config: DriverConfig) -> None:
        self.config = config
        self.memory = RuleMemory.empty(0)

    def reset(self, capacity: int) -> None:
        self.memory = RuleMemory.empty(capacity)

    def spawned(self, row: int) -> None:
        m = self.memory
        m.yield_leg[row] = m.yield_target[row] = m.courtesy_seen[row] = -1
        m.yield_until[row] = 0.0
        # An external vehicle ahead when it appears is known to it (a driver arriving sees the road ahead).
        m.known_intruder[row] = self.FIRST_LOOK
        m.intruder_since[row] = -np.inf

    def removed(self, row: int, last: int) -> None:
        self.memory.swap_remove(row, last)

    def act(self, view: DriverView) -> DriverDecision:
        veh, traffic, t = view.vehicles, view.traffic, view.table
        n = view.n
        memory = self.memory.rows(n)
        committed, commit, yields = veh.committed, None, None
        if view.decide:
            heads = self._queue_heads(view)
            committing = self._gap_acceptance(view, heads)
            if len(committing):
                commit = np.zeros(n, dtype=bool)
                commit[committing] = True
                committed = committed | commit
            yields = self._courtesy(view, memory, heads, committed)

        leader_gap = self._seen_leader_gaps(view, memory)
        desired, gap, lead_speed = car_following_targets(
            veh.route,
            veh.s,
            traffic.front,
            veh.target_speed,
            veh.lateral_acceleration,
            committed,
            veh.creep_distance,
            veh.min_gap,
            memory.yield_leg,
            leader_gap,
            traffic.leader_speed,
            t.kappa_ahead,
            t.length,
            t.inv_ds,
            t.count,
            t.offset,
            t.stop_s,
            t.span_start,
            YIELD_SETBACK,
        )
        acceleration = idm_acceleration(
            veh.v,
            desired,
            gap,
            veh.v - lead_speed,
            veh.max_acceleration,
            veh.comfort_deceleration,
            veh.time_headway,
            veh.min_gap,
            self.config.idm_delta,
        )
        return DriverDecision(acceleration, commit, yields)

    def _seen_leader_gaps(self, view: DriverView, memory: RuleMemory) -> np.ndarray:
        """The leader gaps each driver reacts to: an external vehicle (the active) that becomes a driver's
        leader for the first time, cutting in or appearing ahead, is not seen for ``intruder_reaction_time`` s.

        Each driver remembers the last external vehicle it has seen as its leader, so one that stays in view
        (a leader that alternates with a merging car) is not a new surprise each time.
        """
        veh, traffic = view.vehicles, view.traffic
        if not veh.external.any():  # no active, no replayed vehicle: nobody can cut in (the same result, sooner)
            memory.known_intruder[memory.known_intruder == self.FIRST_LOOK] = -1
            return traffic.leader_gap
        leader = np.maximum(traffic.leader, 0)
        intruder = (traffic.leader >= 0) & veh.external[leader] & ~veh.external
        first_look = memory.known_intruder == self.FIRST_LOOK
        new = intruder & (veh.id[leader] != memory.known_intruder)
        memory.intruder_since[new] = np.where(first_look[new], -np.inf, view.time)
        memory.known_intruder[new] = veh.id[leader][new]
        memory.known_intruder[first_look & ~intruder] = -1
        unseen = intruder & (view.time - memory.intruder_since < self.config.intruder_reaction_time)
        return np.where(unseen, np.inf, traffic.leader_gap) if unseen.any() else traffic.leader_gap

    # --------------------------------------------------------------------------------------- decisions

    @staticmethod
    def _queue_heads(view: DriverView) -> np.ndarray:
        """Rows of uncommitted drivers with no uncommitted driver ahead of them on their approach."""
        veh = view.vehicles
        waiting = ~veh.committed
        entry = view.table.entry[veh.route]
        s = veh.s
        behind = waiting[None, :] & (entry[None, :] == entry[:, None]) & (s[None, :] > s[:, None])
        return np.flatnonzero(waiting & ~behind.any(axis=1))

    def _gap_acceptance(self, view: DriverView, heads: np.ndarray) -> np.ndarray:
        """Rows of queue heads that commit now."""
        veh, t, cfg = view.vehicles, view.table, self.config
        front = view.traffic.front
        heads = heads[~veh.external[heads]]
        stop = t.stop_s[veh.route[heads]]
        heads = heads[stop - front[heads] <= cfg.decision_distance]
        if not len(heads):
            return heads
        stop = t.stop_s[veh.route[heads]]
        route, v, a, half = veh.route, veh.v, veh.a, veh.length / 2
        legs = t.entry[route[heads]]
        # The conflict point is the merge point, the end of the zone: the lag of the next circulating vehicle
        # is its time to reach it (vehicles already past it are leaders, handled by the room check below).
        merge_point = t.span_end[route[None, :], legs[:, None]]  # (h, n)
        crossing = np.isfinite(merge_point) & ~t.span_entering[route[None, :], legs[:, None]]
        crossing[np.arange(len(heads)), heads] = False
        distance = merge_point - front[None, :]
        coming = crossing & (distance > 0.0)
        arrival = arrival_times(distance, v[None, :])
        stopping_distance = v * v / (-2.0 * np.minimum(a, -1e-9))
        stops_short = (a < -YIELD_DECELERATION)[None, :] & (stopping_distance[None, :] < distance)
        arrival = np.where(coming & ~stops_short, arrival, np.inf).min(axis=1)
        reach = np.maximum(stop - front[heads], 0.0) / np.maximum(v[heads], 1.0)
        gap_ok = arrival > veh.critical_gap[heads] + reach
        # Room past the merge: a slow leader must be far enough beyond the merge point.
        leader_gap = view.traffic.leader_gap[heads]
        need = t.merge_s[route[heads]] - front[heads] + 2 * half[heads] + veh.min_gap[heads] + cfg.merge_clearance
        room = (leader_gap >= need) | (view.traffic.leader_speed[heads] > cfg.moving_leader_speed)
        return heads[gap_ok & room]

    def _courtesy(self, view: DriverView, memory: RuleMemory, heads: np.ndarray, committed: np.ndarray) -> np.ndarray:
        """Update who yields; returns the rows that start to yield now."""
        veh, t, cfg = view.vehicles, view.table, self.config
        n = view.n
        started: list[int] = []
        if not n:
            return np.asarray(started, dtype=np.int64)
        front, route, v = view.traffic.front, veh.route, veh.v
        n_legs = t.span_start.shape[1]
        # The creeping entrant at each leg, if any: first in its queue, near the line and slow.
        creeper = np.full(n_legs, -1)
        excess = front[heads] - t.stop_s[route[heads]]
        nosing = heads[(excess >= -cfg.courtesy_trigger) & (v[heads] <= cfg.creep_speed)]
        creeper[t.entry[route[nosing]]] = nosing

        # Release yields that have served their purpose.
        yielding = np.flatnonzero(memory.yield_leg >= 0)
        for r in yielding:
            leg = memory.yield_leg[r]
            target = creeper[leg]
            gone = target < 0 or veh.id[target] != memory.yield_target[r]
            if gone or view.time > memory.yield_until[r] or front[r] > t.span_start[route[r], leg]:
                memory.yield_leg[r] = -1

        if not (creeper >= 0).any():
            return np.asarray(started, dtype=np.int64)
        # Circulating drivers with a creeper's zone within their courtesy window.
        distance = t.span_start[route] - front[:, None]  # (n, legs)
        lo, hi = cfg.courtesy_distance
        window = (distance >= lo) & (distance <= hi) & ~t.span_entering[route] & (creeper >= 0)[None, :]
        window &= (committed & ~veh.external & (memory.yield_leg < 0))[:, None]
        rows, legs = np.nonzero(window)
        for r, leg in zip(rows, legs):
            target_id = veh.id[creeper[leg]]
            if memory.courtesy_seen[r] == target_id:
                continue  # already decided for this entrant
            memory.courtesy_seen[r] = target_id
            can_stop = v[r] ** 2 / (2.0 * veh.comfort_deceleration[r]) <= distance[r, leg] - YIELD_SETBACK
            if can_stop and view.rng.random() < veh.courtesy_probability[r]:
                memory.yield_leg[r] = leg
                memory.yield_target[r] = target_id
                memory.yield_until[r] = view.time + cfg.max_yield_time
                started.append(int(r))
        return np.asarray(started, dtype=np.int64)
