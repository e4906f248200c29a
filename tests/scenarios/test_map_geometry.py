"""Geometry a real map can fill: polyline segments, polygon conflict zones, routes from a lane graph
(hand-computed values; the circular scenarios are built on the same pieces)."""

import dataclasses
import math

import numpy as np
import pytest
from highway_env.road.lane import LineType

from hwround.scenarios import GeometryError, make_scenario
from hwround.scenarios.geometry import Arc, Line, Path, Polyline, Segment
from hwround.scenarios.roundabout import (
    ConflictZone,
    LaneGraph,
    LanePiece,
    PolygonZone,
    RingSector,
    conflict_span,
)
from hwround.traffic import TrafficSimulator

L_SHAPE = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])


def test_polyline_hand_values():
    pl = Polyline(L_SHAPE)
    assert isinstance(pl, Segment) and pl.length == 20.0
    np.testing.assert_allclose(pl.points(np.array([5.0, 15.0])), [[5.0, 0.0], [10.0, 5.0]])
    # Vertex headings 0, pi/4 (the mean at the corner), pi/2; linear in s between them.
    np.testing.assert_allclose(
        pl.headings(np.array([0.0, 5.0, 10.0, 20.0])), [0.0, math.pi / 8, math.pi / 4, math.pi / 2]
    )
    np.testing.assert_allclose(pl.curvatures(np.array([3.0, 12.0])), [math.pi / 40, math.pi / 40])
    first, second = pl.split(4.0)
    assert (first.length, second.length) == (4.0, 16.0)
    np.testing.assert_allclose(second.vertices, [[4.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    np.testing.assert_allclose(pl.reversed().vertices[0], [10.0, 10.0])
    np.testing.assert_allclose(pl.mirrored().vertices[-1], [10.0, -10.0])
    np.testing.assert_allclose(pl.offset(1.0).vertices[0], [0.0, 1.0])  # left of travel along +x
    lane = pl.to_lane(3.5, (LineType.NONE, LineType.CONTINUOUS))
    np.testing.assert_allclose(lane.position(15.0, 0.0), [10.0, 5.0], atol=1e-6)


def test_a_dense_polyline_of_an_arc_is_that_arc():
    arc = Arc(np.zeros(2), 20.0, 0.0, math.pi / 2)
    pl = Polyline(arc.points(np.linspace(0.0, arc.length, 400)))
    assert pl.length == pytest.approx(arc.length, rel=1e-5)
    assert pl.curvatures(np.array([10.0]))[0] == pytest.approx(1 / 20.0, rel=1e-3)


def test_bad_polylines_are_refused():
    with pytest.raises(ValueError, match=r"\(n >= 2, 2\) vertices, got shape \(1, 2\)"):
        Polyline(np.zeros((1, 2)))
    with pytest.raises(ValueError, match=r"vertices \[1\] repeat the next one"):
        Polyline(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0]]))


def test_a_path_mixes_exact_and_polyline_segments():
    path = Path((Line(np.array([-5.0, 0.0]), np.array([0.0, 0.0])), Polyline(L_SHAPE)))
    assert path.length == 25.0
    np.testing.assert_allclose(path.points(np.array([2.0, 20.0])), [[-3.0, 0.0], [10.0, 5.0]])


def test_polygon_zone_and_the_span_of_a_path_through_it():
    square = PolygonZone(1, np.array([[2.0, -1.0], [4.0, -1.0], [4.0, 1.0], [2.0, 1.0]]))
    assert isinstance(square, ConflictZone)
    assert square.contains(np.array([[3.0, 0.0], [1.0, 0.0], [3.0, 2.0]])).tolist() == [True, False, False]
    span = conflict_span(Path((Line(np.zeros(2), np.array([10.0, 0.0])),)), square, entering=False)
    assert (span.leg, span.s_start, span.s_end, span.entering) == (1, pytest.approx(2.0), pytest.approx(4.0), False)
    assert conflict_span(Path((Line(np.array([0.0, 5.0]), np.array([10.0, 5.0])),)), square, True) is None
    with pytest.raises(ValueError, match="needs \\(m >= 3, 2\\) points"):
        PolygonZone(0, np.zeros((2, 2)))


def test_a_ring_sector_as_a_polygon_contains_what_the_sector_does():
    zone = make_scenario("train").conflict_zones[0]
    assert isinstance(zone, RingSector) and isinstance(zone, ConflictZone)
    as_polygon = PolygonZone(zone.leg, zone.polygon)
    rng = np.random.default_rng(0)
    points = zone.center + rng.uniform(-zone.outer_radius, zone.outer_radius, (2000, 2))
    agree = zone.contains(points) == as_polygon.contains(points)
    assert agree.mean() > 0.995  # only the outline's chords differ from the exact arcs


def test_routes_from_a_lane_graph():
    def lane(k, a, b):
        return LanePiece(k, a, b, Line(np.array([float(k), 0.0]), np.array([k + 1.0, 0.0])), 3.5, "ring", -1)

    # a -> b -> c, with a branch b -> d -> c: the fewest lanes win.
    lanes = [lane(0, "a", "b"), lane(1, "b", "c"), lane(2, "b", "d"), lane(3, "d", "c"), lane(4, "c", "e")]
    graph = LaneGraph(lanes)
    assert graph.successors[0] == (1, 2)
    assert graph.path(0, 4) == (0, 1, 4) and graph.path(2, 4) == (2, 3, 4)
    with pytest.raises(GeometryError, match="no lanes lead from lane 4 to lane 0"):
        graph.path(4, 0)


def test_the_circular_scenarios_routes_are_paths_of_their_lane_graph():
    for r in (make_scenario("train"), make_scenario("campus")):
        graph = LaneGraph(r.lanes)
        for route in r.routes:
            assert all(b in graph.successors[a] for a, b in zip(route.lanes, route.lanes[1:]))


def as_map(roundabout, spacing=0.5):
    """The roundabout as a map would give it: every lane a polyline of its centre line, every conflict zone a
    polygon, the routes rebuilt as paths of the lane graph."""
    lanes = [
        dataclasses.replace(lane, segment=Polyline(lane.segment.points(np.linspace(0, lane.segment.length, n))))
        for lane in roundabout.lanes
        for n in [max(2, int(np.ceil(lane.segment.length / spacing)) + 1)]
    ]
    graph = LaneGraph(lanes)
    routes = []
    for route in roundabout.routes:
        seq = graph.path(route.lanes[0], route.lanes[-1])
        path = Path(tuple(lanes[k].segment for k in seq))
        routes.append(dataclasses.replace(route, lanes=seq, path=path))
    zones = tuple(PolygonZone(z.leg, z.polygon) for z in roundabout.conflict_zones)
    return dataclasses.replace(roundabout, lanes=tuple(lanes), routes=tuple(routes), conflict_zones=zones)


def test_traffic_runs_on_a_roundabout_made_of_polylines():
    original = make_scenario("train")
    mapped = as_map(original)
    assert all(isinstance(lane.segment, Polyline) for lane in mapped.lanes)
    for a, b in zip(original.routes, mapped.routes):
        assert a.lanes == b.lanes and b.path.length == pytest.approx(a.path.length, rel=1e-3)
    sim = TrafficSimulator(mapped, "high", seed=0)
    sim.run(300.0)
    assert len(sim.log.finished) > 50 and sim.n > 0
    assert not [c for c in sim.log.collisions if c[3]] and not sim.log.deadlocks
    mapped.road_network()  # highway-env lanes for drawing
