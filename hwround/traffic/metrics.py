"""Traffic figures from a :class:`~hwround.traffic.TrafficLog`, and the entry-capacity experiment."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from hwround.config.schema import DriverConfig, SimulationConfig, TrafficExperimentConfig, TrafficLevelConfig
from hwround.scenarios.roundabout import Roundabout
from hwround.traffic.simulator import TrafficLog, TrafficSimulator
from hwround.traffic.view import arrival_times


def hcm_capacity(circulating_flow: np.ndarray | float) -> np.ndarray:
    """HCM 2010 single-lane roundabout entry capacity (veh/h): c = 1130 * exp(-0.001 * v_c), v_c in veh/h."""
    return 1130.0 * np.exp(-0.001 * np.asarray(circulating_flow, dtype=float))


@dataclass(frozen=True)
class TrafficFigures:
    """Flows and delays of one run, measured after a warm-up.

    ``entry_flow`` and ``circulating_flow``: veh/h through each leg's yield line and through each leg's
    conflict zone (circulating traffic). ``yield_delay``: mean per leg of the time from arrival to the yield
    line beyond the free-flow time (s, NaN where no vehicle entered).
    """

    duration: float
    entry_flow: np.ndarray
    circulating_flow: np.ndarray
    yield_delay: np.ndarray
    mean_delay: float
    finished: int
    max_time_in_system: float
    collisions: int
    deadlocks: int
    yields_per_hour: float
    yielder_aggressiveness: float


def passive_collisions(log: TrafficLog) -> list[tuple[float, int, int, bool]]:
    """The passive-passive collisions, one per pair of vehicles (its first step: two vehicles that overlap stay
    in the log at every step they overlap)."""
    seen: set[tuple[int, int]] = set()
    out = []
    for c in log.collisions:
        pair = (min(c[1], c[2]), max(c[1], c[2]))
        if c[3] and pair not in seen:
            seen.add(pair)
            out.append(c)
    return out


def traffic_figures(log: TrafficLog, n_legs: int, start: float, end: float) -> TrafficFigures:
    """Figures of the events between ``start`` and ``end`` (simulated seconds)."""
    span = end - start
    if span <= 0:
        raise ValueError(f"measurement window [{start}, {end}] is empty")
    hours = span / 3600.0
    entries = np.array([leg for t, leg in log.entries if start <= t < end], dtype=int)
    circ = np.array([leg for t, leg in log.circulating if start <= t < end], dtype=int)
    entry_flow = np.bincount(entries, minlength=n_legs) / hours
    circulating_flow = np.bincount(circ, minlength=n_legs) / hours
    rows = [f for f in log.finished if np.isfinite(f[4]) and start <= f[4] < end]
    delay = np.array([f[4] - f[3] - f[6] for f in rows])
    legs = np.array([f[1] for f in rows], dtype=int)
    per_leg = np.array([delay[legs == k].mean() if (legs == k).any() else np.nan for k in range(n_legs)])
    in_system = [f[5] - f[3] for f in log.finished]
    yields = [y[2] for y in log.yields if start <= y[0] < end]
    return TrafficFigures(
        duration=span,
        entry_flow=entry_flow,
        circulating_flow=circulating_flow,
        yield_delay=per_leg,
        mean_delay=float(delay.mean()) if len(delay) else float("nan"),
        finished=len(log.finished),
        max_time_in_system=float(max(in_system)) if in_system else 0.0,
        collisions=len(passive_collisions(log)),
        deadlocks=len(log.deadlocks),
        yields_per_hour=len(yields) / hours,
        yielder_aggressiveness=float(np.mean(yields)) if yields else float("nan"),
    )


def simulate_figures(
    roundabout: Roundabout,
    level: str,
    duration: float,
    seed: int = 0,
    warmup: float | None = None,
    drivers: DriverConfig | None = None,
    simulation: SimulationConfig | None = None,
) -> TrafficFigures:
    """Simulate ``warmup + duration`` seconds and measure the last ``duration`` (warm-up: the experiment
    default, ``TrafficExperimentConfig.warmup``)."""
    return simulate_experiment(
        roundabout,
        TrafficExperimentConfig(
            level=level,
            seed=seed,
            duration=duration,
            warmup=TrafficExperimentConfig().warmup if warmup is None else warmup,
            drivers=drivers or DriverConfig(),
            simulation=simulation or SimulationConfig(),
        ),
    )[1]


def simulate_experiment(
    roundabout: Roundabout, cfg: TrafficExperimentConfig, level: str | None = None
) -> tuple[TrafficSimulator, TrafficFigures, float]:
    """Run ``cfg`` (at ``level`` instead of ``cfg.level`` when given) on ``roundabout``: the simulator at the
    end, the figures of the measured span, and the wall-clock seconds it took."""
    sim = TrafficSimulator(roundabout, level or cfg.level, cfg.drivers, cfg.simulation, seed=cfg.seed)
    start = time.perf_counter()
    sim.run(cfg.warmup + cfg.duration)
    wall = time.perf_counter() - start
    return sim, traffic_figures(sim.log, roundabout.n_legs, cfg.warmup, cfg.warmup + cfg.duration), wall


@dataclass(frozen=True)
class CapacityPoint:
    circulating_flow: float  # veh/h through the subject leg's conflict zone
    entry_flow: float  # veh/h entering from the saturated subject leg
    hcm: float  # HCM 2010 capacity at that circulating flow


def capacity_simulator(
    roundabout: Roundabout,
    circulating_demand: float,
    subject: int = 0,
    seed: int = 0,
    drivers: DriverConfig | None = None,
    simulation: SimulationConfig | None = None,
) -> TrafficSimulator:
    """The simulator of one point of :func:`capacity_curve`: leg ``subject`` saturated (3,600 arrivals/h spread
    over the other exits), ``circulating_demand`` arrivals/h at the upstream leg all driving past the subject
    leg to the exit just after it, the level cap lifted (100 vehicles)."""
    n = roundabout.n_legs
    upstream, past = (subject - 1) % n, (subject + 1) % n
    rates = np.zeros(n)
    rates[subject] = 3600.0
    rates[upstream] = circulating_demand
    dest = (1.0 - np.eye(n)) / (n - 1)
    dest[upstream] = np.eye(n)[past]
    level = TrafficLevelConfig(max_vehicles=100, arrival_rate=1.0)
    return TrafficSimulator(roundabout, level, drivers, simulation, seed=seed, arrival_rates=rates, destinations=dest)


def capacity_curve(
    roundabout: Roundabout,
    circulating_demands: list[float],
    subject: int = 0,
    duration: float = 1800.0,
    warmup: float = 120.0,
    seed: int = 0,
    drivers: DriverConfig | None = None,
    simulation: SimulationConfig | None = None,
    progress: bool = True,
) -> list[CapacityPoint]:
    """Entry capacity of leg ``subject`` against circulating flow, as traffic engineers measure it.

    The subject leg is saturated (demand far above capacity, so a queue always waits), its traffic spread
    over the other exits. The upstream leg's arrivals, the demand swept, all drive past the subject leg
    (to the exit just after it), which creates the circulating flow. Each point: flows measured over
    ``duration`` seconds after ``warmup``. The level cap is lifted (100 vehicles) so only the geometry and
    the drivers limit the flows.
    """
    n = roundabout.n_legs
    points = []
    for k, demand in enumerate(tqdm(circulating_demands, desc="capacity curve", disable=not progress)):
        sim = capacity_simulator(roundabout, demand, subject, seed + k, drivers, simulation)
        sim.run(warmup + duration)
        fig = traffic_figures(sim.log, n, warmup, warmup + duration)
        vc = float(fig.circulating_flow[subject])
        points.append(CapacityPoint(vc, float(fig.entry_flow[subject]), float(hcm_capacity(vc))))
    return points


@dataclass(frozen=True)
class SoakResult:
    """Safety figures of one long run: passive-passive collisions, deadlocks, the longest stay."""

    scenario: str
    level: str
    seed: int
    simulated: float
    collisions: list
    deadlocks: list
    max_in_system: float
    finished: int
    #: Share of the learned passives' decisions their safety shield replaced (None: no shield drove).
    overridden: float | None = None


def soak_run(job: tuple[str, str, int, float], drivers: DriverConfig | None = None) -> SoakResult:
    """Simulate ``(scenario, level, seed, seconds)`` with ``drivers`` (default: the default drivers); picklable
    for worker processes.

    ``max_in_system`` covers passives that left and those still on the road at the end.
    """
    from hwround.scenarios import make_scenario

    name, level, seed, seconds = job
    sim = TrafficSimulator(make_scenario(name, seed), level, drivers, seed=seed)
    sim.run(seconds)
    log = sim.log
    ages_alive = [sim.time - sim.vehicles.spawn_time[r] for r in range(sim.n)]
    return SoakResult(
        scenario=name,
        level=level,
        seed=seed,
        simulated=sim.time,
        collisions=passive_collisions(log),
        deadlocks=list(log.deadlocks),
        max_in_system=max([f[5] - f[3] for f in log.finished] + ages_alive),
        finished=len(log.finished),
        overridden=shield_share(sim.policy),
    )


def shield_share(driver) -> float | None:
    """Share of a learned driver's decisions its shield replaced; None for a driver without a working shield."""
    decisions = getattr(driver, "decisions", 0)
    return getattr(driver, "overrides", 0) / decisions if decisions else None


#: The soak of the test suite: every level of train, campus and random, two seeds, 3400 s each (1020 min).
SOAK_JOBS = [
    (name, level, seed, 3400.0)
    for name in ("train", "campus", "random")
    for level in ("low", "medium", "high")
    for seed in (0, 1)
]


# ------------------------------------------------------------------------------------------------ negotiation


@dataclass(frozen=True)
class Conflict:
    """One entrant and one circulating vehicle that met at a conflict zone, and who went first.

    A conflict opens when the first entrant of a leg's queue is within ``decision_distance`` of its yield line
    while a circulating vehicle is due at that leg's conflict zone within ``horizon`` seconds; it resolves when
    either reaches the zone (an entrant: its front more than ``simulation.commit_distance`` past its yield line,
    the zone's start on its route, so that nosing in is not entering).
    """

    leg: int
    entrant_aggressiveness: float
    circulating_aggressiveness: float
    entrant_first: bool

    @property
    def timid_yielded(self) -> bool | None:
        """Whether the less aggressive of the two went second (None for equal aggressiveness)."""
        if self.entrant_aggressiveness == self.circulating_aggressiveness:
            return None
        entrant_timid = self.entrant_aggressiveness < self.circulating_aggressiveness
        return entrant_timid != self.entrant_first


def negotiations(
    roundabout: Roundabout,
    level: str,
    duration: float,
    seed: int = 0,
    drivers: DriverConfig | None = None,
    simulation: SimulationConfig | None = None,
    warmup: float | None = None,
    horizon: float | None = None,
) -> list[Conflict]:
    """The conflicts of ``duration`` simulated seconds after ``warmup`` (default: the experiments' warm-up,
    ``TrafficExperimentConfig.warmup``), checked at every decision step."""
    sim = TrafficSimulator(roundabout, level, drivers or DriverConfig(), simulation, seed=seed)
    sim.run(TrafficExperimentConfig().warmup if warmup is None else warmup)
    return track_conflicts(sim, duration, CONFLICT_HORIZON if horizon is None else horizon)


#: A circulating vehicle due at a waiting entrant's zone within this many seconds is in conflict with it: the
#: upper end of critical gaps (HCM 2010: 4.1-5.2 s; ours 3.2-5.5 s) less the entrant's time to move off.
CONFLICT_HORIZON = 4.0


def track_conflicts(sim: TrafficSimulator, duration: float, horizon: float = CONFLICT_HORIZON) -> list[Conflict]:
    """Simulate ``duration`` seconds of ``sim`` and return the conflicts resolved meanwhile (see
    :class:`Conflict`; ``horizon``: how soon a circulating vehicle must be due at the zone, s)."""
    t, drivers, roundabout = sim.table, sim.drivers, sim.roundabout
    pending: dict[tuple[int, int], tuple[int, float, float]] = {}
    out: list[Conflict] = []
    for _ in range(int(round(duration / (sim.dt * sim.decision_every)))):
        for _ in range(sim.decision_every):
            sim.step()
        n, veh = sim.n, sim.vehicles
        route, front, v = veh.route[:n], sim.view.front, veh.v[:n]
        to_zone = t.span_start[route] - front[:, None]  # (n, L): NaN where a route does not pass a leg
        rows = {int(i): r for r, i in enumerate(veh.id[:n])}
        for (e, c), (leg, a_e, a_c) in list(pending.items()):
            # An entrant is in once its front is past the zone's start (its yield line) by more than a creep.
            e_in = e not in rows or to_zone[rows[e], leg] <= -sim.config.commit_distance
            c_in = c not in rows or to_zone[rows[c], leg] <= 0.0
            if e_in or c_in:
                # Both in at the same check: the one deeper into the zone went first.
                first = e_in and (
                    not c_in or (e in rows and c in rows and to_zone[rows[e], leg] < to_zone[rows[c], leg])
                )
                out.append(Conflict(leg, a_e, a_c, bool(first)))
                del pending[(e, c)]
        for leg in range(roundabout.n_legs):
            d = to_zone[:, leg]
            entering = t.span_entering[route, leg]
            waiting = entering & (d > 0.0) & ~veh.committed[:n]
            if not waiting.any():
                continue
            head = np.flatnonzero(waiting)[np.argmin(d[waiting])]
            if t.stop_s[route[head]] - front[head] > drivers.decision_distance:
                continue
            due = np.isfinite(d) & ~entering & (d > 0.0) & (arrival_times(np.nan_to_num(d, nan=np.inf), v) <= horizon)
            for c in np.flatnonzero(due).tolist():
                key = (int(veh.id[head]), int(veh.id[c]))
                if key not in pending:
                    pending[key] = (leg, float(veh.aggressiveness[head]), float(veh.aggressiveness[c]))
    return out
