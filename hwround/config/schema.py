"""Typed config objects. The defaults written here are the only defaults in the project.

Every field says what it means and why its default is what it is; YAML files in ``configs/`` override them.
A style parameter ``(x0, x1)`` gives the value for a driver of aggressiveness 0 and of aggressiveness 1;
in between it is interpolated linearly (:func:`hwround.traffic.style.interpolate`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from hwround.config.validation import ConfigError, from_mapping, param, plain_name

#: Two numbers: a range (low, high) to draw from, or the values of the timid and the aggressive driver.
Pair = tuple[float, float]


def _range_problem(config: object, names: tuple[str, ...]) -> tuple[str, object, str] | None:
    """The first of ``names`` whose value is not a [min, max] pair with min <= max (a ``check()`` answer)."""
    for name in names:
        value = getattr(config, name)
        if len(value) != 2 or value[0] > value[1]:
            return name, list(value), "a list [min, max] with min <= max"
    return None


def _pair_problem(name: str, value: tuple) -> tuple[str, object, str] | None:
    if len(value) != 2:
        return name, list(value), "a list of exactly 2 numbers"
    return None


@dataclass(frozen=True)
class RingConfig:
    """The circulatory roadway."""

    shape: Literal["circle", "stadium"] = param(doc="circle, or stadium: two half circles joined by straights")
    inscribed_diameter: float = param(
        doc="diameter of the outer edge of the circulatory roadway", gt=10.0, le=200.0, unit="m"
    )
    circulatory_width: float = param(doc="width of the circulatory roadway", gt=3.0, le=15.0, unit="m")
    straight_length: float = param(0.0, doc="stadium only: length of each straight", ge=0.0, le=200.0, unit="m")
    orientation_deg: float = param(0.0, doc="stadium only: direction of its long axis", ge=-180.0, le=180.0)

    def check(self) -> tuple[str, object, str] | None:
        if self.shape == "circle" and self.straight_length != 0.0:
            return "straight_length", self.straight_length, "0 for a circle (straights belong to a stadium)"
        if self.shape == "stadium" and self.straight_length <= 0.0:
            return "straight_length", self.straight_length, "> 0 for a stadium"
        if self.circulatory_width >= self.inscribed_diameter / 2:
            return (
                "circulatory_width",
                self.circulatory_width,
                f"< inscribed_diameter / 2 = {self.inscribed_diameter / 2}",
            )
        return None


@dataclass(frozen=True)
class EntryConfig:
    """One leg of the roundabout: an approach lane in, an exit lane out, on a two-way road."""

    angle_deg: float = param(
        doc="direction of the leg from the centre of its ring arc, counter-clockwise from east (map view)",
        ge=-360.0,
        le=360.0,
    )
    approach_length: float = param(
        doc="length of the approach lane before the entry curve", gt=10.0, le=1000.0, unit="m"
    )
    exit_length: float = param(doc="length of the exit lane after the exit curve", gt=10.0, le=1000.0, unit="m")
    entry_radius: float = param(doc="radius of the entry curve (FHWA: 15-30 m single-lane)", gt=3.0, le=200.0, unit="m")
    exit_radius: float = param(doc="radius of the exit curve (FHWA: 15-45 m single-lane)", gt=3.0, le=200.0, unit="m")
    bend_deg: float = param(
        0.0, doc="bend of the approach road, positive to the left seen from the roundabout", ge=-90.0, le=90.0
    )
    bend_radius: float = param(50.0, doc="radius of the approach road's bend", gt=5.0, le=1000.0, unit="m")
    bend_start: float = param(
        25.0, doc="distance from the entry curve where the bend starts", ge=0.0, le=1000.0, unit="m"
    )
    arc: int = param(0, doc="which half circle the leg joins (stadium: 0 east end, 1 west end; circle: 0)", ge=0, le=1)


@dataclass(frozen=True)
class TrafficLevelConfig:
    """How busy the roundabout is."""

    max_vehicles: int = param(doc="maximum number of passives at once", ge=1, le=200)
    arrival_rate: float = param(
        doc="mean arrivals per entry (Poisson); arrivals wait off-map while the cap or space forbids",
        gt=0.0,
        le=5000.0,
        unit="veh/h",
    )


@dataclass(frozen=True)
class GeneratorConfig:
    """Ranges of the seeded procedural roundabout generator (scenario ``random``)."""

    entries: tuple[int, ...] = param((3, 6), doc="min and max number of legs", ge=3, le=6)
    inscribed_diameter: Pair = param((28.0, 55.0), doc="range of the inscribed diameter", gt=10.0, le=200.0, unit="m")
    circulatory_width: Pair = param((5.0, 7.0), doc="range of the circulatory roadway width", gt=3.0, le=15.0, unit="m")
    min_separation_deg: float = param(50.0, doc="minimum angle between neighbouring legs", gt=10.0, le=120.0)
    entry_radius: Pair = param((12.0, 25.0), doc="range of entry curve radii", gt=3.0, le=200.0, unit="m")
    exit_radius: Pair = param((15.0, 30.0), doc="range of exit curve radii", gt=3.0, le=200.0, unit="m")
    approach_length: Pair = param((50.0, 90.0), doc="range of approach and exit lengths", gt=10.0, le=1000.0, unit="m")
    bend_deg: float = param(35.0, doc="largest approach bend, either way", ge=0.0, le=90.0)
    bend_radius: Pair = param((30.0, 80.0), doc="range of approach bend radii", gt=5.0, le=1000.0, unit="m")
    bend_start: Pair = param(
        (10.0, 30.0), doc="range of an entry's bend_start (from the entry curve)", ge=0.0, le=1000.0, unit="m"
    )
    min_bend_deg: float = param(1.0, doc="a drawn bend smaller than this is drawn straight", ge=0.0, le=90.0)

    def check(self) -> tuple[str, object, str] | None:
        names = ("entries", "inscribed_diameter", "circulatory_width", "entry_radius", "exit_radius")
        return _range_problem(self, (*names, "approach_length", "bend_radius", "bend_start"))


@dataclass(frozen=True)
class ScenarioConfig:
    """A roundabout: its geometry (fixed, or drawn by the generator) and its traffic levels."""

    name: str = param(doc="scenario name")
    levels: dict[str, TrafficLevelConfig] = param(doc="traffic levels by name, e.g. low / medium / high")
    description: str = param("", doc="what the scenario models and where its dimensions come from")
    lane_width: float = param(
        3.5, doc="entry and exit lane width (EU urban roads: 3.0-3.75 m)", gt=2.0, le=6.0, unit="m"
    )
    splitter_width: float = param(
        2.0, doc="width of the splitter island between entry and exit lanes", ge=0.0, le=20.0, unit="m"
    )
    stop_line_setback: float = param(
        1.0, doc="yield line distance outside the circulatory roadway's outer edge", ge=0.0, le=10.0, unit="m"
    )
    time_limit: float = param(
        40.0,
        doc="the active's available time on this roundabout (the paper's maximum available time; "
        "the task's time_limit overrides it)",
        gt=1.0,
        le=3600.0,
        unit="s",
    )
    drivers: dict[str, Pair | float] | None = param(
        None,
        doc="the scenario's own driver style (e.g. calibrated to a real map's recordings): keys of the task's "
        "drivers (numbers and pairs) that replace the task's for this scenario's passives; None: the task's drivers",
    )
    ring: RingConfig | None = param(None, doc="the circulatory roadway (fixed scenarios)")
    entries: tuple[EntryConfig, ...] = param((), doc="the legs, counter-clockwise (fixed scenarios)")
    generator: GeneratorConfig | None = param(None, doc="procedural ranges (random scenarios)")
    map: str | None = param(
        None,
        doc="a lanelet2 map (.osm, e.g. an INTERACTION roundabout) the geometry is read from (map scenarios), or "
        "interaction:<map> (a map of the dataset in $HWROUND_INTERACTION)",
    )
    time_limit_speed: float | None = param(
        None,
        doc="map scenarios: the available time is the longest route an active drives (no U-turn) at this speed, "
        "instead of time_limit (train's calibrated 28 s is its 156 m at 5.6 m/s); None: time_limit",
        gt=0.5,
        le=40.0,
        unit="m/s",
    )
    map_road_length: float | None = param(
        None,
        doc="map scenarios: the most road kept before each yield line and after the ring on each exit (routes cut "
        "at the roundabout's edge: a map's roads may run on for hundreds of metres); None: the map's whole roads",
        gt=10.0,
        le=2000.0,
        unit="m",
    )
    map_min_road: float | None = param(
        None,
        doc="map scenarios: an approach shorter than this before its yield line (a stub, where the map's edge cuts "
        "the road) is extended straight back to it, so actives and passives have room to start; None: as drawn",
        gt=5.0,
        le=500.0,
        unit="m",
    )

    def check(self) -> tuple[str, object, str] | None:
        if sum(x is not None for x in (self.ring, self.generator, self.map)) != 1:
            return "ring", self.ring, "exactly one of 'ring' (with 'entries'), 'generator' or 'map'"
        if self.ring is not None and not 3 <= len(self.entries) <= 6:
            return "entries", len(self.entries), "3 to 6 entries"
        if self.generator is not None and self.entries:
            return "entries", len(self.entries), "no entries with a generator (it draws them)"
        if not self.levels:
            return "levels", self.levels, "at least one traffic level"
        try:
            from_mapping(DriverConfig, self.drivers or {}, source="scenario", prefix="drivers")
        except ConfigError as err:
            return err.key, err.value, err.allowed
        return None


@dataclass(frozen=True)
class PassiveRewardConfig:
    """The learned passives' reward (hwround.traffic.drivers.learned): reach the goal in time, no crash, no time-out,
    risk weighed by the driver's aggressiveness (Bacchiani et al. 2019)."""

    progress: float = param(
        1.0,
        doc="weight of the progress term: metres driven / the longest route of the scenario (the reference's "
        "normalisation), so a whole route pays at most this much",
        ge=0.0,
        le=10.0,
    )
    reach: float = param(1.0, doc="terminal reward for reaching the end of the route", ge=0.0, le=10.0)
    crash_base: float = param(1.0, doc="a crash costs crash_base + crash_timid * (1 - aggressiveness)", ge=0.0, le=10.0)
    crash_timid: float = param(
        1.0, doc="extra crash cost of a timid driver (aggressiveness 0): risk weighs more for it", ge=0.0, le=10.0
    )
    time_over_base: float = param(
        0.5, doc="a time-out costs time_over_base + time_over_aggressive * aggressiveness", ge=0.0, le=10.0
    )
    time_over_aggressive: float = param(
        0.5, doc="extra time-out cost of an aggressive driver (aggressiveness 1): lateness weighs more", ge=0.0, le=10.0
    )
    overspeed: float = param(
        0.02,
        doc="per decision, weight of the excess over the desired speed min(target, curve speed), as a fraction of it",
        ge=0.0,
        le=10.0,
    )
    safety: float = param(
        0.01,
        doc="per decision, cost of a gap to the leader shorter than safety_time at one's speed, times (1 - aggr.)",
        ge=0.0,
        le=10.0,
    )
    safety_time: float = param(
        1.0, doc="the safety gap: distance driven in this time (the paper's d_s)", gt=0.0, le=10.0, unit="s"
    )
    cut_in: float = param(
        0.0,
        doc="per decision, cost of an entrant inside its entry's conflict zone while a circulating vehicle is due "
        "there within cut_in_time, times (1 - aggr.): the paper's c_f for the active, here for the passives; 0: off",
        ge=0.0,
        le=10.0,
    )
    cut_in_time: float = param(
        3.0, doc="a circulating vehicle due within this time is cut in on (the paper's 3 s)", gt=0.0, le=20.0, unit="s"
    )


@dataclass(frozen=True)
class ShieldConfig:
    """The learned passives' safety shield (``drivers.learned.shield``): before a chosen action is held for a
    decision period, a kinematic check replaces it by the strongest safe one where it would leave the driver unable
    to stop behind its leader, or an entrant unable to stop at its yield line while a crossing vehicle is due within
    ``gap`` (a shield in the sense of Alshiekh et al., AAAI 2018: the policy chooses among the safe actions)."""

    enabled: bool = param(
        True,
        doc="check every chosen action (off: the policy's action is driven as chosen, as the passives' training "
        "configs train it)",
    )
    gap: float = param(
        4.5,
        doc="an entrant may pass its yield line only while the most pressing crossing vehicle is due at its "
        "conflict zone this much later than the entrant at the line (an entry at +1 m/s^2 from a stop is slow: 3 s "
        "left collisions in the soak)",
        ge=0.0,
        le=15.0,
        unit="s",
    )
    aggressive_gap: float | None = param(
        None,
        doc="the gap an entrant of aggressiveness 1 accepts; an entrant of aggressiveness a accepts gap + "
        "(aggressive_gap - gap) a, so that timid entrants wait for longer gaps than aggressive ones, as the "
        "rule-based critical gap (None: gap for all)",
        ge=0.0,
        le=15.0,
        unit="s",
    )
    yield_to_entrants: bool = param(
        False,
        doc="a crossing protocol: an entrant passes its yield line only while every circulating vehicle bound for "
        "its zone can still stop before it, and a circulating vehicle keeps able to stop before a zone an entrant "
        "is crossing (off: the circulating vehicles never yield; entrants rely on the gap alone)",
    )
    margin: float = param(
        1.0,
        doc="the room kept in both checks: bumper to bumper behind a stopped leader, before the yield line",
        ge=0.0,
        le=10.0,
        unit="m",
    )


@dataclass(frozen=True)
class LearnedDriverConfig:
    """The learned passive driver (``drivers.policy: learned``): one shared policy for every passive, its style
    from its inputs (target speed, aggressiveness, distance to goal, elapsed-time ratio)."""

    model: str = param(
        "passives_learned",
        doc="the shared policy (an SB3 / sb3_dA3C zip trained by hwround train with agent: passives): a path, or a "
        "shipped model's name; a path that is not a file is looked up by its file name in $HWROUND_MODELS, the "
        "checkout's models/ and the package's own models (hwround.config.shipped; the default ships in the wheel)",
    )
    accelerations: tuple[float, ...] = param(
        (1.0, 0.0, -2.0),
        doc="the actions: accelerate, keep speed, brake (Bacchiani et al. 2019)",
        ge=-8.0,
        le=4.0,
        unit="m/s^2",
    )
    deterministic: bool = param(True, doc="drive by the most likely action (False: sample it from the policy)")
    horizon: float = param(
        50.0,
        doc="distances (leader gap, conflict zone, yield line) are seen up to this far",
        gt=1.0,
        le=500.0,
        unit="m",
    )
    speed_scale: float = param(15.0, doc="speeds are divided by this in the observation", gt=0.0, le=100.0, unit="m/s")
    time_scale: float = param(
        10.0, doc="times to reach a conflict zone are seen up to this long", gt=0.0, le=100.0, unit="s"
    )
    time_budget_factor: float = param(
        2.0,
        doc="a passive's available time: this times its route's length at its target speed, plus time_budget_slack",
        gt=0.0,
        le=20.0,
    )
    time_budget_slack: float = param(10.0, doc="see time_budget_factor", ge=0.0, le=600.0, unit="s")
    reward: PassiveRewardConfig = param(PassiveRewardConfig(), doc="the reward the shared policy is trained on")
    shield: ShieldConfig = param(ShieldConfig(), doc="the safety shield over the policy's actions (off by default)")


@dataclass(frozen=True)
class DriverConfig:
    """The passive drivers: which driver, and the rule-based one's styles and rules. Pairs are (value at
    aggressiveness 0, value at aggressiveness 1)."""

    policy: str = param(
        "rule",
        doc="the driver of the passives, a name in hwround.traffic.drivers.DRIVERS (rule: IDM, gaps, courtesy; "
        "learned: the shared policy of drivers.learned.model)",
    )
    learned: LearnedDriverConfig = param(LearnedDriverConfig(), doc="the learned driver (drivers.policy: learned)")
    aggressiveness: Pair = param((0.0, 1.0), doc="range each passive's aggressiveness is drawn from", ge=-2.0, le=3.0)
    target_speed: Pair = param(
        (8.0, 13.9),
        doc="range of target speeds (13.9 m/s = 50 km/h, the urban limit)",
        gt=0.0,
        le=40.0,
        unit="m/s",
    )
    target_speed_style_weight: float = param(
        0.5, doc="share of the target speed set by aggressiveness (the rest is uniform noise)", ge=0.0, le=1.0
    )
    length: Pair = param((4.0, 4.8), doc="range of vehicle lengths (EU passenger cars)", gt=1.0, le=20.0, unit="m")
    width: Pair = param((1.7, 1.9), doc="range of vehicle widths", gt=0.5, le=3.0, unit="m")
    time_headway: Pair = param(
        (1.8, 0.9), doc="IDM desired time headway (Treiber: 1.0-2.0 s)", gt=0.1, le=5.0, unit="s"
    )
    min_gap: Pair = param((2.5, 1.5), doc="IDM jam distance (Treiber: 2 m)", gt=0.2, le=10.0, unit="m")
    max_acceleration: Pair = param(
        (1.2, 2.0), doc="IDM maximum acceleration (Treiber: 1.0-1.5)", gt=0.1, le=6.0, unit="m/s^2"
    )
    comfort_deceleration: Pair = param(
        (1.5, 2.5), doc="IDM comfortable deceleration (Treiber: 1.5-2)", gt=0.1, le=8.0, unit="m/s^2"
    )
    lateral_acceleration: Pair = param(
        (2.0, 3.5),
        doc="lateral acceleration accepted in curves: sets the curve speed sqrt(a/kappa)",
        gt=0.5,
        le=8.0,
        unit="m/s^2",
    )
    critical_gap: Pair = param(
        (5.5, 3.2),
        doc="smallest time gap to the next circulating vehicle accepted (HCM 2010: 5.2 s)",
        gt=0.5,
        le=15.0,
        unit="s",
    )
    creep_distance: Pair = param(
        (0.0, 1.0), doc="how far past the yield line a waiting driver noses in", ge=0.0, le=3.0, unit="m"
    )
    courtesy_probability: Pair = param(
        (0.8, 0.0),
        doc="chance that a circulating driver slows to let a fully creeping entrant in",
        ge=0.0,
        le=1.0,
    )
    idm_delta: float = param(4.0, doc="IDM free-road exponent (Treiber: 4)", gt=0.5, le=10.0)
    max_braking: float = param(8.0, doc="physical braking limit (dry asphalt ~0.8 g)", gt=1.0, le=12.0, unit="m/s^2")
    decision_distance: float = param(
        25.0,
        doc="distance before the yield line from which a driver judges gaps (sight distance)",
        gt=1.0,
        le=200.0,
        unit="m",
    )
    courtesy_distance: Pair = param(
        (6.0, 40.0),
        doc="a circulating driver considers yielding when the conflict zone is this far ahead",
        ge=0.0,
        le=200.0,
        unit="m",
    )
    courtesy_trigger: float = param(
        3.0,
        doc="an entrant creeps (asks to enter) when this close to its yield line, or past it, and slow",
        ge=0.0,
        le=20.0,
        unit="m",
    )
    creep_speed: float = param(
        3.0, doc="an entrant slower than this near its yield line is creeping", gt=0.0, le=15.0, unit="m/s"
    )
    max_yield_time: float = param(
        6.0, doc="a courteous driver gives up waiting after this long", gt=0.0, le=60.0, unit="s"
    )
    intruder_reaction_time: float = param(
        1.0,
        doc="perception-reaction time to an external vehicle (the active) that becomes one's leader: cutting in "
        "or appearing ahead is unexpected (Green 2000: 0.7 s expected, 1.25 s unexpected, 1.5 s surprise)",
        ge=0.0,
        le=5.0,
        unit="s",
    )
    merge_clearance: float = param(
        1.0, doc="extra space an entrant needs behind the vehicle it merges after", ge=0.0, le=20.0, unit="m"
    )
    moving_leader_speed: float = param(
        3.0,
        doc="a leader past the merge faster than this is driving away: an entrant needs no extra room behind it",
        gt=0.0,
        le=15.0,
        unit="m/s",
    )

    def check(self) -> tuple[str, object, str] | None:
        for name, value in self.__dict__.items():
            if isinstance(value, tuple):
                problem = _pair_problem(name, value)
                if problem:
                    return problem
        for name in ("aggressiveness", "target_speed", "length", "width", "courtesy_distance"):
            lo, hi = getattr(self, name)
            if lo > hi:
                return name, [lo, hi], "[min, max] with min <= max"
        return None


@dataclass(frozen=True)
class SimulationConfig:
    """The traffic simulator's numerics."""

    frequency: float = param(
        15.0,
        doc="simulation steps per second (highway-env's default; <= 0.1 m travel error at 15 m/s)",
        ge=1.0,
        le=200.0,
        unit="Hz",
    )
    sample_spacing: float = param(
        0.5,
        doc="route sampling step; linear interpolation error < 0.01 m on radii >= 5 m",
        gt=0.01,
        le=2.0,
        unit="m",
    )
    decision_frequency: float = param(
        5.0,
        doc="how often passives re-judge gaps and courtesy (0.2 s: a driver's perception-reaction step)",
        gt=0.0,
        le=200.0,
        unit="Hz",
    )
    leader_horizon: float = param(80.0, doc="farthest leader a driver reacts to", gt=5.0, le=1000.0, unit="m")
    merge_lookahead: float = param(
        25.0,
        doc="a committed vehicle this far before a merge already counts as a leader there",
        gt=0.0,
        le=500.0,
        unit="m",
    )
    diverge_separation: float = param(
        2.6,
        doc="lanes closer than this (centre to centre) still conflict after a diverge (car width + 0.8 m)",
        gt=0.5,
        le=10.0,
        unit="m",
    )
    diverge_clearance: float = param(
        1.5,
        doc="a leader still counts this far past a diverge, beyond its own length",
        ge=0.0,
        le=50.0,
        unit="m",
    )
    commit_distance: float = param(
        1.5,
        doc="a vehicle this far past its yield line is entering for everyone (beyond any creep)",
        ge=0.0,
        le=20.0,
        unit="m",
    )
    curvature_lookahead: float = param(
        20.0, doc="drivers slow for the sharpest curve within this distance", ge=0.0, le=200.0, unit="m"
    )
    max_lifetime: float = param(
        300.0,
        doc="a passive older than this counts as deadlocked (free flow takes < 60 s everywhere)",
        gt=10.0,
        le=10000.0,
        unit="s",
    )


@dataclass(frozen=True)
class TrafficExperimentConfig:
    """A traffic simulation run: which roundabout, how busy, who drives, for how long."""

    scenario: str = param("train", doc="a scenario name in configs/scenarios, or a path to a scenario YAML")
    level: str = param("high", doc="traffic level name, one of the scenario's levels")
    seed: int = param(0, doc="seed of the traffic (and of the geometry for random scenarios)", ge=0)
    duration: float = param(180.0, doc="simulated time measured", gt=0.0, le=1e7, unit="s")
    warmup: float = param(
        60.0,
        doc="simulated time before measuring (the roundabout fills from empty in under a minute)",
        ge=0.0,
        le=1e5,
        unit="s",
    )
    drivers: DriverConfig = param(DriverConfig(), doc="the passive drivers")
    simulation: SimulationConfig = param(SimulationConfig(), doc="numerics")


@dataclass(frozen=True)
class ActionConfig:
    """The active's three output states turned into accelerations (paper, section Output)."""

    max_acceleration: float = param(
        2.0, doc="a_max, Permitted's comfort acceleration (ISO 15622 ACC: <= 2 m/s^2)", gt=0.0, le=10.0, unit="m/s^2"
    )
    max_deceleration: float = param(
        3.5, doc="d_max, the comfort deceleration limit (ISO 15622 ACC: <= 3.5 m/s^2)", gt=0.0, le=10.0, unit="m/s^2"
    )
    hysteresis: float = param(0.5, doc="h of Caution's speed band (paper: 0.5)", ge=0.0, le=5.0, unit="m/s")
    lateral_acceleration: float = param(
        2.0,
        doc="the active's comfort lateral acceleration: Permitted and Caution speeds are capped at "
        "sqrt(a_lat / kappa) of the sharpest curve ahead (the passives' timid value; ISO 15622: 2-3 m/s^2)",
        gt=0.1,
        le=10.0,
        unit="m/s^2",
    )
    stop_behind_leader: bool = param(
        True, doc="Not Permitted stops at the yield line or behind a car queued before it, whichever is nearer"
    )
    leader_margin: float = param(2.0, doc="where Not Permitted stops behind a queued car", ge=0.0, le=20.0, unit="m")


@dataclass(frozen=True)
class RewardConfig:
    """The paper's reward terms (section Reward); every default is the paper's value."""

    w_safety_distance: float = param(0.002, doc="w_ds, weight of the safety-distance violation", ge=0.0, le=10.0)
    w_cut_in: float = param(0.005, doc="w_cf, weight of cutting in front of a circulating passive", ge=0.0, le=10.0)
    safety_time: float = param(1.0, doc="safety distance = distance travelled in this time", gt=0.0, le=10.0, unit="s")
    cut_in_time: float = param(3.0, doc="cut-in region = passive's travel in this time", gt=0.0, le=20.0, unit="s")
    reach: float = param(1.0, doc="terminal reward for reaching the goal", ge=-10.0, le=10.0)
    crash_base: float = param(0.2, doc="beta: crash reward is -beta - gamma * alpha", ge=0.0, le=10.0)
    crash_alpha: float = param(1.8, doc="gamma, the weight of alpha in the crash reward", ge=0.0, le=10.0)
    time_over: float = param(-1.0, doc="terminal reward when the available time runs out", ge=-10.0, le=10.0)
    permitted_to_caution: float = param(-0.05, doc="r_indecision for Permitted -> Caution", ge=-10.0, le=0.0)
    permitted_to_not_permitted: float = param(
        -0.15, doc="r_indecision for Permitted -> Not Permitted", ge=-10.0, le=0.0
    )
    speed: float = param(0.0045, doc="psi, weight of speed / target speed", ge=0.0, le=10.0)


@dataclass(frozen=True)
class PathNoiseConfig:
    """Bezier perturbation of the active's path (paper, section Perception-noise Injection)."""

    enabled: bool = param(False, doc="perturb the active's path each episode")
    control_sigma: float = param(
        0.5,
        doc="std of the sideways Gaussian noise on the control points P1, P2 (a lane-keeping error of a few dm)",
        ge=0.0,
        le=10.0,
        unit="m",
    )
    max_offset: float = param(
        0.8,
        doc="largest sideways offset of the curve from the path ((3.5 m lane - 1.8 m car) / 2: the car stays in lane)",
        ge=0.0,
        le=5.0,
        unit="m",
    )


@dataclass(frozen=True)
class ObservationConfig:
    """The active's semantic bird's-eye view (paper, section Input Space)."""

    layers: tuple[str, ...] = param(
        ("navigable", "path", "obstacles", "stop_line"),
        doc="the layers of each frame, in channel order: names in hwround.task.layers.LAYERS (the paper's four)",
    )
    size: int = param(84, doc="pixels per side of each layer (paper: 84)", ge=36, le=256)
    extent: float = param(50.0, doc="metres per side of the view (paper: 50 x 50 m)", gt=5.0, le=200.0, unit="m")
    frames: int = param(4, doc="consecutive frames stacked (paper: 4)", ge=1, le=16)
    path_width: float = param(
        2.0, doc="width the active's path is drawn with (a car's width)", gt=0.1, le=10.0, unit="m"
    )
    stop_line_width: float = param(1.0, doc="thickness the stop line is drawn with", gt=0.1, le=10.0, unit="m")
    raster_resolution: float = param(
        0.25, doc="metres per pixel of the world raster the static layers are cut from", gt=0.02, le=2.0, unit="m"
    )
    speed_scale: float = param(15.0, doc="speeds in the vector are divided by this", gt=0.0, le=100.0, unit="m/s")


@dataclass(frozen=True)
class PerceptionNoiseConfig:
    """Gaussian errors of the perceived passives (observation only, never the simulation)."""

    enabled: bool = param(False, doc="perturb what the active perceives")
    position_sigma: float = param(0.3, doc="std of the perceived position, per axis", ge=0.0, le=10.0, unit="m")
    size_sigma: float = param(0.15, doc="std of the perceived length and width", ge=0.0, le=5.0, unit="m")
    heading_sigma: float = param(0.05, doc="std of the perceived heading", ge=0.0, le=3.2, unit="rad")


@dataclass(frozen=True)
class NoiseLevel:
    """One named level of perception and path noise (``configs/noise.yaml``; paper, Perception-noise Injection).

    A curriculum or a robustness sweep multiplies every sigma by one scale (:func:`hwround.task.noise.noise_task`).
    """

    description: str = param(doc="why these values, in a line")
    position_sigma: float = param(doc="std of a passive's perceived position, per axis", ge=0.0, le=10.0, unit="m")
    size_sigma: float = param(doc="std of a passive's perceived length and width", ge=0.0, le=5.0, unit="m")
    heading_sigma: float = param(doc="std of a passive's perceived heading", ge=0.0, le=3.2, unit="rad")
    path_sigma: float = param(
        doc="std of the sideways noise on the Bezier anchors P1, P2 of the active's path", ge=0.0, le=10.0, unit="m"
    )


@dataclass(frozen=True)
class NoisePresets:
    """The named noise levels, and the one the project's tables report (``configs/noise.yaml``)."""

    evaluation: str = param(doc="the preset the noised tables (the paper's Table 3) are evaluated at")
    presets: dict[str, NoiseLevel] = param(doc="noise levels by name")

    def check(self) -> tuple[str, object, str] | None:
        if self.evaluation not in self.presets:
            return "evaluation", self.evaluation, f"one of the presets {list(self.presets)}"
        return None


@dataclass(frozen=True)
class AuxiliaryTargetsConfig:
    """Simulator quantities of the active's situation, put in ``info["auxiliary_targets"]`` for learners that
    train their features to predict them (``algorithm.aux_coef``). Training only: never an input, never a label
    for the action, and off in every evaluation (see :mod:`hwround.task.auxiliary`)."""

    enabled: bool = param(False, doc="compute the targets each decision (they cost ~2 % of a step)")
    lag_horizon: float = param(
        10.0,
        doc="the lag to the next conflicting vehicle is clipped here and divided by it (gap acceptance reads "
        "lags of 2-6 s; beyond 10 s the merge is free)",
        gt=0.5,
        le=120.0,
        unit="s",
    )
    distance_scale: float = param(
        50.0,
        doc="distances (to the yield line, to the leader) are clipped to +-this and divided by it (the view's extent)",
        gt=1.0,
        le=1000.0,
        unit="m",
    )


@dataclass(frozen=True)
class StartConfig:
    """Where and how fast the active appears: only where it fits (:mod:`hwround.task.spawn`)."""

    distance: Pair = param(
        (10.0, 40.0),
        doc="range of the active's start distance (its front) before its yield line",
        ge=0.0,
        le=500.0,
        unit="m",
    )
    speed_fraction: Pair = param(
        (0.0, 1.0), doc="start speed as a share of the target speed, before the fit clips it", ge=0.0, le=1.0
    )
    margin: float = param(
        2.0,
        doc="clearance kept to the vehicles ahead and behind at the start (a queue's jam gap)",
        ge=0.0,
        le=20.0,
        unit="m",
    )
    follower_reaction_time: float = param(
        1.0,
        doc="a follower's perception-reaction time to the active braking (Green 2000: 0.7-1.5 s, expected event)",
        ge=0.0,
        le=5.0,
        unit="s",
    )
    follower_braking: float = param(
        3.0,
        doc="the comfortable braking a follower must manage to stop behind the active (AASHTO: 3.4 m/s^2)",
        gt=0.0,
        le=3.0,
        unit="m/s^2",
    )
    attempts: int = param(20, doc="draws of distance and speed before the active waits for room", ge=1, le=1000)
    max_wait: float = param(
        300.0,
        doc="longest the traffic may run before a start fits (a jammed approach clears long before)",
        gt=0.0,
        le=3600.0,
        unit="s",
    )

    def check(self) -> tuple[str, object, str] | None:
        return _range_problem(self, ("distance", "speed_fraction"))


@dataclass(frozen=True)
class TaskConfig:
    """The insertion task: where the active starts, what it wants, how long it may take, how it is judged."""

    scenario: str = param("train", doc="scenario name or YAML path")
    scenario_seed: int = param(0, doc="geometry seed of generator scenarios (random)", ge=0)
    level: str = param("high", doc="traffic level of the scenario")
    actives: int = param(1, doc="actives driving at once in one roundabout (each its own episode)", ge=1, le=12)
    policy_frequency: float = param(
        5.0,
        doc="decisions per second (a 0.2 s perception-action cycle, as highway-env's roundabout); at least 0.1 "
        "(one decision in 10 s: fewer would let one decision outlast the episode's time limit)",
        ge=0.1,
        le=60.0,
        unit="Hz",
    )
    time_limit: float | None = param(
        None,
        doc="the paper's maximum available time; None: the scenario's own (``time_limit`` in its YAML)",
        gt=1.0,
        le=3600.0,
        unit="s",
    )
    start: StartConfig = param(StartConfig(), doc="where and how fast the active appears")
    target_speed: Pair = param((7.0, 12.0), doc="range of the active's target speed", gt=0.0, le=40.0, unit="m/s")
    aggressiveness: Pair = param(
        (0.0, 1.0), doc="range of the active's aggressiveness (paper: U[0, 1])", ge=-5.0, le=5.0
    )
    warmup: float = param(20.0, doc="traffic simulated before the active appears", ge=0.0, le=3600.0, unit="s")
    continuous_traffic: bool = param(
        True,
        doc="reset() without a seed lets the next active enter the running traffic (as MultiActiveVecEnv's "
        "actives do) instead of simulating a new warmup; reset(seed=...) always starts anew",
    )
    length: float = param(4.5, doc="the active's length", gt=1.0, le=20.0, unit="m")
    width: float = param(1.8, doc="the active's width", gt=0.5, le=5.0, unit="m")
    observation: ObservationConfig = param(ObservationConfig(), doc="the semantic view")
    action: ActionConfig = param(ActionConfig(), doc="output states to accelerations")
    reward: RewardConfig = param(RewardConfig(), doc="reward terms")
    perception_noise: PerceptionNoiseConfig = param(PerceptionNoiseConfig(), doc="noise on perceived passives")
    path_noise: PathNoiseConfig = param(PathNoiseConfig(), doc="Bezier noise on the active's path")
    noise_scale: Pair = param(
        (1.0, 1.0),
        doc="each episode multiplies every sigma of perception_noise and path_noise by a factor drawn uniformly "
        "from this range (noise drawn per episode, as a curriculum stage trains); (1, 1): the sigmas as given",
        ge=0.0,
        le=10.0,
    )
    drivers: DriverConfig = param(DriverConfig(), doc="the passives")
    simulation: SimulationConfig = param(SimulationConfig(), doc="numerics")
    auxiliary_targets: AuxiliaryTargetsConfig = param(
        AuxiliaryTargetsConfig(), doc="training-only prediction targets in the info (off by default)"
    )

    def check(self) -> tuple[str, object, str] | None:
        return _range_problem(self, ("target_speed", "aggressiveness", "noise_scale"))


# ---------------------------------------------------------------------------------------------- training


@dataclass(frozen=True)
class AlgorithmConfig:
    """The learning algorithm and its hyperparameters (one set for every algorithm; each uses what it has)."""

    name: str = param(
        "da3c",
        doc="a name in hwround.training.ALGORITHMS (register_algorithm): da3c and a3c from sb3_dA3C; a2c and ppo "
        "from Stable-Baselines3",
    )
    learners: int = param(
        2, doc="asynchronous learners (da3c, a3c) or envs stepped together (a2c, ppo): one per core here", ge=1, le=256
    )
    learning_rate: float = param(1e-4, doc="Adam's (RMSprop's for SB3 A2C) step size", gt=0.0, le=1.0)
    linear_decay: bool = param(False, doc="decay the learning rate linearly to 0 over the frame budget")
    gamma: float = param(0.99, doc="discount per decision (0.2 s)", ge=0.0, le=1.0)
    ent_coef: float = param(0.01, doc="weight of the entropy bonus", ge=0.0, le=10.0)
    vf_coef: float = param(0.5, doc="weight of the value loss", ge=0.0, le=100.0)
    max_grad_norm: float = param(0.5, doc="gradient clipping norm of each update", gt=0.0, le=1e6)
    n_steps: int | None = param(
        None, doc="steps between updates: None for da3c (whole episodes); A3C's paper 5; PPO 128", ge=1, le=100_000
    )
    gae_lambda: float = param(
        1.0,
        doc="lambda of the TD(lambda) targets and GAE advantages; 1.0 is the plain discounted return",
        ge=0.0,
        le=1.0,
    )
    batch_size: int = param(64, doc="PPO's minibatch size", ge=1, le=100_000)
    n_epochs: int = param(4, doc="PPO's epochs per rollout", ge=1, le=100)
    clip_range: float = param(0.2, doc="PPO's clip range", gt=0.0, le=10.0)
    anchor_coef: float = param(
        0.0,
        doc="da3c, a3c: weight of KL(pi_0 || pi) to the network at the start of RL (after init_from or the "
        "imitation warm start), so that the policy gradient refines the warm start instead of replacing it; 0: off",
        ge=0.0,
        le=100.0,
    )

    aux_coef: float = param(
        0.0,
        doc="da3c, a3c: weight of the auxiliary loss that trains the shared features to predict the simulator's "
        "task.auxiliary_targets (a documented deviation: a training signal for the features, never for the action; "
        "hwround.task.auxiliary); 0: off",
        ge=0.0,
        le=100.0,
    )
    hold: tuple[int, ...] = param(
        (1, 1),
        doc="[min, max] decisions a sampled output state is kept for while training (exploration consistent in "
        "time; evaluations decide every step). da3c, a3c hold it in the learner; a2c, ppo through the env "
        "(sb3_dA3C.common.held: one transition per held output state); [1, 1]: every decision samples",
        ge=1,
        le=1000,
    )

    policy_warmup: int = param(
        0,
        doc="da3c, a3c: frames at the start of a run during which only the critic and the auxiliary head learn "
        "(the policy keeps its initial near-uniform output while the features form); 0: off",
        ge=0,
        le=10**9,
    )

    def check(self) -> tuple[str, object, str] | None:
        # What each algorithm can use is checked where the algorithms are registered
        # (hwround.training.algorithms.algorithm_problem, when a training config is loaded).
        if len(self.hold) != 2 or self.hold[0] > self.hold[1]:
            return "hold", list(self.hold), "a list [min, max] of decisions with 1 <= min <= max"
        return None


@dataclass(frozen=True)
class NetworkConfig:
    """The one network every algorithm trains: the paper's CNN + vector (hwround.task.network.InsertionExtractor),
    then heads."""

    features_dim: int = param(256, doc="width of the shared features (after the vector joins the CNN)", ge=8, le=4096)
    cnn_features: int = param(256, doc="width of the FC layer on the CNN's output", ge=8, le=4096)
    heads: tuple[int, ...] = param(
        (),
        doc="hidden layers of the policy and value heads on the shared features; () is A3C's network: linear "
        "policy and value heads (Mnih et al. 2016; the paper gives no sizes)",
        ge=1,
        le=4096,
    )


@dataclass(frozen=True)
class TrainEvaluationConfig:
    """The periodic evaluation during training: the protocol's own code, a deterministic policy, held-out seeds."""

    every: int = param(50_000, doc="frames between two evaluations", ge=1, le=10**9)
    episodes: int = param(100, doc="episodes per traffic level", ge=1, le=100_000)
    levels: tuple[str, ...] = param(("medium",), doc="traffic levels evaluated (the best model is kept by their mean)")
    seed: int = param(
        1_000_003, doc="protocol seed of these evaluations: not the reported tables' seed (0) nor training's", ge=0
    )


@dataclass(frozen=True)
class ImitationConfig:
    """A warm start before reinforcement learning: the network imitates a privileged baseline's decisions
    (hwround.training.imitation; a documented deviation: the paper trains from scratch)."""

    teacher: str | None = param(
        None, doc="baseline spec whose decisions are imitated (e.g. gap:5); None: no warm start (the paper's way)"
    )
    decisions: int = param(30_000, doc="decisions recorded from the teacher", ge=100, le=1_000_000)
    other_share: float = param(
        0.1,
        doc="share of the decisions after the active has entered that are recorded (Not Permitted always is)",
        ge=0.0,
        le=1.0,
    )
    dagger_rounds: int = param(
        0,
        doc="DAgger rounds after cloning: the network drives, the teacher labels the states it reaches, and the "
        "network is fitted again to all decisions so far (Ross et al. 2011); 0: behaviour cloning only",
        ge=0,
        le=100,
    )
    dagger_decisions: int = param(10_000, doc="decisions recorded per DAgger round", ge=100, le=1_000_000)
    epochs: int = param(3, doc="passes over the recorded decisions (after each round)", ge=1, le=100)
    learning_rate: float = param(3e-4, doc="Adam's step size while imitating", gt=0.0, le=1.0)
    batch_size: int = param(64, doc="decisions per gradient step", ge=1, le=100_000)
    seed: int = param(0, doc="seed of the recorded traffic and of the sampling", ge=0)


@dataclass(frozen=True)
class PretrainingConfig:
    """Feature pre-training before reinforcement learning, without a teacher (:mod:`hwround.training.pretraining`):
    the untrained agent drives (uniformly random output states, each held for ``hold`` decisions) and the shared
    features, the auxiliary head (a temporary one for a policy without) and the critic learn the simulator's
    targets and the drive's returns by supervised regression; every algorithm can use it, with
    ``task.auxiliary_targets.enabled``. No action is ever a label: the policy head is left as it was initialised."""

    decisions: int = param(
        0, doc="decisions recorded (each ~113 kB of images in memory); 0: no pre-training", ge=0, le=200_000
    )
    hold: tuple[int, ...] = param(
        (1, 8), doc="[min, max] decisions each random output state is kept for while recording", ge=1, le=1000
    )
    steps: int = param(5000, doc="gradient steps", ge=1, le=1_000_000)
    batch_size: int = param(64, doc="decisions per gradient step", ge=1, le=100_000)
    learning_rate: float = param(1e-3, doc="Adam's step size", gt=0.0, le=1.0)
    seed: int = param(0, doc="seed of the recorded traffic, the random output states and the batches", ge=0)

    def check(self) -> tuple[str, object, str] | None:
        if len(self.hold) != 2 or self.hold[0] > self.hold[1]:
            return "hold", list(self.hold), "a list [min, max] of decisions with 1 <= min <= max"
        return None


@dataclass(frozen=True)
class CurriculumConfig:
    """A noise curriculum (hwround.training.curriculum): stages of ``stage_frames`` frames, each a run that starts
    from the previous stage's network, at the noise of preset ``noise`` times each of ``scales`` in turn; a stage
    is repeated (up to ``max_repeats`` times) until its evaluation reach at its own scale is ``advance_reach``."""

    noise: str | None = param(None, doc="noise preset (configs/noise.yaml) the scales multiply; None: no curriculum")
    scales: tuple[float, ...] = param(
        (), doc="the stages' noise scales, in order (the last is the target)", ge=0.0, le=10.0
    )
    stage_frames: int = param(20_000, doc="RL frames of one stage (and of each repeat)", ge=1, le=10**9)
    advance_reach: float = param(
        0.9,
        doc="evaluation reach (mean of the evaluated levels) at a stage's scale that moves to the next",
        ge=0.0,
        le=1.0,
    )
    max_repeats: int = param(1, doc="times a stage may be repeated before the curriculum moves on anyway", ge=0, le=100)
    episode_floor: float | None = param(
        None,
        doc="None: every episode of a stage at the stage's scale; a number: each episode's scale drawn uniformly "
        "from [episode_floor, the stage's scale] (task.noise_scale; 0 keeps clean episodes in every stage)",
        ge=0.0,
        le=10.0,
    )

    def check(self) -> tuple[str, object, str] | None:
        if self.noise is not None and not self.scales:
            return "scales", self.scales, "at least one noise scale when a noise preset is named"
        if list(self.scales) != sorted(self.scales):
            return "scales", self.scales, "non-decreasing scales (a curriculum raises the noise)"
        if self.episode_floor is not None and self.scales and self.episode_floor > self.scales[0]:
            return "episode_floor", self.episode_floor, f"at most the first scale ({self.scales[0]:g})"
        return None


@dataclass(frozen=True)
class TrainConfig:
    """A training run: what learns, on which task, for how long, how it is judged and kept."""

    name: str = param(doc="name of the run (its folder under the --out folder)")
    description: str = param("", doc="what the run is for")
    agent: Literal["active", "passives"] = param(
        "active",
        doc="what learns: the active's insertion task, or the passives' shared driving policy (every passive of "
        "task.scenario a learner slot: multi-agent, as Bacchiani et al. 2019; level_mix caps how many drive, "
        "the level drawn every 300 simulated s)",
    )
    algorithm: AlgorithmConfig = param(AlgorithmConfig(), doc="the algorithm")
    network: NetworkConfig = param(NetworkConfig(), doc="the network")
    task: TaskConfig = param(TaskConfig(), doc="the task learned (scenario, levels via level_mix, noise, ...)")
    level_mix: tuple[str, ...] = param(
        ("low", "medium", "high"),
        doc="traffic levels the learners train in, drawn every 20 episodes (the paper reports all three)",
    )
    scenario_seeds: int = param(
        1,
        doc="procedural scenarios (random): how many roundabouts (seeds 0..n-1) the learners draw from",
        ge=1,
        le=10**6,
    )
    scenario_mix: tuple[str, ...] = param(
        (),
        doc="more scenarios the learners train in beside task.scenario (names, paths, interaction:<map>): at "
        "each level draw one of task.scenario and these is drawn uniformly (a name listed twice, twice as often)",
    )
    init_from: str | None = param(
        None, doc="a model .zip whose network starts this run (a curriculum stage); None: a fresh network"
    )
    imitation: ImitationConfig = param(ImitationConfig(), doc="warm start by imitation (off by default)")
    pretraining: PretrainingConfig = param(
        PretrainingConfig(), doc="feature pre-training on simulator targets, no teacher (off by default)"
    )
    frames: int = param(400_000, doc="frame (decision) budget over all learners", ge=1, le=10**10)
    extrapolated_aggressiveness: bool = param(
        False,
        doc="allow task.aggressiveness outside the paper's training range [0, 1] (outside it is the paper's "
        "evaluation sweep: the reward's alpha = 1 - aggressiveness is clipped at 0, so above 1 danger costs nothing)",
    )
    seed: int = param(0, doc="seed of the network and of the learners' traffic", ge=0)
    checkpoint_every: int = param(
        25_000, doc="frames between checkpoints (a killed run resumes from the last)", ge=1, le=10**10
    )
    evaluation: TrainEvaluationConfig = param(TrainEvaluationConfig(), doc="periodic evaluation")
    curriculum: CurriculumConfig = param(CurriculumConfig(), doc="noise curriculum (off by default)")

    def check(self) -> tuple[str, object, str] | None:
        # The run folder is <out>/<name>, and --force deletes it first: a name that is a path ('..', '/x',
        # '') would delete and write outside --out.
        try:
            plain_name(self.name, "name")
        except ValueError:
            return "name", self.name, "a plain folder name (no '/', not '.' or '..', not empty)"
        return None
