"""Bezier path noise (paper, section Perception-noise Injection), kept on the road.

Each episode the active's path is replaced, between a point ``P_i`` (anywhere from the path's start to the stop
line) and a point ``P_f`` (anywhere from the stop line to the path's end), by a cubic Bezier curve whose inner
control points ``P1``, ``P2`` are random points of the path between them, moved by Gaussian noise. The curve is
evaluated with De Casteljau's algorithm.

Deviation from the paper, for a curve that stays on the road: the control points live in the path's own frame,
(arc length s, lateral offset d), and the noise moves ``P1``, ``P2`` sideways only, clipped at ``max_offset``.
A Bezier curve lies in the convex hull of its control points, so its offset never exceeds the clip, and the
curve follows the road's bends. The paper's noise on (x, y) cuts the chord of a curved path: on our routes,
80 % of such draws drove more than 5 % of their points off the road, across the central island.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hwround.config.schema import PathNoiseConfig
from hwround.scenarios.roundabout import Route


def de_casteljau(control: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Points of the Bezier curve with ``control`` points (k, 2) at parameters ``t`` (n,) -> (n, 2).

    Repeated linear interpolation: P_j^(r) = (1 - t) P_j^(r-1) + t P_(j+1)^(r-1), until one point is left.
    """
    t = np.asarray(t, dtype=float)[:, None, None]
    points = np.broadcast_to(np.asarray(control, dtype=float), (t.shape[0], *np.shape(control))).copy()
    while points.shape[1] > 1:
        points = (1.0 - t) * points[:, :-1] + t * points[:, 1:]
    return points[:, 0]


@dataclass(frozen=True)
class BezierDraw:
    """One episode's draw: ``P_i`` and ``P_f`` as indices of the path, and the four control points
    (P_i, P1, P2, P_f) in the path's frame as (arc length, lateral offset) rows (the noise: ``controls[1:3, 1]``)."""

    start: int
    end: int
    controls: np.ndarray


def arc_lengths(points: np.ndarray) -> np.ndarray:
    """Arc length (n,) of each point of a polyline (n, 2), from its first point."""
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])


def draw_bezier(
    points: np.ndarray, stop_index: int, rng: np.random.Generator, sigma: float, max_offset: float = np.inf
) -> BezierDraw:
    """Draw ``P_i`` before the stop line, ``P_f`` after it, and ``P1``, ``P2`` on the path between them, moved
    sideways by N(0, ``sigma``) clipped to +-``max_offset`` metres."""
    n = len(points)
    if not 0 < stop_index < n - 1:
        raise ValueError(f"stop_index {stop_index} must lie strictly inside the path (0, {n - 1})")
    s = arc_lengths(points)
    i = int(rng.integers(0, stop_index))
    f = int(rng.integers(stop_index + 1, n))
    anchors = np.sort(rng.integers(i, f + 1, size=2))
    offsets = np.clip(rng.normal(0.0, sigma, size=2), -max_offset, max_offset)
    controls = np.array([[s[i], 0.0], [s[anchors[0]], offsets[0]], [s[anchors[1]], offsets[1]], [s[f], 0.0]])
    return BezierDraw(i, f, controls)


def frenet_to_xy(points: np.ndarray, sd: np.ndarray) -> np.ndarray:
    """World points (m, 2) of (arc length, left offset) pairs ``sd`` (m, 2) along the polyline ``points``."""
    s = arc_lengths(points)
    tangent = np.gradient(points, axis=0)
    tangent /= np.maximum(np.hypot(tangent[:, 0], tangent[:, 1]), 1e-12)[:, None]
    x = np.interp(sd[:, 0], s, points[:, 0])
    y = np.interp(sd[:, 0], s, points[:, 1])
    tx = np.interp(sd[:, 0], s, tangent[:, 0])
    ty = np.interp(sd[:, 0], s, tangent[:, 1])
    norm = np.maximum(np.hypot(tx, ty), 1e-12)
    left = np.stack([-ty / norm, tx / norm], axis=1)  # the tangent turned by +90 degrees
    return np.stack([x, y], axis=1) + sd[:, 1:2] * left


def perturb_polyline(
    points: np.ndarray,
    stop_index: int,
    rng: np.random.Generator,
    sigma: float,
    max_offset: float = np.inf,
    samples: int = 100,
) -> tuple[np.ndarray, BezierDraw]:
    """Replace the stretch of ``points`` (n, 2) from ``P_i`` to ``P_f`` by the drawn cubic Bezier curve.

    The curve starts at ``P_i`` and ends at ``P_f`` (both kept, offset 0), so the new path joins the old one
    without a jump; every point of it is within ``max_offset`` of the original path. With ``sigma = 0`` the
    curve lies on the original path.
    """
    draw = draw_bezier(points, stop_index, rng, sigma, max_offset)
    curve = frenet_to_xy(points, de_casteljau(draw.controls, np.linspace(0.0, 1.0, samples)))
    return np.concatenate([points[: draw.start], curve, points[draw.end + 1 :]]), draw


def episode_path(
    route: Route, spacing: float, noise: PathNoiseConfig, rng: np.random.Generator, noise_scale: float
) -> tuple[np.ndarray, bool]:
    """The path an active drives this episode: ``route`` sampled every ~``spacing`` m, with its Bezier noise
    (``noise_scale`` times ``noise.control_sigma``) when enabled; and whether it was noised."""
    path = route.polyline(spacing)
    if not (noise.enabled and noise_scale > 0.0):
        return path, False
    stop_index = int(route.stop_s / route.length * (len(path) - 1))
    path, _ = perturb_polyline(path, stop_index, rng, noise.control_sigma * noise_scale, noise.max_offset)
    return path, True
