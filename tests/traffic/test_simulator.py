"""Behaviour of the traffic simulator: spawning, caps, determinism, gap acceptance, courtesy."""

import numpy as np
import pytest

from hwround.config import DriverConfig, TrafficLevelConfig
from hwround.traffic import DRIVERS, DriverDecision, TrafficSimulator, register_driver
from hwround.traffic.collisions import colliding_pairs
from hwround.traffic.state import VehicleState

QUIET = TrafficLevelConfig(max_vehicles=8, arrival_rate=1.0)


def quiet_sim(roundabout, drivers=None):
    """A simulator with no arrivals: vehicles are placed by hand."""
    return TrafficSimulator(roundabout, QUIET, drivers=drivers, seed=0, arrival_rates=np.zeros(roundabout.n_legs))


def crossing_route(sim, leg):
    """A route that circulates through ``leg``'s conflict zone."""
    t = sim.table
    return int(np.flatnonzero(np.isfinite(t.span_start[:, leg]) & ~t.span_entering[:, leg])[0])


def test_spawns_never_overlap_and_respect_the_cap(train):
    sim = TrafficSimulator(train, "high", seed=3)
    cap = train.levels["high"].max_vehicles
    seen = set()
    peak = 0
    for _ in range(int(600 / sim.dt)):
        sim.step()
        assert sim.n_passive <= cap
        peak = max(peak, sim.n_passive)
        for row in range(sim.n):
            vid = int(sim.vehicles.id[row])
            if vid not in seen:
                seen.add(vid)
                # A new vehicle keeps at least its jam distance to whoever is ahead of it.
                assert sim.view.leader_gap[row] >= sim.vehicles.min_gap[row]
    assert sim.log.spawned == len(seen) > 100
    assert peak == cap  # demand saturates the cap
    assert not sim.log.collisions


def test_cap_is_reached_under_saturated_demand(train):
    sim = TrafficSimulator(train, "low", seed=0)
    counts = []
    for _ in range(int(300 / sim.dt)):
        sim.step()
        counts.append(sim.n_passive)
    assert max(counts) == 4 and np.mean(counts[len(counts) // 2 :]) > 3.0


def test_same_seed_same_trajectories(train):
    def trace(seed):
        sim = TrafficSimulator(train, "high", seed=seed)
        out = []
        for _ in range(int(120 / sim.dt)):
            sim.step()
            out.append(np.concatenate([sim.vehicles.id[: sim.n], sim.vehicles.s[: sim.n], sim.vehicles.v[: sim.n]]))
        return out

    a, b, c = trace(5), trace(5), trace(6)
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))
    assert any(len(x) != len(y) or not np.array_equal(x, y) for x, y in zip(a, c))


def test_reset_replays_the_same_run(train):
    sim = TrafficSimulator(train, "medium", seed=9)
    sim.run(60)
    first = sim.vehicles.s[: sim.n].copy()
    sim.reset()
    sim.run(60)
    np.testing.assert_array_equal(sim.vehicles.s[: sim.n], first)


def place_waiting(sim, leg, aggressiveness, creep=None):
    """A passive entering at ``leg``, stopped with its front at the yield line plus its creep distance."""
    route = sim.roundabout.route(leg, (leg + 1) % sim.roundabout.n_legs).index
    vid = sim.add_vehicle(route, 0.0, 0.0, aggressiveness=aggressiveness, length=4.5)
    row = sim.row_of(vid)
    creep = sim.vehicles.creep_distance[row] if creep is None else creep
    sim.vehicles.s[row] = sim.table.stop_s[route] + creep - 2.25
    sim.refresh_view()
    return vid


def place_circulating(sim, leg, distance_to_merge, speed, aggressiveness=1.0, external=True):
    route = crossing_route(sim, leg)
    s = sim.table.span_end[route, leg] - distance_to_merge - 2.25
    vid = sim.add_vehicle(route, s, speed, aggressiveness=aggressiveness, length=4.5, external=external)
    sim.refresh_view()
    return vid


@pytest.mark.parametrize("lag, commits", [(3.0, False), (8.0, True)])
def test_gap_acceptance_against_the_critical_gap(train, lag, commits):
    sim = quiet_sim(train)
    entrant = place_waiting(sim, 0, aggressiveness=0.0)  # critical gap 5.5 s
    assert sim.vehicles.critical_gap[sim.row_of(entrant)] == pytest.approx(5.5)
    place_circulating(sim, 0, distance_to_merge=6.0 * lag, speed=6.0)  # constant speed (external)
    sim.step()  # step 0 is a decision step
    assert bool(sim.vehicles.committed[sim.row_of(entrant)]) is commits


def test_entrant_waits_for_a_short_lag_then_enters(train):
    sim = quiet_sim(train)
    entrant = place_waiting(sim, 0, aggressiveness=0.0)
    other = place_circulating(sim, 0, distance_to_merge=18.0, speed=6.0)
    merge = sim.table.span_end[sim.vehicles.route[sim.row_of(other)], 0]
    committed_while_close = False
    for _ in range(int(12 / sim.dt)):
        sim.step()
        try:
            o = sim.row_of(other)
            if sim.view.front[o] < merge and sim.vehicles.committed[sim.row_of(entrant)]:
                committed_while_close = True
        except KeyError:
            pass
    assert not committed_while_close
    assert sim.vehicles.committed[sim.row_of(entrant)]
    assert not sim.log.collisions


def passage_order(train, circulating_aggressiveness):
    """Who passes the merge point first: a creeping entrant or a circulating driver who may yield."""
    drivers = DriverConfig(courtesy_probability=(1.0, 0.0))
    sim = quiet_sim(train, drivers)
    entrant = place_waiting(sim, 0, aggressiveness=0.6)  # creeps 0.6 m, critical gap 4.12 s
    circ = place_circulating(
        sim, 0, distance_to_merge=20.0, speed=5.0, aggressiveness=circulating_aggressiveness, external=False
    )
    sim.vehicles.committed[sim.row_of(circ)] = True
    merges = {}
    for _ in range(int(20 / sim.dt)):
        sim.step()
        for vid in (entrant, circ):
            if vid in merges:
                continue
            row = sim.row_of(vid)
            if sim.view.front[row] >= sim.table.span_end[sim.vehicles.route[row], 0]:
                merges[vid] = sim.time
    assert not sim.log.collisions
    return merges[entrant] < merges[circ]


def test_timid_circulating_driver_yields_to_a_creeper(train):
    assert passage_order(train, circulating_aggressiveness=0.0) is True


def test_aggressive_circulating_driver_does_not_yield(train):
    assert passage_order(train, circulating_aggressiveness=1.0) is False


def test_courtesy_is_visible_in_traffic(campus):
    """In busy traffic courtesy yields happen often, and timid drivers give way more than aggressive ones."""
    # Saturated demand at every entry (the shipped campus levels are calibrated lower).
    sim = TrafficSimulator(campus, "high", seed=1, arrival_rates=[900.0] * campus.n_legs)
    sim.run(900)
    aggressiveness = np.array([y[2] for y in sim.log.yields])
    assert len(aggressiveness) >= 30
    # With p proportional to (1 - a) and a ~ U(0, 1), yielders average a = 1/3; non-yielding would be 1/2.
    assert aggressiveness.mean() < 0.42
    assert not sim.log.collisions


def test_external_vehicle_follows_its_commands(train):
    sim = quiet_sim(train)
    vid = sim.add_vehicle(0, 10.0, 5.0, external=True)
    sim.set_acceleration(vid, 1.0)
    sim.run(1.0)
    assert sim.vehicles.v[sim.row_of(vid)] == pytest.approx(6.0)
    with pytest.raises(KeyError):
        sim.set_acceleration(999, 0.0)
    with pytest.raises(ValueError, match="route 99"):
        sim.add_vehicle(99, 0.0, 0.0)


def test_bad_arguments(train):
    with pytest.raises(ValueError, match="'rush'"):
        TrafficSimulator(train, "rush")
    with pytest.raises(ValueError, match="arrival_rates"):
        TrafficSimulator(train, "low", arrival_rates=[1.0, 2.0])
    with pytest.raises(ValueError, match="destinations"):
        TrafficSimulator(train, "low", destinations=np.ones((3, 3)))


def test_poses_lie_on_routes(train):
    sim = TrafficSimulator(train, "high", seed=2)
    sim.run(90)
    for row in range(sim.n):
        route = train.routes[sim.vehicles.route[row]]
        exact = route.path.points(np.array([sim.vehicles.s[row]]))[0]
        assert np.hypot(*(sim.view.xy[row] - exact)) < 0.01
    assert (
        len(colliding_pairs(sim.view.xy, sim.view.cos_sin, sim.vehicles.length[: sim.n], sim.vehicles.width[: sim.n]))
        == 0
    )


class ConstantSpeedDriver:
    """A new driver in a few lines (a stand-in for a learned shared policy): every passive holds its speed
    and commits at once; its memory (here: each vehicle's step count) follows spawns and swap-removes."""

    def __init__(self, config=None):
        self.calls = 0

    def reset(self, capacity):
        self.steps = np.zeros(capacity, dtype=np.int64)

    def spawned(self, row):
        self.steps[row] = 0

    def removed(self, row, last):
        self.steps[row] = self.steps[last]

    def act(self, view):
        self.calls += 1
        self.steps[: view.n] += 1
        return DriverDecision(np.zeros(view.n), np.ones(view.n, dtype=bool), np.empty(0, dtype=np.int64))


def test_a_new_driver_plugs_in_by_name(train):
    register_driver("constant-speed", ConstantSpeedDriver)
    try:
        sim = TrafficSimulator(train, "low", DriverConfig(policy="constant-speed"), seed=0)
        sim.run(20.0)
    finally:
        DRIVERS.unregister("constant-speed")
    driver = sim.policy
    assert isinstance(driver, ConstantSpeedDriver) and driver.calls > 250 and sim.n > 0
    # Held speeds, everyone committed at once, and the memory moved with its vehicle on every removal:
    # a vehicle's step count is the steps since its spawn.
    n = sim.n
    assert np.all(sim.vehicles.a[:n] == 0.0) and sim.vehicles.committed[:n].all()
    since_spawn = np.round((sim.time - sim.vehicles.spawn_time[:n]) / sim.dt).astype(int)
    np.testing.assert_array_equal(driver.steps[:n], since_spawn)


def test_an_unknown_driver_is_refused_by_name(train):
    message = r"driver 'learnt' is not registered \(drivers.policy\); allowed: rule, learned"
    with pytest.raises(ValueError, match=message):
        TrafficSimulator(train, "low", DriverConfig(policy="learnt"))


def test_the_driver_sees_read_only_state(train):
    sim = TrafficSimulator(train, "high", seed=0)
    sim.run(10.0)
    view = sim.driver_view()
    assert view.n == sim.n > 0
    with pytest.raises(ValueError, match="read-only"):
        view.vehicles.v[0] = 0.0


def test_route_polyline(train):
    route = train.route(0, 1)
    pts = route.polyline(0.5)
    np.testing.assert_allclose(pts[0], route.path.start)
    np.testing.assert_allclose(pts[-1], route.path.end)
    assert np.hypot(*np.diff(pts, axis=0).T).max() <= 0.5 + 1e-9


def test_vehicle_state_swap_remove_moves_the_last_row_whole():
    state = VehicleState.empty(4)
    for row in range(3):
        state.id[row], state.s[row], state.committed[row] = 10 + row, 5.0 * row, row == 2
    state.swap_remove(0, 2)
    assert (state.id[0], state.s[0], state.committed[0]) == (12, 10.0, True)
    assert (state.id[1], state.s[1], state.committed[1]) == (11, 5.0, False)
    live = state.rows(2, read_only=True)
    assert live.id.tolist() == [12, 11] and live is state.rows(2, read_only=True)  # made once per n
    with pytest.raises(ValueError, match="read-only"):
        live.s[0] = 1.0
    state.s[0] = 7.0  # the views follow the arrays they look at
    assert live.s[0] == 7.0
    assert VehicleState.empty(2).route.tolist() == [-1, -1] and VehicleState.empty(2).v.dtype == np.float64


def test_the_capacity_setup_saturates_the_subject_leg_and_sends_the_upstream_leg_past_it():
    from hwround.scenarios import make_scenario
    from hwround.traffic.metrics import capacity_simulator, traffic_figures

    roundabout = make_scenario("train")
    sim = capacity_simulator(roundabout, 900.0, subject=0, seed=0)
    sim.run(300.0)
    t, veh = sim.table, sim.vehicles
    entries, exits = t.entry[veh.route[: sim.n]], t.exit[veh.route[: sim.n]]
    assert set(entries) <= {0, 2}  # leg 1 has no demand
    assert (exits[entries == 2] == 1).all()  # the upstream leg (2) drives past leg 0 to the exit after it (1)
    assert (exits[entries == 0] != 0).all()
    fig = traffic_figures(sim.log, roundabout.n_legs, 60.0, 300.0)
    assert fig.circulating_flow[0] > 300.0  # the upstream demand circulates past leg 0
    assert (entries == 0).sum() >= 3  # a queue waits at the saturated leg


def test_conflict_timing_reads_the_next_arrival_and_the_occupants_clearing(train):
    """Hand values: a crossing car 20 m before its zone at 10 m/s arrives in 2 s; one inside whose rear is 6 m
    before the zone's end at 3 m/s clears it in 2 s; one standing inside never does."""
    sim = quiet_sim(train)
    assert sim.conflict_timing(0) == (np.inf, 0.0)
    route = crossing_route(sim, 0)
    start, end = sim.table.span_start[route, 0], sim.table.span_end[route, 0]
    sim.add_vehicle(route, start - 20.0 - 2.25, 10.0, length=4.5, external=True)
    inside = sim.add_vehicle(route, end - 6.0 + 2.25, 3.0, length=4.5, external=True)
    sim.refresh_view()
    arrival, clearing = sim.conflict_timing(0)
    assert arrival == pytest.approx(2.0) and clearing == pytest.approx(2.0)
    assert sim.conflict_timing(0, inside)[1] == 0.0  # the vehicle left out does not count
    sim.set_progress(inside, end - 6.0 + 2.25, 0.0)
    assert sim.conflict_timing(0)[1] == np.inf


def test_the_query_api_answers_about_one_vehicle_by_id(train):
    """What the layers above read, by vehicle id, on hand-placed vehicles: speed, front, pose, leaders, the merge
    lag at an entry, an entry's approach."""
    sim = quiet_sim(train)
    route = train.route(0, 1)
    back = sim.add_vehicle(route.index, 10.0, 3.0, length=4.0, external=True)
    ahead = sim.add_vehicle(route.index, 20.0, 5.0, length=4.0, external=True)
    assert (sim.speed_of(back), sim.length_of(back), sim.front_of(back)) == (3.0, 4.0, 12.0)
    xy, heading = sim.pose_of(back)
    expected_xy, expected_heading = sim.table.pose(np.array([route.index]), np.array([10.0]))
    np.testing.assert_allclose(xy, expected_xy[0])
    np.testing.assert_allclose(heading, expected_heading[0])
    # Bumper to bumper: (20 - 2) - (10 + 2) = 6 m, by either leader.
    assert sim.queue_leader_of(back) == (sim.row_of(ahead), pytest.approx(6.0))
    assert sim.leader_of(back) == (sim.row_of(ahead), pytest.approx(6.0))
    assert sim.queue_leader_of(ahead) == (-1, np.inf)
    fronts, rears, speeds = sim.approach(0)
    np.testing.assert_allclose(np.sort(fronts), [12.0, 22.0])
    np.testing.assert_allclose(np.sort(rears), [8.0, 18.0])
    np.testing.assert_allclose(np.sort(speeds), [3.0, 5.0])
    assert sim.approach(1)[0].size == 0
    assert not sim.has_committed(back)
    box = sim.boxes()[sim.row_of(back)]
    np.testing.assert_allclose(box[:3], [*expected_xy[0], np.arctan2(expected_heading[0, 1], expected_heading[0, 0])])
    assert box[3] == 4.0
    # Nobody crosses leg 0's zone: no lag. A circulating car 20 m before the merge point at 10 m/s: 2 s.
    assert sim.merge_lag(0, back) == (np.inf, False)
    place_circulating(sim, 0, distance_to_merge=20.0, speed=10.0)
    lag, inside = sim.merge_lag(0, back)
    assert lag == pytest.approx(2.0) and not inside
    with pytest.raises(KeyError, match="vehicle 999 is not on the road"):
        sim.speed_of(999)
