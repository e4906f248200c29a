"""The roundabout insertion task as a highway-env environment (paper, section Decision-Making Module).

Life cycle (highway-env's ``AbstractEnv``): ``default_config`` -> ``reset`` (``_make_road``: the scenario's
road network and the traffic simulator, warmed up; ``_make_vehicles``: the actives) -> ``step`` (output
states -> accelerations, ``policy_frequency`` decisions per second of ``simulation.frequency`` Hz simulation)
-> per active ``_judge`` (the outcome) -> ``_rewards`` (the paper's terms) -> ``_reward`` (their sum) ->
``_is_terminated`` / ``_is_truncated`` -> ``_info``, hooks a subclass overrides as highway-env's. Passive
traffic runs in :class:`~hwround.traffic.TrafficSimulator`; highway-env provides the road network, lanes, the
life cycle and gymnasium compliance.

The env assembles the task's parts, each in its own module of :mod:`hwround.task`, and asks the simulator
through its query API (by vehicle id) rather than reading its state arrays:

* where a new active starts: :mod:`~hwround.task.spawn` (starts that fit), :mod:`~hwround.task.path_noise`
  (its episode's path);
* what it sees: :class:`~hwround.task.observer.ActiveObserver` (frames), ``observation_vector``;
* what its reward reads: :mod:`~hwround.task.judging` (leader, d_s, c_f, outcome), and the terms themselves:
  :mod:`~hwround.task.reward`;
* how its output state drives it: :func:`~hwround.task.actions.command_acceleration`.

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
from typing import TYPE_CHECKING, Any, ClassVar

import gymnasium as gym
import numpy as np
from highway_env.envs.common.abstract import AbstractEnv
from highway_env.road.road import Road

from hwround.config.schema import StartConfig, TaskConfig
from hwround.config.validation import check_scalar, deep_merge, from_mapping, shown, to_mapping
from hwround.scenarios import Roundabout, make_scenario
from hwround.task import judging
from hwround.task.actions import OutputState, command_acceleration, curve_speed
from hwround.task.auxiliary import auxiliary_targets
from hwround.task.network import register_network
from hwround.task.observer import VECTOR_BOUND, VECTOR_SIZE, ActiveObserver, observation_vector
from hwround.task.path_noise import episode_path
from hwround.task.reward import r_danger, r_indecision, r_speed, r_terminal
from hwround.task.spawn import Start, check_room_to_start, fit_start
from hwround.traffic import TrafficSimulator

#: Spacing (m) of the places a new active among driving ones may take when no drawn start fits.
SCAN_STEP = 0.5

if TYPE_CHECKING:  # the renderer is imported when render() first runs
    from hwround.rendering import TrafficRenderer


# DA3C("CnnPolicy", env) on this env's Dict(image, vector) builds the paper's network; model files may name it.
register_network()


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
    RENDER_MODES = ("rgb_array",)
    metadata: ClassVar[dict[str, Any]] = {
        "render_modes": list(RENDER_MODES),
        "render_fps": round(TaskConfig().simulation.frequency),
    }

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
        :param scenario: the scenario a registered id names; a ``config["task"]["scenario"]`` that names another
            is refused (one precedence, as the command line's: the id's scenario is the id's, never overridden).
        """
        if render_mode is not None and render_mode not in self.RENDER_MODES:
            raise ValueError(f"render_mode {render_mode!r} is not supported; allowed: None, 'rgb_array'")
        if config is not None and not isinstance(config, Mapping):
            raise ValueError(
                f"config = {shown(config)} is not allowed; allowed: a mapping of config keys, e.g. "
                "{'task': {'level': 'low'}}"
            )
        if scenario is not None:
            config = dict(config or {})
            task = config.get("task", {})
            if isinstance(task, Mapping):
                given = task.get("scenario", scenario)
                if given != scenario:
                    raise ValueError(
                        f"config task.scenario = {shown(given)} contradicts the id's scenario {scenario!r}: make the "
                        f"id of that scenario (hwround.registration.ENV_IDS), or build RoundaboutInsertionEnv("
                        "config=...) with no scenario of its own"
                    )
                config["task"] = {"scenario": scenario, **task}
        # The traffic, what the actives see and the roundabout are built by the first reset() (step() refuses to run
        # before one has completed): typed as what they are from then on.
        self.sim: TrafficSimulator = None  # type: ignore[assignment]
        #: What the actives see (built with the road: the scenario's raster and each route's static layers).
        self.observer: ActiveObserver = None  # type: ignore[assignment]
        #: False until a reset() has completed (and again while one runs): step() needs a finished reset.
        self._ready = False
        self.roundabout: Roundabout = None  # type: ignore[assignment]
        self.actives: list[Active] = []
        self._scenario_key: tuple | None = None
        self._renderer: TrafficRenderer | None = None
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
        settings: TaskConfig = self.config["task"]
        # One source for the frequencies: the task config; highway-env's keys mirror it.
        self.config["simulation_frequency"] = settings.simulation.frequency
        self.config["policy_frequency"] = settings.policy_frequency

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
        self.time, self.steps = 0.0, 0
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
            self._observer_key = None
            self._renderer = None
        if self._observer_key != (key, task.observation):
            self.observer = ActiveObserver(self.roundabout, task.observation)
            self._observer_key = (key, task.observation)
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
        low, high = task.aggressiveness
        aggressiveness = float(options.get("aggressiveness", rng.uniform(low, high)))
        target = float(options.get("target_speed", rng.uniform(task.target_speed[0], task.target_speed[1])))
        start = self._fit_start(route, target, rng, task.start)
        if start is None:
            check_room_to_start(route, task.length, task.start)
        if start is None and not wait:
            # Any free place on the approach, nearest to the drawn range first, as slow as fits; a follower
            # may have to brake as hard as it can (drivers.max_braking) rather than comfortably.
            farthest = route.stop_s - task.length - task.start.margin
            scan = np.arange(0.0, farthest, SCAN_STEP)
            scan = scan[np.argsort(np.abs(scan - np.mean(task.start.distance)), kind="stable")]
            hard = replace(task.start, follower_braking=self.sim.drivers.max_braking)
            start = self._fit_start(route, target_speed=target, rng=rng, cfg=hard, scan=scan)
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
            start = self._fit_start(route, target, rng, task.start)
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
            vehicle_id=vid,
            route=route.index,
            entry=entry,
            target_speed=target,
            aggressiveness=aggressiveness,
            start_time=sim.time,
            frames=deque(maxlen=task.observation.frames),
            rng=rng,
        )
        active.noise_scale = episode_noise_scale((task.noise_scale[0], task.noise_scale[1]), rng)
        path, noised = episode_path(
            route,
            spacing=task.simulation.sample_spacing,
            noise=task.path_noise,
            rng=rng,
            noise_scale=active.noise_scale,
        )
        if noised:
            sim.set_path(vid, path)
        active.path = path
        active.static = self.observer.static_layers(route.index, path, self.roundabout.stop_lines[entry], noised)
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
        terminated, truncated = self._is_terminated(active), self._is_truncated(active)
        return obs, terms["reward"], terminated, truncated, self.info_for(active, terms)

    def _is_terminated(self, active: Active) -> bool:
        # A time-over ends the task (paper, Reward: r_terminal = -1 "if the time available ... expires"): it is
        # terminal, not a truncation, so learners do not bootstrap past it (the observation has no clock).
        return active.outcome is not None

    def _is_truncated(self, active: Active) -> bool:
        return False

    def step_actives(self, actions: np.ndarray) -> list[dict]:
        """Advance one decision for every active; returns each one's reward terms (outcomes set on them)."""
        if not self._ready:
            raise RuntimeError(
                "call reset() before stepping (no reset() has completed since the env was made or failed)"
            )
        chosen = [check_action(a) for a in np.asarray(actions).reshape(-1)]
        if len(chosen) != len(self.actives):
            raise ValueError(f"{len(chosen)} actions for {len(self.actives)} actives")
        sim = self.sim
        live = [a for a in self.actives if a.outcome is None]
        for active, action in zip(self.actives, chosen):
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
            self._judge(active, crashed)
            d_s, c_f = self._danger(active)
            rewards = self._rewards(active, d_s, c_f)
            terms = {**rewards, "d_s": d_s, "c_f": c_f, "reward": self._reward(rewards)}
            self._record(active)
            active.episode_return += terms["reward"]
            results.append(terms)
        for active in live:
            if active.outcome is not None and self.row(active) is not None:
                sim.remove_vehicle(active.vehicle_id)
        return results

    def _fit_start(
        self, route, target_speed: float, rng: np.random.Generator, cfg: StartConfig, scan: np.ndarray | None = None
    ) -> Start | None:
        """Where the new active on ``route`` starts, or None when no start fits now (:func:`fit_start`); a
        subclass that places its active otherwise (a replay: where the recording has it) overrides this."""
        return fit_start(
            self.sim,
            route,
            length=self.task.length,
            target_speed=target_speed,
            rng=rng,
            cfg=cfg,
            d_max=self.task.action.max_deceleration,
            scan=scan,
        )

    def _substeps(self) -> int:
        """Simulation steps per decision."""
        return max(1, int(round(self.task.simulation.frequency / self.task.policy_frequency)))

    def row(self, active: Active) -> int | None:
        """The row of ``active`` in the simulator's state arrays (None once it has left the road)."""
        return self.sim.find_row(active.vehicle_id)

    def has_entered(self, active: Active) -> bool:
        """Whether ``active`` has started its entry: its front ``simulation.commit_distance`` past its yield
        line (stopped at the line, it has not)."""
        return self.sim.has_committed(active.vehicle_id)

    def active_leader(self, active: Active) -> tuple[int, float]:
        """The row of the vehicle ahead of ``active`` and the bumper-to-bumper gap (-1, inf: none): only a queue
        ahead on its own lane until it enters, then the simulator's leader (:func:`judging.active_leader`)."""
        return judging.active_leader(self.sim, active.vehicle_id)

    def merge_lag(self, active: Active, after_inside: bool = False) -> tuple[float, bool]:
        """How the active's merge looks now: the seconds until the next vehicle that crosses its entry's
        conflict zone reaches the merge point (inf: none coming), and whether one is inside that zone.
        ``after_inside``: the next such vehicle not yet inside the zone (:meth:`TrafficSimulator.merge_lag`).

        Gap acceptance (:class:`~hwround.baselines.CriticalGapPolicy`) and the auxiliary targets read it."""
        return self.sim.merge_lag(active.entry, active.vehicle_id, after_inside)

    def conflict_timing(self, active: Active) -> tuple[float, float]:
        """The active's conflict zone as a driver at its line judges it: seconds until the next crossing vehicle
        reaches the zone, and until those inside have left it (:meth:`TrafficSimulator.conflict_timing`)."""
        return self.sim.conflict_timing(active.entry, active.vehicle_id)

    def distance_to_stop_line(self, active: Active) -> float:
        """Metres from the active's front bumper to its yield line (negative once past it)."""
        return float(self.sim.table.stop_s[active.route] - self.sim.front_of(active.vehicle_id))

    def _acceleration(self, active: Active) -> float:
        sim, a = self.sim, self.task.action
        to_stop = self.distance_to_stop_line(active)
        if a.stop_behind_leader and to_stop > 0:
            leader, gap = self.active_leader(active)
            if leader >= 0:
                # A car queued before the yield line is where "stop at the line" has to stop.
                to_stop = max(min(to_stop, gap - a.leader_margin), 1e-3)
        curvature = sim.curvature_of(active.vehicle_id)
        state = OutputState.NOT_PERMITTED if active.last_action is None else active.last_action
        return command_acceleration(
            state,
            speed=sim.speed_of(active.vehicle_id),
            target_speed=active.target_speed,
            distance_to_stop_line=to_stop,
            a_max=a.max_acceleration,
            d_max=a.max_deceleration,
            hysteresis=a.hysteresis,
            speed_cap=curve_speed(curvature, a.lateral_acceleration),
        )

    # ------------------------------------------------------------------------------------------ judging

    def _outcome(self, active: Active, crashed: set[int]) -> str | None:
        elapsed = self.sim.time - active.start_time
        return judging.outcome(
            self.sim,
            active.vehicle_id,
            route=active.route,
            crashed=crashed,
            elapsed=elapsed,
            time_limit=self.time_limit,
        )

    def _judge(self, active: Active, crashed: set[int]) -> None:
        """The step's outcome of ``active`` (reach, crash, time-over or None) and the time it crossed its line."""
        active.outcome = self._outcome(active, crashed)
        on_road = self.sim.has_vehicle(active.vehicle_id)
        if on_road and np.isnan(active.stop_line_time) and self.distance_to_stop_line(active) <= 0.0:
            active.stop_line_time = self.sim.time - active.start_time

    def _speed(self, active: Active) -> float:
        """The active's speed (its target speed once it has left the road: r_speed then does not punish)."""
        on_road = self.sim.has_vehicle(active.vehicle_id)
        return self.sim.speed_of(active.vehicle_id) if on_road else active.target_speed

    def _danger(self, active: Active) -> tuple[bool, bool]:
        """The paper's danger flags d_s (too close to its leader) and c_f (cut in front of a circulating passive)."""
        if not self.sim.has_vehicle(active.vehicle_id):
            return False, False
        return judging.danger_flags(self.sim, active.vehicle_id, active.route, self.task.reward)

    def _rewards(self, active: Active, d_s: bool, c_f: bool) -> dict[str, float]:
        """The paper's reward terms of this step (section Reward); rewards only, the outcome is judged before."""
        cfg = self.task.reward
        return {
            "r_danger": r_danger(active.aggressiveness, d_s, c_f, cfg),
            "r_terminal": r_terminal(active.outcome, active.aggressiveness, cfg),
            "r_indecision": r_indecision(active.previous_action, active.last_action, cfg)
            if active.previous_action is not None and active.last_action is not None
            else 0.0,
            "r_speed": r_speed(self._speed(active), active.target_speed, cfg),
        }

    def _reward(self, rewards: dict[str, float]) -> float:
        """r_t = r_danger + r_terminal + r_indecision + r_speed."""
        return rewards["r_danger"] + rewards["r_terminal"] + rewards["r_indecision"] + rewards["r_speed"]

    def _record(self, active: Active) -> None:
        """The episode's counters (decisions, mean speed and passives) and, while it goes on, its next frame."""
        active.decisions += 1
        active.speed_sum += self._speed(active)
        active.passives_sum += self.sim.n_passive
        if active.outcome is None:
            active.frames.append(self._frame(active))

    # ------------------------------------------------------------------------------------------ observing

    def _frame(self, active: Active) -> np.ndarray:
        if not self._observation_enabled:
            return self.observer.blank_frame()
        task = self.task
        assert active.static is not None, "an active's static layers are drawn when it spawns"
        return self.observer.frame(
            self.sim,
            active.vehicle_id,
            static=active.static,
            noise=task.perception_noise,
            rng=active.rng,
            noise_scale=active.noise_scale,
        )

    def observation(self, active: Active) -> dict:
        """``active``'s observation: its stack of the last ``observation.frames`` frames and its vector."""
        on_road = self.sim.has_vehicle(active.vehicle_id)
        speed = self.sim.speed_of(active.vehicle_id) if on_road else 0.0
        vector = observation_vector(
            speed,
            target_speed=active.target_speed,
            aggressiveness=active.aggressiveness,
            last_action=active.last_action,
            speed_scale=self.task.observation.speed_scale,
        )
        return {"image": np.concatenate(list(active.frames), axis=0), "vector": vector}

    def info_for(self, active: Active, terms: dict) -> dict:
        """The info dict of ``active`` after a step whose reward terms are ``terms`` (the :meth:`_info` hook)."""
        return self._info(active, terms)

    def _info(self, active: Active, terms: dict) -> dict:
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
        return auxiliary_targets(
            lag,
            zone_occupied=occupied,
            stop_line_distance=self.distance_to_stop_line(active),
            leader_gap=gap,
            cfg=self.task.auxiliary_targets,
        )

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
        shared = [self.roundabout, self.observer, self.road]
        shared += [self.observation_space, self.action_space, self.config.get("task")]
        shared += [self._scenario_key, getattr(self, "_observer_key", None)]  # tuples of frozen configs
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
