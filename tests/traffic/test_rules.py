"""Car following, curve speed, integration, styles and collision tests against hand-computed values."""

import math

import numpy as np
import pytest

from hwround.config import DriverConfig
from hwround.traffic.collisions import box_corners, colliding_pairs
from hwround.traffic.idm import ballistic_step, curve_speed, idm_acceleration, stopping_speed
from hwround.traffic.style import interpolate, sample_styles
from hwround.traffic.view import STOPPED_SPEED, arrival_times

#: IDM's free-road exponent, Treiber's 4 (the schema's default, DriverConfig.idm_delta).
DELTA = 4.0


def test_idm_hand_value():
    # s* = 2 + 10*1.5 + 10*2/(2*sqrt(1*2)) = 24.0711; a = 1 - (10/20)^4 - (24.0711/20)^2 = -0.511041
    a = idm_acceleration(
        np.array([10.0]),
        np.array([20.0]),
        np.array([20.0]),
        np.array([2.0]),
        np.array([1.0]),
        np.array([2.0]),
        np.array([1.5]),
        np.array([2.0]),
        DELTA,
    )
    assert a[0] == pytest.approx(-0.5110407640, rel=1e-9)


def test_idm_free_road_and_contact():
    one = np.array([1.0])
    free = idm_acceleration(
        np.array([0.0]),
        np.array([10.0]),
        np.array([np.inf]),
        np.array([0.0]),
        1.5 * one,
        2 * one,
        one,
        2 * one,
        DELTA,
    )
    assert free[0] == pytest.approx(1.5)  # standing start on a free road: a_max
    at_speed = idm_acceleration(
        np.array([10.0]), np.array([10.0]), np.array([np.inf]), np.array([0.0]), one, one, one, one, DELTA
    )
    assert at_speed[0] == pytest.approx(0.0)
    touching = idm_acceleration(
        np.array([5.0]), np.array([10.0]), np.array([0.0]), np.array([0.0]), one, one, one, one, DELTA
    )
    assert touching[0] == -np.inf


def test_curve_speed():
    # v = sqrt(a_lat / kappa): 3 m/s^2 on a 15 m radius -> sqrt(45) = 6.7082 m/s; straights unlimited.
    v = curve_speed(np.array([1 / 15, 0.0, -1 / 15]), np.array([3.0, 3.0, 3.0]))
    assert v[0] == pytest.approx(math.sqrt(45.0)) and v[2] == v[0] and v[1] > 1e5


def test_ballistic_step_never_reverses():
    v, d = ballistic_step(np.array([10.0, 1.0, 0.0]), np.array([1.0, -4.0, -3.0]), 0.5)
    np.testing.assert_allclose(v, [10.5, 0.0, 0.0])
    # 10 m/s for 0.5 s at +1 m/s^2: 5.125 m; 1 m/s braking at 4 m/s^2 stops after 1/8 m.
    np.testing.assert_allclose(d, [5.125, 0.125, 0.0])


def test_stopping_speed():
    # 25 m at 2 m/s^2: v^2 / 4 = 25, v = 10; after 0.5 s of reaction, v / 2 + v^2 / 4 = 25: v = -1 + sqrt(101).
    assert stopping_speed(25.0, 2.0) == pytest.approx(10.0)
    assert stopping_speed(25.0, 2.0, 0.5) == pytest.approx(-1.0 + math.sqrt(101.0))
    assert stopping_speed(-3.0, 2.0, 0.5) == 0.0  # no room: stand still


def test_style_interpolation():
    assert interpolate((1.8, 0.9), np.array([0.0, 0.5, 1.0])).tolist() == pytest.approx([1.8, 1.35, 0.9])
    assert interpolate((1.8, 0.9), np.array([-1.0, 2.0])).tolist() == pytest.approx([1.8, 0.9])  # clipped


def test_sampled_styles_follow_aggressiveness():
    styles = sample_styles(DriverConfig(), 2000, np.random.default_rng(0))
    a = styles.aggressiveness
    assert a.min() >= 0.0 and a.max() <= 1.0
    assert np.corrcoef(a, styles.params["critical_gap"])[0, 1] == pytest.approx(-1.0)
    assert np.corrcoef(a, styles.target_speed)[0, 1] > 0.5  # aggressive drivers tend to go faster
    assert 8.0 <= styles.target_speed.min() and styles.target_speed.max() <= 13.9


def test_box_corners():
    c = box_corners(np.array([[1.0, 2.0]]), np.array([[0.0, 1.0]]), np.array([4.0]), np.array([2.0]))
    np.testing.assert_allclose(c[0], [[0, 4], [0, 0], [2, 0], [2, 4]])


def test_collisions_hand_cases():
    heading = np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0], [math.cos(math.pi / 4), math.sin(math.pi / 4)]])
    xy = np.array([[0.0, 0.0], [4.05, 0.0], [0.0, 2.0], [20.0, 0.0]])
    length, width = np.full(4, 4.0), np.full(4, 2.0)
    # Boxes 0 and 1 are 0.05 m apart nose to tail; box 2 (vertical) overlaps box 0; box 3 is far away.
    pairs = colliding_pairs(xy, heading, length, width)
    assert pairs.tolist() == [[0, 2]]
    assert colliding_pairs(xy, heading, length, width, margin=0.1).tolist() == [[0, 1], [0, 2]]
    # Rotated box: corner of a 45-degree box just touching an axis-aligned one.
    xy2 = np.array([[0.0, 0.0], [2.0 + math.sqrt(2) * 1.5 + 0.01, 0.0]])
    hd2 = np.array([[1.0, 0.0], [math.cos(math.pi / 4), math.sin(math.pi / 4)]])
    assert len(colliding_pairs(xy2, hd2, np.array([4.0, 3.0]), np.array([2.0, 3.0]))) == 0
    xy2[1, 0] -= 0.05
    assert len(colliding_pairs(xy2, hd2, np.array([4.0, 3.0]), np.array([2.0, 3.0]))) == 1


def test_arrival_times_hand_values():
    # 30 m at 10 m/s: 3 s; a vehicle at or below the stopped speed never arrives; distances broadcast.
    got = arrival_times(np.array([[30.0, 30.0, 12.0]]), np.array([10.0, STOPPED_SPEED, 0.4]))
    np.testing.assert_allclose(got, [[3.0, np.inf, 30.0]])
