"""The route-based, vectorized roundabout traffic simulator.

A vehicle is a row of flat arrays: its route, its arc length ``s`` (of its centre) along the route, its speed
and its style. Rows of live vehicles are kept packed at the front (a removed row is replaced by the last), so
every per-step computation is a handful of numpy operations on arrays of length ``n``:

1. the driver policy turns the current :class:`TrafficView` (poses, leaders) into accelerations;
2. speeds and positions advance (ballistic, never reversing);
3. finished vehicles leave, new ones arrive at the entries (Poisson, never on top of another vehicle,
   never above the level's maximum);
4. poses and leaders are recomputed for the next step and collisions are checked.

Leaders come from the route pair tables of :mod:`hwround.traffic.routes`: vehicle B is a leader of A when
both are on a shared run of lanes and B is ahead, or when B, *committed* to enter, approaches the run where
it will merge ahead of A (a virtual leader), or B has just diverged and its rear is not clear yet.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from hwround.config.schema import DriverConfig, SimulationConfig, TrafficLevelConfig
from hwround.scenarios.roundabout import Roundabout
from hwround.traffic.collisions import colliding_pairs
from hwround.traffic.kernels import advance_vehicles, leader_gaps
from hwround.traffic.routes import RouteTable, build_route_table
from hwround.traffic.style import STYLE_FIELDS, Styles, interpolate, sample_styles

_FLOAT_FIELDS = (
    "s",
    "v",
    "a",
    "length",
    "width",
    "aggressiveness",
    "target_speed",
    *STYLE_FIELDS,
    "spawn_time",
    "stop_time",
    "free_time",
    "external_acceleration",
    "yield_until",
    "intruder_since",
)
_INT_FIELDS = ("id", "route", "yield_leg", "yield_target", "courtesy_seen", "known_intruder")
_BOOL_FIELDS = ("committed", "external")


class DriverPolicy(Protocol):
    """What drives the passives. A rule-based driver implements it; a learned shared policy can too.

    ``act`` returns one acceleration (m/s^2) per live row ``0..sim.n-1``; rows of external vehicles are
    ignored. It may set ``sim.committed[i] = True`` when a driver decides to enter (others then treat it as
    entering). It must draw randomness only from ``sim.rng`` so runs stay reproducible.
    """

    def reset(self, sim: TrafficSimulator) -> None: ...

    def act(self, sim: TrafficSimulator) -> np.ndarray: ...


@dataclass
class TrafficView:
    """Per-step quantities shared by drivers, observations and renderers (rows ``0..n-1``)."""

    xy: np.ndarray
    cos_sin: np.ndarray
    front: np.ndarray
    leader: np.ndarray  # row of the leader, -1 for none
    leader_gap: np.ndarray  # bumper to bumper (m), inf for none
    leader_speed: np.ndarray


@dataclass
class TrafficLog:
    """Events recorded while simulating, for traffic statistics."""

    # one row per passive that left: id, entry, exit, spawn, yield-line crossing, exit time, free-flow time
    finished: list[tuple[int, int, int, float, float, float, float]] = field(default_factory=list)
    entries: list[tuple[float, int]] = field(default_factory=list)  # (time, leg) a front crossed a yield line
    circulating: list[tuple[float, int]] = field(default_factory=list)  # (time, leg) a front entered a zone
    collisions: list[tuple[float, int, int, bool]] = field(default_factory=list)  # time, id, id, both passive
    deadlocks: list[tuple[float, int]] = field(default_factory=list)  # (time, id) older than max_lifetime
    yields: list[tuple[float, int, float]] = field(default_factory=list)  # courtesy: time, id, aggressiveness
    spawned: int = 0


class TrafficSimulator:
    """Simulate passive traffic (and, optionally, externally driven vehicles) on a roundabout.

    :param roundabout: the built scenario.
    :param level: a traffic level name of the scenario, or a level config.
    :param drivers: the passives' style ranges and rules.
    :param simulation: numerics (frequency, sampling, horizons).
    :param policy: the driver policy for passives; the rule-based driver by default.
    :param seed: seed of every random draw (arrivals, destinations, styles, decisions).
    :param extra_capacity: rows reserved beyond the level's maximum for external vehicles.
    :param arrival_rates: veh/h arriving at each leg (default: the level's rate at every leg).
    :param destinations: (legs, legs) row-stochastic matrix of exit probabilities per entry
        (default: every other exit equally likely; U-turns are not drawn).
    :param render_mode: ``"rgb_array"`` to get frames from :meth:`render` (offscreen, no display), or None.
    """

    metadata = {"render_modes": ["rgb_array"]}
    #: ``known_intruder`` of a vehicle that has not looked ahead yet: an external leader it has then is no surprise.
    FIRST_LOOK = -2

    def __init__(
        self,
        roundabout: Roundabout,
        level: str | TrafficLevelConfig,
        drivers: DriverConfig | None = None,
        simulation: SimulationConfig | None = None,
        policy: DriverPolicy | None = None,
        seed: int = 0,
        extra_capacity: int = 4,
        arrival_rates: np.ndarray | list[float] | None = None,
        destinations: np.ndarray | None = None,
        render_mode: str | None = None,
    ) -> None:
        from hwround.traffic.drivers import RuleBasedDriver

        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode {render_mode!r} is not supported; allowed: None, 'rgb_array'")
        self.render_mode = render_mode
        self._renderer = None

        if isinstance(level, str):
            if level not in roundabout.levels:
                raise ValueError(f"traffic level {level!r} is not one of {list(roundabout.levels)}")
            level = roundabout.levels[level]
        self.roundabout = roundabout
        self.level = level
        self.drivers = drivers or DriverConfig()
        self.config = simulation or SimulationConfig()
        self.dt = 1.0 / self.config.frequency
        #: Passives' decisions (gap acceptance, courtesy) run every this many steps.
        self.decision_every = max(1, int(round(self.config.frequency / self.config.decision_frequency)))
        self.table: RouteTable = build_route_table(
            roundabout,
            self.config.sample_spacing,
            self.config.curvature_lookahead,
            self.config.diverge_separation,
        )
        self.policy: DriverPolicy = policy or RuleBasedDriver(self.drivers)
        self.capacity = level.max_vehicles + extra_capacity
        n_legs = roundabout.n_legs
        rates = np.full(n_legs, level.arrival_rate) if arrival_rates is None else np.asarray(arrival_rates, float)
        if rates.shape != (n_legs,) or (rates < 0).any():
            raise ValueError(f"arrival_rates must be {n_legs} non-negative rates (veh/h), got {rates.tolist()}")
        self.arrival_rates = rates
        if destinations is None:
            destinations = (1.0 - np.eye(n_legs)) / (n_legs - 1)
        destinations = np.asarray(destinations, dtype=float)
        if (
            destinations.shape != (n_legs, n_legs)
            or (destinations < 0).any()
            or not np.allclose(destinations.sum(1), 1.0)
        ):
            raise ValueError(f"destinations must be a {n_legs}x{n_legs} matrix of probabilities with rows summing to 1")
        self.destinations = destinations
        self._route_of = np.array([[roundabout.route(e, x).index for x in range(n_legs)] for e in range(n_legs)])
        self.reset(seed)

    # ------------------------------------------------------------------------------------------ life cycle

    def reset(self, seed: int | None = None) -> None:
        """Empty the roundabout and restart the clock; a new ``seed`` reseeds every draw."""
        if seed is not None:
            self.seed = seed
        self.rng = np.random.default_rng(self.seed)
        self.time = 0.0
        self.steps = 0
        self.n = 0
        self._next_id = 0
        self._rows: dict[int, int] = {}  # vehicle id -> row, kept in step with the packed arrays
        c = self.capacity
        for name in _FLOAT_FIELDS:
            setattr(self, name, np.zeros(c))
        for name in _INT_FIELDS:
            setattr(self, name, np.full(c, -1, dtype=np.int64))
        for name in _BOOL_FIELDS:
            setattr(self, name, np.zeros(c, dtype=bool))
        with np.errstate(divide="ignore"):
            self._mean_gap = 3600.0 / self.arrival_rates  # inf where a leg has no demand
        n_legs = self.roundabout.n_legs
        self.next_arrival = np.where(
            np.isfinite(self._mean_gap), self.rng.exponential(np.minimum(self._mean_gap, 1e12)), np.inf
        )
        self.pending = np.zeros(n_legs, dtype=bool)
        self.pending_since = np.full(n_legs, np.inf)
        self.log = TrafficLog()
        #: Drawn paths that replace some vehicles' route geometry (vehicle id -> points, headings, length).
        self.paths: dict[int, tuple[np.ndarray, np.ndarray, float]] = {}
        self.policy.reset(self)
        self.refresh_view()

    def render(self) -> np.ndarray | None:
        """The current frame (height, width, 3) uint8 when ``render_mode="rgb_array"``, else None."""
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            from hwround.rendering import TrafficRenderer

            self._renderer = TrafficRenderer(self.roundabout)
        return self._renderer.render_traffic(self)

    @property
    def n_passive(self) -> int:
        return int(self.n - self.external[: self.n].sum())

    def step(self) -> np.ndarray:
        """Advance one simulation step; returns the id pairs (m, 2) that collided during it."""
        n = self.n
        if n:
            acc = np.asarray(self.policy.act(self), dtype=float)
            ext = self.external[:n]
            if ext.any():
                acc = np.where(ext, self.external_acceleration[:n], acc)
            acc = np.maximum(acc, -self.drivers.max_braking)
            self._advance(acc)
        self.time += self.dt
        self.steps += 1
        self._remove_finished()
        self._arrivals()
        self.refresh_view()
        return self._collisions()

    def run(self, duration: float) -> None:
        """Simulate ``duration`` seconds."""
        for _ in range(int(round(duration / self.dt))):
            self.step()

    # ------------------------------------------------------------------------------------------ vehicles

    def add_vehicle(
        self,
        route: int,
        s: float,
        speed: float,
        *,
        aggressiveness: float | None = None,
        target_speed: float | None = None,
        length: float | None = None,
        width: float | None = None,
        external: bool = False,
    ) -> int:
        """Place a vehicle (its centre at arc length ``s`` of ``route``); returns its id.

        Style values not given are drawn as for a passive; a given aggressiveness sets the style parameters
        that follow from it. An ``external`` vehicle is driven by :meth:`set_acceleration` instead of the
        policy (the active agent, a replayed recording).
        """
        if not 0 <= route < self.table.n_routes:
            raise ValueError(f"route {route} does not exist (0..{self.table.n_routes - 1})")
        styles = sample_styles(self.drivers, 1, self.rng)
        if aggressiveness is not None:
            styles.aggressiveness[0] = aggressiveness
            for name in STYLE_FIELDS:
                styles.params[name][0] = interpolate(getattr(self.drivers, name), np.array(aggressiveness))
        for name, value in (("target_speed", target_speed), ("length", length), ("width", width)):
            if value is not None:
                getattr(styles, name)[0] = value
        vehicle_id = self._insert(route, s, speed, styles, external)
        self.refresh_view()
        return vehicle_id

    def _insert(self, route: int, s: float, speed: float, styles: Styles, external: bool) -> int:
        if self.n >= self.capacity:
            raise RuntimeError(f"no room for another vehicle (capacity {self.capacity})")
        i = self.n
        self.n += 1
        self.id[i] = self._next_id
        self._rows[self._next_id] = i
        self._next_id += 1
        self.route[i], self.s[i], self.v[i], self.a[i] = route, s, speed, 0.0
        self.aggressiveness[i] = styles.aggressiveness[0]
        self.target_speed[i] = styles.target_speed[0]
        self.length[i] = styles.length[0]
        self.width[i] = styles.width[0]
        for name in STYLE_FIELDS:
            getattr(self, name)[i] = styles.params[name][0]
        self.spawn_time[i] = self.time
        self.stop_time[i] = np.nan
        self.free_time[i] = self._free_flow_time(
            route, s + self.length[i] / 2, self.target_speed[i], self.lateral_acceleration[i]
        )
        self.external[i] = external
        self.external_acceleration[i] = 0.0
        self.committed[i] = s + self.length[i] / 2 > self.table.stop_s[route] + self.config.commit_distance
        self.yield_leg[i] = self.yield_target[i] = self.courtesy_seen[i] = -1
        self.yield_until[i] = 0.0
        # An external vehicle ahead when it appears is known to it (a driver arriving sees the road ahead).
        self.known_intruder[i] = self.FIRST_LOOK
        self.intruder_since[i] = -np.inf
        return int(self.id[i])

    def row_of(self, vehicle_id: int) -> int:
        """The row of a vehicle in the state arrays (rows move when vehicles leave)."""
        try:
            return self._rows[vehicle_id]
        except KeyError:
            raise KeyError(f"vehicle {vehicle_id} is not on the road") from None

    def find_row(self, vehicle_id: int) -> int | None:
        """The row of a vehicle, or None when it is not on the road."""
        return self._rows.get(vehicle_id)

    def has_vehicle(self, vehicle_id: int) -> bool:
        return vehicle_id in self._rows

    def set_acceleration(self, vehicle_id: int, acceleration: float) -> None:
        """Acceleration (m/s^2) an external vehicle applies from the next step on."""
        self.external_acceleration[self.row_of(vehicle_id)] = acceleration

    def set_path(self, vehicle_id: int, points: np.ndarray) -> None:
        """Make a vehicle drive the polyline ``points`` instead of its route's geometry (Bezier path noise).

        The vehicle keeps its route for interactions (leaders, yield line, conflict zones); its pose, used for
        collisions and observations, moves along ``points`` at the same fraction of the length.
        """
        points = np.asarray(points, dtype=float)
        seg = np.hypot(*np.diff(points, axis=0).T)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        grid = np.linspace(0.0, s[-1], max(2, int(s[-1] / self.config.sample_spacing) + 1))
        xy = np.stack([np.interp(grid, s, points[:, 0]), np.interp(grid, s, points[:, 1])], axis=1)
        d = np.gradient(xy, axis=0)
        cs = d / np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)[:, None]
        route = self.route[self.row_of(vehicle_id)]
        self.paths[vehicle_id] = (xy, cs, float(self.table.length[route]))
        self.refresh_view()

    def remove_vehicle(self, vehicle_id: int) -> None:
        self._remove_rows(np.array([self.row_of(vehicle_id)]))
        self.refresh_view()

    # ------------------------------------------------------------------------------------------ internals

    def _advance(self, acc: np.ndarray) -> None:
        n, t = self.n, self.table
        route = self.route[:n]
        crossed, entered = advance_vehicles(
            self.s[:n],
            self.v[:n],
            self.a[:n],
            self.committed[:n],
            self.length[:n],
            route,
            acc,
            self.dt,
            t.stop_s,
            t.span_start,
            t.span_entering,
            self.config.commit_distance,
        )
        if crossed.any():
            rows = np.flatnonzero(crossed)
            self.stop_time[rows] = self.time + self.dt
            self.log.entries.extend((self.time + self.dt, int(t.entry[route[r]])) for r in rows)
        if entered.any():
            rows, legs = np.nonzero(entered)
            self.log.circulating.extend((self.time + self.dt, int(leg)) for leg in legs)

    def _remove_finished(self) -> None:
        n = self.n
        done = self.s[:n] + self.length[:n] / 2 >= self.table.length[self.route[:n]]
        old = (self.time - self.spawn_time[:n] > self.config.max_lifetime) & ~self.external[:n]
        if self.steps % self.decision_every == 0 and old.any():
            for r in np.flatnonzero(old):
                if not any(d[1] == self.id[r] for d in self.log.deadlocks):
                    self.log.deadlocks.append((self.time, int(self.id[r])))
        if done.any():
            rows = np.flatnonzero(done)
            for r in rows:
                if not self.external[r]:
                    rt = self.route[r]
                    self.log.finished.append(
                        (
                            int(self.id[r]),
                            int(self.table.entry[rt]),
                            int(self.table.exit[rt]),
                            float(self.spawn_time[r]),
                            float(self.stop_time[r]),
                            self.time,
                            float(self.free_time[r]),
                        )
                    )
            self._remove_rows(rows)

    def _remove_rows(self, rows: np.ndarray) -> None:
        for r in sorted(rows.tolist(), reverse=True):
            self.paths.pop(int(self.id[r]), None)
            del self._rows[int(self.id[r])]
            last = self.n - 1
            if r != last:
                for name in _FLOAT_FIELDS + _INT_FIELDS + _BOOL_FIELDS:
                    arr = getattr(self, name)
                    arr[r] = arr[last]
                self._rows[int(self.id[r])] = r
            self.n -= 1

    def _arrivals(self) -> None:
        due = self.next_arrival <= self.time
        if due.any():
            # An arrival waits off-map while the entry is blocked or the cap is reached; further
            # arrivals at a blocked entry are lost (demand above what the entry admits).
            fresh = due & ~self.pending
            self.pending_since[fresh] = self.time
            self.pending |= due
            self.next_arrival[due] = self.time + self.rng.exponential(self._mean_gap[due])
        if not self.pending.any():
            return
        # First come, first served: when the cap binds, the longest-waiting arrival gets the free place.
        for leg in np.argsort(self.pending_since, kind="stable")[: int(self.pending.sum())]:
            if self.n_passive >= self.level.max_vehicles or self.n >= self.capacity:
                return
            self._try_spawn(int(leg))

    def _try_spawn(self, leg: int) -> None:
        n, t = self.n, self.table
        route = int(self._route_of[leg, self.rng.choice(len(self.destinations), p=self.destinations[leg])])
        styles = sample_styles(self.drivers, 1, self.rng)
        length = float(styles.length[0])
        # Space on the approach: behind the rearmost point of any vehicle that started from this leg.
        same = t.entry[self.route[:n]] == leg
        space = np.inf
        if same.any():
            space = float((self.s[:n][same] - self.length[:n][same] / 2).min()) - length
        s0 = float(styles.params["min_gap"][0])
        if space < s0 + 1.0:
            return
        b = float(styles.params["comfort_deceleration"][0])
        speed = float(min(styles.target_speed[0], np.sqrt(max(0.0, 2.0 * b * (space - s0)))))
        self._insert(route, length / 2, speed, styles, external=False)
        self.pending[leg] = False
        self.pending_since[leg] = np.inf
        self.log.spawned += 1

    def _free_flow_time(self, route: int, front: float, target_speed: float, lateral_acceleration: float) -> float:
        """Time to reach the yield line from ``front`` alone on the road, at the desired-speed profile."""
        t = self.table
        stop = t.stop_s[route]
        if front >= stop:
            return 0.0
        grid = np.arange(front, stop, 1.0)
        kappa = t.kappa_at(np.full(len(grid), route), grid)
        with np.errstate(divide="ignore"):
            v = np.minimum(target_speed, np.sqrt(lateral_acceleration / np.abs(kappa)))
        return float((1.0 / np.maximum(v, 0.1)).sum())

    def refresh_view(self) -> None:
        """Recompute poses and leaders (done every step; call it after editing vehicle state by hand)."""
        n = self.n
        route, s, length = self.route[:n], self.s[:n], self.length[:n]
        xy, cs = self.table.pose(route, s)
        for vid, (pxy, pcs, route_length) in self.paths.items():
            r = self.row_of(vid)
            k = min(int(np.clip(s[r] / route_length, 0.0, 1.0) * (len(pxy) - 1)), len(pxy) - 1)
            xy[r], cs[r] = pxy[k], pcs[k]
        leader, gap, speed = self._leaders(route, s, length)
        self.view = TrafficView(xy, cs, s + length / 2, leader, gap, speed)

    def _leaders(
        self, route: np.ndarray, s: np.ndarray, length: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n = len(route)
        if n == 0:
            empty = np.empty(0)
            return np.empty(0, dtype=np.int64), empty, empty
        cfg = self.config
        return leader_gaps(
            self.table.runs,
            route,
            s,
            length,
            self.committed[:n],
            self.v[:n],
            cfg.merge_lookahead,
            cfg.diverge_clearance,
            cfg.leader_horizon,
        )

    def _collisions(self) -> np.ndarray:
        n = self.n
        pairs = colliding_pairs(self.view.xy, self.view.cos_sin, self.length[:n], self.width[:n])
        if len(pairs):
            ids = self.id[:n][pairs]
            passive = ~self.external[:n][pairs].any(axis=1)
            self.log.collisions.extend((self.time, int(a), int(b), bool(p)) for (a, b), p in zip(ids, passive))
            return ids
        return np.empty((0, 2), dtype=np.int64)
