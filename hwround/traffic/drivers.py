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

from typing import TYPE_CHECKING

import numpy as np

from hwround.config.schema import DriverConfig
from hwround.traffic.idm import idm_acceleration
from hwround.traffic.kernels import car_following_targets

if TYPE_CHECKING:
    from hwround.traffic.simulator import TrafficSimulator

#: Below this speed (m/s) a vehicle counts as stopped: it is not about to reach a conflict zone.
STOPPED_SPEED = 0.3
#: A vehicle braking harder than this (m/s^2) that would stop short of the zone is yielding.
YIELD_DECELERATION = 0.3
#: Where a courteous driver stops: this far before the start of the conflict zone (m).
YIELD_SETBACK = 0.5


class RuleBasedDriver:
    """The default :class:`~hwround.traffic.simulator.DriverPolicy` of passives."""

    def __init__(self, config: DriverConfig) -> None:
        self.config = config

    def reset(self, sim: TrafficSimulator) -> None:
        pass

    def act(self, sim: TrafficSimulator) -> np.ndarray:
        n = sim.n
        view, t = sim.view, sim.table
        route, v, front = sim.route[:n], sim.v[:n], view.front
        s0 = sim.min_gap[:n]
        if sim.steps % sim.decision_every == 0:
            heads = self._queue_heads(sim)
            self._gap_acceptance(sim, heads)
            self._courtesy(sim, heads)

        leader_gap = self._seen_leader_gaps(sim)
        desired, gap, lead_speed = car_following_targets(
            route,
            sim.s[:n],
            front,
            sim.target_speed[:n],
            sim.lateral_acceleration[:n],
            sim.committed[:n],
            sim.creep_distance[:n],
            s0,
            sim.yield_leg[:n],
            leader_gap,
            view.leader_speed,
            t.kappa_ahead,
            t.length,
            t.inv_ds,
            t.count,
            t.offset,
            t.stop_s,
            t.span_start,
            YIELD_SETBACK,
        )
        return idm_acceleration(
            v,
            desired,
            gap,
            v - lead_speed,
            sim.max_acceleration[:n],
            sim.comfort_deceleration[:n],
            sim.time_headway[:n],
            s0,
            self.config.idm_delta,
        )

    def _seen_leader_gaps(self, sim: TrafficSimulator) -> np.ndarray:
        """The leader gaps each driver reacts to: an external vehicle (the active) that becomes a driver's
        leader for the first time, cutting in or appearing ahead, is not seen for ``intruder_reaction_time`` s.

        Each driver remembers the last external vehicle it has seen as its leader, so one that stays in view
        (a leader that alternates with a merging car) is not a new surprise each time.
        """
        n, view = sim.n, sim.view
        leader = np.maximum(view.leader, 0)
        intruder = (view.leader >= 0) & sim.external[leader] & ~sim.external[:n]
        first_look = sim.known_intruder[:n] == sim.FIRST_LOOK
        new = intruder & (sim.id[leader] != sim.known_intruder[:n])
        sim.intruder_since[:n][new] = np.where(first_look[new], -np.inf, sim.time)
        sim.known_intruder[:n][new] = sim.id[leader][new]
        sim.known_intruder[:n][first_look & ~intruder] = -1
        unseen = intruder & (sim.time - sim.intruder_since[:n] < self.config.intruder_reaction_time)
        return np.where(unseen, np.inf, view.leader_gap) if unseen.any() else view.leader_gap

    # --------------------------------------------------------------------------------------- decisions

    @staticmethod
    def _queue_heads(sim: TrafficSimulator) -> np.ndarray:
        """Rows of uncommitted drivers with no uncommitted driver ahead of them on their approach."""
        n = sim.n
        waiting = ~sim.committed[:n]
        entry = sim.table.entry[sim.route[:n]]
        s = sim.s[:n]
        behind = waiting[None, :] & (entry[None, :] == entry[:, None]) & (s[None, :] > s[:, None])
        return np.flatnonzero(waiting & ~behind.any(axis=1))

    def _gap_acceptance(self, sim: TrafficSimulator, heads: np.ndarray) -> None:
        n, t, cfg = sim.n, sim.table, self.config
        front = sim.view.front
        heads = heads[~sim.external[heads]]
        stop = t.stop_s[sim.route[heads]]
        heads = heads[stop - front[heads] <= cfg.decision_distance]
        if not len(heads):
            return
        stop = t.stop_s[sim.route[heads]]
        route, v, a, half = sim.route[:n], sim.v[:n], sim.a[:n], sim.length[:n] / 2
        legs = t.entry[route[heads]]
        # The conflict point is the merge point, the end of the zone: the lag of the next circulating vehicle
        # is its time to reach it (vehicles already past it are leaders, handled by the room check below).
        merge_point = t.span_end[route[None, :], legs[:, None]]  # (h, n)
        crossing = np.isfinite(merge_point) & ~t.span_entering[route[None, :], legs[:, None]]
        crossing[np.arange(len(heads)), heads] = False
        distance = merge_point - front[None, :]
        coming = crossing & (distance > 0.0)
        arrival = np.where(v[None, :] > STOPPED_SPEED, distance / np.maximum(v, STOPPED_SPEED)[None, :], np.inf)
        stopping_distance = v * v / (-2.0 * np.minimum(a, -1e-9))
        stops_short = (a < -YIELD_DECELERATION)[None, :] & (stopping_distance[None, :] < distance)
        arrival = np.where(coming & ~stops_short, arrival, np.inf).min(axis=1)
        reach = np.maximum(stop - front[heads], 0.0) / np.maximum(v[heads], 1.0)
        gap_ok = arrival > sim.critical_gap[heads] + reach
        # Room past the merge: a slow leader must be far enough beyond the merge point.
        leader_gap = sim.view.leader_gap[heads]
        need = t.merge_s[route[heads]] - front[heads] + 2 * half[heads] + sim.min_gap[heads] + cfg.merge_clearance
        room = (leader_gap >= need) | (sim.view.leader_speed[heads] > 3.0)
        sim.committed[heads[gap_ok & room]] = True

    def _courtesy(self, sim: TrafficSimulator, heads: np.ndarray) -> None:
        n, t, cfg = sim.n, sim.table, self.config
        if not n:
            return
        front, route, v = sim.view.front, sim.route[:n], sim.v[:n]
        n_legs = t.span_start.shape[1]
        # The creeping entrant at each leg, if any: first in its queue, near the line and slow.
        creeper = np.full(n_legs, -1)
        excess = front[heads] - t.stop_s[route[heads]]
        nosing = heads[(excess >= -cfg.courtesy_trigger) & (v[heads] <= cfg.creep_speed)]
        creeper[t.entry[route[nosing]]] = nosing

        # Release yields that have served their purpose.
        yielding = np.flatnonzero(sim.yield_leg[:n] >= 0)
        for r in yielding:
            leg = sim.yield_leg[r]
            target = creeper[leg]
            gone = target < 0 or sim.id[target] != sim.yield_target[r]
            if gone or sim.time > sim.yield_until[r] or front[r] > t.span_start[route[r], leg]:
                sim.yield_leg[r] = -1

        if not (creeper >= 0).any():
            return
        # Circulating drivers with a creeper's zone within their courtesy window.
        distance = t.span_start[route] - front[:, None]  # (n, legs)
        lo, hi = cfg.courtesy_distance
        window = (distance >= lo) & (distance <= hi) & ~t.span_entering[route] & (creeper >= 0)[None, :]
        window &= (sim.committed[:n] & ~sim.external[:n] & (sim.yield_leg[:n] < 0))[:, None]
        rows, legs = np.nonzero(window)
        for r, leg in zip(rows, legs):
            target_id = sim.id[creeper[leg]]
            if sim.courtesy_seen[r] == target_id:
                continue  # already decided for this entrant
            sim.courtesy_seen[r] = target_id
            can_stop = v[r] ** 2 / (2.0 * sim.comfort_deceleration[r]) <= distance[r, leg] - YIELD_SETBACK
            if can_stop and sim.rng.random() < sim.courtesy_probability[r]:
                sim.yield_leg[r] = leg
                sim.yield_target[r] = target_id
                sim.yield_until[r] = sim.time + cfg.max_yield_time
                sim.log.yields.append((sim.time, int(sim.id[r]), float(sim.aggressiveness[r])))
