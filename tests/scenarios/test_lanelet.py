"""Roundabouts read from lanelet2 maps (hwround.scenarios.lanelet), on maps the project writes itself: the
shipped roundabouts exported as lanelet2 maps and read back must give the same routes, yield lines and conflicts,
and traffic, the task and the protocol must run on them."""

import numpy as np
import pytest
import yaml

lanelet2 = pytest.importorskip("lanelet2")

from hwround.cli import main, validate_file  # noqa: E402
from hwround.config import CONFIG_DIR, ConfigError, load_scenario_config  # noqa: E402
from hwround.evaluation import evaluate  # noqa: E402
from hwround.scenarios import make_scenario  # noqa: E402
from hwround.scenarios.geometry import Polyline  # noqa: E402
from hwround.scenarios.lanelet import export_lanelet_map, map_projector, ring_lanelet_ids  # noqa: E402
from hwround.scenarios.roundabout import GeometryError  # noqa: E402
from hwround.traffic.simulator import TrafficSimulator  # noqa: E402

pytestmark = pytest.mark.maps


@pytest.fixture(scope="module")
def maps(tmp_path_factory):
    folder = tmp_path_factory.mktemp("maps")
    return {name: export_lanelet_map(make_scenario(name), folder / f"{name}.osm") for name in ("train", "campus")}


def _legs_by_stop_line(original, loaded):
    """Loaded leg -> original leg, by the nearest yield line (a map numbers legs by angle around its centre)."""
    return {
        s.leg: min(original.stop_lines, key=lambda o: np.hypot(*(o.center - s.center))).leg for s in loaded.stop_lines
    }


@pytest.mark.parametrize("name", ["train", "campus"])
def test_a_roundabout_read_back_from_its_map_has_the_same_routes_and_conflicts(maps, name):
    original, loaded = make_scenario(name), make_scenario(maps[name])
    assert loaded.n_legs == original.n_legs and len(loaded.routes) == len(original.routes)
    assert all(isinstance(lane.segment, Polyline) for lane in loaded.lanes)
    leg = _legs_by_stop_line(original, loaded)
    assert sorted(leg.values()) == list(range(original.n_legs))
    for b in loaded.routes:
        a = original.route(leg[b.entry], leg[b.exit])
        # Centre lines from 1 m-spaced bounds, smoothed (a curve's chord is a little shorter than its arc):
        # decimetres on routes of 120-270 m.
        for key in ("length", "stop_s", "merge_s", "diverge_s"):
            assert getattr(b, key) == pytest.approx(getattr(a, key), abs=0.4), (b.entry, b.exit, key)
        assert [leg[c.leg] for c in b.conflicts] == [c.leg for c in a.conflicts]
        for cb, ca in zip(b.conflicts, a.conflicts):
            assert (cb.entering, cb.s_start, cb.s_end) == (
                ca.entering,
                pytest.approx(ca.s_start, abs=0.4),
                pytest.approx(ca.s_end, abs=0.4),
            )
    loaded.road_network()  # highway-env lanes for drawing, short map lanes included
    for s in loaded.stop_lines:
        o = original.stop_lines[leg[s.leg]]
        # Where the (smoothed) lane centre line crosses the stop line: a few centimetres off the drawn centre.
        assert np.allclose(s.center, o.center, atol=0.1) and s.width == pytest.approx(o.width, abs=0.01)


def test_map_lanes_bend_as_the_roads_they_draw(maps):
    """Their centre lines' curvature is the road's (train: entry radius 15 m, ring 14.5 m), not the kinks of
    metre-spaced bounds or of a lanelet that flares to the ring's width where it merges."""
    for name in ("train", "campus"):
        original, loaded = make_scenario(name), make_scenario(maps[name])
        kappa = [np.abs(r.path.curvatures(np.linspace(0, r.length, 4000))).max() for r in (*original.routes,)]
        mapped = [np.abs(r.path.curvatures(np.linspace(0, r.length, 4000))).max() for r in loaded.routes]
        assert max(mapped) < 1.1 * max(kappa), name


def test_the_train_map_keeps_the_ring(maps):
    loaded = make_scenario(maps["train"])
    assert np.allclose(loaded.ring_centers[0], [0.0, 0.0], atol=0.01)
    assert loaded.outer_radius == pytest.approx(18.0, abs=0.05) and loaded.inner_radius == pytest.approx(11.0, abs=0.05)
    assert loaded.name == "train" and set(loaded.levels) == {"low", "medium", "high"}  # map_defaults.yaml
    # The available time: the longest route without a U-turn (155.6 m) at 5.5 m/s, as train's calibrated 28 s.
    assert loaded.config.time_limit == 29.0


def test_traffic_runs_on_a_map_without_collisions_or_deadlocks(maps):
    sim = TrafficSimulator(make_scenario(maps["campus"]), "high", seed=0)
    sim.run(300.0)
    assert len(sim.log.finished) > 30 and not [c for c in sim.log.collisions if c[3]] and not sim.log.deadlocks


def test_the_protocol_evaluates_an_agent_on_a_map(maps):
    summaries, records = evaluate(["gap:3"], str(maps["train"]), 2, ["low"], workers=1, progress=False)
    assert len(records) == 2 and summaries[-1].level == "mean"
    assert {r.outcome for r in records} <= {"reach", "crash", "time_over"}


def test_a_scenario_yaml_names_its_map_relative_to_itself(maps, tmp_path):
    (tmp_path / "maps").mkdir()
    (tmp_path / "maps" / "mine.osm").write_bytes(maps["train"].read_bytes())
    levels = {"busy": {"max_vehicles": 10, "arrival_rate": 1200.0}}
    (tmp_path / "mine.yaml").write_text(yaml.safe_dump({"name": "mine", "map": "maps/mine.osm", "levels": levels}))
    config = load_scenario_config(tmp_path / "mine.yaml")
    assert config.map == str(tmp_path / "maps" / "mine.osm")
    assert set(make_scenario(tmp_path / "mine.yaml").levels) == {"busy"}
    assert main(["validate", str(tmp_path / "mine.yaml")]) == 0


def test_bad_maps_are_refused_by_name(tmp_path, maps):
    import lanelet2
    from lanelet2.core import Lanelet, LineString3d, Point3d, createMapFromLanelets

    with pytest.raises(FileNotFoundError, match=r"nowhere.osm"):
        make_scenario(tmp_path / "nowhere.osm")
    with pytest.raises(ConfigError, match="exactly one of"):
        load_scenario_config_from(
            {"name": "x", "map": "a.osm", "generator": {}, "levels": {"l": {"max_vehicles": 1, "arrival_rate": 1.0}}},
            tmp_path,
        )
    # A straight road: no ring.
    p = lambda i, x, y: Point3d(i, x, y, 0.0)
    road = Lanelet(
        10,
        LineString3d(11, [p(1, 0, 3), p(2, 50, 3)]),
        LineString3d(12, [p(3, 0, 0), p(4, 50, 0)]),
        _road(),
    )
    lanelet2.io.write(str(tmp_path / "road.osm"), createMapFromLanelets([road]), map_projector())
    with pytest.raises(GeometryError, match="no circulatory roadway"):
        make_scenario(tmp_path / "road.osm")


def load_scenario_config_from(data, folder):
    path = folder / "scenario.yaml"
    path.write_text(yaml.safe_dump(data))
    return load_scenario_config(path)


def _curved_stop_line(stop, length=34.0, radius=12.0, points=9):
    """A stop line as real maps draw some: across the lane, then curving along the ring's edge in the driving
    direction, ``length`` metres and ``points`` vertices in all (its mean point lies metres off the lane)."""
    across = np.array([-np.sin(stop.heading), np.cos(stop.heading)])
    ahead = np.array([np.cos(stop.heading), np.sin(stop.heading)])
    start, corner = stop.center - across * stop.width / 2, stop.center + across * stop.width / 2
    angles = np.linspace(0.0, (length - stop.width) / radius, points - 2)  # a quarter-ish turn, towards the ring
    arc = corner + radius * (np.sin(angles)[:, None] * across + (1 - np.cos(angles))[:, None] * ahead)
    return np.concatenate([[start], arc])


def test_a_curved_stop_line_gives_the_yield_line_where_the_lane_crosses_it(tmp_path):
    train = make_scenario("train")
    drawn = _curved_stop_line(train.stop_lines[0])
    assert np.hypot(*(drawn.mean(axis=0) - train.stop_lines[0].center)) > 5.0  # its mean is far off the lane
    path = export_lanelet_map(train, tmp_path / "curved.osm", stop_lines={0: drawn})
    loaded = make_scenario(str(path))
    leg = _legs_by_stop_line(train, loaded)
    for s in loaded.stop_lines:
        o = train.stop_lines[leg[s.leg]]
        # As wide as the lane (its mean width, a little over the drawn 3.5 m where it flares into the ring).
        assert np.hypot(*(s.center - o.center)) < 0.3 and s.width == pytest.approx(o.width, abs=0.3)
    for route in loaded.routes:
        original = train.route(leg[route.entry], leg[route.exit])
        assert route.stop_s == pytest.approx(original.stop_s, abs=0.3)
    _drives(path, loaded)


def test_a_stub_of_an_approach_is_extended_or_refused_with_its_length(tmp_path):
    """A leg whose road begins just before its yield line (real maps have 2-3 m stubs where the map's edge cuts
    the road). A bare map extends it straight back to map_min_road (50 m); read as drawn, an active that cannot
    start there is refused with the reason (not that its approach stays jammed, after minutes of waiting)."""
    from hwround.envs import RoundaboutInsertionEnv

    data = yaml.safe_load((CONFIG_DIR / "scenarios" / "train.yaml").read_text())
    data["entries"][0]["approach_length"] = 10.5
    config = load_scenario_config_from(data, tmp_path)
    path = export_lanelet_map(make_scenario(config), tmp_path / "short.osm")
    extended = make_scenario(str(path))
    legs = _legs_by_stop_line(make_scenario(config), extended)
    entry = next(leg for leg, original in legs.items() if original == 0)
    (note,) = extended.map_notes
    assert note.startswith(f"entry {entry}: its road extended 3") and note.endswith("to 50 m before its yield line")
    assert {round(r.stop_s, 1) for r in extended.routes_from(entry)} == {50.0}
    _drives(path, extended)
    # As drawn (map_min_road: null): 15.5 m.
    (tmp_path / "as_drawn.yaml").write_text(
        yaml.safe_dump({"name": "as drawn", "map": "short.osm", "levels": data["levels"], "map_min_road": None})
    )
    short = make_scenario(tmp_path / "as_drawn.yaml")
    assert short.map_notes == ()
    # Starts 2-8 m before the line fit on every leg; then the same env with other task settings.
    scenario = str(tmp_path / "as_drawn.yaml")
    env = RoundaboutInsertionEnv(config={"task": {"scenario": scenario, "level": "low", "start": {"distance": [2, 8]}}})
    env.reset(seed=0, options={"entry": entry})
    assert 2.0 - 1e-6 <= env.distance_to_stop_line(env.actives[0]) <= 8.0 + 1e-6
    stop_s = short.route(entry, (entry + 1) % short.n_legs).stop_s
    assert stop_s < 12.0 + 20.0 < min(r.stop_s for r in short.routes if r.entry != entry)
    big = {"task": {"length": 12.0, "start": {"margin": 20.0}}}
    with pytest.raises(ValueError, match=rf"entry {entry}'s approach is {stop_s:.1f} m .* task.length"):
        env.reset(seed=0, options={"entry": entry, "config": big})
    # The usual active (4.5 m, 2 m behind it) fits there, but not at the usual start distances (10-40 m).
    usual = {"task": {"length": 4.5, "start": {"margin": 2.0, "distance": [10.0, 40.0]}}}
    with pytest.raises(ValueError, match=r"task.start.distance \[10.0, 40.0\] m needs 16.5 m .* at most 9.0 m"):
        env.reset(seed=0, options={"entry": entry, "config": usual})


def _road():
    """The attributes of a one-way urban road lanelet, as the project's exported maps have."""
    from lanelet2.core import AttributeMap

    return AttributeMap({"type": "lanelet", "subtype": "road", "location": "urban", "one_way": "yes"})


def _line_attrs(subtype):
    from lanelet2.core import AttributeMap

    return AttributeMap({"type": "line_thin", "subtype": subtype})


def _drives(path, roundabout):
    """300 s of high traffic without a collision or a deadlock, and two protocol episodes, on a map."""
    sim = TrafficSimulator(roundabout, "high", seed=0)
    sim.run(300.0)
    assert len(sim.log.finished) > 30 and not [c for c in sim.log.collisions if c[3]] and not sim.log.deadlocks
    _, records = evaluate(["gap:3"], str(path), 2, ["medium"], workers=1, progress=False)
    assert len(records) == 2 and {r.outcome for r in records} <= {"reach", "crash", "time_over"}


def _read_beside_train(path, maps):
    """The roundabout of a map made from ``train``'s, and ``train``'s own: still 3 legs and 9 routes, each yield
    line within 0.3 m of train's and each route as long as train's."""
    loaded, train = make_scenario(str(path)), make_scenario(maps["train"])
    assert loaded.n_legs == 3 and len(loaded.routes) == len(train.routes)
    leg = _legs_by_stop_line(train, loaded)
    for s in loaded.stop_lines:
        assert np.hypot(*(s.center - train.stop_lines[leg[s.leg]].center)) < 0.3
    for route in loaded.routes:  # the roads the roundabout was drawn with, round its ring
        original = train.route(leg[route.entry], leg[route.exit])
        assert route.stop_s == pytest.approx(original.stop_s, abs=0.3)
        assert route.length == pytest.approx(original.length, abs=0.4)
    return loaded, train


def _with_second_entry_road(source, target, length=30.0):
    """``source``'s map with a second entry road into leg 0's stretch of ring, as real maps have (two entry roads
    of one leg): a straight lanelet from outside that joins the ring one lanelet upstream of leg 0's entry, with a
    RightOfWay element yielding to the ring lanelet before it. Returns the path and the new lanelet's id."""
    import lanelet2
    from lanelet2.core import AttributeMap, Lanelet, LineString3d, Point3d, RightOfWay

    projector = map_projector()
    m = lanelet2.io.load(str(source), projector)
    by_id = {ll.id: ll for ll in m.laneletLayer}
    graph = lanelet2.routing.RoutingGraph(
        m,
        lanelet2.traffic_rules.create(
            lanelet2.traffic_rules.Locations.Germany, lanelet2.traffic_rules.Participants.Vehicle
        ),
    )
    regs = sorted((r for r in m.regulatoryElementLayer if isinstance(r, RightOfWay)), key=lambda r: r.id)
    entry = regs[0].yieldLanelets()[0]
    merge = graph.following(entry)[0]  # the ring lanelet the entry joins
    ring_before = next(p for p in graph.previous(merge) if p.id != entry.id)
    attach = ring_before  # the new road joins where this ring lanelet starts...
    upstream = m.laneletLayer[graph.previous(attach)[0].id]  # ...and yields to the one before it
    xy = lambda p: np.array([p.x, p.y])
    left, right = xy(attach.leftBound[0]), xy(attach.rightBound[0])
    all_points = np.array([xy(p) for ll in by_id.values() for p in ll.centerline])
    middle = (left + right) / 2
    outward = middle - all_points.mean(axis=0)
    outward /= np.linalg.norm(outward)
    far = middle + outward * length
    side = np.array([-outward[1], outward[0]]) * np.linalg.norm(left - right) / 2
    far_left, far_right = (
        (far + side, far - side)
        if np.linalg.norm(far + side - left) < np.linalg.norm(far - side - left)
        else (far - side, far + side)
    )
    ids = iter(range(10**7, 10**8))
    point = lambda q: Point3d(next(ids), float(q[0]), float(q[1]), 0.0)
    bound = _line_attrs("solid")
    road = Lanelet(
        next(ids),
        LineString3d(next(ids), [point(far_left), m.pointLayer[attach.leftBound[0].id]], bound),
        LineString3d(next(ids), [point(far_right), m.pointLayer[attach.rightBound[0].id]], bound),
        _road(),
    )
    stop = [left + (far_left - left) / length * 1.0, right + (far_right - right) / length * 1.0]
    reg = RightOfWay(
        next(ids),
        AttributeMap({"type": "regulatory_element", "subtype": "right_of_way"}),
        [upstream],
        [road],
        LineString3d(next(ids), [point(q) for q in stop], AttributeMap({"type": "stop_line"})),
    )
    road.addRegulatoryElement(reg)
    upstream.addRegulatoryElement(reg)
    m.add(road)
    lanelet2.io.write(str(target), m, projector)
    return target, road.id


def test_a_second_entry_road_of_a_leg_is_left_out_by_name(maps, tmp_path):
    path, road = _with_second_entry_road(maps["train"], tmp_path / "two_entries.osm")
    loaded, train = _read_beside_train(path, maps)
    assert [line for line in loaded.map_notes if f"entry lanelet {road}" in line] == list(loaded.map_notes)
    assert "a second entry road of the leg" in loaded.map_notes[0]
    leg = _legs_by_stop_line(train, loaded)
    for s in loaded.stop_lines:  # the kept entries are the roads, not the 30 m stub
        assert np.hypot(*(s.center - train.stop_lines[leg[s.leg]].center)) < 0.3
    _drives(path, loaded)
    assert f"entry lanelet {road}" in validate_file(str(path))  # hwround validate names what is left out


def _with_second_lane_and_far_junction(source, target):
    """``source``'s map with (1) a second yielding lanelet in leg 0's RightOfWay element, beside its entry lanelet
    (sharing its left bound), and (2) a junction elsewhere on the map: a RightOfWay element 500 m away whose
    lanelets do not lead to the ring. Returns the path and the two new yielding lanelets' ids."""
    import lanelet2
    from lanelet2.core import AttributeMap, Lanelet, LineString3d, Point3d, RightOfWay

    projector = map_projector()
    m = lanelet2.io.load(str(source), projector)
    regs = sorted((r for r in m.regulatoryElementLayer if isinstance(r, RightOfWay)), key=lambda r: r.id)
    entry = m.laneletLayer[regs[0].yieldLanelets()[0].id]
    ids = iter(range(10**7, 10**8))
    point = lambda q: Point3d(next(ids), float(q[0]), float(q[1]), 0.0)
    bound = lambda pts: LineString3d(next(ids), pts, _line_attrs("solid"))
    shared = m.lineStringLayer[entry.leftBound.id]
    xy = np.array([[p.x, p.y] for p in shared])
    other = np.array([[p.x, p.y] for p in entry.rightBound])
    outward = xy - other  # from the right bound to the left: the side the new lane lies on
    beside = Lanelet(next(ids), bound([point(q) for q in xy + outward]), shared, _road())
    regs[0].addYieldLanelet(beside)
    beside.addRegulatoryElement(regs[0])
    m.add(beside)
    far = [
        Lanelet(
            next(ids),
            bound([point((x, 503.0)), point((x + 40, 503.0))]),
            bound([point((x, 500.0)), point((x + 40, 500.0))]),
            _road(),
        )
        for x in (500.0, 560.0)
    ]
    stop = bound([point((539.0, 500.0)), point((539.0, 503.0))])
    reg = RightOfWay(
        next(ids), AttributeMap({"type": "regulatory_element", "subtype": "right_of_way"}), [far[1]], [far[0]], stop
    )
    for ll in far:
        ll.addRegulatoryElement(reg)
        m.add(ll)
    lanelet2.io.write(str(target), m, projector)
    return target, beside.id, reg.id


def test_a_second_lane_of_an_entry_and_another_junction_are_left_out_by_name(maps, tmp_path):
    path, beside, junction = _with_second_lane_and_far_junction(maps["train"], tmp_path / "lanes.osm")
    loaded, _train = _read_beside_train(path, maps)
    assert len(loaded.map_notes) == 2
    assert any(
        f"yielding lanelet {beside} " in line and "another lane of the entry" in line for line in loaded.map_notes
    )
    assert any(f"RightOfWay {junction}:" in line and "another junction" in line for line in loaded.map_notes)
    _drives(path, loaded)


def _with_inner_ring_lane(source, target, entry_lane=False):
    """``source``'s map with a second ring lane inside the ring: a lanelet beside every ring lanelet (sharing its
    inner bound), the new lanelets following one another round a second cycle. ``entry_lane``: leg 0's entry gets
    a second lane too, beside its entry lanelet, that joins the inner ring lane (a two-lane entry of a two-lane
    ring), in its RightOfWay element, and an exit a second lane that leaves the inner ring lane; returns (path,
    the entry lane's id, the exit lane's id) then."""
    import lanelet2
    from lanelet2.core import Lanelet, LineString3d, Point3d, RightOfWay

    projector = map_projector()
    m = lanelet2.io.load(str(source), projector)
    ring_ids = ring_lanelet_ids(m)
    ids = iter(range(10**7, 10**8))
    centre = np.mean([[p.x, p.y] for k in ring_ids for p in m.laneletLayer[k].centerline], axis=0)
    inner_points: dict[int, Point3d] = {}  # one inner point per ring bound point, shared round the cycle

    def inner(p, width):
        if p.id not in inner_points:
            q = np.array([p.x, p.y])
            q = q + (centre - q) / np.linalg.norm(centre - q) * width
            inner_points[p.id] = Point3d(next(ids), float(q[0]), float(q[1]), 0.0)
        return inner_points[p.id]

    for k in ring_ids:
        ll = m.laneletLayer[k]
        width = float(np.mean([np.hypot(a.x - b.x, a.y - b.y) for a, b in zip(ll.leftBound, ll.rightBound)]))
        left = np.array([[p.x, p.y] for p in ll.leftBound])
        right = np.array([[p.x, p.y] for p in ll.rightBound])
        inner_bound = (
            ll.leftBound
            if np.linalg.norm(left - centre, axis=1).mean() < np.linalg.norm(right - centre, axis=1).mean()
            else ll.rightBound
        )
        shared = m.lineStringLayer[inner_bound.id]
        offset = LineString3d(next(ids), [inner(p, width) for p in shared], _line_attrs("dashed"))
        attrs = _road()
        pair = (offset, shared) if inner_bound.id == ll.leftBound.id else (shared, offset)
        m.add(Lanelet(next(ids), *pair, attrs))
    if not entry_lane:
        lanelet2.io.write(str(target), m, projector)
        return target
    reg = min((r for r in m.regulatoryElementLayer if isinstance(r, RightOfWay)), key=lambda r: r.id)
    entry = m.laneletLayer[reg.yieldLanelets()[0].id]
    shared = m.lineStringLayer[entry.leftBound.id]  # ends where the inner ring lane's outer bound starts
    assert shared[-1].id in inner_points, "the entry's left bound must end on the ring's inner bound"
    side = np.array([[p.x, p.y] for p in entry.leftBound]) - np.array([[p.x, p.y] for p in entry.rightBound])
    points = [Point3d(next(ids), float(p.x + d[0]), float(p.y + d[1]), 0.0) for p, d in zip(shared, side)]
    points[-1] = inner_points[shared[-1].id]  # the inner ring lane's inner bound starts there
    bound = LineString3d(next(ids), points, _line_attrs("dashed"))
    attrs = _road()
    second = Lanelet(next(ids), bound, shared, attrs)
    reg.addYieldLanelet(second)
    second.addRegulatoryElement(reg)
    m.add(second)
    # A two-lane exit too: beside the first exit lanelet off the ring, a lanelet that follows the inner ring lane.
    ring_set = set(ring_ids)
    exit_lanelet = min(
        (
            m.laneletLayer[f.id]
            for k in ring_ids
            for f in _routing(m).following(m.laneletLayer[k])
            if f.id not in ring_set
        ),
        key=lambda ll: ll.id,
    )
    shared = m.lineStringLayer[exit_lanelet.leftBound.id]  # starts where the inner ring lane's outer bound ends
    assert shared[0].id in inner_points, "the exit's left bound must start on the ring's inner bound"
    side = np.array([[p.x, p.y] for p in exit_lanelet.leftBound]) - np.array(
        [[p.x, p.y] for p in exit_lanelet.rightBound]
    )
    points = [Point3d(next(ids), float(p.x + d[0]), float(p.y + d[1]), 0.0) for p, d in zip(shared, side)]
    points[0] = inner_points[shared[0].id]
    exit_lane = Lanelet(
        next(ids),
        LineString3d(next(ids), points, _line_attrs("dashed")),
        shared,
        _road(),
    )
    m.add(exit_lane)
    lanelet2.io.write(str(target), m, projector)
    return target, second.id, exit_lane.id


def _routing(m):
    import lanelet2

    rules = lanelet2.traffic_rules.create(
        lanelet2.traffic_rules.Locations.Germany, lanelet2.traffic_rules.Participants.Vehicle
    )
    return lanelet2.routing.RoutingGraph(m, rules)


def test_a_two_lane_ring_is_driven_as_the_lane_its_roads_join(maps, tmp_path):
    path = _with_inner_ring_lane(maps["train"], tmp_path / "two_lane_ring.osm")
    loaded, train = _read_beside_train(path, maps)
    (line,) = loaded.map_notes
    assert line.startswith("ring lanelets 1000") and "another lane of the ring" in line
    leg = _legs_by_stop_line(train, loaded)
    assert [len(r.conflicts) for r in loaded.routes] == [
        len(train.route(leg[r.entry], leg[r.exit]).conflicts) for r in loaded.routes
    ]
    _drives(path, loaded)


def _with_slip_lane(source, target):
    """``source``'s map with a slip lane: a lanelet from the end of leg 0's approach (where its entry lanelet
    begins) straight to the start of another leg's exit lanelet, never entering the ring. Returns the path and
    the slip lane's id."""
    import lanelet2
    from lanelet2.core import Lanelet, LineString3d, RightOfWay

    projector = map_projector()
    m = lanelet2.io.load(str(source), projector)
    rules = lanelet2.traffic_rules.create(
        lanelet2.traffic_rules.Locations.Germany, lanelet2.traffic_rules.Participants.Vehicle
    )
    graph = lanelet2.routing.RoutingGraph(m, rules)
    ring = set(ring_lanelet_ids(m))
    regs = sorted((r for r in m.regulatoryElementLayer if isinstance(r, RightOfWay)), key=lambda r: r.id)
    approach = m.laneletLayer[graph.previous(regs[0].yieldLanelets()[0])[0].id]
    own_exit = [f for r in ring for f in graph.following(m.laneletLayer[r]) if f.id not in ring]
    curves = sorted(own_exit, key=lambda ll: ll.id)
    exit_lane = m.laneletLayer[graph.following(curves[-1])[0].id]  # the lanelet after some exit curve
    ids = iter(range(10**7, 10**8))
    bound = lambda a, b: LineString3d(next(ids), [m.pointLayer[a.id], m.pointLayer[b.id]], _line_attrs("solid"))
    attrs = _road()
    slip = Lanelet(
        next(ids),
        bound(approach.leftBound[-1], exit_lane.leftBound[0]),
        bound(approach.rightBound[-1], exit_lane.rightBound[0]),
        attrs,
    )
    m.add(slip)
    lanelet2.io.write(str(target), m, projector)
    return target, slip.id


def test_a_slip_lane_is_no_route_and_is_named(maps, tmp_path):
    path, slip = _with_slip_lane(maps["train"], tmp_path / "slip.osm")
    loaded, _train = _read_beside_train(path, maps)
    (line,) = loaded.map_notes
    assert line.startswith(f"lanelet {slip}: branches off the approach of entry ") and "a slip lane" in line
    _drives(path, loaded)


def _with_exit_only_leg(source, target, length=25.0):
    """``source``'s map with a road leaving the ring where no leg is (an exit-only leg): a straight lanelet from
    the end of the ring lanelet farthest round the ring from every yield line, outwards. Returns the path and its
    id."""
    import lanelet2
    from lanelet2.core import Lanelet, LineString3d, Point3d, RightOfWay

    projector = map_projector()
    m = lanelet2.io.load(str(source), projector)
    ring = [m.laneletLayer[k] for k in ring_lanelet_ids(m)]
    xy = lambda p: np.array([p.x, p.y])
    centre = np.mean([xy(p) for ll in ring for p in ll.centerline], axis=0)
    angle = lambda q: np.arctan2(*(q - centre)[::-1])
    stops = [
        np.mean([xy(p) for p in r.stopLine], axis=0) for r in m.regulatoryElementLayer if isinstance(r, RightOfWay)
    ]
    gap = lambda a, b: abs((a - b + np.pi) % (2 * np.pi) - np.pi)
    far = max(ring, key=lambda ll: min(gap(angle(xy(ll.centerline[-1])), angle(q)) for q in stops))
    # It follows the ring lanelet: its bounds start where the ring lanelet's end, then turn outwards, its left
    # bound ending on its left (the map is y-up: left is outward turned counter-clockwise).
    left, right = m.pointLayer[far.leftBound[-1].id], m.pointLayer[far.rightBound[-1].id]
    middle = (xy(left) + xy(right)) / 2
    outward = (middle - centre) / np.linalg.norm(middle - centre)
    half = np.array([-outward[1], outward[0]]) * np.linalg.norm(xy(left) - xy(right)) / 2
    ids = iter(range(10**7, 10**8))
    point = lambda q: Point3d(next(ids), float(q[0]), float(q[1]), 0.0)
    bound = lambda a, q: LineString3d(next(ids), [a, point(q)], _line_attrs("solid"))
    road = Lanelet(
        next(ids),
        bound(left, middle + outward * length + half),
        bound(right, middle + outward * length - half),
        _road(),
    )
    m.add(road)
    lanelet2.io.write(str(target), m, projector)
    return target, road.id


def test_an_exit_only_leg_is_left_out_by_name(maps, tmp_path):
    path, road = _with_exit_only_leg(maps["train"], tmp_path / "exit_only.osm")
    loaded, _train = _read_beside_train(path, maps)
    (line,) = loaded.map_notes
    assert line == f"exit lanelet {road}: no entry lies nearer to it than to another exit (an exit-only leg)"
    _drives(path, loaded)


def test_a_two_lane_entry_and_exit_of_a_two_lane_ring_drive_its_outer_lane(maps, tmp_path):
    path, second, exit_lane = _with_inner_ring_lane(maps["train"], tmp_path / "two_lanes.osm", entry_lane=True)
    m = lanelet2.io.load(str(path), map_projector())
    graph = _routing(m)
    joins = {f.id for f in graph.following(m.laneletLayer[second])}  # the entry's second lane joins the inner lane,
    leaves = {f.id for f in graph.previous(m.laneletLayer[exit_lane])}  # the exit's leaves it
    assert joins and leaves and not (joins | leaves) & set(ring_lanelet_ids(m))
    loaded, _train = _read_beside_train(path, maps)
    ring_line, lane_line = sorted(loaded.map_notes)
    assert ring_line.startswith("ring lanelets 1000") and "another lane of the ring" in ring_line
    assert lane_line.startswith(f"yielding lanelet {second} of RightOfWay") and "another lane of the entry" in lane_line
    _drives(path, loaded)


def test_long_roads_are_cut_at_the_roundabout_edge(tmp_path):
    """A leg whose approach and exit run on for 150 m: its routes keep ``map_road_length`` of road before the
    yield line and after the ring, and say so; the other legs' shorter roads are kept whole."""
    data = yaml.safe_load((CONFIG_DIR / "scenarios" / "train.yaml").read_text())
    data["entries"][0].update(approach_length=150.0, exit_length=150.0)
    long_roads = make_scenario(load_scenario_config_from(data, tmp_path))
    osm = export_lanelet_map(long_roads, tmp_path / "long.osm")
    levels = data["levels"]
    (tmp_path / "cut.yaml").write_text(
        yaml.safe_dump({"name": "cut", "map": "long.osm", "levels": levels, "map_road_length": 60.0})
    )
    cut = make_scenario(tmp_path / "cut.yaml")
    leg = _legs_by_stop_line(long_roads, cut)
    entry = next(k for k, original in leg.items() if original == 0)
    route = long_roads.route(0, 1)
    (entry_line, exit_line) = sorted(cut.map_notes)
    off = lambda line: float(line.rsplit("(", 1)[1].split()[0])
    assert entry_line.startswith(f"entry {entry}: its road cut to the last 60 m before its yield line (")
    assert off(entry_line) == pytest.approx(route.stop_s - 60.0, abs=1.0)
    assert exit_line.startswith(f"exit {entry}: its road cut to the first 60 m after the ring (")
    back = long_roads.route(1, 0)
    assert off(exit_line) == pytest.approx(back.length - back.diverge_s - 60.0, abs=1.0)
    for route in cut.routes:
        original = long_roads.route(leg[route.entry], leg[route.exit])
        before = 60.0 if route.entry == entry else original.stop_s
        after = 60.0 if route.exit == entry else original.length - original.diverge_s
        assert route.stop_s == pytest.approx(before, abs=0.3)
        assert route.length - route.diverge_s == pytest.approx(after, abs=0.3)
        assert route.diverge_s - route.stop_s == pytest.approx(original.diverge_s - original.stop_s, abs=0.4)
    # A bare map gets configs/map_defaults.yaml's 80 m.
    assert {round(r.stop_s) for r in make_scenario(str(osm)).routes if r.entry == entry} == {80}
    _drives(tmp_path / "cut.yaml", cut)
