"""The learned passive driver: one shared policy drives every passive (``drivers.policy: learned``).

As the passives of the paper's authors (Bacchiani et al., AAMAS 2019): every
passive is an agent of one shared policy, trained in a multi-agent fashion (:mod:`hwround.envs.passives`); its
style comes from its inputs (target speed, aggressiveness, distance to goal, elapsed-time ratio); its actions
are accelerate +1 m/s^2, keep speed, brake -2 m/s^2 (``drivers.learned.accelerations``), chosen at the
simulator's decision frequency and held in between; there is no communication: drivers read each other through
motion only.

**Observation** (a deviation, measured in ``benchmarks/``): instead of the reference's semantic raster around
each passive, the compact equivalent a raster encodes for a vehicle bound to its route: its own speed, target
speed, aggressiveness, elapsed-time ratio and distance to goal; its yield line; its leader (gap, speed); the
speed its next curve allows; and the next conflict zone on its route with the most pressing vehicle that
crosses it from the other direction (an entrant for a circulating driver, a circulating one for an entrant):
its distance to the zone, its time to reach it and its speed. :func:`observations` computes them for every
vehicle at once (arrays ``(n, OBSERVATION_SIZE)``, each feature scaled into about [-1, 1]).

**Reward** (:func:`rewards`, weights in ``drivers.learned.reward``): progress along the route normalised by the
scenario's longest route (the reference's normalisation), a small cost for exceeding the desired speed and for
a gap to the leader shorter than ``safety_time`` (weighed by timidity), and the terminal terms: reaching the
route's end, a crash (costlier for a timid driver), a time-out (costlier for an aggressive one).

**Shield** (:func:`shield`, ``drivers.learned.shield``, on by default; the policy trains without it): a kinematic
check that replaces a chosen action which would leave the driver unable to stop behind its leader (or its queue
leader), or an entrant unable to stop at its yield line while a crossing vehicle is due. The bare policy collides
at the merges (``benchmarks/soak.py --passives MODEL --set task.drivers.learned.shield.enabled=false``); the
shield is what makes its traffic nearly as safe as the rule-based one. Two options of it (off by default):
``aggressive_gap`` grades the entrants' gap by aggressiveness, and ``yield_to_entrants`` adds a crossing
protocol (an entrant goes only while every circulating vehicle bound for its zone can still stop before it, and
those then keep able to stop until it has crossed), so that entrants may take gaps shorter than their own slow
entry and the circulating drivers give way by braking.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from hwround.config.schema import (
    DriverConfig,
    LearnedDriverConfig,
    PassiveRewardConfig,
    ShieldConfig,
    SimulationConfig,
)
from hwround.config.shipped import find_model, resolve_model, shipped_names, trusted_models
from hwround.traffic.drivers.base import DriverDecision
from hwround.traffic.view import DriverView, arrival_times

#: Names of the observation's features, in order (the policy's input).
FEATURES = (
    "on_road",  # 1 for a vehicle on the road (0: a training slot waiting for room to appear)
    "speed",
    "target_speed",
    "aggressiveness",
    "elapsed_ratio",  # time since spawn / available time
    "to_goal",  # remaining route / longest route of the scenario
    "to_yield_line",  # signed distance from the front to its yield line / horizon (negative: past it)
    "committed",
    "leader_gap",  # / horizon, 1 when no leader within it
    "leader_speed",
    "closing_speed",  # own speed - leader's, 0 without a leader
    "desired_speed",  # min(target, curve speed ahead)
    "to_zone",  # front to the next conflict zone's start / horizon (0 inside it, 1 when none ahead)
    "entering_zone",  # 1 when the vehicle enters the roundabout at that zone (it yields there)
    "other_to_zone",  # the most pressing crossing vehicle's distance to that zone / horizon (1: none)
    "other_time",  # its time to reach the zone / time scale (1: none, or stopped)
    "other_speed",
)
OBSERVATION_SIZE = len(FEATURES)
#: Feature name -> its column in the observation.
FEATURE_INDEX = {name: k for k, name in enumerate(FEATURES)}
#: What each feature is clipped to (time ratios may exceed 1: a late driver).
CLIP = 1.5


def observations(view: DriverView, config: LearnedDriverConfig, longest_route: float) -> np.ndarray:
    """The policy's input for every live row of ``view``: (n, OBSERVATION_SIZE) float32."""
    veh, traffic, t = view.vehicles, view.traffic, view.table
    n = view.n
    obs = np.zeros((n, OBSERVATION_SIZE), dtype=np.float32)
    if n == 0:
        return obs
    vs, horizon = config.speed_scale, config.horizon
    route, front, v = veh.route, traffic.front, veh.v
    obs[:, 0] = 1.0
    obs[:, 1] = v / vs
    obs[:, 2] = veh.target_speed / vs
    obs[:, 3] = veh.aggressiveness
    obs[:, 4] = (view.time - veh.spawn_time) / available_time(t.length[route], veh.target_speed, config)
    obs[:, 5] = (t.length[route] - front) / longest_route
    obs[:, 6] = (t.stop_s[route] - front) / horizon
    obs[:, 7] = veh.committed
    has_leader = traffic.leader >= 0
    obs[:, 8] = np.where(has_leader, np.minimum(traffic.leader_gap, horizon) / horizon, 1.0)
    obs[:, 9] = np.where(has_leader, traffic.leader_speed, 0.0) / vs
    obs[:, 10] = np.where(has_leader, v - traffic.leader_speed, 0.0) / vs
    obs[:, 11] = desired_speed(veh.target_speed, veh.lateral_acceleration, t.kappa_at(route, front)) / vs
    obs[:, 12:] = _conflicts(view, config)
    return np.clip(obs, -CLIP, CLIP)


def available_time(route_length: np.ndarray, target_speed: np.ndarray, config: LearnedDriverConfig) -> np.ndarray:
    """A passive's available time (s): ``time_budget_factor`` x its route at its target speed, plus the slack."""
    return config.time_budget_factor * route_length / np.maximum(target_speed, 0.1) + config.time_budget_slack


def desired_speed(target_speed: np.ndarray, lateral_acceleration: np.ndarray, kappa: np.ndarray) -> np.ndarray:
    """``min(target, sqrt(a_lat / kappa))``: the speed a driver wants where the sharpest curve ahead allows it."""
    with np.errstate(divide="ignore"):
        curve = np.sqrt(lateral_acceleration / np.maximum(np.abs(kappa), 1e-9))
    return np.minimum(target_speed, curve)


def next_zones(view: DriverView) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The conflict zones ahead of every live row: ``to_zone`` (n, L), front to leg l's zone start on its route
    (0 inside it; inf where the route does not pass it or the rear has left it), and the next one's ``leg`` (n,)
    with ``has_zone`` (n,) where there is one."""
    veh, t = view.vehicles, view.table
    front, route = view.traffic.front, veh.route
    rear = front - veh.length
    start, end = t.span_start[route], t.span_end[route]  # (n, L), NaN where the route does not pass leg l
    ahead = np.isfinite(start) & (end > rear[:, None])  # a zone not yet left behind
    to_zone = np.where(ahead, np.maximum(start - front[:, None], 0.0), np.inf)
    leg = np.argmin(to_zone, axis=1) if view.n else np.zeros(0, dtype=np.int64)
    return to_zone, leg, np.isfinite(to_zone[np.arange(view.n), leg])


def _conflicts(view: DriverView, config: LearnedDriverConfig) -> np.ndarray:
    """Features 12..16 of :data:`FEATURES`: the next conflict zone ahead and its most pressing crossing vehicle."""
    veh, t = view.vehicles, view.table
    n = view.n
    v = veh.v
    entering = t.span_entering[veh.route]
    to_zone, leg, has_zone = next_zones(view)
    rows = np.arange(n)
    out = np.ones((n, 5), dtype=np.float64)
    out[:, 1] = np.where(has_zone, entering[rows, leg], 0.0)
    out[:, 0] = np.where(has_zone, np.minimum(to_zone[rows, leg], config.horizon) / config.horizon, 1.0)
    # Vehicle j crosses i's zone from the other direction: it passes the same leg, the other way in, not yet out.
    j_start = to_zone[:, leg].T  # (i, j): j's distance to i's zone (inf: j does not pass it, or has left it)
    crossing = (entering[:, leg].T != entering[rows, leg][:, None]) & np.isfinite(j_start) & has_zone[:, None]
    crossing[rows, rows] = False
    arrival = np.where(crossing, arrival_times(j_start, v[None, :]), np.inf)
    arrival = np.where(crossing & (j_start <= 0.0), 0.0, arrival)  # already in the zone: it is there now
    # The most pressing: the first to arrive; among stopped ones (never arriving), the nearest.
    key = np.where(np.isfinite(arrival), arrival, config.time_scale + np.where(crossing, j_start, np.inf))
    other = np.argmin(key, axis=1)
    found = np.isfinite(key[rows, other])
    dist = j_start[rows, other]
    out[:, 2] = np.where(found, np.minimum(dist, config.horizon) / config.horizon, 1.0)
    time = np.where(found & np.isfinite(arrival[rows, other]), arrival[rows, other], config.time_scale)
    out[:, 3] = np.minimum(time, config.time_scale) / config.time_scale
    out[:, 4] = np.where(found, v[other], 0.0) / config.speed_scale
    return out


# ------------------------------------------------------------------------------------------------ reward


def step_rewards(
    progress: np.ndarray,
    speed: np.ndarray,
    desired: np.ndarray,
    leader_gap: np.ndarray,
    aggressiveness: np.ndarray,
    longest_route: float,
    reward: PassiveRewardConfig,
    cutting_in: np.ndarray | None = None,
) -> np.ndarray:
    """The per-decision reward of each passive: ``progress * ds / L_max - overspeed * max(0, v - v_d) / v_d
    - (1 - a) * (safety * [gap < v * safety_time] + cut_in * [cutting in])`` (``ds`` metres driven since the
    last decision; ``cutting_in``: see :func:`cutting_in`)."""
    timid = 1.0 - np.clip(aggressiveness, 0.0, 1.0)
    excess = np.maximum(speed - desired, 0.0) / np.maximum(desired, 0.1)
    close = leader_gap < speed * reward.safety_time
    danger = reward.safety * close
    if cutting_in is not None:
        danger = danger + reward.cut_in * cutting_in
    return reward.progress * progress / longest_route - reward.overspeed * excess - timid * danger


def cutting_in(obs: np.ndarray, config: LearnedDriverConfig) -> np.ndarray:
    """Which passives cut in, from their observations: an entrant inside its entry's conflict zone while the
    most pressing circulating vehicle is due there within ``reward.cut_in_time``."""
    f = FEATURE_INDEX
    inside = (obs[:, f["to_zone"]] <= 0.0) & (obs[:, f["entering_zone"]] == 1.0) & (obs[:, f["on_road"]] == 1.0)
    due = obs[:, f["other_time"]] * config.time_scale < config.reward.cut_in_time
    return inside & due


def terminal_reward(outcome: str, aggressiveness: float, reward: PassiveRewardConfig) -> float:
    """The reward of an episode's end: ``reach``; ``-(crash_base + crash_timid * (1 - a))`` for a crash;
    ``-(time_over_base + time_over_aggressive * a)`` for a time-out."""
    a = float(np.clip(aggressiveness, 0.0, 1.0))
    if outcome == "reach":
        return reward.reach
    if outcome == "crash":
        return -(reward.crash_base + reward.crash_timid * (1.0 - a))
    if outcome == "time_over":
        return -(reward.time_over_base + reward.time_over_aggressive * a)
    raise ValueError(f"outcome {outcome!r} is not allowed; allowed: reach, crash, time_over")


# ------------------------------------------------------------------------------------------------ the shield


def held_motion(v: np.ndarray, a: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Speed and distance after holding acceleration ``a`` for ``period`` s from speed ``v`` (a braking vehicle
    stops and stays): ``v' = max(v + a T, 0)``, ``d = v T + a T^2 / 2``, or ``v^2 / (2 |a|)`` if it stops first."""
    v_end = v + a * period
    stops = v_end < 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        d_stop = v * v / (-2.0 * np.where(stops, a, -1.0))
    d = np.where(stops, d_stop, v * period + 0.5 * a * period * period)
    return np.maximum(v_end, 0.0), d


def queue_leaders(view: DriverView) -> tuple[np.ndarray, np.ndarray]:
    """Per vehicle, the gap (bumper to bumper, m; inf: none) to and speed of the nearest vehicle ahead on the same
    approach that has not merged yet (its front short of its route's merge point): the queue leader, which the
    simulator's nearest leader can hide behind a circulating vehicle that projects closer near the merge."""
    veh, t = view.vehicles, view.table
    route, s, length = veh.route, veh.s, veh.length
    front = view.traffic.front
    approaching = front < t.merge_s[route] + length
    same = (t.entry[route][None, :] == t.entry[route][:, None]) & approaching[None, :] & (s[None, :] > s[:, None])
    gap = np.where(same, s[None, :] - s[:, None] - (length[None, :] + length[:, None]) / 2, np.inf)
    nearest = gap.argmin(axis=1) if len(s) else np.zeros(0, dtype=np.int64)
    rows = np.arange(len(s))
    return gap[rows, nearest], veh.v[nearest]


def entry_gap(aggressiveness: np.ndarray, config: ShieldConfig) -> np.ndarray:
    """Per entrant, the gap (s) the shield requires: ``gap + (aggressive_gap - gap) a`` (``a`` clipped to [0, 1];
    ``gap`` for all without ``aggressive_gap``)."""
    a = np.clip(np.asarray(aggressiveness, dtype=float), 0.0, 1.0)
    if config.aggressive_gap is None:
        return np.full_like(a, config.gap)
    return config.gap + (config.aggressive_gap - config.gap) * a


@dataclass(frozen=True)
class Crossings:
    """What the crossing protocol (``shield.yield_to_entrants``) reads beyond the observation, per live row."""

    #: The leg of the next conflict zone on the route; -1 for none.
    zone_leg: np.ndarray
    #: (n, L): front to leg l's zone start (0 inside it; inf where the route does not pass it or has left it).
    to_zone: np.ndarray
    #: (n, L): whether the route enters the roundabout at leg l.
    entering: np.ndarray
    #: For an entrant: a circulating vehicle bound for its zone can no longer stop before it (or is in it).
    unstoppable: np.ndarray


def crossings(view: DriverView, brake: float, margin: float) -> Crossings:
    """:class:`Crossings` of every live row: a circulating vehicle ``d`` m before an entrant's zone at speed ``v``
    cannot stop before it braking at ``brake`` when ``d - v^2 / 2b < margin`` (one inside has ``d = 0``)."""
    to_zone, leg, has_zone = next_zones(view)
    entering = view.table.span_entering[view.vehicles.route]  # (n, L)
    v = view.vehicles.v
    # j is bound for i's zone from the ring: j passes leg(i) without entering there, and has not left it.
    d = to_zone[:, leg].T  # (i, j): j's distance to i's next zone
    ring = ~entering[:, leg].T & np.isfinite(d)
    cannot_stop = d - v[None, :] * v[None, :] / (2.0 * brake) < margin
    rows = np.arange(view.n)
    entrant = has_zone & entering[rows, leg]
    unstoppable = entrant & (ring & cannot_stop).any(axis=1)
    return Crossings(zone_leg=np.where(has_zone, leg, -1), to_zone=to_zone, entering=entering, unstoppable=unstoppable)


def _safe_choice(safe: np.ndarray, chosen: np.ndarray, acc: np.ndarray) -> np.ndarray:
    """The chosen action where safe, else the safe one of highest acceleration below it, else the strongest brake."""
    rows = np.arange(len(chosen))
    below = safe & (acc[None, :] <= acc[chosen][:, None])
    best = np.where(below, acc[None, :], -np.inf).argmax(axis=1)
    fallback = np.where(below.any(axis=1), best, int(acc.argmin()))
    return np.where(safe[rows, chosen], chosen, fallback)


def shield(
    obs: np.ndarray,
    actions: np.ndarray,
    accelerations: np.ndarray,
    config: LearnedDriverConfig,
    period: float,
    queue_gap: np.ndarray | None = None,
    queue_speed: np.ndarray | None = None,
    crossing: Crossings | None = None,
) -> np.ndarray:
    """The actions the shield lets through (``drivers.learned.shield``), from each passive's observation.

    An action is safe when, held for ``period`` s and followed by the strongest brake ``b`` (the most negative
    of ``accelerations``), it leaves (1) at least ``margin`` behind the leader once both have stopped, the leader
    braking at ``b`` from now: ``gap + v_l^2 / 2b - (d + v'^2 / 2b) >= margin``; and (2), for an entrant not yet
    committed while the most pressing crossing vehicle is due within its gap (:func:`entry_gap`) of the entrant's
    own arrival at its yield line (``to_yield_line / max(v, 1 m/s)``, as the rule-based gap acceptance), a stop
    before that line: ``d + v'^2 / 2b <= max(to_yield_line - margin, 0)``. Where no action passes (2) the entrant
    can no longer stop before the line and check (2) is dropped: stopping inside the conflict zone would be worse
    than going on. A chosen action that is not safe becomes the safe one of highest acceleration below it, else the
    strongest brake.
    Check (1) holds for the queue leader too where ``queue_gap`` / ``queue_speed`` are given
    (:func:`queue_leaders`).

    With ``crossing`` (``shield.yield_to_entrants``; :func:`crossings`) a protocol at the conflict zones: check (2)
    also holds an entrant while a circulating vehicle bound for its zone could no longer stop before it; and (3),
    once an entrant is crossing (past its yield line, or its action leaves it unable to stop before the line), a
    circulating vehicle bound for that zone (the next on its route or a later one: zones can lie close together)
    keeps able to stop before it: ``d + v'^2 / 2b <= max(to_zone - margin, 0)``, dropped where no action can (it is
    too close: it goes on, as the entrant's check foresaw).
    Entrants decide first, so that (3) sees who crosses this decision.
    """
    f, cfg = FEATURE_INDEX, config.shield
    vs, horizon = config.speed_scale, config.horizon
    acc = np.asarray(accelerations, dtype=float)
    brake = -float(acc.min())
    v = obs[:, f["speed"]].astype(float)[:, None] * vs
    v_end, d = held_motion(v, acc[None, :], period)  # (n, K)
    needed = d + v_end * v_end / (2.0 * brake)
    # (1) The leader: a gap of 1 (the horizon) or more means none within sight.
    gap = obs[:, f["leader_gap"]].astype(float)[:, None] * horizon
    v_leader = obs[:, f["leader_speed"]].astype(float)[:, None] * vs
    has_leader = obs[:, f["leader_gap"]][:, None] < 1.0
    safe = ~has_leader | (gap + v_leader * v_leader / (2.0 * brake) - needed >= cfg.margin)
    if queue_gap is not None:
        q_gap, q_speed = np.asarray(queue_gap, float)[:, None], np.asarray(queue_speed, float)[:, None]
        safe &= ~np.isfinite(q_gap) | (q_gap + q_speed * q_speed / (2.0 * brake) - needed >= cfg.margin)
    # (2) The yield line.
    to_line = obs[:, f["to_yield_line"]].astype(float) * horizon
    reach = np.maximum(to_line, 0.0) / np.maximum(v[:, 0], 1.0)
    yields = (
        (obs[:, f["entering_zone"]] == 1.0)
        & (obs[:, f["committed"]] == 0.0)
        & (
            (obs[:, f["other_time"]] * config.time_scale < entry_gap(obs[:, f["aggressiveness"]], cfg) + reach)
            | (False if crossing is None else crossing.unstoppable)
        )
    )
    room = np.maximum(to_line - cfg.margin, 0.0)[:, None]
    stops = needed <= room + 1e-9
    yields &= stops.any(axis=1)
    safe &= ~yields[:, None] | stops
    chosen = _safe_choice(safe, np.asarray(actions, dtype=np.int64), acc)
    if crossing is None:
        return chosen
    # (3) Circulating vehicles keep able to stop before a zone an entrant crosses.
    rows = np.arange(len(chosen))
    entering = obs[:, f["entering_zone"]] == 1.0
    crossing_now = entering & (crossing.zone_leg >= 0) & ((to_line <= 0.0) | ~stops[rows, chosen])
    crossed = np.zeros(crossing.to_zone.shape[1], dtype=bool)
    crossed[crossing.zone_leg[crossing_now]] = True
    bound = crossed[None, :] & ~crossing.entering & (crossing.to_zone > 0.0)  # inf where not on the route
    to_zone = np.where(bound, crossing.to_zone, np.inf).min(axis=1) if len(chosen) else np.zeros(0)
    before = needed <= np.maximum(to_zone - cfg.margin, 0.0)[:, None] + 1e-9
    circulating = np.isfinite(to_zone) & before.any(axis=1)
    if not circulating.any():
        return chosen
    return _safe_choice(safe & (~circulating[:, None] | before), chosen, acc)


# ------------------------------------------------------------------------------------------------ the policy


def _relu(x: np.ndarray) -> np.ndarray:
    return np.maximum(x, 0.0)


class NumpyPolicy:
    """The shared policy's action head as numpy matrices: one batched forward pass for every passive costs
    microseconds, where torch costs tens of them per call.

    :param layers: ``(weight, bias)`` of each linear layer of the policy's path, input to logits.
    :param activation: applied after every layer but the last.
    """

    ACTIVATIONS: ClassVar[dict[str, Callable[[np.ndarray], np.ndarray]]] = {
        "Tanh": np.tanh,
        "ReLU": _relu,  # a named function, not a lambda: the policy pickles
    }

    def __init__(self, layers: list[tuple[np.ndarray, np.ndarray]], activation: str = "Tanh") -> None:
        if activation not in self.ACTIVATIONS:
            raise ValueError(f"activation {activation!r} is not allowed; allowed: {sorted(self.ACTIVATIONS)}")
        self.layers = [(np.asarray(w, np.float32), np.asarray(b, np.float32)) for w, b in layers]
        self.activation = self.ACTIVATIONS[activation]

    def __deepcopy__(self, memo: dict) -> NumpyPolicy:
        return self  # weights never change once loaded: copies of an env share them

    @classmethod
    def from_sb3_policy(cls, policy) -> NumpyPolicy:
        """From an SB3 ``ActorCriticPolicy`` with an MLP extractor and a flat (vector) observation."""
        state = {k: v.detach().cpu().numpy() for k, v in policy.state_dict().items()}
        net = policy.mlp_extractor.policy_net
        activation = type(net[1]).__name__ if len(net) > 1 else "Tanh"
        return cls(_policy_layers(state), activation)

    @classmethod
    def load(cls, path: str | Path) -> NumpyPolicy:
        """From a saved SB3 / sb3_dA3C model zip (its policy parameters; the class that saved it does not matter)."""
        from stable_baselines3.common.save_util import load_from_zip_file

        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no learned-driver model at {path}: train one (docs/learned_passives.md)")
        from sb3_dA3C.common.model_file import load_custom_objects

        objects = load_custom_objects(path, trust=trusted_models())  # nothing unpickled that could run code
        data, params, _ = load_from_zip_file(path, device="cpu", custom_objects=objects, print_system_info=False)
        activation = (data or {}).get("policy_kwargs", {}).get("activation_fn")
        policy_state: Any = params["policy"]  # a state dict: name -> tensor
        state = {k: v.numpy() for k, v in policy_state.items()}
        return cls(_policy_layers(state), activation.__name__ if activation is not None else "Tanh")

    @property
    def input_size(self) -> int:
        return self.layers[0][0].shape[1]

    @property
    def output_size(self) -> int:
        return self.layers[-1][0].shape[0]

    def logits(self, obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs, np.float32)
        for k, (w, b) in enumerate(self.layers):
            x = x @ w.T + b
            if k < len(self.layers) - 1:
                x = self.activation(x)
        return x


def _policy_layers(state: dict[str, np.ndarray]) -> list[tuple[np.ndarray, np.ndarray]]:
    prefix = "mlp_extractor.policy_net."
    hidden = sorted({int(k[len(prefix) :].split(".")[0]) for k in state if k.startswith(prefix)})
    layers = [(state[f"{prefix}{i}.weight"], state[f"{prefix}{i}.bias"]) for i in hidden]
    return layers + [(state["action_net.weight"], state["action_net.bias"])]


# ------------------------------------------------------------------------------------------------ the driver


class LearnedDriver:
    """The :class:`~hwround.traffic.drivers.Driver` of learned passives (``drivers.policy: learned``).

    At each decision step it computes every live passive's observation, runs one batched forward pass of the
    shared policy, lets the shield check the chosen actions (when enabled), and holds each passive's
    acceleration until the next decision. Rows of external
    vehicles are ignored (the simulator drives them).

    :param config: the drivers' config (``config.learned``: model, actions, observation scales).
    :param policy: the shared policy; None loads ``config.learned.model``.
    :param longest_route: the scenario's longest route (m), the distance-to-goal scale; None: set by the
        simulator's first view (the route table's longest route).
    """

    def __init__(self, config: DriverConfig, policy: NumpyPolicy | None = None) -> None:
        self.config = config
        self.learned = config.learned
        self.accelerations = np.asarray(self.learned.accelerations, dtype=float)
        self._policy = policy
        if policy is not None:
            self._check_actions()
        self.held = np.zeros(0)
        self.last_action = np.zeros(0, dtype=np.int64)
        #: Actions chosen outside (a training env's learners), by vehicle id; used instead of the policy's.
        self.given: dict[int, int] | None = None
        #: The shield's record: per row, the action the policy chose and whether the shield replaced it by the
        #: one driven now (``last_action``); running counts.
        self.chosen = np.zeros(0, dtype=np.int64)
        self.overridden = np.zeros(0, dtype=bool)
        self.decisions = 0
        self.overrides = 0
        self.period = 1.0 / SimulationConfig().decision_frequency
        self._last_decision: float | None = None

    @property
    def policy(self) -> NumpyPolicy:
        if self._policy is None:
            try:
                path = resolve_model(self.learned.model)
            except FileNotFoundError as err:
                raise FileNotFoundError(
                    f"no learned-driver model: {err}; train one (docs/learned_passives.md)"
                ) from None
            self._policy = NumpyPolicy.load(path)
            if self._policy.input_size != OBSERVATION_SIZE:
                raise ValueError(
                    f"{self.learned.model} takes {self._policy.input_size} inputs; the learned driver gives "
                    f"{OBSERVATION_SIZE} ({', '.join(FEATURES)})"
                )
            self._check_actions()
        return self._policy

    @property
    def braking(self) -> float:
        """The strongest deceleration among the actions (m/s^2): new vehicles enter at speeds it can stop from."""
        return float(-self.accelerations.min())

    def _check_actions(self) -> None:
        assert self._policy is not None, "checked as the policy loads"
        outputs = self._policy.output_size
        if outputs != len(self.accelerations):
            raise ValueError(
                f"{self.learned.model} chooses among {outputs} actions; drivers.learned.accelerations = "
                f"{list(self.learned.accelerations)} has {len(self.accelerations)}: set the accelerations it was "
                "trained with (its card's config)"
            )

    def reset(self, capacity: int) -> None:
        self.held = np.zeros(capacity)
        self.last_action = np.full(capacity, 1, dtype=np.int64)  # keep speed until the first decision
        self.chosen = np.full(capacity, 1, dtype=np.int64)
        self.overridden = np.zeros(capacity, dtype=bool)
        self._last_decision = None

    def spawned(self, row: int) -> None:
        self.held[row] = 0.0
        self.last_action[row] = 1
        self.chosen[row] = 1
        self.overridden[row] = False

    def removed(self, row: int, last: int) -> None:
        self.held[row] = self.held[last]
        self.last_action[row] = self.last_action[last]
        self.chosen[row] = self.chosen[last]
        self.overridden[row] = self.overridden[last]

    def observe(self, view: DriverView) -> np.ndarray:
        """Every live row's observation (what the policy sees)."""
        return observations(view, self.learned, float(view.table.length.max()))

    def act(self, view: DriverView) -> DriverDecision:
        n = view.n
        if view.decide and n:
            obs = None  # computed only where it is read: a training env's learners choose from their own copy
            if self.given is not None:
                ids = view.vehicles.id
                actions = np.array([self.given.get(int(i), 1) for i in ids], dtype=np.int64)
            else:
                obs = self.observe(view)
                actions = self.choose(obs, view.rng)
            self.chosen[:n] = actions
            if self.learned.shield.enabled:
                obs = self.observe(view) if obs is None else obs
                queue_gap, queue_speed = queue_leaders(view)
                period = self._period(view.time)
                checks = self.learned.shield
                crossing = crossings(view, self.braking, checks.margin) if checks.yield_to_entrants else None
                safe = shield(obs, actions, self.accelerations, self.learned, period, queue_gap, queue_speed, crossing)
                self.overridden[:n] = safe != actions
                self.decisions += n
                self.overrides += int(self.overridden[:n].sum())
                actions = safe
            self.last_action[:n] = actions
            self.held[:n] = self.accelerations[actions]
        return DriverDecision(self.held[:n].copy())

    def _period(self, time: float) -> float:
        """The decision period (s), measured between decisions; the default simulation's before the second."""
        if self._last_decision is not None and time > self._last_decision:
            self.period = time - self._last_decision
        self._last_decision = time
        return self.period

    def choose(self, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The shared policy's action per row: its most likely one, or a sample (``deterministic: false``)."""
        logits = self.policy.logits(obs)
        if self.learned.deterministic:
            return np.argmax(logits, axis=1)
        p = np.exp(logits - logits.max(axis=1, keepdims=True))
        p /= p.sum(axis=1, keepdims=True)
        return (p.cumsum(axis=1) > rng.random((len(p), 1))).argmax(axis=1)


def learned_drivers(
    model: str | Path, base: DriverConfig | None = None, shield: bool = True, **options: Any
) -> DriverConfig:
    """``base`` (default: the default drivers) switched to the learned driver of ``model``, with the actions it
    was trained with when its card or run config says (:func:`trained_accelerations`); ``shield``: whether its
    safety shield checks the policy's actions; ``options``: other fields of its :class:`ShieldConfig` (``gap``,
    ``aggressive_gap``, ``yield_to_entrants``, ...; None: the config's)."""
    from dataclasses import replace

    base = base or DriverConfig()
    checks = replace(base.learned.shield, enabled=shield, **{k: v for k, v in options.items() if v is not None})
    learned = replace(base.learned, model=str(model), shield=checks)
    accelerations = trained_accelerations(model)
    if accelerations is not None:
        learned = replace(learned, accelerations=accelerations)
    return replace(base, policy="learned", learned=learned)


def trained_accelerations(model: str | Path) -> tuple[float, ...] | None:
    """The ``drivers.learned.accelerations`` a model was trained with: from its card (``<model>.json``, written by
    ``hwround ship``) or its run's ``config.yaml`` beside it; None when neither says."""
    import json

    import yaml

    path = find_model(model) or Path(model)
    card, run_config = path.with_suffix(".json"), path.parent / "config.yaml"
    config: Any = None
    if card.is_file():
        config = json.loads(card.read_text()).get("config")
    elif run_config.is_file():
        config = yaml.safe_load(run_config.read_text())
    try:
        return tuple(float(a) for a in config["task"]["drivers"]["learned"]["accelerations"])
    except (TypeError, KeyError):
        return None


def check_passives_spec(text: str) -> str:
    """``text`` when it is ``rule`` or a learned-driver model: a ``.zip`` that exists, or a shipped model's path or
    name (:func:`~hwround.config.shipped.find_model`, e.g. ``passives_learned``).

    :raises ValueError: anything else, naming what is allowed.
    """
    if text == "rule" or find_model(text) is not None:
        return text
    raise ValueError(
        f"{text!r} is not allowed; allowed: rule, or a learned-driver model (an existing .zip, or a shipped one: "
        f"{', '.join(shipped_names())})"
    )


def traffic_task(passives: str | None, task: Mapping[str, Any] | None = None) -> dict:
    """The task override of ``--passives SPEC --set task.KEY=VALUE ...``: :func:`passives_task` of ``passives``
    with ``task`` (the ``--set`` mapping) merged over it, so a ``--set`` key wins.

    :raises ValueError: ``task`` sets options of the learned passives (``drivers.learned``) while the passives
        are not learned ones: the options would do nothing.
    """
    from hwround.config.overrides import dotted_keys
    from hwround.config.validation import deep_merge

    task = dict(task or {})
    merged = deep_merge(passives_task(passives), task)
    learned_keys = dotted_keys(task.get("drivers", {}).get("learned", {}), "task.drivers.learned.")
    policy = merged.get("drivers", {}).get("policy", DriverConfig().policy)
    if learned_keys and policy != "learned":
        raise ValueError(
            f"{', '.join(learned_keys)} set options of learned passives, but the passives are {policy!r}: choose "
            "learned ones with --passives MODEL (or --set task.drivers.policy=learned)"
        )
    return merged


def passives_task(spec: str | None, shield: dict | None = None) -> dict:
    """The task override that drives the passives by ``spec``: ``rule``, or a learned-driver model path (None:
    no override, the config's drivers); ``shield``: overrides of the learned passives' shield
    (``drivers.learned.shield``, e.g. ``{"yield_to_entrants": True}``), only with a model."""
    if shield and (spec is None or spec == "rule"):
        raise ValueError(f"shield options {shield} need learned passives (a model), not {spec or 'the default'!r}")
    if spec is None:
        return {}
    if spec == "rule":
        return {"drivers": {"policy": "rule"}}
    learned: dict = {"model": str(spec)}
    if shield:
        learned["shield"] = dict(shield)
    accelerations = trained_accelerations(spec)
    if accelerations is not None:
        learned["accelerations"] = list(accelerations)
    return {"drivers": {"policy": "learned", "learned": learned}}


def shield_label(drivers: DriverConfig | None) -> str:
    """How a report names the passives' shield: ``""`` for rule-based drivers (None), else ``", shielded (gap
    ...)"`` or ``", bare policy"``."""
    if drivers is None:
        return ""
    shield = drivers.learned.shield
    if not shield.enabled:
        return ", bare policy"
    gap = f"gap {shield.gap:g} s" + (
        "" if shield.aggressive_gap is None else f" timid .. {shield.aggressive_gap:g} s aggressive"
    )
    return f", shielded ({gap}{', circulating yield to crossing entrants' if shield.yield_to_entrants else ''})"
