"""Bezier path noise (paper, section Perception-noise Injection).

Each episode the active's path is replaced, between a point ``P_i`` (anywhere from the path's start to the stop
line) and a point ``P_f`` (anywhere from the stop line to the path's end), by a cubic Bezier curve whose inner
control points ``P1``, ``P2`` are random points of the path between them, moved by Gaussian noise. The curve is
evaluated with De Casteljau's algorithm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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
    """One episode's draw: ``P_i`` and ``P_f`` as indices of the path, the un-noised anchors of ``P1``, ``P2``,
    and the four control points (P_i, P1, P2, P_f)."""

    start: int
    end: int
    anchors: np.ndarray
    controls: np.ndarray


def draw_bezier(points: np.ndarray, stop_index: int, rng: np.random.Generator, sigma: float) -> BezierDraw:
    """Draw ``P_i`` before the stop line, ``P_f`` after it, and ``P1``, ``P2`` on the path between, plus noise."""
    n = len(points)
    if not 0 < stop_index < n - 1:
        raise ValueError(f"stop_index {stop_index} must lie strictly inside the path (0, {n - 1})")
    i = int(rng.integers(0, stop_index))
    f = int(rng.integers(stop_index + 1, n))
    anchors = points[np.sort(rng.integers(i, f + 1, size=2))]
    noisy = anchors + rng.normal(0.0, sigma, size=(2, 2))
    return BezierDraw(i, f, anchors, np.stack([points[i], noisy[0], noisy[1], points[f]]))


def perturb_polyline(
    points: np.ndarray, stop_index: int, rng: np.random.Generator, sigma: float, samples: int = 100
) -> tuple[np.ndarray, BezierDraw]:
    """Replace the stretch of ``points`` (n, 2) from ``P_i`` to ``P_f`` by the drawn cubic Bezier curve.

    The curve starts at ``P_i`` and ends at ``P_f`` (both kept), so the new path joins the old one
    without a jump. With ``sigma = 0`` on a straight stretch, the curve lies on the original path.
    """
    draw = draw_bezier(points, stop_index, rng, sigma)
    curve = de_casteljau(draw.controls, np.linspace(0.0, 1.0, samples))
    return np.concatenate([points[: draw.start], curve, points[draw.end + 1 :]]), draw
