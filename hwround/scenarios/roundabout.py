"""Single-lane roundabouts built from a :class:`~hwround.config.ScenarioConfig`.

Construction happens in a y-up *design* frame where counter-clockwise circulation is right-hand traffic:

* the ring is a closed path (a circle, or a stadium of two half circles and two straights) along the centre
  of the circulatory roadway;
* each leg is a two-way road along a ray from the centre of the half circle it joins; its entry lane lies on
  the ray's left (seen outward), its exit lane on the right, a splitter island between them;
* the entry curve is a circular fillet tangent to the entry lane and to the ring (it merges into it at the
  node ``M<i>``); the exit curve a fillet tangent to the ring (diverging at ``X<i>``) and to the exit lane.

Every piece is then mirrored (y -> -y) into highway-env's y-down frame, so the viewer shows the design as
drawn: in world coordinates circulation is clockwise in the maths sense and headings follow highway-env.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Protocol, runtime_checkable

import numpy as np
from highway_env.road.lane import LineType
from highway_env.road.road import RoadNetwork

from hwround.config.schema import EntryConfig, RingConfig, ScenarioConfig, TrafficLevelConfig
from hwround.scenarios.geometry import (
    TWO_PI,
    Arc,
    Line,
    Path,
    Segment,
    ccw_angle,
    left_normal,
    line_circle_fillet,
    unit,
)

_MIRROR = np.array([1.0, -1.0])
_EPS = 1e-9
#: Halvings that refine where a path crosses a zone's outline (0.1 m / 2^30: far below a millimetre).
BISECTIONS = 30


class GeometryError(ValueError):
    """The scenario's dimensions do not make a valid roundabout (pieces overlap or cannot be joined)."""


@dataclass(frozen=True, eq=False)
class LanePiece:
    """One lane of the network: a single exact segment between two nodes (world frame)."""

    index: int
    start_node: str
    end_node: str
    segment: Segment
    width: float
    kind: str  # approach | entry_curve | ring | exit_curve | exit
    leg: int  # leg index, -1 for the ring

    #: Spacing (m) of the centre-line samples drawn as the lane's band (pictures and the navigable layer).
    DRAW_SPACING = 0.5

    def centerline(self, spacing: float = DRAW_SPACING) -> tuple[np.ndarray, np.ndarray]:
        """Points (m, 2) and headings (m,) of the centre line, every ~``spacing`` m, both ends included."""
        seg = self.segment
        s = np.linspace(0.0, seg.length, max(2, int(seg.length / spacing) + 1))
        return seg.points(s), seg.headings(s)


def shortest_path(successors: Mapping[int, Sequence[int]], first: int, last: int) -> tuple[int, ...] | None:
    """The nodes from ``first`` to ``last`` of a directed graph, both included, with the fewest steps (breadth
    first); None when none leads there."""
    came_from: dict[int, int | None] = {first: None}
    queue = deque([first])
    while queue:
        node = queue.popleft()
        if node == last:
            out = [node]
            while (prev := came_from[out[-1]]) is not None:
                out.append(prev)
            return tuple(reversed(out))
        for nxt in successors[node]:
            if nxt not in came_from:
                came_from[nxt] = node
                queue.append(nxt)
    return None


class LaneGraph:
    """The lanes as a directed graph: a lane leads to every lane that starts at the node where it ends.

    Routes are paths in it, so a roundabout whose lanes come from a map (nodes where lanelets meet) gets its
    routes the same way as the circular scenarios.
    """

    def __init__(self, lanes: Sequence[LanePiece]) -> None:
        self.lanes = tuple(lanes)
        starting: dict[str, list[int]] = {}
        for lane in self.lanes:
            starting.setdefault(lane.start_node, []).append(lane.index)
        self.successors = {lane.index: tuple(starting.get(lane.end_node, ())) for lane in self.lanes}

    def path(self, first: int, last: int) -> tuple[int, ...]:
        """The lanes from lane ``first`` to lane ``last``, both included, with the fewest lanes (breadth-first)."""
        found = shortest_path(self.successors, first, last)
        if found is not None:
            return found
        raise GeometryError(f"no lanes lead from lane {first} to lane {last}")


@dataclass(frozen=True)
class StopLine:
    """The yield line across an entry lane (world frame)."""

    leg: int
    center: np.ndarray
    heading: float
    width: float

    @property
    def endpoints(self) -> np.ndarray:
        across = np.array([-math.sin(self.heading), math.cos(self.heading)]) * self.width / 2
        return np.stack([self.center - across, self.center + across])


@runtime_checkable
class ConflictZone(Protocol):
    """Where traffic entering from ``leg`` meets circulating traffic (world frame): an outline, and a test of
    which points lie inside. The circular scenarios make ring sectors; a map gives polygons."""

    @property
    def leg(self) -> int:
        """The leg whose entering traffic meets the ring here."""

    @property
    def polygon(self) -> np.ndarray:
        """The outline (m, 2)."""

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Whether each of ``points`` (n, 2) lies inside."""


@dataclass(frozen=True)
class RingSector:
    """A :class:`ConflictZone` that is a sector of a circular ring, exact.

    Seen from ``center`` (world frame), the zone spans the angles swept from ``angle_start`` (upstream, where
    circulating traffic comes from) to ``angle_end`` (the merge point), between ``inner_radius`` and
    ``outer_radius``.
    """

    leg: int
    center: np.ndarray
    inner_radius: float
    outer_radius: float
    angle_start: float
    angle_end: float

    #: Points per arc of the drawn outline.
    OUTLINE_POINTS = 24

    @property
    def sweep(self) -> float:
        # Circulation is clockwise in world coordinates: angles decrease downstream.
        return ccw_angle(self.angle_end, self.angle_start)

    def contains(self, points: np.ndarray) -> np.ndarray:
        d = np.atleast_2d(points) - self.center
        r = np.hypot(d[:, 0], d[:, 1])
        phi = np.arctan2(d[:, 1], d[:, 0])
        along = (self.angle_start - phi) % TWO_PI
        return (r >= self.inner_radius) & (r <= self.outer_radius) & (along <= self.sweep)

    @property
    def polygon(self) -> np.ndarray:
        phis = self.angle_start - np.linspace(0.0, self.sweep, self.OUTLINE_POINTS)
        outer = self.center + self.outer_radius * np.stack([np.cos(phis), np.sin(phis)], axis=1)
        inner = self.center + self.inner_radius * np.stack([np.cos(phis[::-1]), np.sin(phis[::-1])], axis=1)
        return np.concatenate([outer, inner])


@dataclass(frozen=True, eq=False)
class PolygonZone:
    """A :class:`ConflictZone` given by its outline (a map's overlap of the yielding lane and the ring)."""

    leg: int
    outline: np.ndarray

    def __post_init__(self) -> None:
        outline = np.asarray(self.outline, dtype=float)
        if outline.ndim != 2 or outline.shape[1] != 2 or len(outline) < 3:
            raise ValueError(f"a conflict zone's outline needs (m >= 3, 2) points, got shape {outline.shape}")
        object.__setattr__(self, "outline", outline)

    @property
    def polygon(self) -> np.ndarray:
        return self.outline

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Even-odd rule: a point is inside when a ray from it crosses the outline an odd number of times."""
        p = np.atleast_2d(points)[:, None, :]
        a, b = self.outline, np.roll(self.outline, -1, axis=0)
        straddles = (a[:, 1] > p[..., 1]) != (b[:, 1] > p[..., 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            x_cross = a[:, 0] + (p[..., 1] - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
        return (straddles & (p[..., 0] < x_cross)).sum(axis=1) % 2 == 1


@dataclass(frozen=True)
class ConflictSpan:
    """The stretch ``[s_start, s_end]`` of a route inside the conflict zone of ``leg``.

    ``entering`` is true on the route that enters at ``leg`` (it must yield there), false on routes that
    circulate through the zone (they have priority).
    """

    leg: int
    s_start: float
    s_end: float
    entering: bool


def conflict_span(path: Path, zone: ConflictZone, entering: bool, spacing: float = 0.1) -> ConflictSpan | None:
    """The stretch of ``path`` inside ``zone``, or None when the path misses it: how a route from a map finds
    its conflicts. The path is sampled every ``spacing`` m; the first and last samples inside are refined to
    the outline by bisection."""
    s = np.linspace(0.0, path.length, max(2, int(np.ceil(path.length / spacing)) + 1))
    inside = np.flatnonzero(zone.contains(path.points(s)))
    if not len(inside):
        return None

    def edge(inner: float, outer: float) -> float:
        for _ in range(BISECTIONS):
            mid = (inner + outer) / 2
            inner, outer = (mid, outer) if zone.contains(path.points(np.array([mid])))[0] else (inner, mid)
        return (inner + outer) / 2

    first, last = inside[0], inside[-1]
    start = edge(s[first], s[first - 1]) if first > 0 else 0.0
    end = edge(s[last], s[last + 1]) if last + 1 < len(s) else float(path.length)
    return ConflictSpan(zone.leg, float(start), float(end), entering)


@dataclass(frozen=True, eq=False)
class Route:
    """A vehicle's path from the start of an entry lane to the end of an exit lane (world frame)."""

    index: int
    entry: int
    exit: int
    lanes: tuple[int, ...]
    lane_starts: np.ndarray
    path: Path
    stop_s: float
    merge_s: float
    diverge_s: float
    conflicts: tuple[ConflictSpan, ...]

    @property
    def length(self) -> float:
        return self.path.length

    def polyline(self, spacing: float = 0.5) -> np.ndarray:
        """The route sampled every ~``spacing`` metres, start and end included: (n, 2) world points."""
        n = max(2, int(np.ceil(self.length / spacing)) + 1)
        return self.path.points(np.linspace(0.0, self.length, n))

    def conflict_with(self, leg: int) -> ConflictSpan | None:
        for span in self.conflicts:
            if span.leg == leg:
                return span
        return None


@dataclass(frozen=True, eq=False)
class Roundabout:
    """A built scenario: lanes, routes between every entry and exit, yield lines and conflict zones."""

    name: str
    config: ScenarioConfig
    lanes: tuple[LanePiece, ...]
    routes: tuple[Route, ...]
    stop_lines: tuple[StopLine, ...]
    conflict_zones: tuple[ConflictZone, ...]
    ring_centers: tuple[np.ndarray, ...]
    outer_radius: float
    inner_radius: float
    levels: dict[str, TrafficLevelConfig] = field(default_factory=dict)
    #: What a map's reader left out, cut or extended of the map, each naming the map element and why (empty: nothing).
    map_notes: tuple[str, ...] = ()

    @property
    def n_legs(self) -> int:
        return len(self.stop_lines)

    def route(self, entry: int, exit: int) -> Route:
        for r in self.routes:
            if r.entry == entry and r.exit == exit:
                return r
        raise KeyError(f"no route from entry {entry} to exit {exit} (legs 0..{self.n_legs - 1})")

    def routes_from(self, entry: int) -> list[Route]:
        return [r for r in self.routes if r.entry == entry]

    @cached_property
    def bounds(self) -> tuple[float, float, float, float]:
        pts = np.concatenate([lane.segment.points(np.linspace(0, lane.segment.length, 8)) for lane in self.lanes])
        return float(pts[:, 0].min()), float(pts[:, 1].min()), float(pts[:, 0].max()), float(pts[:, 1].max())

    def road_network(self) -> RoadNetwork:
        """The roundabout as a highway-env :class:`RoadNetwork` (for its viewer and lane queries)."""
        net = RoadNetwork()
        c, s, n = LineType.CONTINUOUS, LineType.STRIPED, LineType.NONE
        styles = {
            "approach": (s, c),
            "entry_curve": (n, c),
            "ring": (n, n),
            "exit_curve": (n, c),
            "exit": (s, c),
        }
        for lane in self.lanes:
            net.add_lane(lane.start_node, lane.end_node, lane.segment.to_lane(lane.width, styles[lane.kind]))
        return net


# ----------------------------------------------------------------------------------------------- the ring


@dataclass(frozen=True)
class _Ring:
    """The ring's centre line as a closed path, in the design frame, with its half-circle centres."""

    path: Path
    centers: tuple[np.ndarray, ...]
    arc_starts: tuple[float, ...]  # ring arc length where each half circle (or the circle) begins
    arc_spans: tuple[float, ...]  # angle covered by each circular part
    arc_start_angles: tuple[float, ...]
    radius: float

    @property
    def perimeter(self) -> float:
        return self.path.length

    def sigma(self, arc: int, angle: float) -> float:
        """Ring arc length of the point at ``angle`` on circular part ``arc``."""
        along = ccw_angle(self.arc_start_angles[arc], angle)
        if along > self.arc_spans[arc] + 1e-9:
            raise GeometryError(f"angle {math.degrees(angle):.1f} deg lies outside half circle {arc} of the stadium")
        return self.arc_starts[arc] + along * self.radius


def _make_ring(cfg: RingConfig) -> _Ring:
    radius = cfg.inscribed_diameter / 2 - cfg.circulatory_width / 2
    if cfg.shape == "circle":
        zero = np.zeros(2)
        return _Ring(Path((Arc(zero, radius, 0.0, TWO_PI),)), (zero,), (0.0,), (TWO_PI,), (0.0,), radius)
    axis = math.radians(cfg.orientation_deg)
    half = cfg.straight_length / 2
    east, west = half * unit(axis), -half * unit(axis)
    east_arc = Arc(east, radius, axis - math.pi / 2, math.pi)
    west_arc = Arc(west, radius, axis + math.pi / 2, math.pi)
    top = Line(east_arc.points(np.array([east_arc.length]))[0], west_arc.points(np.array([0.0]))[0])
    bottom = Line(west_arc.points(np.array([west_arc.length]))[0], east_arc.points(np.array([0.0]))[0])
    path = Path((east_arc, top, west_arc, bottom))
    quarter = math.pi * radius
    return _Ring(
        path,
        (east, west),
        (0.0, quarter + cfg.straight_length),
        (math.pi, math.pi),
        (axis - math.pi / 2, axis + math.pi / 2),
        radius,
    )


def _sub_path(path: Path, s0: float, s1: float) -> Path:
    """The part of ``path`` between arc lengths ``s0 < s1`` (no wrap-around)."""
    pieces: list[Segment] = []
    start = 0.0
    for seg in path.segments:
        end = start + seg.length
        lo, hi = max(s0, start), min(s1, end)
        if hi - lo > _EPS:
            piece = seg
            if lo - start > _EPS:
                piece = piece.split(lo - start)[1]
            if hi - lo < piece.length - _EPS:
                piece = piece.split(hi - lo)[0]
            pieces.append(piece)
        start = end
    return Path(tuple(pieces))


# ----------------------------------------------------------------------------------------------- the legs


@dataclass(frozen=True)
class _Leg:
    inbound: Path  # design frame, travelled towards the ring, ending at the entry curve
    entry_curve: Arc
    exit_curve: Arc
    outbound: Path
    merge_sigma: float
    diverge_sigma: float
    center: np.ndarray
    axis_angle: float


def _bend(start: np.ndarray, direction_angle: float, bend_deg: float, radius: float) -> Arc:
    d = unit(direction_angle)
    side = 1.0 if bend_deg > 0 else -1.0
    center = start + side * radius * left_normal(d)
    start_angle = math.atan2(*(start - center)[::-1])
    return Arc(center, radius, start_angle, math.radians(bend_deg))


def _make_leg(index: int, cfg: EntryConfig, scenario: ScenarioConfig, ring: _Ring) -> _Leg:
    center = ring.centers[cfg.arc] if cfg.arc < len(ring.centers) else None
    if center is None:
        raise GeometryError(f"entry {index}: arc {cfg.arc} does not exist on a {len(ring.centers)}-arc ring")
    theta = math.radians(cfg.angle_deg)
    u, t = unit(theta), left_normal(unit(theta))
    offset = scenario.lane_width / 2 + scenario.splitter_width / 2
    try:
        c_in, along_in, phi_merge = line_circle_fillet(center, ring.radius, theta, +offset, cfg.entry_radius)
        c_out, along_out, phi_diverge = line_circle_fillet(center, ring.radius, theta, -offset, cfg.exit_radius)
    except ValueError as err:
        raise GeometryError(f"entry {index}: {err}") from err

    t_in = center + along_in * u + offset * t
    m = center + ring.radius * unit(phi_merge)
    a0, a1 = math.atan2(*(t_in - c_in)[::-1]), math.atan2(*(m - c_in)[::-1])
    entry_curve = Arc(c_in, cfg.entry_radius, a0, -ccw_angle(a1, a0))

    x = center + ring.radius * unit(phi_diverge)
    t_out = center + along_out * u - offset * t
    b0, b1 = math.atan2(*(x - c_out)[::-1]), math.atan2(*(t_out - c_out)[::-1])
    exit_curve = Arc(c_out, cfg.exit_radius, b0, -ccw_angle(b1, b0))

    # The road axis, travelled outwards from where both lanes are straight.
    s_a = max(along_in, along_out)
    far = max(cfg.approach_length, cfg.exit_length) + abs(cfg.bend_radius * math.radians(cfg.bend_deg)) + 50.0
    straight = Line(center + s_a * u, center + (s_a + cfg.bend_start) * u)
    axis_segments: list[Segment] = [straight]
    heading = theta
    if cfg.bend_deg != 0.0:
        if cfg.bend_radius <= offset + scenario.lane_width:
            raise GeometryError(f"entry {index}: bend_radius {cfg.bend_radius} m is too tight for the road width")
        bend = _bend(straight.end, heading, cfg.bend_deg, cfg.bend_radius)
        axis_segments.append(bend)
        heading += math.radians(cfg.bend_deg)
    last = bend.points(np.array([bend.length]))[0] if cfg.bend_deg != 0.0 else straight.end
    axis_segments.append(Line(last, last + far * unit(heading)))
    axis = Path(tuple(s for s in axis_segments if s.length > _EPS))

    def lane(along: float, lateral: float, length: float) -> Path:
        head = (Line(center + along * u + lateral * t, center + s_a * u + lateral * t),) if s_a - along > _EPS else ()
        return (Path(head) + axis.offset(lateral)).truncated(length)

    inbound = lane(along_in, +offset, cfg.approach_length).reversed()
    outbound = lane(along_out, -offset, cfg.exit_length)
    return _Leg(
        inbound,
        entry_curve,
        exit_curve,
        outbound,
        ring.sigma(cfg.arc, phi_merge),
        ring.sigma(cfg.arc, phi_diverge),
        center,
        theta,
    )


# ----------------------------------------------------------------------------------------------- assembly


def build_roundabout(
    config: ScenarioConfig,
    ring_cfg: RingConfig | None = None,
    entries: tuple[EntryConfig, ...] | None = None,
    name: str | None = None,
) -> Roundabout:
    """Build a fixed roundabout from its config (``ring_cfg`` / ``entries`` override, for generators)."""
    ring_cfg = ring_cfg or config.ring
    entries = entries if entries is not None else config.entries
    if ring_cfg is None:
        raise GeometryError(f"scenario {config.name!r} has no ring: build it with its generator")
    ring = _make_ring(ring_cfg)
    legs = [_make_leg(i, e, config, ring) for i, e in enumerate(entries)]
    _check_ring_order(legs, ring)

    lanes: list[LanePiece] = []

    def add(start: str, end: str, seg: Segment, width: float, kind: str, leg: int) -> int:
        lanes.append(LanePiece(len(lanes), start, end, seg.mirrored(), width, kind, leg))
        return len(lanes) - 1

    w = config.lane_width
    inbound_lanes, outbound_lanes, entry_lane, exit_lane = [], [], [], []
    for i, leg in enumerate(legs):
        n = len(leg.inbound.segments)
        inbound_lanes.append(
            [
                add(f"in{i}:{n - k}", f"in{i}:{n - k - 1}", seg, w, "approach", i)
                for k, seg in enumerate(leg.inbound.segments)
            ]
        )
        entry_lane.append(add(f"in{i}:0", f"M{i}", leg.entry_curve, w, "entry_curve", i))
        exit_lane.append(add(f"X{i}", f"out{i}:0", leg.exit_curve, w, "exit_curve", i))
        outbound_lanes.append(
            [add(f"out{i}:{k}", f"out{i}:{k + 1}", seg, w, "exit", i) for k, seg in enumerate(leg.outbound.segments)]
        )

    # Ring pieces between consecutive nodes (merges, diverges and the ring's own segment joints).
    nodes: dict[float, str] = {}
    bound = 0.0
    for k, seg in enumerate(ring.path.segments):
        nodes[round(bound, 9)] = f"R{k}"
        bound += seg.length
    for i, leg in enumerate(legs):
        nodes[round(leg.merge_sigma, 9)] = f"M{i}"
        nodes[round(leg.diverge_sigma, 9)] = f"X{i}"
    sigmas = sorted(nodes)
    for k, s0 in enumerate(sigmas):
        s1 = sigmas[k + 1] if k + 1 < len(sigmas) else ring.perimeter
        end_node = nodes[sigmas[(k + 1) % len(sigmas)]]
        pieces = _sub_path(ring.path, s0, s1).segments
        # Several pieces between two nodes (a straight, then a half circle) meet at nodes of their own.
        joints = [nodes[s0]] + [f"{nodes[s0]}.{m}" for m in range(1, len(pieces))] + [end_node]
        for m, seg in enumerate(pieces):
            add(joints[m], joints[m + 1], seg, ring_cfg.circulatory_width, "ring", -1)

    outer_r = ring_cfg.inscribed_diameter / 2
    inner_r = outer_r - ring_cfg.circulatory_width
    stop_lines = [_stop_line(i, leg, config, outer_r) for i, leg in enumerate(legs)]
    zones = [
        _conflict_zone(i, leg, stop_lines[i], inner_r, outer_r + config.stop_line_setback) for i, leg in enumerate(legs)
    ]

    graph = LaneGraph(lanes)
    routes: list[Route] = []
    for i in range(len(legs)):
        for j in range(len(legs)):
            seq = graph.path((inbound_lanes[i] + [entry_lane[i]])[0], ([exit_lane[j]] + outbound_lanes[j])[-1])
            routes.append(_make_route(len(routes), i, j, seq, lanes, legs, ring, stop_lines, zones, outer_r, config))

    return Roundabout(
        name=name or config.name,
        config=config,
        lanes=tuple(lanes),
        routes=tuple(routes),
        stop_lines=tuple(stop_lines),
        conflict_zones=tuple(zones),
        ring_centers=tuple(c * _MIRROR for c in ring.centers),
        outer_radius=outer_r,
        inner_radius=inner_r,
        levels=dict(config.levels),
    )


def _check_ring_order(legs: list[_Leg], ring: _Ring) -> None:
    """Around the ring, each leg's diverge must come before its merge, and both before the next leg's."""
    events = sorted(
        [(leg.diverge_sigma, "X", i) for i, leg in enumerate(legs)]
        + [(leg.merge_sigma, "M", i) for i, leg in enumerate(legs)]
    )
    # Rotate so that the sequence starts with the first diverge.
    first = next(k for k, e in enumerate(events) if e[1] == "X")
    events = events[first:] + events[:first]
    for k in range(0, len(events), 2):
        x, m = events[k], events[k + 1] if k + 1 < len(events) else None
        if m is None or x[1] != "X" or m[1] != "M" or x[2] != m[2]:
            raise GeometryError(
                "legs overlap on the ring: neighbouring entry and exit curves cross; "
                "increase the angle between legs or reduce the entry/exit radii"
            )
    for k, event in enumerate(events):
        gap = (events[(k + 1) % len(events)][0] - event[0]) % ring.perimeter
        if gap < 0.5:
            raise GeometryError(f"leg {event[2]}: its curves leave under 0.5 m of ring to the next leg")


def _stop_line(i: int, leg: _Leg, config: ScenarioConfig, outer_r: float) -> StopLine:
    approach = leg.inbound + Path((leg.entry_curve,))
    target = outer_r + config.stop_line_setback
    lo, hi = 0.0, approach.length  # distance to the ring centre decreases along the approach
    dist = lambda s: float(np.hypot(*(approach.points(np.array([s]))[0] - leg.center)))
    if dist(lo) < target:
        raise GeometryError(f"entry {i}: the approach starts inside the yield line; lengthen approach_length")
    if dist(hi) > target:
        raise GeometryError(f"entry {i}: the entry curve never reaches the circulatory roadway")
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if dist(mid) > target else (lo, mid)
    s = (lo + hi) / 2
    point = approach.points(np.array([s]))[0] * _MIRROR
    heading = -float(approach.headings(np.array([s]))[0])
    return StopLine(i, point, heading, config.lane_width)


def _conflict_zone(i: int, leg: _Leg, stop: StopLine, inner_r: float, outer_r: float) -> RingSector:
    center = leg.center * _MIRROR
    ends = stop.endpoints - center
    # World frame: circulation runs towards decreasing angles; the zone starts at the stop line end that
    # lies furthest upstream (largest angle ahead of the merge point).
    m_world = leg.entry_curve.points(np.array([leg.entry_curve.length]))[0] * _MIRROR - center
    merge_angle = math.atan2(m_world[1], m_world[0])
    upstream = max(ccw_angle(merge_angle, math.atan2(e[1], e[0])) for e in ends)
    return RingSector(i, center, inner_r, outer_r, merge_angle + upstream, merge_angle)


def _make_route(
    index: int,
    entry: int,
    exit_: int,
    seq: tuple[int, ...],
    lanes: list[LanePiece],
    legs: list[_Leg],
    ring: _Ring,
    stops: list[StopLine],
    zones: list[RingSector],
    outer_r: float,
    config: ScenarioConfig,
) -> Route:
    segs = tuple(lanes[k].segment for k in seq)
    path = Path(segs)
    starts = np.concatenate([[0.0], np.cumsum([s.length for s in segs])[:-1]])
    entry_pos = seq.index(next(k for k in seq if lanes[k].kind == "entry_curve"))
    exit_pos = seq.index(next(k for k in seq if lanes[k].kind == "exit_curve"))
    merge_s = float(starts[entry_pos + 1])
    diverge_s = float(starts[exit_pos])
    inbound_len = float(starts[entry_pos])
    stop_s = inbound_len + arc_length_at(Path((lanes[seq[entry_pos]].segment,)), stops[entry].center)
    if len(seq) > 0 and not stop_s <= merge_s:
        raise GeometryError(f"entry {entry}: yield line beyond the merge point")

    spans = [ConflictSpan(entry, stop_s, merge_s, True)]
    ring_len = diverge_s - merge_s
    for z in zones:
        if z.leg == entry:
            continue
        leg = legs[z.leg]
        zone_len = z.sweep * ring.radius
        start_sigma = leg.merge_sigma - zone_len
        offset = (start_sigma - legs[entry].merge_sigma) % ring.perimeter
        if offset + zone_len <= ring_len + 1e-6:
            spans.append(ConflictSpan(z.leg, merge_s + offset, merge_s + offset + zone_len, False))
    return Route(
        index,
        entry,
        exit_,
        seq,
        starts,
        path,
        stop_s,
        merge_s,
        diverge_s,
        tuple(sorted(spans, key=lambda c: c.s_start)),
    )


def arc_length_at(path: Path, point: np.ndarray) -> float:
    """Arc length of the point of ``path`` closest to ``point`` (dense search then refinement)."""
    s = np.linspace(0.0, path.length, 2001)
    d = np.hypot(*(path.points(s) - point).T)
    k = int(np.argmin(d))
    lo, hi = s[max(k - 1, 0)], s[min(k + 1, len(s) - 1)]
    fine = np.linspace(lo, hi, 2001)
    return float(fine[np.argmin(np.hypot(*(path.points(fine) - point).T))])
