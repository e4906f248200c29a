"""The active's semantic observation (paper, section Input Space).

The layers of :mod:`hwround.task.layers` (``task.observation.layers``; the paper's four: navigable space, the
active's path, obstacles, the active's stop line), each ``size x size`` pixels covering ``extent x extent`` metres
centred on the active and rotated so that its heading points up the image; ``frames`` consecutive frames are
stacked: ``(4 * 4, 84, 84)`` uint8 by default.

Static layers (they do not change during an episode) are rasterized into a world-aligned raster, packed as the
bits of one byte per cell, and only *sampled* each step (one gather for all of them); dynamic layers (obstacles)
are drawn each step, in the ego frame, from the vehicles' (possibly noised) boxes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pygame

from hwround.config.schema import ObservationConfig
from hwround.scenarios.roundabout import Roundabout, StopLine
from hwround.task.layers import DynamicLayer, Layer, Scene, StaticLayer, resolve_layers
from hwround.traffic.kernels import fill_boxes, sample_static_layers

ON = 255
#: Metres of raster beyond the roundabout's bounds: more than half the view's diagonal, so a view of a vehicle
#: on the map never leaves the raster.
RASTER_MARGIN = 40.0


def strip_polygon(points: np.ndarray, width: float) -> np.ndarray:
    """The outline (2n, 2) of a band of ``width`` metres around a polyline (n, 2)."""
    d = np.gradient(points, axis=0)
    d /= np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)[:, None]
    normal = np.stack([-d[:, 1], d[:, 0]], axis=1) * (width / 2)
    return np.concatenate([points + normal, (points - normal)[::-1]])


class Canvas:
    """One static layer's drawing surface, in world coordinates (metres) on the raster's grid."""

    def __init__(self, shape: tuple[int, int], origin: np.ndarray, resolution: float) -> None:
        self.surface = pygame.Surface(shape)
        self.origin, self.resolution = origin, resolution

    def __getstate__(self) -> dict:
        # A pygame Surface does not pickle: its pixels do.
        return {**self.__dict__, "surface": pygame.surfarray.array3d(self.surface)}

    def __setstate__(self, state: dict) -> None:
        pixels = state.pop("surface")
        self.__dict__.update(state)
        self.surface = pygame.Surface(pixels.shape[:2])
        pygame.surfarray.blit_array(self.surface, pixels)

    def clear(self) -> None:
        self.surface.fill((0, 0, 0))

    def pixels(self) -> np.ndarray:
        """The layer as (x_px, y_px) uint8, 0 or 255."""
        return pygame.surfarray.pixels_red(self.surface).copy()

    def polygon(self, polygon: np.ndarray) -> None:
        pygame.draw.polygon(self.surface, (ON, ON, ON), [tuple(p) for p in (polygon - self.origin) / self.resolution])

    def band(self, points: np.ndarray, width: float) -> None:
        """A band along a polyline, drawn as one convex quad per segment (robust where it bends)."""
        outline = strip_polygon(points, width)
        n = len(points)
        left, right = outline[:n], outline[n:][::-1]
        for k in range(n - 1):
            self.polygon(np.stack([left[k], left[k + 1], right[k + 1], right[k]]))


class WorldRaster:
    """World-aligned raster of the static layers: roundabout-wide ones once, per-episode ones per path."""

    def __init__(
        self, roundabout: Roundabout, config: ObservationConfig, layers: Sequence[Layer] | None = None
    ) -> None:
        xmin, ymin, xmax, ymax = roundabout.bounds
        self.origin = np.array([xmin - RASTER_MARGIN, ymin - RASTER_MARGIN])
        self.resolution = config.raster_resolution
        self.shape = (
            int(np.ceil((xmax - xmin + 2 * RASTER_MARGIN) / self.resolution)),
            int(np.ceil((ymax - ymin + 2 * RASTER_MARGIN) / self.resolution)),
        )
        self.roundabout = roundabout
        layers = resolve_layers(config.layers) if layers is None else tuple(layers)
        #: The static layers, in the order of their bits.
        self.static: tuple[StaticLayer, ...] = tuple(x for x in layers if isinstance(x, StaticLayer))
        self.layers = np.zeros((*self.shape, len(self.static)), dtype=np.uint8)  # indexed [x_px, y_px, bit]
        # One canvas per layer: where two layers overlap (the stop line across the path) both keep their pixels.
        self._canvases = [Canvas(self.shape, self.origin, self.resolution) for _ in self.static]
        whole = Scene(roundabout)
        for bit, layer in enumerate(self.static):
            if not layer.per_episode:
                layer.draw(self._canvases[bit], whole, config)
                self.layers[:, :, bit] = self._canvases[bit].pixels()
        self._pack()

    def draw_episode(self, path: np.ndarray, stop_line: StopLine | None, config: ObservationConfig) -> np.ndarray:
        """Rasterize the per-episode layers of one active's path (a polyline) and stop line; returns its packed
        static layers. Every active keeps its own packed array (several actives share a roundabout, not a path)."""
        scene = Scene(self.roundabout, path, stop_line)
        for bit, layer in enumerate(self.static):
            if layer.per_episode:
                canvas = self._canvases[bit]
                canvas.clear()
                layer.draw(canvas, scene, config)
                self.layers[:, :, bit] = canvas.pixels()
        self._pack()
        return self.flat

    def _pack(self) -> None:
        # The static layers as bits of one byte: a view reads one byte per pixel, then unpacks.
        on = (self.layers > 0).astype(np.uint8)
        packed = np.zeros(self.shape, dtype=np.uint8)
        for bit in range(on.shape[2]):
            packed |= on[..., bit] << bit
        self.flat = packed.reshape(-1)


class EgoView:
    """Cuts ego-centred, heading-up static layers out of a :class:`WorldRaster` and draws the dynamic ones."""

    def __init__(self, raster: WorldRaster, config: ObservationConfig, layers: Sequence[Layer] | None = None) -> None:
        self.raster = raster
        self.config = config
        #: Every layer, in channel order.
        self.layers = resolve_layers(config.layers) if layers is None else tuple(layers)
        static = [k for k, layer in enumerate(self.layers) if isinstance(layer, StaticLayer)]
        #: The channel of each bit of the packed raster.
        self.static_channels = np.asarray(static, dtype=np.int64)
        self.dynamic = [(k, layer) for k, layer in enumerate(self.layers) if isinstance(layer, DynamicLayer)]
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
        """One frame (layers, size, size) uint8 for an active at ``position`` with heading unit vector ``heading``.

        ``boxes``: (m, 5) vehicles as centre x, centre y, heading angle, length, width (world frame);
        ``static``: the active's packed static layers from :meth:`WorldRaster.draw_episode` (default: the last drawn).
        """
        r = self.raster
        out = np.empty((len(self.layers), self.config.size, self.config.size), dtype=np.uint8)
        # The raster's margin exceeds half the view's diagonal, so views of vehicles on the map stay inside;
        # clipping only guards the edges.
        sample_static_layers(
            out,
            r.flat if static is None else static,
            self.static_channels,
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
        for channel, layer in self.dynamic:
            out[channel] = layer.draw(self, position, heading, boxes)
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


def perceive(boxes: np.ndarray, own: int, noise, rng: np.random.Generator, scale: float = 1.0) -> np.ndarray:
    """What the active perceives of ``boxes`` (m, 5: x, y, heading, length, width): Gaussian errors on every
    vehicle's position, heading and size except its own row ``own`` (paper, Perception-noise Injection), each
    sigma of ``noise`` times ``scale`` (this episode's factor)."""
    out = boxes.copy()
    others = np.arange(len(boxes)) != own
    k = int(others.sum())
    out[others, :2] += rng.normal(0.0, noise.position_sigma * scale, (k, 2))
    out[others, 2] += rng.normal(0.0, noise.heading_sigma * scale, k)
    out[others, 3:] = np.maximum(out[others, 3:] + rng.normal(0.0, noise.size_sigma * scale, (k, 2)), 0.1)
    return out


def layers_to_rgb(frame: np.ndarray, layers: Sequence[Layer] | None = None) -> np.ndarray:
    """The layers of one frame side by side as an RGB image (size, k * size, 3), each in its own colour
    (``layers``: those of the frame, default the paper's four)."""
    layers = resolve_layers(ObservationConfig().layers) if layers is None else layers
    if len(layers) != len(frame):
        raise ValueError(f"a frame of {len(frame)} layers cannot be drawn with {len(layers)} layer colours")
    tiles = [
        (frame[k][..., None].astype(np.float32) / 255.0 * np.asarray(layer.colour, np.float32)).astype(np.uint8)
        for k, layer in enumerate(layers)
    ]
    for tile in tiles[:-1]:
        tile[:, -1] = 255  # a white separator
    return np.concatenate(tiles, axis=1)
