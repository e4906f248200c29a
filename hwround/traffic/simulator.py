"""The route-based, vectorized roundabout traffic simulator.

A vehicle is a row of flat arrays: its route, its arc length ``s`` (of its centre) along the route, its speed
and its style. Rows of live vehicles are kept packed at the front (a removed row is replaced by the last), so
every per-step computation is a handful of numpy operations on arrays of length ``n``:

1. the driver (:mod:`hwround.traffic.drivers`) turns a read-only :class:`~hwround.traffic.view.DriverView`
   (the vehicles' state, poses, leaders) into accelerations and decisions (who commits to enter, who yields);
2. speeds and positions advance (ballistic, never reversing);
3. finished vehicles leave, new ones arrive at the entries (Poisson, never on top of another vehicle,
   never above the level's maximum);
4. poses and leaders are recomputed for the next step and collisions are checked.

Leaders come from the route pair tables of :mod:`hwround.traffic.routes`: vehicle B is a leader of A when
both are on a shared run of lanes and B is ahead, or when B, *committed* to enter, approaches the run where
it will merge ahead of A (a virtual leader), or B has just diverged and its rear is not clear yet.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from hwround.config.schema import DriverConfig, SimulationConfig, TrafficLevelConfig
from hwround.scenarios.roundabout import Roundabout
from hwround.traffic.collisions import colliding_pairs
from hwround.traffic.drivers import Driver, DriverDecision, make_driver
from hwround.traffic.idm import stopping_speed
from hwround.traffic.kernels import advance_vehicles, lane_leader, leader_gaps
from hwround.traffic.routes import RouteTable, build_route_table
from hwround.traffic.state import VehicleState
from hwround.traffic.style import STYLE_FIELDS, Styles, interpolate, sample_styles, scenario_drivers
from hwround.traffic.view import DriverView, TrafficView, arrival_times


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
    :param policy: the driver of the passives; by default the one ``drivers.policy`` names.
    :param seed: seed of every random draw (arrivals, destinations, styles, decisions).
    :param extra_capacity: rows reserved beyond the level's maximum for external vehicles.
    :param arrival_rates: veh/h arriving at each leg (default: the level's rate at every leg).
    :param destinations: (legs, legs) row-stochastic matrix of exit probabilities per entry
        (default: every other exit equally likely; U-turns are not drawn).

    The vehicles' state is :attr:`vehicles` (a :class:`~hwround.traffic.state.VehicleState`, live rows
    ``0..n-1``); :attr:`view` holds their poses and leaders. Frames are drawn by
    :class:`hwround.rendering.TrafficRenderer` (rendering sits above traffic, which never imports it).
    """

    def __deepcopy__(self, memo: dict) -> TrafficSimulator:
        """An exact copy (the same future for the same inputs: state, random generator, driver memory) that
        shares what never changes once built: the roundabout, the route tables and the configs."""
        for part in (self.roundabout, self.table, self.level, self.drivers, self.config):
            memo.setdefault(id(part), part)
        clone = object.__new__(type(self))
        memo[id(self)] = clone
        for key, value in self.__dict__.items():
            setattr(clone, key, copy.deepcopy(value, memo))
        return clone

    def __init__(
        self,
        roundabout: Roundabout,
        level: str | TrafficLevelConfig,
        drivers: DriverConfig | None = None,
        simulation: SimulationConfig | None = None,
        policy: Driver | None = None,
        seed: int = 0,
        extra_capacity: int = 4,
        arrival_rates: np.ndarray | list[float] | None = None,
        destinations: np.ndarray | None = None,
    ) -> None:
        if isinstance(level, str):
            if level not in roundabout.levels:
                raise ValueError(f"traffic level {level!r} is not one of {list(roundabout.levels)}")
            level = roundabout.levels[level]
        self.roundabout = roundabout
        self.level = level
        self.drivers = scenario_drivers(roundabout.config, drivers or DriverConfig())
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
        self.policy: Driver = policy if policy is not None else make_driver(self.drivers)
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
        self.vehicles = VehicleState.empty(self.capacity)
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
        self.policy.reset(self.capacity)
        self.refresh_view()

    @property
    def n_passive(self) -> int:
        return int(self.n - self.vehicles.external[: self.n].sum())

    def step(self) -> np.ndarray:
        """Advance one simulation step; returns the id pairs (m, 2) that collided during it."""
        n, veh = self.n, self.vehicles
        if n:
            acc = self._apply(self.policy.act(self.driver_view()))
            ext = veh.external[:n]
            if ext.any():
                acc = np.where(ext, veh.external_acceleration[:n], acc)
            acc = np.maximum(acc, -self.drivers.max_braking)
            self._advance(acc)
        self.time += self.dt
        self.steps += 1
        self._remove_finished()
        self._arrivals()
        self.refresh_view()
        return self._collisions()

    def driver_view(self) -> DriverView:
        """What the driver sees now: the live rows, read-only."""
        return DriverView(
            time=self.time,
            decide=self.steps % self.decision_every == 0,
            vehicles=self.vehicles.rows(self.n, read_only=True),
            traffic=self.view,
            table=self.table,
            rng=self.rng,
        )

    def _apply(self, decision: DriverDecision) -> np.ndarray:
        """Record the driver's decisions; returns its accelerations."""
        n, veh = self.n, self.vehicles
        if decision.commit is not None:
            veh.committed[:n] |= decision.commit
        if decision.yields is not None:
            for r in decision.yields:
                self.log.yields.append((self.time, int(veh.id[r]), float(veh.aggressiveness[r])))
        return decision.acceleration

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
        veh, i = self.vehicles, self.n
        self.n += 1
        veh.id[i] = self._next_id
        self._rows[self._next_id] = i
        self._next_id += 1
        veh.route[i], veh.s[i], veh.v[i], veh.a[i] = route, s, speed, 0.0
        veh.aggressiveness[i] = styles.aggressiveness[0]
        veh.target_speed[i] = styles.target_speed[0]
        veh.length[i] = styles.length[0]
        veh.width[i] = styles.width[0]
        for name in STYLE_FIELDS:
            getattr(veh, name)[i] = styles.params[name][0]
        veh.spawn_time[i] = self.time
        veh.stop_time[i] = np.nan
        veh.free_time[i] = self._free_flow_time(
            route, s + veh.length[i] / 2, veh.target_speed[i], veh.lateral_acceleration[i]
        )
        veh.external[i] = external
        veh.external_acceleration[i] = 0.0
        veh.committed[i] = s + veh.length[i] / 2 > self.table.stop_s[route] + self.config.commit_distance
        self.policy.spawned(i)
        return int(veh.id[i])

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

    def live(self) -> VehicleState:
        """The live rows ``0..n-1`` of the vehicle state, read-only: how layers above the simulator read it (poses
        and leaders: :attr:`view`; one vehicle's row: :meth:`row_of`)."""
        return self.vehicles.rows(self.n, read_only=True)

    # ------------------------------------------------------------------------------------------ queries
    # What the layers above ask about one vehicle, by id (rows move when vehicles leave), read-only: the task's
    # rules, the env and the baselines ask these instead of reading the state arrays.

    def speed_of(self, vehicle_id: int) -> float:
        """Its speed (m/s)."""
        return float(self.vehicles.v[self.row_of(vehicle_id)])

    def length_of(self, vehicle_id: int) -> float:
        """Its length (m)."""
        return float(self.vehicles.length[self.row_of(vehicle_id)])

    def front_of(self, vehicle_id: int) -> float:
        """The arc length (m) of its front bumper along its route, as of the last step (:attr:`view`)."""
        return float(self.view.front[self.row_of(vehicle_id)])

    def has_committed(self, vehicle_id: int) -> bool:
        """Whether it has started its entry: its front ``simulation.commit_distance`` past its yield line."""
        return bool(self.vehicles.committed[self.row_of(vehicle_id)])

    def pose_of(self, vehicle_id: int) -> tuple[np.ndarray, np.ndarray]:
        """Its centre (x, y) and heading as (cos, sin), as of the last step."""
        row = self.row_of(vehicle_id)
        return self.view.xy[row], self.view.cos_sin[row]

    def curvature_of(self, vehicle_id: int) -> float:
        """The curvature (1/m) its route has where its centre is."""
        row = self.row_of(vehicle_id)
        return float(self.table.kappa_at(self.vehicles.route[row : row + 1], self.vehicles.s[row : row + 1])[0])

    def leader_of(self, vehicle_id: int) -> tuple[int, float]:
        """The row of the vehicle it follows and the bumper-to-bumper gap (m), as the drivers see it (virtual
        leaders included: a committed vehicle about to merge ahead); (-1, inf) for none."""
        row = self.row_of(vehicle_id)
        return int(self.view.leader[row]), float(self.view.leader_gap[row])

    def queue_leader_of(self, vehicle_id: int) -> tuple[int, float]:
        """The row of the vehicle physically ahead of it on its own lane and the gap (m), without virtual leaders
        (a circulating vehicle near its merge point is a conflict there, not a leader); (-1, inf) for none."""
        n, veh = self.n, self.vehicles
        leader, gap = lane_leader(self.table.runs, veh.route[:n], veh.s[:n], veh.length[:n], self.row_of(vehicle_id))
        return int(leader), float(gap)

    def ring_followers_of(self, vehicle_id: int) -> tuple[np.ndarray, np.ndarray]:
        """The passives already in the ring (centre past their own merge point) that have it as their leader:
        their gaps to it (m) and their speeds (m/s)."""
        n, veh, t = self.n, self.vehicles, self.table
        followers = np.flatnonzero(self.view.leader[:n] == self.row_of(vehicle_id))
        inside = (t.merge_s[veh.route[followers]] <= veh.s[followers]) & ~veh.external[followers]
        followers = followers[inside]
        return self.view.leader_gap[followers], veh.v[followers]

    def approach(self, entry: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The vehicles on ``entry``'s lanes (every route from it shares its approach): the arc lengths of their
        fronts and rears along their routes, and their speeds."""
        n, veh = self.n, self.vehicles
        lane = self.table.entry[veh.route[:n]] == entry
        half = veh.length[:n][lane] / 2
        s = veh.s[:n][lane]
        return s + half, s - half, veh.v[:n][lane]

    def merge_lag(self, entry: int, vehicle_id: int | None = None, after_inside: bool = False) -> tuple[float, bool]:
        """How a merge at ``entry`` looks now: the seconds until the next vehicle that crosses the entry's conflict
        zone reaches its merge point (inf: none coming), and whether one is inside that zone.

        :param vehicle_id: a vehicle left out (the one that would merge).
        :param after_inside: the next such vehicle not yet inside the zone (the gap offered behind the one
            passing, which drivers who go as it clears accept).
        """
        t, n, veh = self.table, self.n, self.vehicles
        routes = veh.route[:n]
        merge = t.span_end[routes, entry]
        crosses = np.isfinite(t.span_start[routes, entry]) & ~t.span_entering[routes, entry]
        if vehicle_id is not None:
            crosses[self.row_of(vehicle_id)] = False
        distance = merge - self.view.front
        inside = crosses & (self.view.front > t.span_start[routes, entry]) & (veh.s[:n] - veh.length[:n] / 2 < merge)
        coming = crosses & (distance > 0)
        if after_inside:
            coming &= ~inside
        lag = np.where(coming, arrival_times(distance, veh.v[:n]), np.inf).min(initial=np.inf)
        return float(lag), bool(inside.any())

    def conflict_timing(self, entry: int, vehicle_id: int | None = None) -> tuple[float, float]:
        """The entry's conflict zone as a driver waiting at its line judges it, at current speeds: the seconds
        until the next vehicle that crosses the zone reaches it (its front at the zone's start; inf: none coming),
        and the seconds until every vehicle now inside has left it (its rear past the zone's end; 0: none inside,
        inf: one stands in it). A driver who needs a few seconds to reach the zone from a stop goes when the one
        inside will have left by then, not only once it has (what :meth:`merge_lag`'s ``inside`` reads).

        :param vehicle_id: a vehicle left out (the one that would merge).
        """
        t, n, veh = self.table, self.n, self.vehicles
        routes = veh.route[:n]
        start, end = t.span_start[routes, entry], t.span_end[routes, entry]
        crosses = np.isfinite(start) & ~t.span_entering[routes, entry]
        if vehicle_id is not None:
            crosses[self.row_of(vehicle_id)] = False
        front, rear = self.view.front, veh.s[:n] - veh.length[:n] / 2
        inside = crosses & (front > start) & (rear < end)
        coming = crosses & (front <= start)
        arrival = np.where(coming, arrival_times(start - front, veh.v[:n]), np.inf).min(initial=np.inf)
        clearing = np.where(inside, arrival_times(end - rear, veh.v[:n]), 0.0).max(initial=0.0)
        return float(arrival), float(clearing)

    def boxes(self) -> np.ndarray:
        """Every vehicle as a box (n, 5): centre x, y, heading (rad), length, width (m), as of the last step."""
        n = self.n
        boxes = np.empty((n, 5))
        boxes[:, :2] = self.view.xy
        boxes[:, 2] = np.arctan2(self.view.cos_sin[:, 1], self.view.cos_sin[:, 0])
        boxes[:, 3] = self.vehicles.length[:n]
        boxes[:, 4] = self.vehicles.width[:n]
        return boxes

    def set_progress(self, vehicle_id: int, s: float, speed: float) -> None:
        """Put a vehicle driven by hand (an external one) at arc length ``s`` (m) of its route with speed ``speed``
        (m/s): a replayed recording drives its vehicles so; call :meth:`refresh_view` once all are placed."""
        row = self.row_of(vehicle_id)
        self.vehicles.s[row], self.vehicles.v[row] = s, speed

    def set_acceleration(self, vehicle_id: int, acceleration: float) -> None:
        """Acceleration (m/s^2) an external vehicle applies from the next step on."""
        self.vehicles.external_acceleration[self.row_of(vehicle_id)] = acceleration

    def set_path(self, vehicle_id: int, points: np.ndarray) -> None:
        """Make a vehicle drive the polyline ``points`` instead of its route's geometry (Bezier path noise).

        The vehicle keeps its route for interactions (leaders, yield line, conflict zones); its pose, used for
        collisions and observations, moves along ``points`` at the same fraction of the length.
        """
        points = np.asarray(points, dtype=float)
        seg = np.hypot(*np.diff(points, axis=0).T)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        grid = np.linspace(0.0, s[-1], max(2, int(s[-1] / self.config.sample_spacing) + 1))
        self.set_pose_grid(
            vehicle_id, np.stack([np.interp(grid, s, points[:, 0]), np.interp(grid, s, points[:, 1])], 1)
        )

    def set_pose_grid(self, vehicle_id: int, xy: np.ndarray) -> None:
        """Where a vehicle is at each arc length of its route: ``xy`` (m, 2) is its centre at m evenly spaced arc
        lengths from 0 to the route's length (a replayed recording's positions; headings follow the points).

        As with :meth:`set_path`, the route still decides interactions; only the pose moves."""
        xy = np.asarray(xy, dtype=float)
        if xy.ndim != 2 or xy.shape[1] != 2 or len(xy) < 2:
            raise ValueError(f"a pose grid needs (m >= 2, 2) points, got shape {xy.shape}")
        d = np.gradient(xy, axis=0)
        cs = d / np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)[:, None]
        route = self.vehicles.route[self.row_of(vehicle_id)]
        self.paths[vehicle_id] = (xy, cs, float(self.table.length[route]))
        self.refresh_view()

    def remove_vehicle(self, vehicle_id: int) -> None:
        self._remove_rows(np.array([self.row_of(vehicle_id)]))
        self.refresh_view()

    # ------------------------------------------------------------------------------------------ internals

    def _advance(self, acc: np.ndarray) -> None:
        n, t = self.n, self.table
        route = self.vehicles.route[:n]
        crossed, entered = advance_vehicles(
            self.vehicles.s[:n],
            self.vehicles.v[:n],
            self.vehicles.a[:n],
            self.vehicles.committed[:n],
            self.vehicles.length[:n],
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
            self.vehicles.stop_time[rows] = self.time + self.dt
            self.log.entries.extend((self.time + self.dt, int(t.entry[route[r]])) for r in rows)
        if entered.any():
            rows, legs = np.nonzero(entered)
            self.log.circulating.extend((self.time + self.dt, int(leg)) for leg in legs)

    def _remove_finished(self) -> None:
        n, veh = self.n, self.vehicles
        done = veh.s[:n] + veh.length[:n] / 2 >= self.table.length[veh.route[:n]]
        old = (self.time - veh.spawn_time[:n] > self.config.max_lifetime) & ~veh.external[:n]
        if self.steps % self.decision_every == 0 and old.any():
            for r in np.flatnonzero(old):
                if not any(d[1] == veh.id[r] for d in self.log.deadlocks):
                    self.log.deadlocks.append((self.time, int(veh.id[r])))
        if done.any():
            rows = np.flatnonzero(done)
            for r in rows:
                if not veh.external[r]:
                    rt = veh.route[r]
                    self.log.finished.append(
                        (
                            int(veh.id[r]),
                            int(self.table.entry[rt]),
                            int(self.table.exit[rt]),
                            float(veh.spawn_time[r]),
                            float(veh.stop_time[r]),
                            self.time,
                            float(veh.free_time[r]),
                        )
                    )
            self._remove_rows(rows)

    def _remove_rows(self, rows: np.ndarray) -> None:
        for r in sorted(rows.tolist(), reverse=True):
            self.paths.pop(int(self.vehicles.id[r]), None)
            del self._rows[int(self.vehicles.id[r])]
            last = self.n - 1
            self.vehicles.swap_remove(r, last)
            self.policy.removed(r, last)
            if r != last:
                self._rows[int(self.vehicles.id[r])] = r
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
        if self._spawn_passive(leg) is not None:
            self.pending[leg] = False
            self.pending_since[leg] = np.inf

    def spawn_at(self, leg: int) -> int | None:
        """A new passive at the start of ``leg``'s approach (route drawn from :attr:`destinations`, style drawn),
        as an arrival gets one: only where it fits behind the last vehicle from that leg, at a speed it can
        stop from behind it (at its comfortable deceleration, or the driver's ``braking`` if that is weaker).
        Returns its id, or None when there is no room."""
        vehicle_id = self._spawn_passive(leg)
        if vehicle_id is not None:
            self.refresh_view()
        return vehicle_id

    def _spawn_passive(self, leg: int) -> int | None:
        n, t = self.n, self.table
        if n >= self.capacity:
            return None
        route = int(self._route_of[leg, self.rng.choice(len(self.destinations), p=self.destinations[leg])])
        styles = sample_styles(self.drivers, 1, self.rng)
        length = float(styles.length[0])
        # Space on the approach: behind the rearmost point of any vehicle that started from this leg.
        same = t.entry[self.vehicles.route[:n]] == leg
        space = np.inf
        if same.any():
            space = float((self.vehicles.s[:n][same] - self.vehicles.length[:n][same] / 2).min()) - length
        s0 = float(styles.params["min_gap"][0])
        if space < s0 + 1.0:
            return None
        speed = min(float(styles.target_speed[0]), self._spawn_limit(route, length, space - s0, s0, styles))
        self.log.spawned += 1
        return self._insert(route, length / 2, speed, styles, external=False)

    def _spawn_limit(self, route: int, length: float, room: float, min_gap: float, styles: Styles) -> float:
        """The fastest a new vehicle may enter with ``room`` metres to stop behind its approach's last vehicle.

        Rule-based drivers (no ``braking`` in the driver contract) stop there at their style's comfortable
        deceleration. A driver that declares ``braking`` (the learned one, whose brake is bounded and whose
        actions hold for a decision period) gets the weaker of the two rates, one decision period of reaction,
        and must also be able to stop ``min_gap`` short of its yield line: a conflict that is due when it
        appears must not find it past the point where it can still yield (traced as the cause of entry crashes).
        """
        b = float(styles.params["comfort_deceleration"][0])
        braking = getattr(self.policy, "braking", None)  # optional in the driver contract
        if braking is None:
            return stopping_speed(room, b)
        b = min(b, float(braking))
        reaction = self.decision_every * self.dt
        to_line = float(self.table.stop_s[route]) - length - min_gap  # the front enters at s = length
        return min(stopping_speed(room, b, reaction), stopping_speed(to_line, b, reaction))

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
        route, s, length = self.vehicles.route[:n], self.vehicles.s[:n], self.vehicles.length[:n]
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
            self.vehicles.committed[:n],
            self.vehicles.v[:n],
            cfg.merge_lookahead,
            cfg.diverge_clearance,
            cfg.leader_horizon,
        )

    def _collisions(self) -> np.ndarray:
        n = self.n
        pairs = colliding_pairs(self.view.xy, self.view.cos_sin, self.vehicles.length[:n], self.vehicles.width[:n])
        if len(pairs):
            ids = self.vehicles.id[:n][pairs]
            passive = ~self.vehicles.external[:n][pairs].any(axis=1)
            self.log.collisions.extend((self.time, int(a), int(b), bool(p)) for (a, b), p in zip(ids, passive))
            return ids
        return np.empty((0, 2), dtype=np.int64)
