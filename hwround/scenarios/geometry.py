"""Geometry value objects: segments behind one protocol, and paths made of them.

Everything a scenario contains (lanes, routes, stop lines, conflict zones) is built from segments
(:class:`Segment`): the exact :class:`Line` and :class:`Arc` (positions, headings and curvatures analytic) that
the circular scenarios are designed with, and :class:`Polyline`, the centre line of a lane read from a map.
Every segment converts to a highway-env lane for drawing. Scenarios are *designed* in a y-up frame, where
counter-clockwise circulation is right-hand traffic, then :meth:`mirrored` into highway-env's y-down screen
frame so the viewer shows them as designed (see :mod:`hwround.scenarios.roundabout`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
from highway_env.road.lane import AbstractLane, CircularLane, LineType, PolyLaneFixedWidth, StraightLane

TWO_PI = 2.0 * math.pi
#: Polylines shorter than this (m) become straight highway-env lanes for drawing (its splines sample every metre).
SHORTEST_POLY_LANE = 2.0


def wrap_to_pi(angle: np.ndarray | float) -> np.ndarray | float:
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(angle) + math.pi) % TWO_PI - math.pi


def ccw_angle(from_angle: float, to_angle: float) -> float:
    """Counter-clockwise angle swept from ``from_angle`` to ``to_angle``, in [0, 2*pi)."""
    return (to_angle - from_angle) % TWO_PI


def unit(angle: float) -> np.ndarray:
    """Unit vector at ``angle`` (rad)."""
    return np.array([math.cos(angle), math.sin(angle)])


def left_normal(direction: np.ndarray) -> np.ndarray:
    """The direction rotated by +90 degrees (to the left in a y-up frame)."""
    return np.array([-direction[1], direction[0]])


@dataclass(frozen=True, eq=False)
class Line:
    """A straight segment from ``start`` to ``end`` (metres)."""

    start: np.ndarray
    end: np.ndarray

    @property
    def length(self) -> float:
        return float(np.hypot(*(self.end - self.start)))

    @property
    def direction(self) -> np.ndarray:
        return (self.end - self.start) / self.length

    def points(self, s: np.ndarray) -> np.ndarray:
        """Positions at arc lengths ``s`` (shape (n,)) -> (n, 2)."""
        return self.start + np.outer(np.asarray(s, dtype=float), self.direction)

    def headings(self, s: np.ndarray) -> np.ndarray:
        d = self.direction
        return np.full(np.shape(s), math.atan2(d[1], d[0]))

    def curvatures(self, s: np.ndarray) -> np.ndarray:
        return np.zeros(np.shape(s))

    def split(self, s: float) -> tuple[Line, Line]:
        mid = self.points(np.array([s]))[0]
        return Line(self.start, mid), Line(mid, self.end)

    def reversed(self) -> Line:
        return Line(self.end, self.start)

    def mirrored(self) -> Line:
        """Mirror across the x axis (y -> -y)."""
        return Line(self.start * [1.0, -1.0], self.end * [1.0, -1.0])

    def offset(self, d: float) -> Line:
        """The parallel segment ``d`` metres to the left of the travel direction."""
        shift = d * left_normal(self.direction)
        return Line(self.start + shift, self.end + shift)

    def to_lane(self, width: float, line_types: tuple[LineType, LineType]) -> AbstractLane:
        return StraightLane(self.start, self.end, width=width, line_types=list(line_types))


@dataclass(frozen=True, eq=False)
class Arc:
    """A circular arc: centre, radius, the angle of its start point seen from the centre, and a signed sweep.

    ``sweep > 0`` turns counter-clockwise in the frame (to the left in a y-up frame).
    """

    center: np.ndarray
    radius: float
    start_angle: float
    sweep: float

    @property
    def length(self) -> float:
        return abs(self.sweep) * self.radius

    @property
    def sign(self) -> float:
        return 1.0 if self.sweep > 0 else -1.0

    @property
    def end_angle(self) -> float:
        return self.start_angle + self.sweep

    def _angles(self, s: np.ndarray) -> np.ndarray:
        return self.start_angle + self.sign * np.asarray(s, dtype=float) / self.radius

    def points(self, s: np.ndarray) -> np.ndarray:
        phi = self._angles(s)
        return self.center + self.radius * np.stack([np.cos(phi), np.sin(phi)], axis=-1)

    def headings(self, s: np.ndarray) -> np.ndarray:
        return self._angles(s) + self.sign * math.pi / 2

    def curvatures(self, s: np.ndarray) -> np.ndarray:
        return np.full(np.shape(s), self.sign / self.radius)

    def split(self, s: float) -> tuple[Arc, Arc]:
        first = self.sign * s / self.radius
        return (
            Arc(self.center, self.radius, self.start_angle, first),
            Arc(self.center, self.radius, self.start_angle + first, self.sweep - first),
        )

    def reversed(self) -> Arc:
        return Arc(self.center, self.radius, self.end_angle, -self.sweep)

    def mirrored(self) -> Arc:
        return Arc(self.center * [1.0, -1.0], self.radius, -self.start_angle, -self.sweep)

    def offset(self, d: float) -> Arc:
        """The concentric arc ``d`` metres to the left of the travel direction."""
        radius = self.radius - self.sign * d
        if radius <= 0:
            raise ValueError(f"offset {d} m collapses an arc of radius {self.radius} m")
        return Arc(self.center, radius, self.start_angle, self.sweep)

    def to_lane(self, width: float, line_types: tuple[LineType, LineType]) -> AbstractLane:
        # highway-env's CircularLane: clockwise=True means the phase increases along the lane.
        return CircularLane(
            self.center,
            self.radius,
            self.start_angle,
            self.end_angle,
            clockwise=self.sweep > 0,
            width=width,
            line_types=list(line_types),
        )


@dataclass(frozen=True, eq=False)
class Polyline:
    """A lane's centre line through ``vertices`` (n >= 2, metres), as a map gives it.

    Positions are piecewise linear. The heading at a vertex is the mean of the headings of the pieces that meet
    there (the first and last piece's at the ends) and varies linearly in arc length between vertices, so the
    curvature (the heading's rate) is constant between vertices and a smooth curve sampled densely has
    nearly its true curvature.
    """

    vertices: np.ndarray
    # Arc length at each vertex and the heading there, made from the vertices.
    _s: np.ndarray = field(init=False, repr=False)
    _vertex_headings: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        v = np.asarray(self.vertices, dtype=float)
        if v.ndim != 2 or v.shape[1] != 2 or len(v) < 2:
            raise ValueError(f"a polyline needs (n >= 2, 2) vertices, got shape {v.shape}")
        steps = np.hypot(*np.diff(v, axis=0).T)
        if (steps <= 1e-9).any():
            raise ValueError(f"polyline vertices {np.flatnonzero(steps <= 1e-9).tolist()} repeat the next one")
        piece = np.unwrap(np.arctan2(np.diff(v[:, 1]), np.diff(v[:, 0])))
        vertex = np.concatenate([[piece[0]], (piece[:-1] + piece[1:]) / 2, [piece[-1]]])
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "_s", np.concatenate([[0.0], np.cumsum(steps)]))
        object.__setattr__(self, "_vertex_headings", vertex)

    @property
    def length(self) -> float:
        return float(self._s[-1])

    def points(self, s: np.ndarray) -> np.ndarray:
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        return np.stack([np.interp(s, self._s, self.vertices[:, 0]), np.interp(s, self._s, self.vertices[:, 1])], -1)

    def headings(self, s: np.ndarray) -> np.ndarray:
        return np.interp(np.asarray(s, dtype=float), self._s, self._vertex_headings)

    def curvatures(self, s: np.ndarray) -> np.ndarray:
        rates = np.diff(self._vertex_headings) / np.diff(self._s)
        k = np.clip(np.searchsorted(self._s, np.asarray(s, dtype=float), side="right") - 1, 0, len(rates) - 1)
        return rates[k]

    def split(self, s: float) -> tuple[Polyline, Polyline]:
        mid = self.points(np.array([s]))[0]
        k = int(np.searchsorted(self._s, s, side="right"))  # vertices before: 0..k-1
        before = [p for p, ps in zip(self.vertices[:k], self._s[:k]) if s - ps > 1e-9]
        after = [p for p, ps in zip(self.vertices[k:], self._s[k:]) if ps - s > 1e-9]
        return Polyline(np.array([*before, mid])), Polyline(np.array([mid, *after]))

    def reversed(self) -> Polyline:
        return Polyline(self.vertices[::-1].copy())

    def mirrored(self) -> Polyline:
        return Polyline(self.vertices * [1.0, -1.0])

    def offset(self, d: float) -> Polyline:
        """The polyline ``d`` metres to the left, each vertex moved along its heading's normal."""
        h = self._vertex_headings
        return Polyline(self.vertices + d * np.stack([-np.sin(h), np.cos(h)], axis=1))

    def to_lane(self, width: float, line_types: tuple[LineType, LineType]) -> AbstractLane:
        if self.length < SHORTEST_POLY_LANE:  # highway-env's spline samples every metre: a stub would have none
            return StraightLane(self.vertices[0], self.vertices[-1], width=width, line_types=line_types)
        return PolyLaneFixedWidth([tuple(p) for p in self.vertices], width=width, line_types=line_types)


@runtime_checkable
class Segment(Protocol):
    """What every piece of a lane provides, whatever its shape (arc length ``s`` from its start)."""

    @property
    def length(self) -> float: ...

    def points(self, s: np.ndarray) -> np.ndarray:
        """Positions (n, 2) at arc lengths ``s`` (n,)."""

    def headings(self, s: np.ndarray) -> np.ndarray:
        """Headings (rad) at ``s``."""

    def curvatures(self, s: np.ndarray) -> np.ndarray:
        """Signed curvatures (1/m, positive turning left in its frame) at ``s``."""

    def split(self, s: float) -> tuple[Segment, Segment]:
        """The pieces before and after ``s``."""

    def reversed(self) -> Segment:
        """The same piece travelled the other way."""

    def mirrored(self) -> Segment:
        """Mirrored across the x axis (y -> -y)."""

    def offset(self, d: float) -> Segment:
        """The parallel piece ``d`` metres to the left of the travel direction."""

    def to_lane(self, width: float, line_types: tuple[LineType, LineType]) -> AbstractLane:
        """A highway-env lane for drawing."""


@dataclass(frozen=True, eq=False)
class Path:
    """A sequence of segments joined end to start, parameterized by arc length ``s``."""

    segments: tuple[Segment, ...]

    @property
    def lengths(self) -> np.ndarray:
        return np.array([seg.length for seg in self.segments])

    @property
    def length(self) -> float:
        return float(self.lengths.sum())

    @property
    def start(self) -> np.ndarray:
        return self.points(np.array([0.0]))[0]

    @property
    def end(self) -> np.ndarray:
        return self.points(np.array([self.length]))[0]

    def _locate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        bounds = np.concatenate([[0.0], np.cumsum(self.lengths)])
        s = np.clip(np.asarray(s, dtype=float), 0.0, bounds[-1])
        index = np.clip(np.searchsorted(bounds, s, side="right") - 1, 0, len(self.segments) - 1)
        return index, s - bounds[index]

    def _evaluate(self, s: np.ndarray, attribute: str) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s, dtype=float))
        index, local = self._locate(s)
        shape = (len(s), 2) if attribute == "points" else (len(s),)
        out = np.empty(shape)
        for k, seg in enumerate(self.segments):
            mask = index == k
            if mask.any():
                out[mask] = getattr(seg, attribute)(local[mask])
        return out

    def points(self, s: np.ndarray) -> np.ndarray:
        return self._evaluate(s, "points")

    def headings(self, s: np.ndarray) -> np.ndarray:
        return self._evaluate(s, "headings")

    def curvatures(self, s: np.ndarray) -> np.ndarray:
        return self._evaluate(s, "curvatures")

    def mirrored(self) -> Path:
        return Path(tuple(seg.mirrored() for seg in self.segments))

    def reversed(self) -> Path:
        return Path(tuple(seg.reversed() for seg in reversed(self.segments)))

    def offset(self, d: float) -> Path:
        return Path(tuple(seg.offset(d) for seg in self.segments))

    def __add__(self, other: Path) -> Path:
        return Path(self.segments + other.segments)

    def truncated(self, length: float) -> Path:
        """The first ``length`` metres of the path."""
        kept: list[Segment] = []
        remaining = length
        for seg in self.segments:
            if remaining <= 1e-9:
                break
            if seg.length <= remaining + 1e-9:
                kept.append(seg)
                remaining -= seg.length
            else:
                kept.append(seg.split(remaining)[0])
                remaining = 0.0
        return Path(tuple(kept))


def line_circle_fillet(
    ring_center: np.ndarray, ring_radius: float, axis_angle: float, lane_offset: float, radius: float
) -> tuple[np.ndarray, float, float]:
    """Circle of ``radius`` tangent to a ring and (externally, on the lane's side) to a straight lane.

    The lane runs parallel to the ray from ``ring_center`` at ``axis_angle``, ``lane_offset`` metres to the
    ray's left (negative: right). Returns the fillet centre, the distance along the ray of the tangent point
    on the lane, and the angle (seen from the ring centre) of the tangent point on the ring. Design frame.
    """
    u, t = unit(axis_angle), left_normal(unit(axis_angle))
    lateral = abs(lane_offset) + radius
    reach = ring_radius + radius
    if lateral >= reach:
        raise ValueError(
            f"fillet radius {radius} m cannot join a lane {abs(lane_offset)} m off axis to a ring of "
            f"radius {ring_radius} m"
        )
    along = math.sqrt(reach**2 - lateral**2)
    center = ring_center + along * u + math.copysign(lateral, lane_offset) * t
    ring_angle = math.atan2(*(center - ring_center)[::-1])
    return center, along, ring_angle


def first_crossing(path: Path, line: np.ndarray, spacing: float = 0.05) -> float | None:
    """The smallest arc length at which ``path`` crosses the polyline ``line`` (k, 2), or None if it never does.

    The path is sampled every ``spacing`` metres; segment p + t (q - p) meets segment a + u (b - a) where
    ``t = cross(a - p, b - a) / cross(q - p, b - a)`` and ``u = cross(a - p, q - p) / cross(q - p, b - a)`` both lie
    in [0, 1] (2-D cross products)."""
    s = np.linspace(0.0, path.length, max(2, int(math.ceil(path.length / spacing)) + 1))
    pts = path.points(s)
    p, r = pts[:-1, None, :], np.diff(pts, axis=0)[:, None, :]  # (n, 1, 2)
    a, e = np.asarray(line, dtype=float)[None, :-1, :], np.diff(line, axis=0)[None, :, :]  # (1, k, 2)
    cross = lambda x, y: x[..., 0] * y[..., 1] - x[..., 1] * y[..., 0]
    denominator = cross(r, e)
    parallel = np.abs(denominator) < 1e-12
    safe = np.where(parallel, 1.0, denominator)
    t, u = cross(a - p, e) / safe, cross(a - p, r) / safe
    hit = ~parallel & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)
    if not hit.any():
        return None
    i, j = np.argwhere(hit)[0]  # rows are in path order: the first row with a hit is the first crossing
    return float(s[i] + t[i, j] * (s[i + 1] - s[i]))
