"""Geometry primitives against hand-computed values, and invariants of built roundabouts."""

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hwround.config import load_scenario_config
from hwround.scenarios import GeometryError, build_roundabout, make_scenario
from hwround.scenarios.geometry import Arc, Line, Path, ccw_angle, line_circle_fillet, wrap_to_pi

# ---------------------------------------------------------------------------------------------- primitives


def test_line_values():
    line = Line(np.array([0.0, 0.0]), np.array([3.0, 4.0]))
    assert line.length == 5.0
    np.testing.assert_allclose(line.points(np.array([2.5])), [[1.5, 2.0]])
    assert line.headings(np.array([1.0]))[0] == pytest.approx(math.atan2(4, 3))
    np.testing.assert_allclose(line.offset(1.0).start, [-0.8, 0.6])  # left of (0.6, 0.8)
    np.testing.assert_allclose(line.mirrored().end, [3.0, -4.0])


def test_arc_values():
    # Quarter circle of radius 2 from (2, 0) to (0, 2), counter-clockwise.
    arc = Arc(np.zeros(2), 2.0, 0.0, math.pi / 2)
    assert arc.length == pytest.approx(math.pi)
    np.testing.assert_allclose(arc.points(np.array([0.0, math.pi])), [[2, 0], [0, 2]], atol=1e-12)
    assert arc.headings(np.array([0.0]))[0] == pytest.approx(math.pi / 2)
    assert arc.curvatures(np.array([0.0]))[0] == pytest.approx(0.5)
    # Clockwise arcs curve to the right: negative curvature, offset to the left grows the radius.
    cw = Arc(np.zeros(2), 2.0, math.pi / 2, -math.pi / 2)
    assert cw.curvatures(np.array([0.0]))[0] == pytest.approx(-0.5)
    assert cw.offset(1.0).radius == 3.0 and arc.offset(1.0).radius == 1.0
    mirrored = arc.mirrored()
    np.testing.assert_allclose(mirrored.points(np.array([math.pi])), [[0, -2]], atol=1e-12)


def test_split_and_reverse_preserve_points():
    arc = Arc(np.array([1.0, 1.0]), 5.0, 0.3, -1.2)
    a, b = arc.split(2.0)
    assert a.length + b.length == pytest.approx(arc.length)
    np.testing.assert_allclose(a.points(np.array([a.length])), b.points(np.array([0.0])))
    np.testing.assert_allclose(arc.reversed().points(np.array([0.0])), arc.points(np.array([arc.length])))


def test_path_truncate_and_lookup():
    path = Path((Line(np.zeros(2), np.array([10.0, 0.0])), Arc(np.array([10.0, 5.0]), 5.0, -math.pi / 2, math.pi)))
    assert path.length == pytest.approx(10 + 5 * math.pi)
    np.testing.assert_allclose(path.points(np.array([10 + 2.5 * math.pi])), [[15.0, 5.0]], atol=1e-9)
    assert path.truncated(12.0).length == pytest.approx(12.0)


def test_angles():
    assert ccw_angle(0.1, -0.1) == pytest.approx(2 * math.pi - 0.2)
    assert wrap_to_pi(3 * math.pi / 2) == pytest.approx(-math.pi / 2)


def test_fillet_is_tangent_to_line_and_ring():
    # Ring radius 10 at the origin, lane 2 m left of the x axis, fillet radius 5:
    # centre at distance 15 from the origin and 7 from the axis -> along = sqrt(15^2 - 7^2).
    center, along, ring_angle = line_circle_fillet(np.zeros(2), 10.0, 0.0, 2.0, 5.0)
    assert along == pytest.approx(math.sqrt(15**2 - 7**2))
    np.testing.assert_allclose(center, [along, 7.0])
    assert np.hypot(*center) == pytest.approx(15.0)
    assert ring_angle == pytest.approx(math.atan2(7.0, along))
    with pytest.raises(ValueError):
        line_circle_fillet(np.zeros(2), 1.0, 0.0, 5.0, 1.0)


# ---------------------------------------------------------------------------------------------- roundabouts


def check_roundabout(r):
    """Invariants every built roundabout must satisfy (exact to 1 mm)."""
    for route in r.routes:
        segs = route.path.segments
        for a, b in itertools.pairwise(segs):
            end, start = a.points(np.array([a.length]))[0], b.points(np.array([0.0]))[0]
            assert np.hypot(*(end - start)) < 1e-6, "routes are continuous"
            turn = wrap_to_pi(a.headings(np.array([a.length]))[0] - b.headings(np.array([0.0]))[0])
            assert abs(turn) < 1e-6, "headings are consistent across joints"
        # Stop line on its entry: the route passes through its centre, perpendicular to it.
        stop = r.stop_lines[route.entry]
        p = route.path.points(np.array([route.stop_s]))[0]
        assert np.hypot(*(p - stop.center)) < 1e-3
        assert abs(wrap_to_pi(route.path.headings(np.array([route.stop_s]))[0] - stop.heading)) < 1e-3
        assert 0.0 < route.stop_s < route.merge_s < route.diverge_s < route.length
        # The yield line lies outside the circulatory roadway, by the setback.
        radius = min(np.hypot(*(stop.center - c)) for c in r.ring_centers)
        assert radius == pytest.approx(r.outer_radius + r.config.stop_line_setback, abs=1e-3)
    for zone in r.conflict_zones:
        entering = r.routes_from(zone.leg)[0]
        crossing = [rt for rt in r.routes if rt.conflict_with(zone.leg) and not rt.conflict_with(zone.leg).entering]
        assert crossing, "every zone has circulating traffic through it"
        for rt in crossing:
            span = rt.conflict_with(zone.leg)
            inside = rt.path.points(np.linspace(span.s_start + 0.05, span.s_end - 0.05, 20))
            assert zone.contains(inside).all(), "circulating span lies in its zone"
            # Entering and circulating paths meet at the merge point, the end of both spans.
            meet = rt.path.points(np.array([span.s_end]))[0] - entering.path.points(np.array([entering.merge_s]))[0]
            assert np.hypot(*meet) < 1e-6
        span = entering.conflict_with(zone.leg)
        assert span.entering and span.s_start == entering.stop_s and span.s_end == entering.merge_s


def test_train_and_campus_invariants(train, campus):
    for r in (train, campus):
        check_roundabout(r)
        assert len(r.routes) == r.n_legs**2
    assert train.n_legs == 3 and campus.n_legs == 5
    assert 2 * train.outer_radius == 36.0


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(min_value=0, max_value=10_000))
def test_random_roundabouts_are_valid(seed):
    r = make_scenario("random", seed)
    assert 3 <= r.n_legs <= 6
    check_roundabout(r)


def test_random_is_seeded():
    a, b, c = make_scenario("random", 7), make_scenario("random", 7), make_scenario("random", 8)
    assert a.n_legs == b.n_legs
    np.testing.assert_array_equal(a.routes[0].path.points(np.array([5.0])), b.routes[0].path.points(np.array([5.0])))
    assert (a.n_legs, a.outer_radius) != (c.n_legs, c.outer_radius)


def test_overlapping_legs_are_rejected():
    cfg = load_scenario_config("train")
    entries = list(cfg.entries)
    entries[1] = type(entries[1])(**{**entries[1].__dict__, "angle_deg": 20.0})
    with pytest.raises(GeometryError, match="overlap"):
        build_roundabout(cfg, entries=tuple(entries))


def test_road_network_for_highway_env(train):
    net = train.road_network()
    lanes = [lane for tos in net.graph.values() for ls in tos.values() for lane in ls]
    assert len(lanes) == len(train.lanes)
    # highway-env's lane geometry agrees with ours.
    piece = train.lanes[0]
    lane = net.get_lane((piece.start_node, piece.end_node, 0))
    np.testing.assert_allclose(lane.position(3.0, 0.0), piece.segment.points(np.array([3.0]))[0], atol=1e-9)
    ring = next(p for p in train.lanes if p.kind == "ring")
    hw = net.get_lane((ring.start_node, ring.end_node, 0))
    np.testing.assert_allclose(hw.position(2.0, 0.0), ring.segment.points(np.array([2.0]))[0], atol=1e-9)
    assert hw.heading_at(2.0) == pytest.approx(ring.segment.headings(np.array([2.0]))[0])
