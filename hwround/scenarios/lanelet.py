"""Roundabouts from lanelet2 maps (the INTERACTION dataset's OSM files), and the project's roundabouts as maps.

Reading a map (:func:`load_lanelet_roundabout`) fills the same :class:`~hwround.scenarios.roundabout.Roundabout`
the circular scenarios build, so traffic, the task, the observation and the protocol run on it unchanged:

* **lanes**: one :class:`~hwround.scenarios.geometry.Polyline` lane per lanelet on a route, its centre line from
  the lanelet's bounds, its width their mean distance; lanelets meet at a node where the routing graph says one
  follows another, so the routes are paths of the :class:`~hwround.scenarios.roundabout.LaneGraph`;
* **the ring**: the routing graph's largest cycle of lanelets; of a multi-lane ring (cycles side by side), the one
  the most roads join and leave, the others named;
* **legs**: one per ``RightOfWay`` regulatory element whose yielding lanelets reach the ring within
  ``ENTRY_REACH`` (others belong to another junction), numbered by the angle of its stop line around the ring's
  centre (counter-clockwise from east in the map); of several yielding lanelets, the one with the longest road
  before it. Each entry joins the exit whose far end lies at the angle nearest its own; a leg keeps the entry of
  the longest approach (a second entry road is named), an exit no entry joins is named (an exit-only leg);
* **routes** go from each entry through its yield lanelet (so round the ring, not along a slip lane, which is
  named) to each exit; ``map_road_length`` cuts them at the roundabout's edge, ``map_min_road`` extends a stub
  of an approach straight back;
* **yield lines**: where each lane's centre line crosses the element's ``ref_line`` (stop line), which real maps
  may draw as a long curve; without one, the end of its yielding lanelet;
* **conflict zones**: the outline of the element's right-of-way lanelets (those whose traffic the entry yields
  to) as a :class:`~hwround.scenarios.roundabout.PolygonZone`; a circulating route conflicts with a leg where it
  runs through that outline, the entering route from its yield line to where it joins the ring.

What the reader left out, cut or extended is named in :attr:`Roundabout.map_notes` (``hwround validate map.osm``
prints it): the simulator drives one lane per entry, ring and exit.

Frames: maps are y-up (east, north), the project's world is highway-env's y-down screen frame, so every point is
mirrored (y -> -y) on the way in and out, as the circular scenarios are after their design.
Maps are projected as INTERACTION's are: ``UtmProjector(Origin(0, 0))``.

Writing a map (:func:`export_lanelet_map`) turns a built roundabout into a lanelet2 map of the same kind (lanelets
sharing their end points where they follow each other, ``RightOfWay`` elements with stop lines), which is how the
tests make maps without the dataset, and how a user takes a synthetic roundabout into lanelet2 tools.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path as FilePath

import numpy as np

from hwround.config.schema import ScenarioConfig
from hwround.scenarios.geometry import Path, Polyline, first_crossing
from hwround.scenarios.roundabout import (
    ConflictSpan,
    GeometryError,
    LaneGraph,
    LanePiece,
    PolygonZone,
    Roundabout,
    Route,
    StopLine,
    conflict_span,
    shortest_path,
)

_MIRROR = np.array([1.0, -1.0])
#: Points each bound is resampled to when a lanelet's centre line and width are computed from its bounds.
BOUND_SAMPLES = 50
#: Spacing (m) of a lane's centre-line vertices, and the smoothing passes over them (see _smooth_centerline).
CENTERLINE_SPACING = 1.0
SMOOTHING_PASSES = 3
#: Spacing of the exported bounds' points.
EXPORT_SPACING = 1.0
#: A road within this (m) of a length limit is not cut or extended (a map read back gives train's 50 m as 49.99).
LENGTH_TOLERANCE = 0.5
#: A yielding lanelet is an entry of the roundabout only if the ring lies within this (m) of its end; others
#: belong to another junction of the map (an all-way stop down the road).
ENTRY_REACH = 30.0
#: A circulating route runs through a zone only if it stays on the ring this far past the zone's end.
ZONE_CLEARANCE = 0.05


def _lanelet2():
    try:
        import lanelet2
        import lanelet2.core
        import lanelet2.io
        import lanelet2.projection
        import lanelet2.routing
        import lanelet2.traffic_rules
    except ImportError as err:  # pragma: no cover - lanelet2 is a dependency of the maps extra
        raise ImportError("reading lanelet2 maps needs the lanelet2 package: pip install 'hwround[maps]'") from err
    return lanelet2


def map_projector():
    """The projection of INTERACTION's maps (latitude / longitude about (0, 0) to metres), for reading and writing."""
    ll2 = _lanelet2()
    return ll2.projection.UtmProjector(ll2.io.Origin(0.0, 0.0))


def _resample(points: np.ndarray, n: int) -> np.ndarray:
    """``n`` points evenly spaced in arc length along the polyline ``points`` (m, 2)."""
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])
    t = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(t, s, points[:, 0]), np.interp(t, s, points[:, 1])], axis=1)


def _smooth_centerline(points: np.ndarray) -> np.ndarray:
    """A lane's centre line for driving: resampled every ~``CENTERLINE_SPACING`` m, then its inner points
    averaged with their neighbours (``SMOOTHING_PASSES`` passes of [1, 2, 1] / 4), its ends kept where the lanes
    meet. Map bounds are polylines with vertices a metre or so apart, and a lanelet that merges ends as wide as
    the ring: the raw midpoints bend at every vertex and at that flare, which the drivers read as curves of a few
    metres' radius (and slow to a walk for)."""
    length = float(np.hypot(*np.diff(points, axis=0).T).sum())
    out = _resample(points, max(2, int(round(length / CENTERLINE_SPACING)) + 1))
    for _ in range(SMOOTHING_PASSES if len(out) > 2 else 0):
        out[1:-1] = (out[:-2] + 2 * out[1:-1] + out[2:]) / 4
    return out


def _world(line) -> np.ndarray:
    """A lanelet2 line string's points in the world frame (mirrored)."""
    return np.array([[p.x, p.y] for p in line]) * _MIRROR


def _strongly_connected(successors: dict[int, list[int]]) -> list[list[int]]:
    """Tarjan's strongly connected components of a directed graph (iterative)."""
    index: dict[int, int] = {}
    low: dict[int, int] = {}
    on_stack: set[int] = set()
    stack: list[int] = []
    out: list[list[int]] = []
    counter = 0
    for root in successors:
        if root in index:
            continue
        work = [(root, iter(successors[root]))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    comp = []
                    while True:
                        top = stack.pop()
                        on_stack.discard(top)
                        comp.append(top)
                        if top == node:
                            break
                    out.append(comp)
            elif child not in index:
                index[child] = low[child] = counter
                counter += 1
                stack.append(child)
                on_stack.add(child)
                work.append((child, iter(successors[child])))
            elif child in on_stack:
                low[node] = min(low[node], index[child])
    return out


class _MapGraph:
    """The lanelets of a map with their world-frame geometry and who follows whom (lanelet ids)."""

    def __init__(self, lanelet_map) -> None:
        ll2 = _lanelet2()
        rules = ll2.traffic_rules.create(ll2.traffic_rules.Locations.Germany, ll2.traffic_rules.Participants.Vehicle)
        graph = ll2.routing.RoutingGraph(lanelet_map, rules)
        self.lanelets = {ll.id: ll for ll in lanelet_map.laneletLayer}
        self.successors = {i: [f.id for f in graph.following(ll, False)] for i, ll in self.lanelets.items()}
        # Lanelets side by side (sharing a bound, a lane change allowed or not).
        self.beside: dict[int, list[int]] = {}
        for i, ll in self.lanelets.items():
            sides = (graph.left(ll), graph.right(ll), graph.adjacentLeft(ll), graph.adjacentRight(ll))
            self.beside[i] = sorted({x.id for x in sides if x is not None})
        self.predecessors: dict[int, list[int]] = {i: [] for i in self.lanelets}
        for i, nxt in self.successors.items():
            for j in nxt:
                self.predecessors[j].append(i)
        self.centerline: dict[int, np.ndarray] = {}
        self.width: dict[int, float] = {}
        self.outline: dict[int, np.ndarray] = {}
        for i, ll in self.lanelets.items():
            left = _resample(_world(ll.leftBound), BOUND_SAMPLES)
            right = _resample(_world(ll.rightBound), BOUND_SAMPLES)
            self.centerline[i] = _smooth_centerline((left + right) / 2)
            self.width[i] = float(np.mean(np.hypot(*(left - right).T)))
            self.outline[i] = np.concatenate([left, right[::-1]])

    def ring_lanes(self) -> list[list[int]]:
        """The ring's lanes: the largest cycle of lanelets and every cycle side by side with it, directly or
        through another (concentric lanes joined by lane changes); one list when the ring has one lane."""
        cycles = [c for c in _strongly_connected(self.successors) if len(c) > 1]
        if not cycles:
            raise GeometryError("the map has no circulatory roadway: no lanelets follow one another in a cycle")
        lanes = [max(cycles, key=len)]
        members = set(lanes[0])
        grown = True
        while grown:
            grown = False
            for c in cycles:
                if c not in lanes and any(j in members for k in c for j in self.beside[k]):
                    lanes.append(c)
                    members |= set(c)
                    grown = True
        return lanes

    def ring(self) -> list[int]:
        """The lanelets of the ring's driven lane, in driving order: of a one-lane ring, its cycle; of a
        multi-lane ring, the lane the most roads join and leave (the outer lane of a roundabout whose entries and
        exits join the outer lane; :meth:`ring_lanes` names the others)."""
        lanes = self.ring_lanes()
        every = {k for lane in lanes for k in lane}

        def roads(lane: list[int]) -> tuple[int, int]:
            joined = sum(any(p not in every for p in self.predecessors[k]) for k in lane)
            left = sum(any(j not in every for j in self.successors[k]) for k in lane)
            return joined + left, len(lane)

        members = set(max(lanes, key=lambda lane: roads(list(lane))))
        order = [min(members)]
        while len(order) < len(members):
            nxt = [j for j in self.successors[order[-1]] if j in members and j not in order]
            if not nxt:
                break
            order.append(nxt[0])
        return order

    def upstream_source(self, lanelet: int, ring: set[int]) -> int:
        """The first lanelet of the chain of predecessors of ``lanelet`` that stays off the ring."""
        seen = {lanelet}
        while True:
            prev = [p for p in self.predecessors[lanelet] if p not in ring and p not in seen]
            if not prev:
                return lanelet
            lanelet = prev[0]
            seen.add(lanelet)

    def downstream_sinks(self, ring: set[int]) -> list[int]:
        """Dead-end lanelets reached from the ring without coming back to it, one per branch leaving it."""
        sinks = []
        for r in ring:
            for start in self.successors[r]:
                if start in ring:
                    continue
                lanelet, seen = start, {start}
                while nxt := [j for j in self.successors[lanelet] if j not in ring and j not in seen]:
                    lanelet = nxt[0]
                    seen.add(lanelet)
                if not self.successors[lanelet]:
                    sinks.append(lanelet)
        return sorted(set(sinks))


def ring_lanelet_ids(lanelet_map) -> list[int]:
    """The ids of the lanelets the reader takes as the ring of a loaded lanelet2 map, in driving order."""
    return _MapGraph(lanelet_map).ring()


def _circle_center(points: np.ndarray) -> np.ndarray:
    """Centre of the circle that fits ``points`` (n, 2) best (Kasa's algebraic least squares:
    x^2 + y^2 + D x + E y + F = 0, centre (-D/2, -E/2)); a stadium's ring gets the centre of its straights."""
    a = np.column_stack([points, np.ones(len(points))])
    d, e, _ = np.linalg.lstsq(a, -(points**2).sum(axis=1), rcond=None)[0]
    return np.array([-d / 2, -e / 2])


def _angle(center: np.ndarray, point: np.ndarray) -> float:
    """Map angle (counter-clockwise from east, the world's y mirrored) of ``point`` seen from ``center``."""
    d = point - center
    return math.atan2(-d[1], d[0]) % (2 * math.pi)


def check_osm_document(path: FilePath) -> None:
    """Refuse a file that is no OSM XML document (empty, not XML, another XML) before lanelet2 reads it: its
    own error ("No document element found") names neither the file nor the cause."""
    import xml.etree.ElementTree as ET

    if path.stat().st_size == 0:
        raise GeometryError(f"{path} is empty; allowed: a lanelet2 map in OSM XML (<osm> with nodes, ways, relations)")
    try:
        root = next(ET.iterparse(path, events=("start",)))[1]
    except (ET.ParseError, StopIteration) as err:
        raise GeometryError(f"{path} is not an OSM XML map: not XML ({err})") from None
    if root.tag != "osm":
        raise GeometryError(f"{path} is not an OSM XML map: its root element is <{root.tag}>, not <osm>")


def load_lanelet_roundabout(path: str | FilePath, config: ScenarioConfig) -> Roundabout:
    """Read the roundabout of the lanelet2 map at ``path``; ``config`` gives its name, traffic levels and time
    limit. Raises :class:`GeometryError` naming what the map lacks (a ring, yield elements, paired exits)."""
    path = FilePath(path)
    if not path.is_file():
        raise FileNotFoundError(f"map file not found: {path}")
    lanelet_map = _read_map(path)
    g = _MapGraph(lanelet_map)
    ring_order = g.ring()
    ring = set(ring_order)
    other_lanes = [lane for lane in g.ring_lanes() if not ring & set(lane)]
    center = _circle_center(np.concatenate([g.centerline[i] for i in ring_order]))

    entries = []  # (angle, source lanelet, yield lanelet, stop line points, right-of-way lanelets)
    left_out: list[str] = [  # what the roundabout leaves out of the map, by name
        f"ring lanelets {', '.join(map(str, sorted(lane)))}: another lane of the ring (a multi-lane ring is driven "
        f"as the lane its roads join, lanelets {', '.join(map(str, sorted(ring)))})"
        for lane in other_lanes
    ]
    for reg in lanelet_map.regulatoryElementLayer:
        entry = _entry_of(g, reg, ring, other_lanes, center, left_out)
        if entry is not None:
            entries.append(entry)
    if len(entries) < 2:
        raise GeometryError(
            f"{path}: {len(entries)} RightOfWay element(s) with a yielding lanelet off the ring; a roundabout needs 2+"
        )
    entries.sort(key=lambda e: e[0])
    entries, exits, grouped_out = _group_legs(g, center, entries, g.downstream_sinks(ring), path)
    left_out += grouped_out

    routes_lanelets, lane_graph_ids = _routes_lanelets(g, entries, exits, path)
    off_ring = sorted(key for key, seq in routes_lanelets.items() if not ring & set(seq))
    if off_ring:  # e.g. a spiral ring: its roads drive lanelets of no cycle, the driven lane is a cycle none uses
        i, j = off_ring[0]
        raise GeometryError(
            f"{path}: {len(off_ring)} of {len(routes_lanelets)} routes (the first: entry {i} to exit {j}, lanelets "
            f"{', '.join(map(str, routes_lanelets[i, j][:8]))}, ...) drive no lanelet of the ring lane read as the "
            f"driven one (lanelets {', '.join(map(str, sorted(ring)[:8]))}, ...): a ring whose roads join lanes that "
            "are not closed cycles (e.g. a spiral design) is not supported yet"
        )
    if config.map_road_length is not None or config.map_min_road is not None:
        routes_lanelets, cuts = _cut_roads(
            g, routes_lanelets, entries, ring, config.map_road_length, config.map_min_road
        )
        left_out += cuts
        lane_graph_ids = list(dict.fromkeys(k for seq in routes_lanelets.values() for k in seq))
    left_out += _side_roads(g, routes_lanelets, ring)

    lanes = _lanes(g, lane_graph_ids, ring, routes_lanelets, exits)
    index_of = {lid: k for k, lid in enumerate(lane_graph_ids)}
    graph = LaneGraph(lanes)
    zones = tuple(_zone(i, g, e[4], ring_order) for i, e in enumerate(entries))
    stop_lines: list[StopLine] = []
    routes: list[Route] = []
    for i, entry in enumerate(entries):
        for j in range(len(exits)):
            seq = graph.path(index_of[routes_lanelets[i, j][0]], index_of[routes_lanelets[i, j][-1]])
            routes.append(_route(len(routes), i, j, seq, lanes, entry[3], zones, path))
        stop_lines.append(_stop_line(i, routes[-1], lanes, entry[3]))
    if config.time_limit_speed is not None:
        longest = max(r.length for r in routes if r.entry != r.exit)
        config = replace(config, time_limit=float(math.ceil(longest / config.time_limit_speed)))
    ring_pts = np.concatenate([g.outline[k] for k in ring_order])
    radii = np.hypot(*(ring_pts - center).T)
    return Roundabout(
        name=config.name,
        config=config,
        lanes=tuple(lanes),
        routes=tuple(routes),
        stop_lines=tuple(stop_lines),
        conflict_zones=zones,
        ring_centers=(center,),
        outer_radius=float(radii.max()),
        inner_radius=float(radii.min()),
        levels=dict(config.levels),
        map_notes=tuple(left_out),
    )


def _read_map(path: FilePath):
    """The lanelet2 map at ``path`` (checked as an OSM document first), or a GeometryError naming the parser's
    complaint."""
    check_osm_document(path)
    ll2 = _lanelet2()
    try:
        return ll2.io.load(str(path), map_projector())
    except RuntimeError as err:  # lanelet2's parser: a relation naming members the map lacks, a broken element
        first = str(err).strip().splitlines()[0][:300] if str(err).strip() else type(err).__name__
        raise GeometryError(f"{path} is not a map lanelet2 can read: {first}") from None


def _entry_of(g: _MapGraph, reg, ring: set[int], other_lanes: list, center: np.ndarray, left_out: list[str]):
    """The entry a regulatory element makes — (angle, source lanelet, yield lanelet, stop line points,
    right-of-way lanelets) — or None (not a RightOfWay, none of its yielding lanelets off the ring, or one that
    does not lead into the ring: named in ``left_out``, as the entry's other lanes are)."""
    ll2 = _lanelet2()
    if not isinstance(reg, ll2.core.RightOfWay):
        return None
    yielding = [ll.id for ll in reg.yieldLanelets() if ll.id in g.lanelets and ll.id not in ring]
    if not yielding:
        return None
    reach = {k: _road_to_ring(g, k, ring) for k in yielding}
    if min(reach.values()) > ENTRY_REACH:
        other = {k for lane in other_lanes for k in lane}
        where = (
            "they join another lane of the ring"
            if any(j in other for k in yielding for j in g.successors[k])
            else "another junction of the map"
        )
        left_out.append(
            f"RightOfWay {reg.id}: its yielding lanelets do not lead into the ring within {ENTRY_REACH:g} m ({where})"
        )
        return None
    # One lane per entry: the yielding lanelet with the longest road before it (the others named).
    y = max((k for k in yielding if reach[k] <= ENTRY_REACH), key=lambda k: _road_before(g, k, ring))
    for k in yielding:
        if k != y:
            left_out.append(
                f"yielding lanelet {k} of RightOfWay {reg.id}: another lane of the entry of lanelet {y} "
                "(one lane per entry is driven)"
            )
    stop = _world(reg.stopLine) if reg.stopLine is not None else None
    if stop is None:
        end = g.outline[y]
        stop = np.stack([end[BOUND_SAMPLES - 1], end[BOUND_SAMPLES]])  # the ends of its left and right bounds
    # Of a multi-lane ring, right-of-way lanelets on another lane stand for the driven lane's beside them.
    named = [ll.id for ll in reg.rightOfWayLanelets() if ll.id in g.lanelets]
    priority = list(dict.fromkeys(k for n in named for k in [n, *g.beside[n]] if k in ring))
    return (_angle(center, stop.mean(axis=0)), g.upstream_source(y, ring), y, stop, priority)


def _routes_lanelets(g: _MapGraph, entries: list, exits: list[int], path) -> tuple[dict, list[int]]:
    """The lanelets of the route from every entry to every exit (through the entry's yield lanelet, so through the
    ring: a slip lane from the approach to an exit is shorter), and every lanelet they drive, in order."""
    routes_lanelets = {}
    lane_graph_ids: list[int] = []
    for i, entry in enumerate(entries):
        for j, sink in enumerate(exits):
            head = shortest_path(g.successors, entry[1], entry[2])
            tail = shortest_path(g.successors, entry[2], sink)
            if head is None or tail is None:
                raise GeometryError(f"{path}: no lanelets lead from entry {i} (lanelet {entry[1]}) to exit {j}")
            seq = tuple(head) + tuple(tail[1:])
            routes_lanelets[i, j] = seq
            lane_graph_ids += [k for k in seq if k not in lane_graph_ids]
    return routes_lanelets, lane_graph_ids


def _group_legs(g: _MapGraph, center: np.ndarray, entries: list, sinks: list[int], path) -> tuple[list, list, list]:
    """Legs by position: each entry joins the exit whose far end lies at the angle nearest its own far end; each
    exit so joined makes one leg with the entry of the longest approach (the road; a second entry road of a leg,
    often a stub of a few metres, is left out), an exit no entry joins is left out (an exit-only leg, or a second
    exit of a leg). One lane per leg is what the simulator drives; what is left out is named.

    Returns the kept entries (in the order given), their exits, and the left-out lines."""
    if not sinks:
        raise GeometryError(f"{path}: no lanelets lead away from the ring: the map has no exits")
    gap = lambda a, b: abs((a - b + math.pi) % (2 * math.pi) - math.pi)
    far_exit = {k: _angle(center, g.centerline[k][-1]) for k in sinks}
    joined: dict[int, list[int]] = {}
    for n, entry in enumerate(entries):
        far = _angle(center, g.centerline[entry[1]][0])
        joined.setdefault(min(sinks, key=lambda k: gap(far, far_exit[k])), []).append(n)
    kept, exits, left_out = [], [], []
    for n, entry in enumerate(entries):
        sink = next(k for k, members in joined.items() if n in members)
        best = max(joined[sink], key=lambda m: _approach_length(g, entries[m]))
        if n == best:
            kept.append(entry)
            exits.append(sink)
        else:
            left_out.append(
                f"entry lanelet {entry[2]}: a second entry road of the leg of entry lanelet {entries[best][2]} "
                f"(its approach {_approach_length(g, entry):.1f} m against {_approach_length(g, entries[best]):.1f} m)"
            )
    for sink in sinks:
        if sink not in joined:
            left_out.append(f"exit lanelet {sink}: no entry lies nearer to it than to another exit (an exit-only leg)")
    if len(kept) < 2:
        raise GeometryError(f"{path}: {len(kept)} leg(s) with an entry and an exit; a roundabout needs 2+")
    return kept, exits, left_out


def _approach_length(g: _MapGraph, entry) -> float:
    """Metres of road from an entry's upstream source to the end of its yielding lanelet."""
    source, lanelet = entry[1], entry[2]
    seq = shortest_path(g.successors, source, lanelet) or (lanelet,)
    return float(sum(_polyline_length(g.centerline[k]) for k in seq))


def _road_before(g: _MapGraph, lanelet: int, ring: set[int]) -> float:
    """Metres of road from ``lanelet``'s upstream source to its end."""
    return _approach_length(g, (None, g.upstream_source(lanelet, ring), lanelet))


def _road_to_ring(g: _MapGraph, lanelet: int, ring: set[int]) -> float:
    """Metres from the end of ``lanelet`` to the ring along the map's lanelets (inf: it does not get there)."""
    best = {lanelet: 0.0}
    queue = [lanelet]
    found = math.inf
    for node in queue:  # breadth first; the lanelets between a yield line and the ring are few
        for nxt in g.successors[node]:
            if nxt in ring:
                found = min(found, best[node])
            elif nxt not in best and best[node] <= ENTRY_REACH:
                best[nxt] = best[node] + _polyline_length(g.centerline[nxt])
                queue.append(nxt)
    return found


def _cut_roads(
    g: _MapGraph, routes: dict, entries: list, ring: set[int], keep: float | None, least: float | None
) -> tuple[dict, list[str]]:
    """Routes cut at the roundabout's edge: at most ``keep`` metres of road before each entry's yield line and
    after the ring on each exit, at least ``least`` before the line (a shorter approach extended straight back
    along its first heading); None: no limit. Whole lanelets beyond a cut are dropped, the one it falls in is
    shortened (its centre line from the cut on, in ``g``). Returns the routes and a line per road cut or
    extended."""
    out = dict(routes)
    notes = []
    for i, entry in enumerate(entries):
        head = [k for k in next(seq for (a, _), seq in routes.items() if a == i) if k not in ring]
        head = head[: head.index(entry[2]) + 1]
        approach = Path(tuple(Polyline(g.centerline[k]) for k in head))
        stop_s = yield_line_s(approach, entry[3])
        if keep is not None and stop_s > keep + LENGTH_TOLERANCE:
            dropped = _cut_front(g, head, stop_s - keep)
            notes.append(
                f"entry {i}: its road cut to the last {keep:g} m before its yield line ({stop_s - keep:.0f} m off)"
            )
            out = {key: tuple(k for k in seq if k not in dropped) if key[0] == i else seq for key, seq in out.items()}
        elif least is not None and stop_s < least - LENGTH_TOLERANCE:
            # A stub (the map's edge cuts the road): extended straight back along its first heading.
            points = g.centerline[head[0]]
            back = (points[0] - points[1]) / np.hypot(*(points[0] - points[1]))
            n = max(1, int(math.ceil((least - stop_s) / CENTERLINE_SPACING)))
            offsets = np.linspace(least - stop_s, 0.0, n + 1)[:-1]  # from the farthest back to a step before
            g.centerline[head[0]] = np.concatenate([points[0] + back * offsets[:, None], points])
            notes.append(
                f"entry {i}: its road extended {least - stop_s:.0f} m straight back from where the map's begins, "
                f"to {least:g} m before its yield line"
            )
    exits = sorted({key[1] for key in routes})
    for j in exits if keep is not None else []:
        assert keep is not None
        seq = next(seq for (_, b), seq in routes.items() if b == j)
        last_ring = max(n for n, k in enumerate(seq) if k in ring)
        tail = list(seq[last_ring + 1 :])
        extra = sum(_polyline_length(g.centerline[k]) for k in tail) - keep
        if extra > LENGTH_TOLERANCE:
            dropped = _cut_back(g, tail, extra)
            notes.append(f"exit {j}: its road cut to the first {keep:g} m after the ring ({extra:.0f} m off)")
            out = {key: tuple(k for k in seq if k not in dropped) if key[1] == j else seq for key, seq in out.items()}
    return out, notes


def _cut_front(g: _MapGraph, lanelets: list[int], length: float) -> set[int]:
    """Take ``length`` metres off the start of the chain ``lanelets``: the lanelets wholly within it are returned
    (to drop), the one it ends in keeps its centre line from there on."""
    dropped = set()
    for k in lanelets:
        own = _polyline_length(g.centerline[k])
        if length >= own - 1e-6 and k != lanelets[-1]:
            dropped.add(k)
            length -= own
            continue
        g.centerline[k] = _trim(g.centerline[k], length, own)
        break
    return dropped


def _cut_back(g: _MapGraph, lanelets: list[int], length: float) -> set[int]:
    """Take ``length`` metres off the end of the chain ``lanelets`` (as :func:`_cut_front`, from its end)."""
    dropped = set()
    for k in reversed(lanelets):
        own = _polyline_length(g.centerline[k])
        if length >= own - 1e-6 and k != lanelets[0]:
            dropped.add(k)
            length -= own
            continue
        g.centerline[k] = _trim(g.centerline[k], 0.0, own - length)
        break
    return dropped


def _trim(points: np.ndarray, start: float, end: float) -> np.ndarray:
    """The polyline ``points`` between arc lengths ``start`` and ``end`` (vertices kept, ends interpolated)."""
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])
    inside = (s > start + 1e-6) & (s < end - 1e-6)  # a vertex at a cut is the cut's end
    ends = [np.array([np.interp(x, s, points[:, 0]), np.interp(x, s, points[:, 1])]) for x in (start, end)]
    return np.concatenate([[ends[0]], points[inside], [ends[1]]])


def _side_roads(g: _MapGraph, routes: dict, ring: set[int]) -> list[str]:
    """Lanelets that branch off a route's approach but are on no route (slip lanes that bypass the ring, side
    roads), named: the simulator does not drive them."""
    driven = {k for seq in routes.values() for k in seq}
    found: dict[int, int] = {}  # branch lanelet -> the entry whose approach it leaves
    for (i, _), seq in sorted(routes.items()):
        for k in seq:
            if k in ring:
                break  # past the approach
            for branch in g.successors[k]:
                if branch not in driven:
                    found.setdefault(branch, i)
    return [
        f"lanelet {branch}: branches off the approach of entry {i} onto no route (a slip lane or a side road)"
        for branch, i in sorted(found.items())
    ]


def _lanes(g: _MapGraph, ids: list[int], ring: set[int], routes, exits: list[int]) -> list[LanePiece]:
    """One lane per lanelet; nodes shared where the routing graph makes one lanelet follow another."""
    parent = {("end", i): ("end", i) for i in ids} | {("start", i): ("start", i) for i in ids}

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for i in ids:
        for j in g.successors[i]:
            if j in ids:
                parent[find(("start", j))] = find(("end", i))
                for k in g.predecessors[j]:  # lanelets merging into j end at one node
                    if k in ids:
                        parent[find(("end", k))] = find(("end", i))
    names = {root: f"N{n}" for n, root in enumerate(dict.fromkeys(find(x) for x in parent))}
    leg_of: dict[int, int] = {}
    for (i, j), seq in routes.items():
        for k in seq:
            if k not in ring:
                on_entry_side = seq.index(k) < min(seq.index(r) for r in seq if r in ring)
                leg_of.setdefault(k, i if on_entry_side else j)
    lanes = []
    for n, i in enumerate(ids):
        lanes.append(
            LanePiece(
                n,
                names[find(("start", i))],
                names[find(("end", i))],
                Polyline(g.centerline[i]),
                g.width[i],
                _lane_kind(g, i, ring, exits),
                -1 if i in ring else leg_of[i],
            )
        )
    return lanes


def _lane_kind(g: _MapGraph, i: int, ring: set[int], exits: list[int]) -> str:
    """What lanelet ``i`` is to the roundabout: ring, entry_curve (into the ring), exit_curve (out of it), exit or
    approach."""
    if i in ring:
        return "ring"
    if any(j in ring for j in g.successors[i]):
        return "entry_curve"
    if any(p in ring for p in g.predecessors[i]):
        return "exit_curve"
    if i in exits or not any(j in ring for j in _downstream(g, i, ring)):
        return "exit"
    return "approach"


def _downstream(g: _MapGraph, i: int, ring: set[int]) -> set[int]:
    """Lanelets reached from ``i`` before the ring (the ring's first lanelet included)."""
    seen, queue = {i}, [i]
    for node in queue:
        if node in ring:
            continue
        for nxt in g.successors[node]:
            if nxt not in seen:
                seen.add(nxt)
                queue.append(nxt)
    return seen


def _zone(leg: int, g: _MapGraph, priority: list[int], ring_order: list[int]) -> PolygonZone:
    """The outline of a leg's right-of-way lanelets on the ring, joined in driving order."""
    if not priority:
        raise GeometryError(f"entry {leg}: its RightOfWay element names no right-of-way lanelet on the ring")
    # The run of consecutive ring lanelets they form (it may wrap past the ring's first lanelet); a second run,
    # if a map had one, is left out.
    where = {k: n for n, k in enumerate(ring_order)}
    named = set(priority)
    first = next((k for k in priority if ring_order[where[k] - 1] not in named), priority[0])
    ordered: list[int] = []
    while len(ordered) < len(named) and (k := ring_order[(where[first] + len(ordered)) % len(ring_order)]) in named:
        ordered.append(k)
    half = BOUND_SAMPLES
    left = np.concatenate([g.outline[k][:half] for k in ordered])
    right = np.concatenate([g.outline[k][half:][::-1] for k in ordered])
    return PolygonZone(leg, np.concatenate([left, right[::-1]]))


def _route(index, entry, exit_, seq, lanes, stop_points, zones, path) -> Route:
    segs = tuple(lanes[k].segment for k in seq)
    p = Path(segs)
    starts = np.concatenate([[0.0], np.cumsum([s.length for s in segs])[:-1]])
    kinds = [lanes[k].kind for k in seq]
    if "ring" not in kinds:
        raise GeometryError(f"{path}: the route from entry {entry} to exit {exit_} never joins the ring")
    first_ring = kinds.index("ring")
    last_ring = len(kinds) - 1 - kinds[::-1].index("ring")
    merge_s = float(starts[first_ring])
    diverge_s = float(starts[last_ring] + segs[last_ring].length)
    stop_s = yield_line_s(Path(segs[:first_ring]), stop_points) if first_ring else 0.0
    spans = [ConflictSpan(entry, stop_s, merge_s, True)]
    for zone in zones:
        if zone.leg == entry:
            continue
        span = conflict_span(p, zone, entering=False)
        if span is not None and span.s_start >= merge_s - 1.0 and span.s_end <= diverge_s - ZONE_CLEARANCE:
            spans.append(ConflictSpan(zone.leg, max(span.s_start, merge_s), span.s_end, False))
    return Route(
        index,
        entry,
        exit_,
        tuple(seq),
        starts,
        p,
        stop_s,
        merge_s,
        diverge_s,
        tuple(sorted(spans, key=lambda c: c.s_start)),
    )


def yield_line_s(approach: Path, stop_points: np.ndarray, spacing: float = 0.05) -> float:
    """Where a lane's yield line is: the arc length at which ``approach`` (the route up to the ring) crosses the
    stop line's polyline; if it never does, the arc length nearest the polyline. Not the polyline's mean point:
    real maps draw stop lines as long curves along the ring's edge (34 m, 8-9 points), whose mean lies metres off
    the lane."""
    crossing = first_crossing(approach, stop_points, spacing)
    if crossing is not None:
        return crossing
    s = np.linspace(0.0, approach.length, max(2, int(math.ceil(approach.length / spacing)) + 1))
    line = _resample(stop_points, max(2, int(math.ceil(_polyline_length(stop_points) / spacing)) + 1))
    d = np.hypot(*(approach.points(s)[:, None, :] - line[None]).transpose(2, 0, 1))
    return float(s[np.unravel_index(int(np.argmin(d)), d.shape)[0]])


def _polyline_length(points: np.ndarray) -> float:
    return float(np.hypot(*np.diff(points, axis=0).T).sum())


def _stop_line(leg: int, route: Route, lanes: list[LanePiece], stop_points: np.ndarray) -> StopLine:
    """The yield line across the entry lane where the route crosses the map's stop line: the route's point and
    heading there; as wide as the stop line, at most the lane's (mean) width (a curve along the ring's edge, or a
    line across several lanes, is drawn across this one)."""
    center = route.path.points(np.array([route.stop_s]))[0]
    heading = float(route.path.headings(np.array([route.stop_s]))[0])
    k = int(np.searchsorted(route.lane_starts, route.stop_s, side="right")) - 1
    width = min(_polyline_length(stop_points), float(lanes[route.lanes[max(k, 0)]].width))
    return StopLine(leg, center, heading, width)


# ------------------------------------------------------------------------------------------------- export


def export_lanelet_map(
    roundabout: Roundabout,
    path: str | FilePath,
    spacing: float = EXPORT_SPACING,
    stop_lines: Mapping[int, np.ndarray] | None = None,
) -> FilePath:
    """Write ``roundabout`` as a lanelet2 map at ``path`` (OSM XML, projected as INTERACTION's maps).

    Every lane becomes a lanelet whose bounds lie half its width either side of its centre line; lanes that meet at
    a node share that node's bound points (the ring's width where the ring passes), so lanelet2's routing graph
    links them. Each leg gets a ``RightOfWay`` element: its yield line as the stop line, the lane holding the yield
    line as the yielding lanelet, the ring lanes its conflict zone overlaps as the right-of-way lanelets.
    ``stop_lines`` (leg -> (k, 2) world-frame points) draws those legs' stop lines as other polylines, as real
    maps do (long curves along the ring's edge)."""
    ll2 = _lanelet2()
    core = ll2.core
    ids = iter(range(1, 10**9))
    to_map = lambda xy: np.asarray(xy, dtype=float) * _MIRROR

    def point(xy) -> object:
        return core.Point3d(next(ids), float(xy[0]), float(xy[1]), 0.0)

    pieces = _split_at_zones(roundabout)
    # The bound points at each node, from the ring lane there if there is one (merges take the ring's width).
    ends: dict[str, tuple[np.ndarray, float, float, int]] = {}
    for lane in pieces:
        for node, s in ((lane.start_node, 0.0), (lane.end_node, lane.segment.length)):
            if node not in ends or (lane.kind == "ring" and ends[node][3] != 1):
                xy = to_map(lane.segment.points(np.array([s]))[0])
                heading = -float(lane.segment.headings(np.array([s]))[0])
                ends[node] = (xy, heading, lane.width, int(lane.kind == "ring"))
    node_points = {}
    for node, (xy, heading, width, _) in ends.items():
        left = np.array([-math.sin(heading), math.cos(heading)]) * width / 2
        node_points[node] = (point(xy + left), point(xy - left))

    lanelets = []
    for lane in pieces:
        n = max(2, int(math.ceil(lane.segment.length / spacing)) + 1)
        along = np.linspace(0.0, lane.segment.length, n)
        xy = to_map(lane.segment.points(along))
        h = -lane.segment.headings(along)
        normal = np.stack([-np.sin(h), np.cos(h)], axis=1) * lane.width / 2
        start, end = node_points[lane.start_node], node_points[lane.end_node]
        left_points = [start[0], *(point(q) for q in (xy + normal)[1:-1]), end[0]]
        right_points = [start[1], *(point(q) for q in (xy - normal)[1:-1]), end[1]]
        bound = {"type": "line_thin", "subtype": "solid"}
        lanelets.append(
            core.Lanelet(
                next(ids),
                core.LineString3d(next(ids), left_points, core.AttributeMap(bound)),
                core.LineString3d(next(ids), right_points, core.AttributeMap(bound)),
                core.AttributeMap({"type": "lanelet", "subtype": "road", "location": "urban", "one_way": "yes"}),
            )
        )
    for stop in roundabout.stop_lines:
        holder = _lane_holding(roundabout, stop)
        zone = roundabout.conflict_zones[stop.leg]
        priority = [
            lanelets[lane.index]
            for lane in pieces
            # Two samples inside: the lane starting at the merge point touches the zone at one point only.
            if lane.kind == "ring" and zone.contains(lane.centerline(0.25)[0]).sum() >= 2
        ]
        drawn = (stop_lines or {}).get(stop.leg, stop.endpoints)
        line = core.LineString3d(next(ids), [point(q) for q in to_map(drawn)], core.AttributeMap({"type": "stop_line"}))
        reg = core.RightOfWay(
            next(ids),
            core.AttributeMap({"type": "regulatory_element", "subtype": "right_of_way"}),
            priority,
            [lanelets[next(p.index for p in pieces if p.leg == stop.leg and p.start_node == holder.start_node)]],
            line,
        )
        for ll in [*priority, reg.yieldLanelets()[0]]:
            ll.addRegulatoryElement(reg)
    path = FilePath(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ll2.io.write(str(path), core.createMapFromLanelets(lanelets), map_projector())
    return path


def _lane_holding(roundabout: Roundabout, stop: StopLine) -> LanePiece:
    """The lane of the leg's entry route that the yield line crosses."""
    route = roundabout.route(stop.leg, (stop.leg + 1) % roundabout.n_legs)
    k = int(np.searchsorted(route.lane_starts, route.stop_s, side="right")) - 1
    return roundabout.lanes[route.lanes[k]]


def _split_at_zones(roundabout: Roundabout, step: float = 0.1) -> list[LanePiece]:
    """The lanes, with each ring lane cut where a conflict zone begins or ends along it, so that a zone's
    right-of-way lanelets cover the zone and little more."""
    pieces: list[LanePiece] = []

    def add(lane: LanePiece, start: str, end: str, segment) -> None:
        pieces.append(LanePiece(len(pieces), start, end, segment, lane.width, lane.kind, lane.leg))

    for lane in roundabout.lanes:
        if lane.kind != "ring":
            add(lane, lane.start_node, lane.end_node, lane.segment)
            continue
        s = np.arange(0.0, lane.segment.length, step)
        inside = np.stack([z.contains(lane.segment.points(s)) for z in roundabout.conflict_zones]).any(axis=0)
        cuts = [float(s[k]) for k in np.flatnonzero(np.diff(inside.astype(int))) + 1 if 1.0 < s[k] < s[-1] - 1.0]
        segment, done, start = lane.segment, 0.0, lane.start_node
        for m, cut in enumerate(cuts):
            head, segment = segment.split(cut - done)
            node = f"{lane.start_node}~{m + 1}"
            add(lane, start, node, head)
            start, done = node, cut
        add(lane, start, lane.end_node, segment)
    return pieces
