"""Vectorized collision checks between oriented rectangles (separating axis theorem)."""

from __future__ import annotations

import numpy as np

from hwround.traffic.kernels import near_pairs


def box_corners(xy: np.ndarray, cos_sin: np.ndarray, length: np.ndarray, width: np.ndarray) -> np.ndarray:
    """Corners (n, 4, 2) of rectangles centred at ``xy`` with headings given as unit vectors ``cos_sin``."""
    forward = cos_sin * (length / 2)[:, None]
    left = np.stack([-cos_sin[:, 1], cos_sin[:, 0]], axis=1) * (width / 2)[:, None]
    return np.stack([xy + forward + left, xy - forward + left, xy - forward - left, xy + forward - left], axis=1)


def colliding_pairs(
    xy: np.ndarray, cos_sin: np.ndarray, length: np.ndarray, width: np.ndarray, margin: float = 0.0
) -> np.ndarray:
    """Index pairs (m, 2), ``i < j``, of rectangles that overlap (grown by ``margin`` metres on every side).

    Pairs whose circumscribed circles are apart are discarded first, so the exact test runs on few pairs.
    """
    n = len(xy)
    if n < 2:
        return np.empty((0, 2), dtype=int)
    radius = 0.5 * np.hypot(length, width) + margin
    i, j = near_pairs(np.ascontiguousarray(xy, dtype=float), radius)
    if not len(i):
        return np.empty((0, 2), dtype=int)
    corners = box_corners(xy, cos_sin, length + 2 * margin, width + 2 * margin)
    ci, cj = corners[i], corners[j]  # (p, 4, 2)
    # Candidate separating axes: both edge directions of both boxes.
    axes = np.concatenate(
        [
            cos_sin[i][:, None],
            np.stack([-cos_sin[i][:, 1], cos_sin[i][:, 0]], 1)[:, None],
            cos_sin[j][:, None],
            np.stack([-cos_sin[j][:, 1], cos_sin[j][:, 0]], 1)[:, None],
        ],
        axis=1,
    )  # (p, 4, 2)
    pi = np.einsum("pac,pkc->pak", axes, ci)
    pj = np.einsum("pac,pkc->pak", axes, cj)
    separated = (pi.max(axis=2) < pj.min(axis=2)) | (pj.max(axis=2) < pi.min(axis=2))
    hit = ~separated.any(axis=1)
    return np.stack([i[hit], j[hit]], axis=1)
