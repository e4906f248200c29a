"""Baseline policies with the ``predict`` method of an SB3 model, usable wherever a model is.

Privileged baselines read the simulator (``uses_observation = False``):

* ``rule:<m>``, the paper's rule (Comparison with a Rule-based Approach): Not Permitted while any other
  vehicle is within m metres of the active, centre to centre, until the active has entered (its front
  ``simulation.commit_distance`` past its yield line); Permitted from then on. Vehicles behind the active on
  its own approach do not count (they are not in its
  way, and would hold it forever).
* ``conflict:<m>``: the same distance, but only for vehicles that *could conflict* (below), and judged all the
  way, so it also brakes for a car ahead after the line.
* ``gap:<s>``: gap acceptance as traffic engineers model it; ``gap:<s0>,<s1>`` makes the critical gap the
  active's style, s0 seconds at aggressiveness 0 and s1 at aggressiveness 1 (interpolated, clipped to [0, 1], as
  the passives' style pairs), so bolder actives accept shorter gaps.

*Could conflict*: a vehicle whose route crosses the active's conflict zone (it circulates through the zone of
the active's entry) and whose rear has not yet passed the zone's end (the merge point), a vehicle ahead of the
active on the same approach, or the active's leader (:meth:`RoundaboutInsertionEnv.active_leader`).

Constant policies read nothing: ``permitted``, ``caution``, ``wait`` (always Not Permitted); ``random`` draws
uniformly (seeded), ``random:<p>`` Permitted with probability p and Not Permitted otherwise (a guess at a base
rate).

``clock:<s>`` reads only the active's own speed and place: Not Permitted until it has stood at its line (speed at
most ``STOP_SPEED`` with its front within ``STOP_DISTANCE`` of the line) for s seconds, Permitted from then on. It
never looks at traffic: the human decision test's clock-only baseline (enter after the recorded drivers' median
wait), which a test that rewards reading traffic must rank below the policies that do.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from hwround.baselines.base import NP, BaselinePolicy, P
from hwround.config.registry import Registry
from hwround.config.shipped import resolve_model, trusted_models
from hwround.task.actions import OutputState
from hwround.traffic.style import interpolate

#: Time headway (s) gap acceptance keeps to the vehicle ahead (the usual 1 s rule of car following).
HEADWAY = 1.0
#: A stop at the line, for the clock baseline and the human decision test's sequences
#: (:mod:`hwround.replay.decisions`): speed at most STOP_SPEED (m/s; a rolling stop is under ~2 m/s) with the front
#: within STOP_DISTANCE (m) before the yield line (drivers in INTERACTION's roundabouts stop ~5 m before it).
STOP_SPEED = 1.5
STOP_DISTANCE = 6.0
#: The human decision test leaves out a driver who stays this long (s, in all) while no recorded vehicle is in
#: its conflict zone or due there within FREE_HORIZON (s; twice the largest critical gap reported, HCM's 5 s):
#: INTERACTION's vehicle track files hold no pedestrian or cyclist, and no policy that sees only vehicles can
#: tell such a wait from a free entry (:func:`hwround.replay.decisions.unexplained_waits`).
UNEXPLAINED_WAIT = 2.0
FREE_HORIZON = 10.0
#: A front this close past the yield line is still at it (m): a car stopped at its line, replayed from a recording,
#: stands there to the last millimetre either side.
LINE_TOLERANCE = 0.01


def safe_following_gap(
    speed: float,
    leader_speed: float,
    decision_period: float,
    max_acceleration: float,
    max_deceleration: float,
    margin: float,
) -> float:
    """The smallest bumper-to-bumper gap (m) at which one more decision of Permitted still lets Not Permitted
    stop behind a leader that brakes as hard as the active can.

    One decision period at full acceleration covers ``v T + a T^2 / 2`` and ends at ``v' = v + a T``; braking
    at ``d_max`` from there needs ``(v'^2 - v_l^2) / (2 d_max)`` more than the leader needs to stop.
    """
    t, a, d = decision_period, max_acceleration, max_deceleration
    faster = speed + a * t
    return margin + speed * t + 0.5 * a * t * t + max(faster**2 - leader_speed**2, 0.0) / (2.0 * d)


def _vehicles_around(env, k: int = 0) -> tuple[np.ndarray, int]:
    """Rows of the vehicles that count for the paper's rule (every other vehicle, passive or active, but those
    behind active ``k`` on its own approach), and that active's row."""
    sim, active = env.sim, env.actives[k]
    live, t = sim.live(), sim.table
    row = env.row(active)
    behind = (t.entry[live.route] == active.entry) & (live.s < live.s[row])
    mask = ~behind
    mask[row] = False
    return np.flatnonzero(mask), row


def _conflicting(env, k: int = 0) -> tuple[np.ndarray, int]:
    """Rows of vehicles that could conflict with active ``k``, and that active's row."""
    sim, active = env.sim, env.actives[k]
    live, t = sim.live(), sim.table
    row = env.row(active)
    leg = active.entry
    routes = live.route
    crosses = np.isfinite(t.span_start[routes, leg]) & ~t.span_entering[routes, leg]
    not_cleared = live.s - live.length / 2 < t.span_end[routes, leg]
    ahead_on_approach = (t.entry[routes] == leg) & (live.s > live.s[row])
    mask = crosses & not_cleared | ahead_on_approach  # other actives count as well; the active itself not
    leader, _ = env.active_leader(active)
    if leader >= 0:
        mask[leader] = True
    mask[row] = False
    return np.flatnonzero(mask), row


class RuleBasedPolicy(BaselinePolicy):
    """The paper's rule: Not Permitted while any passive is within ``threshold`` metres (centre to centre)
    and the active has not crossed its yield line; Permitted otherwise (see the module's docstring)."""

    uses_observation = False
    kind = "rule"

    def __init__(self, threshold: float, env=None, seed: int = 0) -> None:
        super().__init__(env, seed)
        if not np.isfinite(threshold) or threshold <= 0:
            raise ValueError(f"rule threshold {threshold} is not allowed; allowed: a finite number > 0 (metres)")
        self.threshold = threshold
        self.name = f"{self.kind}:{threshold:g}"

    def _watched(self, active: int) -> tuple[np.ndarray, int] | None:
        """The rows this rule watches and the active's row; None once the rule no longer applies."""
        env = self.env
        if env.has_entered(env.actives[active]):
            return None  # the entering maneuver has started
        return _vehicles_around(env, active)

    def act(self, active: int = 0) -> int:
        watched = self._watched(active)
        if watched is None:
            return P
        rows, row = watched
        if not len(rows):
            return P
        xy = self.env.sim.view.xy
        d = np.hypot(*(xy[rows] - xy[row]).T)
        return NP if (d < self.threshold).any() else P


class ConflictRulePolicy(RuleBasedPolicy):
    """A distance rule that reads conflicts: Not Permitted while a vehicle that could conflict with the active
    is within ``threshold`` metres (centre to centre), before and after the yield line."""

    kind = "conflict"

    def _watched(self, active: int) -> tuple[np.ndarray, int]:
        return _conflicting(self.env, active)


class CriticalGapPolicy(BaselinePolicy):
    """Gap acceptance (HCM): before its yield line the active enters when the next circulating vehicle needs
    more than ``critical_gap`` seconds to reach the merge point and none is inside the zone; once past the
    line it goes on. Before and after the line it brakes for the vehicle ahead when the gap is under a 1 s
    headway + ``action.leader_margin`` or under :func:`safe_following_gap` (a queue at the line, standing
    still, is closer than a headway can tell)."""

    uses_observation = False

    def __init__(self, critical_gap: float | tuple[float, float], env=None, seed: int = 0) -> None:
        super().__init__(env, seed)
        pair = tuple(critical_gap) if isinstance(critical_gap, (tuple, list)) else (critical_gap, critical_gap)
        for value in pair:
            if not np.isfinite(value) or value <= 0:
                raise ValueError(f"critical gap {value} is not allowed; allowed: a finite number > 0 (seconds)")
        self.pair = (float(pair[0]), float(pair[1]))
        self.name = f"gap:{pair[0]:g}" if pair[0] == pair[1] else f"gap:{pair[0]:g},{pair[1]:g}"

    @property
    def critical_gap(self) -> float:
        """The critical gap (s) at aggressiveness 0 (the only one unless the gap is a style pair)."""
        return self.pair[0]

    def critical_gap_for(self, aggressiveness: float) -> float:
        """The critical gap (s) of an active of this aggressiveness."""
        return float(interpolate(self.pair, np.float64(aggressiveness)))

    def _following_gap(self, speed: float, leader_speed: float) -> float:
        task = self.env.task
        a = task.action
        safe = safe_following_gap(
            speed, leader_speed, 1.0 / task.policy_frequency, a.max_acceleration, a.max_deceleration, a.leader_margin
        )
        return max(speed * HEADWAY + a.leader_margin, safe)

    def act(self, active: int = 0) -> int:
        env = self.env
        sim, car = env.sim, env.actives[active]
        leader, gap = env.active_leader(car)
        speed = sim.speed_of(car.vehicle_id)
        if leader >= 0 and gap < self._following_gap(speed, float(sim.live().v[leader])):
            return NP
        if sim.front_of(car.vehicle_id) > sim.table.stop_s[car.route] + LINE_TOLERANCE:
            return P
        return P if self._accepts(car) else NP

    def _accepts(self, active) -> bool:
        """Before the line, with room behind the vehicle ahead: whether the gap now is one to enter."""
        lag, inside = self.env.merge_lag(active)
        return not inside and lag > self.critical_gap_for(active.aggressiveness)


class ClearancePolicy(CriticalGapPolicy):
    """Gap acceptance as a driver waiting a few metres before the line does it: before its yield line the active
    enters when the next vehicle that crosses its entry's conflict zone needs at least ``gap`` seconds to reach
    the zone and the vehicles inside it will have left it within ``clearance`` seconds (a driver who starts from
    a stop reaches the zone some 2-3 s later, so the one passing in front need not have left yet). Braking for
    the vehicle ahead and going on past the line are :class:`CriticalGapPolicy`'s.

    Read from the simulator (:meth:`~hwround.traffic.TrafficSimulator.conflict_timing`): privileged, as gap
    acceptance is. The human decision test fits both thresholds on recorded drivers
    (:func:`hwround.replay.decisions.reference_baselines`)."""

    def __init__(self, gap: float, clearance: float, env=None, seed: int = 0) -> None:
        super().__init__(gap, env, seed)
        if not np.isfinite(clearance) or clearance < 0:
            raise ValueError(f"clearance {clearance} is not allowed; allowed: a finite number >= 0 (seconds)")
        self.clearance = float(clearance)
        self.name = f"clearance:{gap:g},{clearance:g}"

    def _accepts(self, active) -> bool:
        arrival, clearing = self.env.conflict_timing(active)
        return arrival >= self.critical_gap and clearing <= self.clearance


class RandomPolicy(BaselinePolicy):
    """Uniformly random output states (seeded); with ``permitted`` given, Permitted with that probability and Not
    Permitted otherwise."""

    uses_observation = False

    def __init__(self, env=None, seed: int = 0, permitted: float | None = None) -> None:
        super().__init__(env, seed)
        if permitted is not None and not 0.0 <= permitted <= 1.0:
            raise ValueError(f"probability {permitted} is not allowed; allowed: a number in [0, 1]")
        self.permitted = permitted
        self.name = "random" if permitted is None else f"random:{permitted:g}"

    def act(self, active: int = 0) -> int:
        if self.permitted is None:
            return int(self.rng.integers(len(OutputState)))
        return P if self.rng.random() < self.permitted else NP


class ClockPolicy(BaselinePolicy):
    """Not Permitted until the active has stood at its line for ``wait`` seconds, Permitted from then on; it
    never looks at traffic (see the module's docstring). The clock starts at the first decision at which the
    active stands there, and again for each new active or episode."""

    uses_observation = False

    def __init__(self, wait: float, env=None, seed: int = 0) -> None:
        super().__init__(env, seed)
        if not np.isfinite(wait) or wait < 0:
            raise ValueError(f"wait {wait} is not allowed; allowed: a finite number >= 0 (seconds)")
        self.wait = float(wait)
        self.name = f"clock:{wait:g}"
        self._stood_since: dict[int, float] = {}  # active's vehicle id -> simulation time it first stood
        self._last_time = -np.inf

    def act(self, active: int = 0) -> int:
        env = self.env
        now = float(env.sim.time)
        if now < self._last_time:  # the env was reset: a new episode
            self._stood_since.clear()
        self._last_time = now
        car = env.actives[active]
        standing = env.sim.speed_of(car.vehicle_id) <= STOP_SPEED
        standing = standing and 0.0 <= env.distance_to_stop_line(car) <= STOP_DISTANCE
        if standing:
            self._stood_since.setdefault(car.vehicle_id, now)
        since = self._stood_since.get(car.vehicle_id)
        return P if since is not None and now - since >= self.wait - 1e-9 else NP


class ConstantPolicy(BaselinePolicy):
    """The same output state at every decision, whatever the traffic: what a learner that does not read
    the observation can do at best."""

    uses_observation = False
    state = P

    def act(self, active: int = 0) -> int:
        return self.state


class PermittedPolicy(ConstantPolicy):
    """Always Permitted."""

    name = "permitted"
    state = P


class CautionPolicy(ConstantPolicy):
    """Always Caution: approach and enter at half the target speed, never looking."""

    name = "caution"
    state = int(OutputState.CAUTION)


class WaitPolicy(ConstantPolicy):
    """Always Not Permitted: stop at the yield line (or behind a queue) and wait there."""

    name = "wait"
    state = NP


CONSTANT_POLICIES = {cls.name: cls for cls in (PermittedPolicy, CautionPolicy, WaitPolicy)}


#: (argument after ``name:`` or None, env, seed) -> policy: how a registered baseline is built from its spec.
BaselineFactory = Callable[[str | None, Any, int], Any]


def _check_baseline_name(name: str) -> None:
    if ":" in name or name.endswith(".zip"):
        raise ValueError(f"baseline name {name!r} is not allowed; allowed: a non-empty name without ':' or '.zip'")


#: The baselines by name (:func:`register_baseline`); a spec is ``name`` or ``name:<argument>``.
BASELINES: Registry[BaselineFactory] = Registry("baseline", "--policy", _check_baseline_name)


def register_baseline(name: str, factory: BaselineFactory, spec: str | None = None) -> None:
    """Make ``make_policy("name[:arg]")`` (and every command's ``--policy``) build ``factory(arg, env, seed)``.

    ``factory`` raises ValueError for an argument it does not take; ``spec`` says how the spec is written
    (default: the bare name)."""
    BASELINES.register(name, factory, spec)


def baseline_specs() -> str:
    """How every registered baseline's spec is written."""
    return BASELINES.allowed()


def _number_policy(cls: type) -> Callable[[str | None, Any, int], Any]:
    def build(arg: str | None, env, seed: int):
        if not arg:
            raise ValueError("it needs a number after ':'")
        return cls(float(arg), env, seed)

    return build


def _gap_policy(arg: str | None, env, seed: int):
    if not arg:
        raise ValueError("it needs a critical gap after ':'")
    if "," in arg:
        values = [float(x) for x in arg.split(",")]
        if len(values) != 2:
            raise ValueError(f"{arg!r} is not a pair; allowed: <seconds at aggressiveness 0>,<at 1>")
        return CriticalGapPolicy((values[0], values[1]), env, seed)
    return CriticalGapPolicy(float(arg), env, seed)


def _clearance_policy(arg: str | None, env, seed: int):
    values = [float(x) for x in (arg or "").split(",") if x.strip()]
    if len(values) != 2:
        raise ValueError("it needs two numbers after ':': <gap seconds>,<clearance seconds>")
    return ClearancePolicy(values[0], values[1], env, seed)


def _no_argument(cls: type) -> Callable[[str | None, Any, int], Any]:
    def build(arg: str | None, env, seed: int):
        if arg is not None:
            raise ValueError("it takes no argument")
        return cls(env, seed)

    return build


def _random_policy(arg: str | None, env, seed: int):
    return RandomPolicy(env, seed, None if arg is None else float(arg))


def _oracle(arg: str | None, env, seed: int):
    from hwround.baselines.oracle import OraclePolicy

    return OraclePolicy(int(arg) if arg else 1, env, seed)


register_baseline("rule", _number_policy(RuleBasedPolicy), "rule:<metres>")
register_baseline("conflict", _number_policy(ConflictRulePolicy), "conflict:<metres>")
register_baseline("gap", _gap_policy, "gap:<seconds>[,<seconds at aggressiveness 1>]")
register_baseline(
    "clearance", _clearance_policy, "clearance:<gap seconds to the zone>,<seconds until the zone is clear>"
)
register_baseline("random", _random_policy, "random[:<probability of Permitted>]")
register_baseline("clock", _number_policy(ClockPolicy), "clock:<seconds standing at the line>")
for _name, _cls in CONSTANT_POLICIES.items():
    register_baseline(_name, _no_argument(_cls))
register_baseline(
    "oracle", _oracle, "oracle[:<decisions between looks>] (perfect foresight: privileged and non-causal)"
)

#: The baselines (they read the simulator or nothing), then every policy spec (a saved model too).
BASELINE_SPECS = baseline_specs()
SPECS = f"{BASELINE_SPECS}, <model>.zip, a shipped model's name (e.g. train_da3c_scratch)"


def make_policy(spec: str, env=None, seed: int = 0):
    """A policy from its spec: a registered baseline (:data:`BASELINES`) or a saved model's ``.zip``."""
    if spec.endswith(".zip"):
        return load_model(spec, env)
    kind, sep, arg = spec.partition(":")
    if kind not in BASELINES:
        raise ValueError(f"unknown policy {spec!r}; allowed: {baseline_specs()}, <model>.zip")
    try:
        return BASELINES[kind](arg if sep else None, env, seed)
    except ValueError as err:
        raise ValueError(f"bad policy {spec!r}: {err}; allowed: {BASELINES.spec(kind)}") from err


def load_model(path: str, env=None, trust: bool | None = None):
    """Load a saved model with the class that saved it (read from the file: sb3_dA3C's DA3C / A3C, SB3's PPO /
    A2C). Given ``env``, a model trained on another observation space is refused, naming both spaces.

    A model file is read without running code (:mod:`sb3_dA3C.common.model_file`): one whose attributes name
    anything a model does not need is refused, naming it, unless ``trust`` (default: :func:`trusted_models`).

    ``path``: a file, or a shipped model's path or name (:func:`hwround.config.shipped.resolve_model`).

    :raises FileNotFoundError: no such file, nor a shipped model of that name.
    :raises ValueError: the file is no model (text, truncated, another archive), or one of another algorithm
        or observation space.
    """
    from pathlib import Path

    from stable_baselines3 import A2C, PPO

    from hwround.task.network import register_network
    from sb3_dA3C import A3C, DA3C
    from sb3_dA3C.common.model_file import check_observation_space, inspect_model_file, load_custom_objects

    register_network()  # the task's network, by its place now or its former one in older files
    path = str(resolve_model(path))
    saved = inspect_model_file(path)
    classes: dict[str, Any] = {"DA3C": DA3C, "A3C": A3C, "PPO": PPO, "A2C": A2C}
    if saved.algorithm not in classes:
        raise ValueError(f"{path} holds a model of an algorithm hwround does not load; allowed: {sorted(classes)}")
    if env is not None:
        check_observation_space(saved, env.observation_space, f"{type(env.unwrapped).__name__}")
    trust = trusted_models() if trust is None else trust
    if saved.algorithm in ("DA3C", "A3C"):
        model = classes[saved.algorithm].load(path, device="cpu", trust=trust)
    else:
        model = classes[saved.algorithm].load(path, device="cpu", custom_objects=load_custom_objects(path, trust=trust))
    model.uses_observation = True
    model.name = Path(path).name
    return model
