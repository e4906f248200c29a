"""The active's semantic observation (paper, section Input Space).

Four layers per frame, each ``size x size`` pixels covering ``extent x extent`` metres centred on the active and
rotated so that its heading points up the image: navigable space, the active's path, obstacles (every vehicle,
the active included) and the active's stop line. Four consecutive frames are stacked: ``(16, 84, 84)`` uint8.

Layers that do not change during an episode (navigable space, path, stop line) are rasterized once into a
world-aligned raster and only *sampled* each step (one gather for all three); obstacles are rasterized each
step, in the ego frame, from the vehicles' (possibly noised) boxes.
"""

from __future__ import annotations

import numpy as np
import pygame

from hwround.config.schema import ObservationConfig
from hwround.scenarios.roundabout import Roundabout, StopLine
from hwround.traffic.kernels import fill_boxes, sample_static_layers

LAYERS = ("navigable", "path", "obstacles", "stop_line")
#: Channels of the world raster (the static layers), in the order they are sampled.
_RASTER = ("navigable", "path", "stop_line")
ON = 255


def strip_polygon(points: np.ndarray, width: float) -> np.ndarray:
    """The outline (2n, 2) of a band of ``width`` metres around a polyline (n, 2)."""
    d = np.gradient(points, axis=0)
    d /= np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)[:, None]
    normal = np.stack([-d[:, 1], d[:, 0]], axis=1) * (width / 2)
    return np.concatenate([points + normal, (points - normal)[::-1]])


class WorldRaster:
    """World-aligned raster of the static layers: navigable space once, path and stop line per episode."""

    def __init__(self, roundabout: Roundabout, resolution: float, margin: float = 40.0) -> None:
        xmin, ymin, xmax, ymax = roundabout.bounds
        self.origin = np.array([xmin - margin, ymin - margin])
        self.resolution = resolution
        self.shape = (
            int(np.ceil((xmax - xmin + 2 * margin) / resolution)),
            int(np.ceil((ymax - ymin + 2 * margin) / resolution)),
        )
        self.roundabout = roundabout
        navigable = pygame.Surface(self.shape)
        for lane in roundabout.lanes:
            self._band(navigable, lane.centerline()[0], lane.width + 0.1, (ON, ON, ON))
        self.layers = np.zeros((*self.shape, len(_RASTER)), dtype=np.uint8)  # indexed [x_px, y_px, channel]
        self.layers[:, :, 0] = pygame.surfarray.pixels_red(navigable)
        self._pack()
        self._path = pygame.Surface(self.shape)
        self._stop = pygame.Surface(self.shape)

    def _pixels(self, points: np.ndarray) -> list[tuple[float, float]]:
        return [tuple(p) for p in (points - self.origin) / self.resolution]

    def _polygon(self, surface: pygame.Surface, polygon: np.ndarray, color=(ON, ON, ON)) -> None:
        pygame.draw.polygon(surface, color, self._pixels(polygon))

    def _band(self, surface: pygame.Surface, points: np.ndarray, width: float, color) -> None:
        """A band along a polyline, drawn as one convex quad per segment (robust where it bends)."""
        outline = strip_polygon(points, width)
        n = len(points)
        left, right = outline[:n], outline[n:][::-1]
        for k in range(n - 1):
            self._polygon(surface, np.stack([left[k], left[k + 1], right[k + 1], right[k]]), color)

    def draw_episode(self, path: np.ndarray, stop_line: StopLine | None, config: ObservationConfig) -> np.ndarray:
        """Rasterize one active's path (a polyline) and stop line; returns its packed static layers.

        Every active keeps its own packed array (several actives share a roundabout, not a path).
        """
        # Separate surfaces: where the stop line crosses the path, both layers keep their pixels.
        self._path.fill((0, 0, 0))
        self._band(self._path, path, config.path_width, (ON, ON, ON))
        self.layers[:, :, 1] = pygame.surfarray.pixels_red(self._path)
        self._stop.fill((0, 0, 0))
        if stop_line is not None:
            self._band(self._stop, stop_line.endpoints, config.stop_line_width, (ON, ON, ON))
        self.layers[:, :, 2] = pygame.surfarray.pixels_red(self._stop)
        self._pack()
        return self.flat

    def _pack(self) -> None:
        # The three static layers as bits of one byte: a view reads one byte per pixel, then unpacks.
        on = self.layers > 0
        self.flat = (on[..., 0] | (on[..., 1] << 1) | (on[..., 2] << 2)).astype(np.uint8).reshape(-1)


class EgoView:
    """Cuts ego-centred, heading-up layers out of a :class:`WorldRaster` and draws obstacles."""

    def __init__(self, raster: WorldRaster, config: ObservationConfig) -> None:
        self.raster = raster
        self.config = config
        n = config.size
        self.pixel = config.extent / n  # metres per output pixel
        centre = (n - 1) / 2.0
        rows, cols = np.mgrid[0:n, 0:n].astype(float)
        # Pixel centres in the ego frame: forward up the image (row 0 is ahead), right along columns.
        self.forward = (centre - rows) * self.pixel
        self.right = (cols - centre) * self.pixel
        self.centre = centre

    def frame(
        self, position: np.ndarray, heading: np.ndarray, boxes: np.ndarray, static: np.ndarray | None = None
    ) -> np.ndarray:
        """One frame (4, size, size) uint8 for an active at ``position`` with heading unit vector ``heading``.

        ``boxes``: (m, 5) vehicles as centre x, centre y, heading angle, length, width (world frame);
        ``static``: the active's packed static layers from :meth:`WorldRaster.draw_episode` (default: the last drawn).
        """
        r = self.raster
        out = np.empty((4, self.config.size, self.config.size), dtype=np.uint8)
        # The raster's margin exceeds half the view's diagonal, so views of vehicles on the map stay inside;
        # clipping only guards the edges.
        sample_static_layers(
            out,
            r.flat if static is None else static,
            self.forward,
            self.right,
            float(position[0]),
            float(position[1]),
            float(heading[0]),
            float(heading[1]),
            float(r.origin[0]),
            float(r.origin[1]),
            1.0 / r.resolution,
            r.shape[0],
            r.shape[1],
            ON,
        )
        out[2] = self.obstacles(position, heading, boxes)
        return out

    def obstacles(self, position: np.ndarray, heading: np.ndarray, boxes: np.ndarray) -> np.ndarray:
        """The obstacle layer: pixels whose centre lies inside a vehicle's rectangle."""
        n = self.config.size
        layer = np.zeros((n, n), dtype=np.uint8)
        if not len(boxes):
            return layer
        hx, hy = heading
        d = boxes[:, :2] - position
        fwd = d[:, 0] * hx + d[:, 1] * hy
        right = -d[:, 0] * hy + d[:, 1] * hx
        reach = 0.5 * np.hypot(boxes[:, 3], boxes[:, 4])
        half_view = self.config.extent / 2
        visible = (np.abs(fwd) < half_view + reach) & (np.abs(right) < half_view + reach)
        ks = np.flatnonzero(visible)
        rel = boxes[ks, 2] - np.arctan2(hy, hx)  # the vehicles' headings in the ego frame (0 = the active's)
        fill_boxes(
            layer,
            self.forward,
            self.right,
            self.centre,
            self.pixel,
            fwd[ks],
            right[ks],
            np.cos(rel),
            np.sin(rel),
            boxes[ks, 3] / 2,
            boxes[ks, 4] / 2,
            reach[ks],
            ON,
        )
        return layer


def perceive(boxes: np.ndarray, own: int, noise, rng: np.random.Generator) -> np.ndarray:
    """What the active perceives of ``boxes`` (m, 5: x, y, heading, length, width): Gaussian errors on every
    vehicle's position, heading and size except its own row ``own`` (paper, Perception-noise Injection)."""
    out = boxes.copy()
    others = np.arange(len(boxes)) != own
    k = int(others.sum())
    out[others, :2] += rng.normal(0.0, noise.position_sigma, (k, 2))
    out[others, 2] += rng.normal(0.0, noise.heading_sigma, k)
    out[others, 3:] = np.maximum(out[others, 3:] + rng.normal(0.0, noise.size_sigma, (k, 2)), 0.1)
    return out


def layers_to_rgb(frame: np.ndarray) -> np.ndarray:
    """The 4 layers of one frame side by side as an RGB image (size, 4 * size, 3), each in its own colour."""
    colours = np.array([[200, 200, 200], [60, 200, 60], [230, 60, 60], [240, 240, 60]], dtype=np.float32)
    tiles = [(frame[k][..., None].astype(np.float32) / 255.0 * colours[k]).astype(np.uint8) for k in range(4)]
    for tile in tiles[:-1]:
        tile[:, -1] = 255  # a white separator
    return np.concatenate(tiles, axis=1)
