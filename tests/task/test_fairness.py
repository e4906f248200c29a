"""The benchmark's fairness fixes: starts that fit, leaders physically ahead, terminal time-overs,
path noise on the road, the passives' late reaction to an intruder. Hand-placed traffic and hand values."""

import numpy as np
import pytest
from conftest import quiet

from hwround.baselines.policies import safe_following_gap
from hwround.config.schema import StartConfig
from hwround.envs import MultiActiveVecEnv, RoundaboutInsertionEnv
from hwround.scenarios import make_scenario
from hwround.task.actions import OutputState, curve_speed, permitted_acceleration
from hwround.task.path_noise import perturb_polyline
from hwround.task.spawn import find_start, max_start_speed, min_start_speed
from hwround.traffic import TrafficSimulator

P, NP, C = int(OutputState.PERMITTED), int(OutputState.NOT_PERMITTED), int(OutputState.CAUTION)


# ------------------------------------------------------------------------------------------ starts


def test_start_speed_bounds_hand_values():
    # Braking at 3.5 m/s^2 within 10 m: v = sqrt(2 * 3.5 * 10) = 8.367 m/s.
    assert max_start_speed(10.0, np.inf, 3.5, 2.0) == pytest.approx(np.sqrt(70.0))
    # A car 6 m ahead leaves 4 m after the 2 m clearance: sqrt(2 * 3.5 * 4) = 5.29 m/s.
    assert max_start_speed(10.0, 6.0, 3.5, 2.0) == pytest.approx(np.sqrt(28.0))
    assert np.isnan(max_start_speed(10.0, 1.0, 3.5, 2.0))
    # A follower 10 m behind at 10 m/s stops in 10 * 1 + 100 / 6 = 26.67 m; 8 m of it is gap beyond the
    # clearance, so the active must itself need >= 18.67 m to stop: v >= sqrt(2 * 3.5 * 18.67) = 11.43 m/s.
    assert min_start_speed(10.0, 10.0, 3.5, 1.0, 3.0, 2.0) == pytest.approx(np.sqrt(7.0 * (10 + 100 / 6 - 8)))
    assert min_start_speed(30.0, 5.0, 3.5, 1.0, 3.0, 2.0) == 0.0


CFG = StartConfig()


def test_find_start_keeps_out_of_every_vehicle_and_obeys_both_bounds():
    rng = np.random.default_rng(0)
    stop_s, length = 60.0, 4.5
    # A car stopped 3 m before the line (front 57), and a follower at 8 m/s with its front at 22.
    fronts, rears, speeds = np.array([57.0, 22.0]), np.array([52.5, 17.5]), np.array([0.0, 8.0])
    for _ in range(200):
        start = find_start(stop_s, length, 10.0, fronts, rears, speeds, rng, CFG, 3.5)
        if start is None:
            continue
        front, rear = start.s + length / 2, start.s - length / 2
        assert front <= 52.5 - CFG.margin and rear >= 22.0 + CFG.margin  # between the two, with clearance
        assert start.speed <= max_start_speed(stop_s - front, 52.5 - front, 3.5, CFG.margin) + 1e-9
        assert start.speed >= min_start_speed(rear - 22.0, 8.0, 3.5, 1.0, 3.0, CFG.margin) - 1e-9


def test_find_start_gives_up_on_a_full_lane():
    fronts = np.arange(5.0, 61.0, 5.0)
    start = find_start(60.0, 4.5, 10.0, fronts, fronts - 4.5, np.zeros_like(fronts), np.random.default_rng(0), CFG, 3.5)
    assert start is None


@pytest.mark.parametrize("level", ["low", "high"])
def test_starts_fit_in_running_traffic(level):
    env = RoundaboutInsertionEnv(config={"task": {"scenario": "train", "level": level}})
    d_max = env.task.action.max_deceleration
    for k in range(60):
        env.reset(seed=k if k % 20 == 0 else None)
        sim, active = env.sim, env.actives[0]
        row = env.row(active)
        front = sim.view.front[row]
        assert sim.vehicles.v[row] ** 2 / (2 * d_max) <= sim.table.stop_s[active.route] - front + 1e-9
        lane = np.flatnonzero(sim.table.entry[sim.vehicles.route[: sim.n]] == active.entry)
        for j in lane[lane != row]:
            gap = (
                max(sim.vehicles.s[j] - sim.vehicles.s[row], sim.vehicles.s[row] - sim.vehicles.s[j])
                - (sim.vehicles.length[j] + sim.vehicles.length[row]) / 2
            )
            assert gap >= env.task.start.margin - 1e-9


# ------------------------------------------------------------------------------------------ leaders


def quiet_env(**task):
    env = RoundaboutInsertionEnv(config={"task": {"scenario": "train", "level": "low", **task}})
    env.reset(seed=0, options={"entry": 0, "exit": 1, "aggressiveness": 0.5, "target_speed": 10.0})
    quiet(env)
    return env


def place(env, distance_to_line, speed):
    sim, active = env.sim, env.actives[0]
    row = env.row(active)
    sim.vehicles.s[row] = sim.table.stop_s[active.route] - distance_to_line - sim.vehicles.length[row] / 2
    sim.vehicles.v[row] = speed
    sim.vehicles.committed[row] = False
    sim.refresh_view()
    return row


def near_merge(env, past_merge):
    """A car on the ring ``past_merge`` metres beyond the active's merge point, at 5 m/s."""
    sim, active = env.sim, env.actives[0]
    t = sim.table
    ring_route = int(np.flatnonzero(np.isfinite(t.span_start[:, active.entry]) & ~t.span_entering[:, active.entry])[0])
    s = t.span_end[ring_route, active.entry] + past_merge
    return sim.add_vehicle(ring_route, float(s), 5.0, length=4.5, external=True)


def test_a_circulating_car_at_the_merge_is_no_leader_before_the_line():
    env = quiet_env()
    row = place(env, 8.0, 0.0)
    near_merge(env, 2.0)
    assert env.sim.view.leader[row] >= 0  # the simulator's virtual leader (what passives use)
    assert env.active_leader(env.actives[0]) == (-1, np.inf)
    # d_s is 0 at rest, and Not Permitted brakes only as hard as the line needs: min(d_max, v^2 / 2d).
    _, _, _, _, info = env.step(NP)
    assert info["d_s"] is False
    row = place(env, 10.0, 6.0)
    before = float(env.sim.vehicles.v[row])
    env.step(NP)
    decel = (before - float(env.sim.vehicles.v[env.row(env.actives[0])])) / 0.2
    assert decel == pytest.approx(6.0**2 / (2 * 10.0), rel=0.08)  # 1.8 m/s^2, not d_max = 3.5


def test_a_queued_car_ahead_is_the_leader_and_not_permitted_stops_behind_it():
    env = quiet_env()
    sim, active = env.sim, env.actives[0]
    row = place(env, 25.0, 6.0)
    queued = sim.add_vehicle(
        int(sim.vehicles.route[row]), float(sim.table.stop_s[active.route] - 2.25), 0.0, length=4.5, external=True
    )
    leader, gap = env.active_leader(active)
    assert leader == sim.row_of(queued) and gap == pytest.approx(25.0 - 4.5, abs=0.01)
    for _ in range(60):
        env.step(NP)
    row = env.row(active)
    assert sim.vehicles.v[row] < 0.3
    assert env.active_leader(active)[1] == pytest.approx(env.task.action.leader_margin, abs=0.5)


def test_after_entering_the_leader_includes_the_car_it_merges_behind():
    env = quiet_env()
    row = place(env, -2.0, 3.0)  # 2 m past the line: entering
    env.sim.vehicles.committed[row] = True
    near_merge(env, 6.0)
    leader, gap = env.active_leader(env.actives[0])
    assert leader == env.sim.row_of(int(env.sim.vehicles.id[env.sim.n - 1])) and gap < 15.0


# ------------------------------------------------------------------------------------------ time-over


def test_time_over_is_terminal_in_the_vec_env():
    venv = MultiActiveVecEnv({"task": {"scenario": "train", "level": "low", "actives": 2, "time_limit": 2.0}})
    venv.seed(0)
    venv.reset()
    time_overs = []
    for _ in range(25):
        _, _, dones, infos = venv.step(np.array([NP, NP]))
        time_overs += [info for done, info in zip(dones, infos) if done and info["outcome"] == "time_over"]
    assert time_overs
    assert all(info["TimeLimit.truncated"] is False and info["r_terminal"] == -1.0 for info in time_overs)


# ------------------------------------------------------------------------------------------ speeds


def test_permitted_and_caution_respect_the_curve_speed():
    # A 14.5 m ring at 2 m/s^2 lateral: sqrt(2 * 14.5) = 5.39 m/s.
    cap = curve_speed(1 / 14.5, 2.0)
    assert cap == pytest.approx(np.sqrt(29.0))
    assert permitted_acceleration(4.0, 10.0, 2.0, 3.5, 0.5, cap) == 2.0
    assert permitted_acceleration(5.6, 10.0, 2.0, 3.5, 0.5, cap) == 0.0  # within the band
    assert permitted_acceleration(7.0, 10.0, 2.0, 3.5, 0.5, cap) == -1.75  # d_max / 2 above the cap
    assert permitted_acceleration(9.0, 10.0, 2.0) == 2.0  # on a straight: the paper's rule
    assert curve_speed(0.0, 2.0) == np.inf


# ------------------------------------------------------------------------------------------ path noise


@pytest.mark.parametrize("scenario, seed", [("train", 0), ("campus", 0), ("random", 0), ("random", 7)])
def test_bezier_paths_stay_on_the_road(scenario, seed):
    """1,000 draws at the default noise over every route: every point of every curve is within the clip of
    the route's centre line, and the clip keeps the whole car (1.8 m wide) inside its narrowest lane."""
    from hwround.config.schema import PathNoiseConfig, TaskConfig

    noise, width = PathNoiseConfig(), TaskConfig().width
    roundabout = make_scenario(scenario, seed)
    narrowest = min(lane.width for lane in roundabout.lanes)
    assert noise.max_offset + width / 2 <= narrowest / 2
    rng = np.random.default_rng(seed)
    worst = 0.0
    for k in range(1000):
        route = roundabout.routes[k % len(roundabout.routes)]
        path = route.polyline(0.5)
        stop_index = int(route.stop_s / route.length * (len(path) - 1))
        curve, draw = perturb_polyline(path, stop_index, rng, noise.control_sigma, noise.max_offset)
        assert draw.start < stop_index < draw.end  # P_i before the line, P_f after it (paper)
        inner = curve[draw.start : draw.start + 100]
        nearest = np.min(np.hypot(*(inner[:, None, :] - path[None, :, :]).transpose(2, 0, 1)), axis=1)
        worst = max(worst, float(nearest.max()))
    assert worst <= noise.max_offset + 0.01


def test_even_wild_noise_keeps_within_the_clip():
    roundabout = make_scenario("train")
    route = roundabout.route(0, 2)
    path = route.polyline(0.5)
    rng = np.random.default_rng(1)
    for _ in range(200):
        curve, _ = perturb_polyline(path, int(route.stop_s / 0.5), rng, sigma=5.0, max_offset=0.8)
        nearest = np.min(np.hypot(*(curve[:, None, :] - path[None, :, :]).transpose(2, 0, 1)), axis=1)
        assert nearest.max() <= 0.8 + 0.01


# ------------------------------------------------------------------------------------------ passives


def test_a_passive_reacts_to_an_intruder_only_after_its_reaction_time(train):
    """The same follower with and without an active appearing 20 m ahead of it: identical accelerations
    for the reaction time, then it brakes for the active."""

    def follower_accelerations(with_intruder: bool) -> list[float]:
        sim = TrafficSimulator(train, "low", seed=0)
        sim.arrival_rates[:] = 0.0
        sim.next_arrival[:] = np.inf
        for vid in list(sim.vehicles.id[: sim.n]):
            sim.remove_vehicle(int(vid))
        route = train.route(0, 1)
        follower = sim.add_vehicle(route.index, 5.0, 8.0, aggressiveness=0.5)
        sim.step()  # it has looked ahead: an empty road
        if with_intruder:
            sim.add_vehicle(route.index, 29.0, 0.0, length=4.5, external=True)
        out = []
        for _ in range(30):
            sim.step()
            out.append(float(sim.vehicles.a[sim.row_of(follower)]))
        return out

    free, intruded = follower_accelerations(False), follower_accelerations(True)
    seen_at = int(np.ceil(TrafficSimulator(train, "low").drivers.intruder_reaction_time * 15))
    assert intruded[: seen_at - 1] == free[: seen_at - 1]
    assert min(intruded[seen_at:]) < min(free) - 2.0


def test_a_passive_arriving_behind_the_active_sees_it_at_once(train):
    sim = TrafficSimulator(train, "low", seed=0)
    sim.arrival_rates[:] = 0.0
    sim.next_arrival[:] = np.inf
    route = train.route(0, 1)
    sim.add_vehicle(route.index, 30.0, 0.0, external=True)
    behind = sim.add_vehicle(route.index, 10.0, 8.0, aggressiveness=0.5)  # arrives with the active ahead
    sim.step()
    assert sim.vehicles.a[sim.row_of(behind)] < -1.0


def test_safe_following_gap_hand_values():
    # 9 m/s behind a standing car, 0.2 s decisions, a_max 2, d_max 3.5, margin 2:
    # 2 + 9*0.2 + 0.5*2*0.04 + (9.4^2 - 0) / 7 = 2 + 1.8 + 0.04 + 12.6229 = 16.4629
    assert safe_following_gap(9.0, 0.0, 0.2, 2.0, 3.5, 2.0) == pytest.approx(16.462857, abs=1e-6)
    # a leader faster than the active after the decision needs only the margin and the distance covered
    assert safe_following_gap(5.0, 8.0, 0.2, 2.0, 3.5, 2.0) == pytest.approx(2 + 1.0 + 0.04)
