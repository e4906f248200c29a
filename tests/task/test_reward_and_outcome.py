"""The paper's output states, reward terms and Bezier path noise, against hand-computed values."""

import numpy as np
import pytest

from hwround.config.schema import ActionConfig, RewardConfig
from hwround.task.actions import (
    OutputState,
    caution_acceleration,
    command_acceleration,
    not_permitted_acceleration,
    permitted_acceleration,
)
from hwround.task.path_noise import de_casteljau, draw_bezier, frenet_to_xy, perturb_polyline
from hwround.task.reward import (
    cuts_in_front,
    r_danger,
    r_indecision,
    r_speed,
    r_terminal,
    safety_distance_violated,
)

R = RewardConfig()
P, NP, C = OutputState.PERMITTED, OutputState.NOT_PERMITTED, OutputState.CAUTION


def test_permitted():
    assert permitted_acceleration(5.0, 10.0, 2.0) == 2.0
    assert permitted_acceleration(10.0, 10.0, 2.0) == 0.0


def test_not_permitted():
    # 10 m/s, line 25 m ahead: d_stop_line = 100 / 50 = 2 m/s^2 < d_max.
    assert not_permitted_acceleration(10.0, 25.0, 3.5) == pytest.approx(-2.0)
    # Line 10 m ahead: 5 m/s^2 needed, capped at d_max.
    assert not_permitted_acceleration(10.0, 10.0, 3.5) == pytest.approx(-3.5)
    # Past the line: d_max; standing still: nothing to brake.
    assert not_permitted_acceleration(3.0, -1.0, 3.5) == -3.5
    assert not_permitted_acceleration(0.0, -1.0, 3.5) == 0.0


def test_caution_hysteresis():
    # target 10 m/s: below 5 accelerate at a_max/2, above 5.5 brake at d_max/2, in between hold.
    assert caution_acceleration(4.0, 10.0, 2.0, 3.5, 0.5) == 1.0
    assert caution_acceleration(5.6, 10.0, 2.0, 3.5, 0.5) == -1.75
    assert caution_acceleration(5.3, 10.0, 2.0, 3.5, 0.5) == 0.0


def test_command_dispatch_uses_config_values():
    a = ActionConfig()
    args = (a.max_acceleration, a.max_deceleration, a.hysteresis)
    assert command_acceleration(P, 0.0, 10.0, 20.0, *args) == a.max_acceleration
    assert command_acceleration(np.int64(2), 0.0, 10.0, 20.0, *args) == a.max_acceleration / 2
    with pytest.raises(ValueError):
        command_acceleration(3, 0.0, 10.0, 20.0, *args)


def test_reward_terms_paper_values():
    # alpha = 0.75: -0.002 * 0.75 - 0.005 * 0.75 = -0.00525
    assert r_danger(0.25, True, True, R) == pytest.approx(-0.00525)
    assert r_danger(0.25, True, False, R) == pytest.approx(-0.0015)
    assert r_danger(1.0, True, True, R) == 0.0
    assert r_terminal("reach", 0.3, R) == 1.0
    assert r_terminal("crash", 0.25, R) == pytest.approx(-0.2 - 1.8 * 0.75)
    assert r_terminal("crash", -1.0, R) == pytest.approx(-3.8)  # outside [0, 1] allowed
    assert r_terminal("time_over", 0.5, R) == -1.0
    assert r_terminal(None, 0.5, R) == 0.0
    with pytest.raises(ValueError, match="'fell'"):
        r_terminal("fell", 0.5, R)
    assert r_indecision(P, C, R) == -0.05 and r_indecision(P, NP, R) == -0.15
    assert r_indecision(C, NP, R) == 0.0 and r_indecision(P, P, R) == 0.0
    assert r_speed(5.0, 10.0, R) == pytest.approx(0.00225)


def test_danger_conditions():
    assert safety_distance_violated(8.0, 10.0, R) and not safety_distance_violated(12.0, 10.0, R)
    assert cuts_in_front(10.0, 5.0, R) and not cuts_in_front(16.0, 5.0, R) and not cuts_in_front(-1.0, 5.0, R)


def test_de_casteljau_hand_value():
    control = np.array([[0.0, 0.0], [1.0, 2.0], [3.0, 2.0], [4.0, 0.0]])
    # B(0.5) = (P0 + 3 P1 + 3 P2 + P3) / 8 = (2.0, 1.5)
    np.testing.assert_allclose(de_casteljau(control, np.array([0.0, 0.5, 1.0])), [[0, 0], [2.0, 1.5], [4, 0]])


def straight(n=101):
    return np.stack([np.linspace(0.0, 100.0, n), np.zeros(n)], axis=1)


def test_zero_noise_is_exact_and_joins_without_jump():
    path = straight()
    new, draw = perturb_polyline(path, 50, np.random.default_rng(0), sigma=0.0)
    assert np.abs(new[:, 1]).max() < 1e-12  # still on the line
    assert 0 <= draw.start < 50 < draw.end <= 100
    curve_start = draw.start
    np.testing.assert_allclose(new[curve_start], path[draw.start])  # meets P_i
    np.testing.assert_allclose(new[curve_start + 99], path[draw.end])  # meets P_f
    assert np.hypot(*np.diff(new, axis=0).T).max() <= 1.0 + 1e-9  # no jump anywhere


def test_noise_has_the_configured_sigma():
    rng = np.random.default_rng(1)
    offsets = np.concatenate([draw_bezier(straight(), 50, rng, 0.8).controls[1:3, 1] for _ in range(3000)])
    assert offsets.std() == pytest.approx(0.8, rel=0.03) and abs(offsets.mean()) < 0.03


def test_offsets_are_clipped_and_the_curve_stays_within_them():
    rng = np.random.default_rng(2)
    for _ in range(200):
        new, draw = perturb_polyline(straight(), 50, rng, sigma=3.0, max_offset=0.8)
        assert np.abs(draw.controls[:, 1]).max() <= 0.8
        assert np.abs(new[:, 1]).max() <= 0.8 + 1e-12  # the path is the x axis: y is the offset


def test_the_curve_follows_a_bend():
    # A quarter circle of radius 20 m: offsets in its frame are radial, so every point stays within the clip
    # of the radius (the chord of the bend would pass up to 5.9 m inside it).
    phi = np.linspace(0.0, np.pi / 2, 200)
    arc = 20.0 * np.stack([np.cos(phi), np.sin(phi)], axis=1)
    rng = np.random.default_rng(3)
    for _ in range(200):
        new, _ = perturb_polyline(arc, 100, rng, sigma=1.0, max_offset=0.8)
        assert np.abs(np.hypot(new[:, 0], new[:, 1]) - 20.0).max() <= 0.8 + 1e-3


def test_frenet_hand_value():
    # 3 m along the x axis and 1 m to its left is (3, 1).
    np.testing.assert_allclose(frenet_to_xy(straight(), np.array([[3.0, 1.0]])), [[3.0, 1.0]])


def test_bad_stop_index():
    with pytest.raises(ValueError, match="stop_index 0"):
        draw_bezier(straight(), 0, np.random.default_rng(0), 1.0)


def merging_active(gap_behind: float, passive_speed: float, gap_ahead: float | None = None):
    """An active 2 m past its merge point at 5 m/s on ``train``, a circulating passive ``gap_behind`` m behind it
    at ``passive_speed``, and (with ``gap_ahead``) a car ahead of it; no arrivals."""
    from hwround.config import TrafficLevelConfig
    from hwround.scenarios import make_scenario
    from hwround.traffic import TrafficSimulator

    train = make_scenario("train")
    sim = TrafficSimulator(train, TrafficLevelConfig(max_vehicles=8, arrival_rate=1.0), arrival_rates=np.zeros(3))
    t, route = sim.table, train.route(0, 1)
    active = sim.add_vehicle(route.index, route.merge_s + 2.0, 5.0, length=4.5, external=True)
    circulating = int(np.flatnonzero(np.isfinite(t.span_start[:, 0]) & ~t.span_entering[:, 0])[0])
    # Its front gap_behind behind the active's rear: the merge point of leg 0 is span_end on its route.
    s = t.span_end[circulating, 0] + 2.0 - 4.5 - gap_behind
    sim.add_vehicle(circulating, s, passive_speed, length=4.5)
    if gap_ahead is not None:
        sim.add_vehicle(route.index, route.merge_s + 2.0 + 4.5 + gap_ahead, 5.0, length=4.5, external=True)
    sim.refresh_view()
    return sim, active, route


@pytest.mark.parametrize(
    "gap_behind, passive_speed, gap_ahead, flags",
    [
        (5.0, 8.0, None, (False, True)),  # c_f: 0 <= 5 m < 8 m/s * 3 s
        (30.0, 8.0, None, (False, False)),  # 30 m >= 24 m: outside the 3 s region
        (5.0, 8.0, 4.0, (True, True)),  # d_s: 4 m ahead < 5 m/s * 1 s
        (30.0, 8.0, 6.0, (False, False)),  # 6 m >= 5 m
    ],
)
def test_danger_flags_read_the_hand_placed_traffic(gap_behind, passive_speed, gap_ahead, flags):
    from hwround.task.judging import danger_flags

    sim, active, route = merging_active(gap_behind, passive_speed, gap_ahead)
    assert danger_flags(sim, active, route.index, R) == flags


def test_the_outcome_is_crash_then_reach_then_time_over():
    from hwround.task.judging import REACH_MARGIN, outcome

    sim, active, route = merging_active(30.0, 8.0)
    assert outcome(sim, active, route.index, set(), elapsed=10.0, time_limit=60.0) is None
    assert outcome(sim, active, route.index, set(), elapsed=60.0, time_limit=60.0) == "time_over"
    assert outcome(sim, active, route.index, {active}, elapsed=60.0, time_limit=60.0) == "crash"
    sim.set_progress(active, route.length - REACH_MARGIN - 2.25, 5.0)  # its front at the margin before the end
    sim.refresh_view()
    assert outcome(sim, active, route.index, set(), elapsed=60.0, time_limit=60.0) == "reach"
    sim.remove_vehicle(active)  # gone from the road at its route's end
    assert outcome(sim, active, route.index, set(), elapsed=1.0, time_limit=60.0) == "reach"
