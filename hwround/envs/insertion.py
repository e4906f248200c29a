"""The roundabout insertion task as a highway-env environment (paper, section Decision-Making Module).

Life cycle (highway-env's ``AbstractEnv``): ``default_config`` -> ``reset`` (``_make_road``: the scenario's
road network and the traffic simulator, warmed up; ``_make_vehicles``: the actives) -> ``step`` (output
states -> accelerations, ``policy_frequency`` decisions per second of ``simulation.frequency`` Hz simulation)
-> ``_rewards`` / ``_outcome``. Passive traffic runs in :class:`~hwround.traffic.TrafficSimulator`; highway-env
provides the road network, lanes, the life cycle and gymnasium compliance.

One instance may hold several actives (``task.actives``), each with its own observation, reward and episode;
:class:`~hwround.envs.vec.MultiActiveVecEnv` presents them as SB3 ``VecEnv`` slots. The gymnasium API
(``reset`` / ``step``) drives a single active.
"""

from __future__ import annotations

import copy
import types
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import gymnasium as gym
import numpy as np
from highway_env.envs.common.abstract import AbstractEnv
from highway_env.road.road import Road

from hwround.config.schema import StartConfig, TaskConfig
from hwround.config.validation import check_scalar, deep_merge, from_mapping, to_mapping
from hwround.scenarios import Roundabout, make_scenario
from hwround.task.actions import OutputState, command_acceleration, curve_speed
from hwround.task.auxiliary import auxiliary_targets
from hwround.task.layers import resolve_layers
from hwround.task.observation import EgoView, WorldRaster, perceive
from hwround.task.path_noise import perturb_polyline
from hwround.task.reward import (
    cuts_in_front,
    r_danger,
    r_indecision,
    r_speed,
    r_terminal,
    safety_distance_violated,
)
from hwround.task.spawn import Start, find_start
from hwround.traffic import TrafficSimulator
from hwround.traffic.kernels import lane_leader
from hwround.traffic.view import arrival_times

#: Spacing (m) of the places a new active among driving ones may take when no drawn start fits.
SCAN_STEP = 0.5
#: Length of the vector observation: speed, target speed, aggressiveness, last action (one-hot of 3).
VECTOR_SIZE = 6
#: The vector's entries are clipped to +-this (aggressiveness may lie outside [0, 1]; speeds are scaled to ~1).
VECTOR_BOUND = 10.0
#: An active whose front is this close (m) to its route's end has reached it (the route ends at the map's edge).
REACH_MARGIN = 0.5


@dataclass
class Active:
    """One active vehicle and its episode."""

    vehicle_id: int
    route: int
    entry: int
    target_speed: float
    aggressiveness: float
    start_time: float
    frames: deque = field(repr=False)
    last_action: int | None = None
    previous_action: int | None = None
    decisions: int = 0
    speed_sum: float = 0.0
    passives_sum: int = 0  # passives present, summed over decisions (the traffic it met)
    state_counts: list[int] = field(default_factory=lambda: [0, 0, 0])  # decisions per output state
    stop_line_time: float = float("nan")
    episode_return: float = 0.0
    outcome: str | None = None
    path: np.ndarray | None = field(default=None, repr=False)
    # this active's packed static layers (navigable space, path, stop line by default)
    static: np.ndarray | None = field(default=None, repr=False)
    rng: np.random.Generator = field(default_factory=np.random.default_rng, repr=False)
    # the factor on every noise sigma this episode (task.noise_scale); 0: a clean episode
    noise_scale: float = 1.0


def episode_noise_scale(bounds: tuple[float, float], rng: np.random.Generator) -> float:
    """This episode's factor on the noise sigmas: uniform in ``bounds`` (task.noise_scale); a range of one
    value draws nothing, so the generator's stream (and every episode) stays as without the option."""
    low, high = bounds
    return float(low) if low == high else float(rng.uniform(low, high))


def check_action(action: Any) -> int:
    """An output state as an int: an integer (Python or numpy, or an integer array of one element) in 0..2.

    Floats and booleans are refused rather than truncated (1.5 is not an output state).
    """
    value = action
    if isinstance(value, np.ndarray) and value.size == 1:
        value = value.reshape(())[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(
            f"action {action!r} is not allowed; allowed: an integer output state "
            f"{', '.join(f'{s.value} ({s.name})' for s in OutputState)}"
        )
    if not 0 <= int(value) < len(OutputState):
        raise ValueError(f"action {int(value)} is not an output state; allowed: 0..{len(OutputState) - 1}")
    return int(value)


class RoundaboutInsertionEnv(AbstractEnv):
    """Enter a busy roundabout: observe the semantic view, output Permitted / Not Permitted / Caution.

    Config (``config={"task": {...}}``, a :class:`~hwround.config.schema.TaskConfig` or its mapping): scenario,
    level, actives, frequencies, time limit, start ranges, observation, action, reward and noise settings.
    ``reset(options=...)`` accepts ``aggressiveness``, ``target_speed``, ``entry`` and ``exit`` to fix this
    episode's values, and ``keep_traffic`` to keep the running traffic (True; the evaluation protocol's
    continuous traffic) or start anew with a warmup (False). Without it, ``reset()`` keeps the traffic when
    ``task.continuous_traffic`` is set and no seed is given.
    """

    # Frames come at the simulation's rate (its default; a config may change it).
    metadata = {"render_modes": ["rgb_array"], "render_fps": round(TaskConfig().simulation.frequency)}

    @classmethod
    def default_config(cls) -> dict:
        config = super().default_config()
        task = TaskConfig()
        # highway-env's own keys mirror the task's (configure() keeps them in step).
        config.update(
            {"task": task, "simulation_frequency": task.simulation.frequency, "policy_frequency": task.policy_frequency}
        )
        return config

    def __init__(self, config: dict | None = None, render_mode: str | None = None, scenario: str | None = None) -> None:
        """:param config: highway-env config; its ``task`` (a mapping) is merged over the defaults.
        :param render_mode: ``"rgb_array"`` or None.
        :param scenario: the default scenario (the registered ids set it); ``config["task"]["scenario"]`` wins.
        """
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode {render_mode!r} is not supported; allowed: None, 'rgb_array'")
        if scenario is not None:
            config = dict(config or {})
            task = config.get("task", {})
            if isinstance(task, Mapping):
                config["task"] = {"scenario": scenario, **task}
        self.sim: TrafficSimulator | None = None
        #: False until a reset() has completed (and again while one runs): step() needs a finished reset.
        self._ready = False
        self.roundabout: Roundabout | None = None
        self.actives: list[Active] = []
        self._scenario_key = None
        self._renderer = None
        self._observation_enabled = True
        #: Called with the env after every simulation step (video recorders use it).
        self.step_hooks: list = []
        super().__init__(config, render_mode)

    # ------------------------------------------------------------------------------------------ config

    def configure(self, config: dict | None) -> None:
        """highway-env's ``configure``; a ``task`` mapping is merged key by key over the current task config.

        A key highway-env's and this env's defaults lack (a typo such as ``taks``) is refused, naming it."""
        if config:
            if not isinstance(config, Mapping):
                raise ValueError(f"config = {config!r} is not allowed; allowed: a mapping of config keys")
            known = self.default_config()
            unknown = sorted(set(config) - set(known))
            if unknown:
                raise ValueError(
                    f"unknown config key(s) {unknown}; allowed: {sorted(known)} (the task's settings go in 'task')"
                )
            task = config.get("task")
            if task is not None and not isinstance(task, (Mapping, TaskConfig)):
                raise ValueError(
                    f"config['task'] = {task!r} is not allowed; allowed: a mapping of TaskConfig keys (e.g. "
                    "{'level': 'low'}) or a TaskConfig"
                )
        if config and "task" in config and isinstance(config["task"], Mapping):
            current = self.config.get("task") if hasattr(self, "config") else None
            base = to_mapping(current) if isinstance(current, TaskConfig) else {}
            merged = deep_merge(base, config["task"])
            config = {**config, "task": from_mapping(TaskConfig, merged, source="<env config>", prefix="task")}
        super().configure(config)
        task: TaskConfig = self.config["task"]
        # One source for the frequencies: the task config; highway-env's keys mirror it.
        self.config["simulation_frequency"] = task.simulation.frequency
        self.config["policy_frequency"] = task.policy_frequency

    @property
    def task(self) -> TaskConfig:
        return self.config["task"]

    @property
    def time_limit(self) -> float:
        """The active's available time (s): the task's ``time_limit``, or else the scenario's."""
        if self.task.time_limit is not None:
            return self.task.time_limit
        return self.roundabout.config.time_limit

    def define_spaces(self) -> None:
        obs = self.task.observation
        self.observation_space = gym.spaces.Dict(
            {
                "image": gym.spaces.Box(0, 255, (len(obs.layers) * obs.frames, obs.size, obs.size), dtype=np.uint8),
                "vector": gym.spaces.Box(-VECTOR_BOUND, VECTOR_BOUND, (VECTOR_SIZE,), dtype=np.float32),
            }
        )
        self.action_space = gym.spaces.Discrete(len(OutputState))

    def set_observation_enabled(self, enabled: bool) -> None:
        """Skip rasterizing images (zeros instead) for policies that read privileged state: a speed option."""
        self._observation_enabled = enabled

    # ------------------------------------------------------------------------------------------ life cycle

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        self._ready = False
        options = dict(options or {})
        if "config" in options:
            self.configure(options.pop("config"))
            self.define_spaces()
        options = self._checked_options(options)
        gym.Env.reset(self, seed=seed)
        self.time = self.steps = 0
        self.done = False
        keep = options.pop("keep_traffic", seed is None and self.task.continuous_traffic)
        keep = keep and self.sim is not None and self._scenario_key == self._traffic_key()
        if not keep:
            self._make_road(seed)
        else:
            for active in self.actives:
                if self.row(active) is not None:
                    self.sim.remove_vehicle(active.vehicle_id)
        self.actives = []
        self._make_vehicles(options)
        self._ready = True
        return self.observation(self.actives[0]), self.info_for(self.actives[0], {})

    #: What ``reset(options=...)`` accepts.
    RESET_OPTIONS = ("aggressiveness", "target_speed", "entry", "exit", "keep_traffic", "config")

    def _checked_options(self, options: dict) -> dict:
        """The episode options, validated before anything changes (bounds from :class:`TaskConfig`)."""
        unknown = set(options) - set(self.RESET_OPTIONS)
        if unknown:
            raise ValueError(f"unknown reset option(s) {sorted(unknown)}; allowed: {', '.join(self.RESET_OPTIONS)}")
        out = dict(options)
        for name in ("aggressiveness", "target_speed"):
            if name in out:
                out[name] = check_scalar(TaskConfig, name, out[name], float, source="reset(options)")
        for name in ("entry", "exit"):
            if name in out:
                value = out[name]
                if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
                    raise ValueError(f"reset option {name} = {value!r} is not allowed; allowed: an integer leg index")
                out[name] = int(value)
        if "keep_traffic" in out and not isinstance(out["keep_traffic"], (bool, np.bool_)):
            raise ValueError(
                f"reset option keep_traffic = {out['keep_traffic']!r} is not allowed; allowed: True, False"
            )
        return out

    def _traffic_key(self) -> tuple:
        task = self.task
        return task.scenario, task.scenario_seed, task.level, task.drivers, task.simulation, task.actives

    def _make_road(self, seed: int | None) -> None:
        task = self.task
        key = self._traffic_key()
        if self._scenario_key != key:
            self.roundabout = make_scenario(task.scenario, task.scenario_seed)
            self.road = Road(network=self.roundabout.road_network(), np_random=self.np_random)
            self.sim = TrafficSimulator(
                self.roundabout, task.level, task.drivers, task.simulation, seed=0, extra_capacity=task.actives
            )
            self._scenario_key = key
            self._raster_key = None
            self._renderer = None
        if self._raster_key != (key, task.observation):
            layers = resolve_layers(task.observation.layers)
            self.raster = WorldRaster(self.roundabout, task.observation, layers)
            self.view = EgoView(self.raster, task.observation, layers)
            self._raster_key = (key, task.observation)
            self._static_cache: dict[tuple, np.ndarray] = {}
        traffic_seed = int(self.np_random.integers(2**31)) if seed is None else seed
        self.sim.reset(traffic_seed)
        self.sim.run(task.warmup)

    def _make_vehicles(self, options: dict) -> None:
        n_legs = self.roundabout.n_legs
        if self.task.actives == 1:
            # One active: its entry is drawn per episode (or given), so every leg gets evaluated.
            entry = int(options.get("entry", self.np_random.integers(n_legs)))
            if not 0 <= entry < n_legs:
                raise ValueError(f"entry {entry} does not exist (legs 0..{n_legs - 1})")
            self.actives.append(self._spawn_active(entry, options))
            return
        # Several actives: one per entry, round robin (the paper trains at every entry at once). The later ones
        # look harder for room before waiting: the ones already placed would wait with them.
        for k in range(self.task.actives):
            self.actives.append(self._spawn_active(k % n_legs, options if k == 0 else {}, wait=k == 0))

    def respawn(self, k: int) -> None:
        """Replace active ``k``, whose episode has ended, by a new one at the same entry in the running traffic
        (the others drive on undisturbed: it does not wait for room, see :meth:`_spawn_active`)."""
        old = self.actives[k]
        if old.outcome is None:
            raise RuntimeError(f"active {k} is still driving: only an ended episode makes room for a new active")
        if self.row(old) is not None:
            self.sim.remove_vehicle(old.vehicle_id)
        self.actives[k] = self._spawn_active(old.entry, {}, wait=False)

    def _spawn_active(self, entry: int, options: Mapping[str, Any], wait: bool = True) -> Active:
        """A new active at ``entry``, placed only where it fits (:mod:`hwround.task.spawn`).

        When no drawn start fits, the traffic runs on, a decision period at a time, until one does. Without
        ``wait`` (a new active among others that are driving) the search first widens to the whole approach, as
        slow as fits, with followers allowed their hardest braking: the others drive on undisturbed unless the
        approach is jammed.
        """
        task, sim = self.task, self.sim
        rng = np.random.default_rng(self.np_random.integers(2**63))
        n_legs = self.roundabout.n_legs
        exits = [x for x in range(n_legs) if x != entry]
        exit_ = int(options.get("exit", exits[rng.integers(len(exits))]))
        if not 0 <= exit_ < n_legs:
            raise ValueError(f"exit {exit_} does not exist (legs 0..{n_legs - 1})")
        route = self.roundabout.route(entry, exit_)
        aggressiveness = float(options.get("aggressiveness", rng.uniform(*task.aggressiveness)))
        target = float(options.get("target_speed", rng.uniform(*task.target_speed)))
        start = self._fit_start(route, entry, target, rng, task.start)
        if start is None:
            self._check_room_to_start(route, entry)
        if start is None and not wait:
            # Any free place on the approach, nearest to the drawn range first, as slow as fits; a follower
            # may have to brake as hard as it can (drivers.max_braking) rather than comfortably.
            farthest = route.stop_s - task.length - task.start.margin
            scan = np.arange(0.0, farthest, SCAN_STEP)
            scan = scan[np.argsort(np.abs(scan - np.mean(task.start.distance)), kind="stable")]
            hard = replace(task.start, follower_braking=task.drivers.max_braking)
            start = self._fit_start(route, entry, target, rng, hard, scan)
        waited = 0.0
        while start is None:
            # Wait for room: the traffic runs on a decision period; actives already driving keep their last
            # output state (Not Permitted before their first decision).
            if waited >= task.start.max_wait:
                raise RuntimeError(
                    f"no start fits at entry {entry} after {waited:.0f} s of traffic (task.start.max_wait): "
                    "its approach stays jammed"
                )
            for _ in range(self._substeps()):
                for other in self.actives:
                    if other.outcome is None and self.row(other) is not None:
                        sim.set_acceleration(other.vehicle_id, self._acceleration(other))
                sim.step()
            waited += 1.0 / task.policy_frequency
            start = self._fit_start(route, entry, target, rng, task.start)
        s, speed = start.s, start.speed
        vid = sim.add_vehicle(
            route.index,
            s,
            speed,
            aggressiveness=aggressiveness,
            target_speed=target,
            length=task.length,
            width=task.width,
            external=True,
        )
        active = Active(
            vid, route.index, entry, target, aggressiveness, sim.time, deque(maxlen=task.observation.frames), rng=rng
        )
        active.noise_scale = episode_noise_scale(task.noise_scale, rng)
        path = route.polyline(task.simulation.sample_spacing)
        path_noised = task.path_noise.enabled and active.noise_scale > 0.0
        if path_noised:
            stop_index = int(route.stop_s / route.length * (len(path) - 1))
            noise = task.path_noise
            sigma = noise.control_sigma * active.noise_scale
            path, _ = perturb_polyline(path, stop_index, rng, sigma, noise.max_offset)
            sim.set_path(vid, path)
        active.path = path
        if path_noised:
            active.static = self.raster.draw_episode(path, self.roundabout.stop_lines[entry], task.observation)
        else:  # the same layers for every episode on this route: rasterize them once
            key = (route.index, task.observation)
            if key not in self._static_cache:
                self._static_cache[key] = self.raster.draw_episode(
                    path, self.roundabout.stop_lines[entry], task.observation
                )
            active.static = self._static_cache[key]
        frame = self._frame(active)
        for _ in range(task.observation.frames):
            active.frames.append(frame)
        return active

    # ------------------------------------------------------------------------------------------ stepping

    def step(self, action: int) -> tuple[dict, float, bool, bool, dict]:
        if not self._ready:
            raise RuntimeError("call reset() before step() (no reset() has completed since the env was made or failed)")
        action = check_action(action)
        if len(self.actives) != 1:
            raise RuntimeError(
                f"this env holds {len(self.actives)} actives: drive them through hwround.envs.MultiActiveVecEnv"
            )
        active = self.actives[0]
        if active.outcome is not None:
            raise RuntimeError("the episode has ended: call reset()")
        terms = self.step_actives(np.array([action]))[0]
        self.steps += 1
        self.time = self.sim.time - active.start_time
        obs = self.observation(active)
        # A time-over ends the task (paper, Reward: r_terminal = -1 "if the time available ... expires"): it is
        # terminal, not a truncation, so learners do not bootstrap past it (the observation has no clock).
        terminated = active.outcome is not None
        truncated = False
        return obs, terms["reward"], terminated, truncated, self.info_for(active, terms)

    def step_actives(self, actions: np.ndarray) -> list[dict]:
        """Advance one decision for every active; returns each one's reward terms (outcomes set on them)."""
        if not self._ready:
            raise RuntimeError(
                "call reset() before stepping (no reset() has completed since the env was made or failed)"
            )
        actions = [check_action(a) for a in np.asarray(actions).reshape(-1)]
        if len(actions) != len(self.actives):
            raise ValueError(f"{len(actions)} actions for {len(self.actives)} actives")
        sim = self.sim
        live = [a for a in self.actives if a.outcome is None]
        for active, action in zip(self.actives, actions):
            if active.outcome is None:
                active.previous_action, active.last_action = active.last_action, int(action)
                active.state_counts[int(action)] += 1
        crashed: set[int] = set()
        for _ in range(self._substeps()):
            for active in live:
                if active.vehicle_id not in crashed and self.row(active) is not None:
                    sim.set_acceleration(active.vehicle_id, self._acceleration(active))
            pairs = sim.step()
            if len(pairs):
                crashed.update(int(v) for v in pairs.ravel())
            for hook in self.step_hooks:
                hook(self)
            if all(self.row(a) is None for a in live):
                break  # every active reached the end of its route and left the simulation
        results = []
        for active in self.actives:
            if active not in live:
                results.append({"reward": 0.0})
                continue
            terms = self._rewards(active, crashed)
            active.episode_return += terms["reward"]
            results.append(terms)
        for active in live:
            if active.outcome is not None and self.row(active) is not None:
                sim.remove_vehicle(active.vehicle_id)
        return results

    def _check_room_to_start(self, route, entry: int) -> None:
        """Refuse an approach too short for any start (a map's stub of a road before its yield line), rather than
        wait for room that never comes."""
        task = self.task
        room = route.stop_s - task.length - task.start.margin  # the farthest start distance that fits
        where = f"entry {entry}'s approach is {route.stop_s:.1f} m from where its road begins to its yield line"
        if room <= 0:
            raise ValueError(
                f"{where}; an active starts on it only if it is longer than the active ({task.length:g} m, "
                f"task.length) and the clearance behind it ({task.start.margin:g} m, task.start.margin): extend "
                "the approach (a map's road before the yield line) or lower those"
            )
        if room < task.start.distance[0]:
            raise ValueError(
                f"{where}; the nearest start of task.start.distance {list(task.start.distance)} m needs "
                f"{task.start.distance[0] + task.length + task.start.margin:g} m (with the active's length and "
                f"task.start.margin): lower task.start.distance to at most {room:.1f} m there, or extend the approach"
            )

    def _fit_start(
        self,
        route,
        entry: int,
        target_speed: float,
        rng: np.random.Generator,
        cfg: StartConfig,
        scan: np.ndarray | None = None,
    ) -> Start | None:
        sim = self.sim
        n = sim.n
        lane = sim.table.entry[sim.vehicles.route[:n]] == entry  # every route from this entry shares its approach
        half = sim.vehicles.length[:n][lane] / 2
        s = sim.vehicles.s[:n][lane]
        return find_start(
            route.stop_s,
            self.task.length,
            target_speed,
            s + half,
            s - half,
            sim.vehicles.v[:n][lane],
            rng,
            cfg,
            self.task.action.max_deceleration,
            scan,
        )

    def _substeps(self) -> int:
        """Simulation steps per decision."""
        return max(1, int(round(self.task.simulation.frequency / self.task.policy_frequency)))

    def row(self, active: Active) -> int | None:
        """The row of ``active`` in the simulator's state arrays (None once it has left the road)."""
        return self.sim.find_row(active.vehicle_id)

    def has_entered(self, active: Active) -> bool:
        """Whether ``active`` has started its entry: its front is ``simulation.commit_distance`` past its yield
        line (stopped at the line, it has not)."""
        return bool(self.sim.vehicles.committed[self.row(active)])

    def active_leader(self, active: Active) -> tuple[int, float]:
        """The row of the vehicle ahead of ``active`` and the bumper-to-bumper gap (-1, inf: none).

        Until it enters (its front ``simulation.commit_distance`` past its yield line, as the passives judge it),
        only a vehicle physically ahead on its own lane (a queue): a circulating vehicle near its merge point is
        a conflict there, not a leader. Once it enters, the simulator's leader, which includes a vehicle it
        merges behind.
        """
        sim, row = self.sim, self.row(active)
        if self.has_entered(active):
            return int(sim.view.leader[row]), float(sim.view.leader_gap[row])
        n = sim.n
        leader, gap = lane_leader(
            sim.table.runs, sim.vehicles.route[:n], sim.vehicles.s[:n], sim.vehicles.length[:n], row
        )
        return int(leader), float(gap)

    def merge_lag(self, active: Active, after_inside: bool = False) -> tuple[float, bool]:
        """How the active's merge looks now: the seconds until the next vehicle that crosses its entry's
        conflict zone reaches the merge point (inf: none coming), and whether one is inside that zone.
        ``after_inside``: the next such vehicle not yet inside the zone (the gap offered behind the one passing,
        which drivers who go as it clears accept).

        Gap acceptance (:class:`~hwround.baselines.CriticalGapPolicy`) and the auxiliary targets read it."""
        sim, t = self.sim, self.sim.table
        row = self.row(active)
        n, leg = sim.n, active.entry
        routes = sim.vehicles.route[:n]
        merge = t.span_end[routes, leg]
        crosses = np.isfinite(t.span_start[routes, leg]) & ~t.span_entering[routes, leg]
        crosses[row] = False
        distance = merge - sim.view.front
        inside = (
            crosses
            & (sim.view.front > t.span_start[routes, leg])
            & (sim.vehicles.s[:n] - sim.vehicles.length[:n] / 2 < merge)
        )
        coming = crosses & (distance > 0)
        if after_inside:
            coming &= ~inside
        lag = np.where(coming, arrival_times(distance, sim.vehicles.v[:n]), np.inf).min(initial=np.inf)
        return float(lag), bool(inside.any())

    def distance_to_stop_line(self, active: Active) -> float:
        """Metres from the active's front bumper to its yield line (negative once past it)."""
        row = self.row(active)
        return float(self.sim.table.stop_s[active.route] - self.sim.view.front[row])

    def _acceleration(self, active: Active) -> float:
        row = self.row(active)
        sim, a = self.sim, self.task.action
        front = sim.vehicles.s[row] + sim.vehicles.length[row] / 2
        to_stop = float(sim.table.stop_s[active.route] - front)
        if a.stop_behind_leader and to_stop > 0:
            leader, gap = self.active_leader(active)
            if leader >= 0:
                # A car queued before the yield line is where "stop at the line" has to stop.
                to_stop = max(min(to_stop, gap - a.leader_margin), 1e-3)
        curvature = float(sim.table.kappa_at(sim.vehicles.route[row : row + 1], sim.vehicles.s[row : row + 1])[0])
        state = OutputState.NOT_PERMITTED if active.last_action is None else active.last_action
        return command_acceleration(
            state,
            float(sim.vehicles.v[row]),
            active.target_speed,
            to_stop,
            a.max_acceleration,
            a.max_deceleration,
            a.hysteresis,
            curve_speed(curvature, a.lateral_acceleration),
        )

    # ------------------------------------------------------------------------------------------ judging

    def _outcome(self, active: Active, crashed: set[int]) -> str | None:
        if active.vehicle_id in crashed:
            return "crash"
        row = self.row(active)
        if row is None or self.sim.view.front[row] >= self.sim.table.length[active.route] - REACH_MARGIN:
            return "reach"
        if self.sim.time - active.start_time >= self.time_limit - 1e-9:
            return "time_over"
        return None

    def _danger(self, active: Active, row: int) -> tuple[bool, bool]:
        """d_s and c_f of the paper's r_danger, from the simulator's leaders (see docs/task.md, Reward)."""
        sim, cfg = self.sim, self.task.reward
        n = sim.n
        leader, gap = self.active_leader(active)
        d_s = bool(leader >= 0 and safety_distance_violated(gap, sim.vehicles.v[row], cfg))
        # c_f: while the active merges (front past its yield line, rear not yet a length past the merge),
        # a passive already in the ring has it as leader within 3 s of its own travel.
        t = sim.table
        front = sim.view.front[row]
        merging = t.stop_s[active.route] <= front <= t.merge_s[active.route] + 2 * sim.vehicles.length[row]
        c_f = False
        if merging:
            followers = np.flatnonzero(sim.view.leader[:n] == row)
            for f in followers:
                inside = t.merge_s[sim.vehicles.route[f]] <= sim.vehicles.s[f] and not sim.vehicles.external[f]
                if inside and cuts_in_front(sim.view.leader_gap[f], sim.vehicles.v[f], cfg):
                    c_f = True
        return d_s, c_f

    def _rewards(self, active: Active, crashed: set[int]) -> dict:
        cfg = self.task.reward
        active.outcome = self._outcome(active, crashed)
        row = self.row(active)
        speed = float(self.sim.vehicles.v[row]) if row is not None else active.target_speed
        d_s, c_f = self._danger(active, row) if row is not None else (False, False)
        if row is not None and np.isnan(active.stop_line_time):
            if self.sim.view.front[row] >= self.sim.table.stop_s[active.route]:
                active.stop_line_time = self.sim.time - active.start_time
        terms = {
            "r_danger": r_danger(active.aggressiveness, d_s, c_f, cfg),
            "r_terminal": r_terminal(active.outcome, active.aggressiveness, cfg),
            "r_indecision": r_indecision(active.previous_action, active.last_action, cfg)
            if active.previous_action is not None
            else 0.0,
            "r_speed": r_speed(speed, active.target_speed, cfg),
            "d_s": d_s,
            "c_f": c_f,
        }
        terms["reward"] = terms["r_danger"] + terms["r_terminal"] + terms["r_indecision"] + terms["r_speed"]
        active.decisions += 1
        active.speed_sum += speed
        active.passives_sum += self.sim.n_passive
        if active.outcome is None:
            active.frames.append(self._frame(active))
        return terms

    # ------------------------------------------------------------------------------------------ observing

    def vehicle_boxes(self) -> np.ndarray:
        """Every vehicle on the road as a box (n, 5): x, y, heading, length, width (what the obstacles layer draws,
        before perception noise)."""
        sim = self.sim
        n = sim.n
        boxes = np.empty((n, 5))
        boxes[:, :2] = sim.view.xy
        boxes[:, 2] = np.arctan2(sim.view.cos_sin[:, 1], sim.view.cos_sin[:, 0])
        boxes[:, 3] = sim.vehicles.length[:n]
        boxes[:, 4] = sim.vehicles.width[:n]
        return boxes

    def _frame(self, active: Active) -> np.ndarray:
        obs = self.task.observation
        if not self._observation_enabled:
            return np.zeros((len(obs.layers), obs.size, obs.size), dtype=np.uint8)
        sim = self.sim
        row = self.row(active)
        boxes = self.vehicle_boxes()
        if self.task.perception_noise.enabled and active.noise_scale > 0.0:
            boxes = perceive(boxes, row, self.task.perception_noise, active.rng, active.noise_scale)
        return self.view.frame(sim.view.xy[row], sim.view.cos_sin[row], boxes, active.static)

    def observation(self, active: Active) -> dict:
        obs = self.task.observation
        row = self.row(active)
        speed = float(self.sim.vehicles.v[row]) if row is not None else 0.0
        vector = np.zeros(VECTOR_SIZE, dtype=np.float32)
        vector[0] = speed / obs.speed_scale
        vector[1] = active.target_speed / obs.speed_scale
        vector[2] = active.aggressiveness
        if active.last_action is not None:
            vector[3 + active.last_action] = 1.0
        return {
            "image": np.concatenate(list(active.frames), axis=0),
            "vector": np.clip(vector, -VECTOR_BOUND, VECTOR_BOUND),
        }

    def info_for(self, active: Active, terms: dict) -> dict:
        info = {k: v for k, v in terms.items() if k != "reward"}
        info.update(
            {
                "outcome": active.outcome,
                "aggressiveness": active.aggressiveness,
                "target_speed": active.target_speed,
                "elapsed": self.sim.time - active.start_time,
                "mean_speed": active.speed_sum / max(active.decisions, 1),
                "mean_passives": active.passives_sum / max(active.decisions, 1),
                # None until the yield line is crossed (NaN would break determinism checks: NaN != NaN).
                "stop_line_time": None if np.isnan(active.stop_line_time) else active.stop_line_time,
                "entry": active.entry,
                "route": active.route,
                "output_state": active.last_action,
                "state_counts": tuple(active.state_counts),
            }
        )
        if active.outcome is not None:
            info["is_success"] = active.outcome == "reach"
        elif self.task.auxiliary_targets.enabled:
            info["auxiliary_targets"] = self.auxiliary_targets(active)
        return info

    def auxiliary_targets(self, active: Active) -> np.ndarray:
        """The training-only prediction targets of :mod:`hwround.task.auxiliary` for ``active`` (on the road)."""
        lag, occupied = self.merge_lag(active)
        _, gap = self.active_leader(active)
        return auxiliary_targets(lag, occupied, self.distance_to_stop_line(active), gap, self.task.auxiliary_targets)

    # ------------------------------------------------------------------------------------------ rendering

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            gym.logger.warn(
                "You are calling render method without specifying any render mode. "
                f'You can specify the render_mode at initialization, e.g. gym.make("{self._spec_id()}", '
                'render_mode="rgb_array")'
            )
            return None
        from hwround.rendering import TrafficRenderer

        if self._renderer is None:
            self._renderer = TrafficRenderer(self.roundabout)
        return self._renderer.render_traffic(self.sim)

    def _spec_id(self) -> str:
        spec = getattr(self, "spec", None)
        return spec.id if spec is not None else type(self).__name__

    # ------------------------------------------------------------------------------------------ snapshots

    def __deepcopy__(self, memo: dict) -> RoundaboutInsertionEnv:
        """An exact copy: stepped with the same actions it gives the same observations, rewards and outcomes as
        this env would (traffic, random generators, drivers' memory and the actives are copied). What never
        changes once built is shared, not copied (geometry, route tables, rasters, configs, spaces, the learned
        passives' weights), so a copy costs milliseconds. The copy has no viewer and no renderer; of the step
        hooks it keeps the plain functions (stateless, such as a replay's sync), not recorders' methods."""
        for part in self.immutable_parts():
            if part is not None:
                memo.setdefault(id(part), part)
        memo[id(self._renderer)] = None
        memo[id(self.step_hooks)] = [h for h in self.step_hooks if isinstance(h, types.FunctionType)]
        return super().__deepcopy__(memo)

    def immutable_parts(self) -> list[Any]:
        """What copies of this env share instead of copying: built once, never changed (a subclass that holds
        more such parts adds them)."""
        shared = [self.roundabout, getattr(self, "raster", None), getattr(self, "view", None), self.road]
        shared += [self.observation_space, self.action_space, self.config.get("task")]
        shared += [self._scenario_key, getattr(self, "_raster_key", None)]  # tuples of frozen configs
        shared += list(getattr(self, "_static_cache", {}).values())
        for active in self.actives:
            shared += [active.static, active.path]
        return shared

    def snapshot(self) -> RoundaboutInsertionEnv:
        """A copy of this env as it is now (see :meth:`__deepcopy__`): step it to look ahead, or hand it to
        :meth:`restore` to put this env back to this moment, as often as needed."""
        return copy.deepcopy(self)

    def restore(self, snapshot: RoundaboutInsertionEnv) -> None:
        """Put this env back to the moment ``snapshot`` (from :meth:`snapshot`) was taken; the snapshot itself is
        left as it is, so it can be restored again. The viewer, renderer and step hooks stay this env's own."""
        if type(snapshot) is not type(self):
            name = type(self).__name__
            raise TypeError(f"snapshot is a {type(snapshot).__name__}; allowed: a snapshot() of a {name}")
        keep = {key: self.__dict__[key] for key in ("viewer", "_record_video_wrapper", "_renderer", "step_hooks")}
        self.__dict__.update(copy.deepcopy(snapshot).__dict__)
        self.__dict__.update(keep)

    def __getstate__(self) -> dict:
        """Pickled without the renderer and the viewer (pygame windows do not pickle): the next ``render()`` makes
        them again. Everything else, the traffic and every random generator, is kept."""
        state = self.__dict__.copy()
        for key in ("_renderer", "viewer", "_record_video_wrapper"):
            if key in state:
                state[key] = None
        return state

    def close(self) -> None:
        self._renderer = None
