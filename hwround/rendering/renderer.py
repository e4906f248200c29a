"""Offscreen bird's-eye rendering of a roundabout and its traffic (no display needed).

The road is drawn once per renderer with highway-env's :class:`WorldSurface` and lane graphics (asphalt
polygons under highway-env's lane markings), then every frame blits it and draws the vehicles: passives
coloured by aggressiveness (blue: timid, purple: aggressive), external vehicles in their own colour.
"""

from __future__ import annotations

import numpy as np
import pygame
from highway_env.road.graphics import LaneGraphics, WorldSurface

from hwround.scenarios.roundabout import Roundabout
from hwround.traffic.collisions import box_corners

GRASS = (96, 140, 80)
ASPHALT = (90, 90, 90)
MARKING = (235, 235, 235)
OUTLINE = (20, 20, 20)
EXTERNAL = (240, 240, 240)
# Passives from blue (timid) to purple (aggressive): distinct from the active's green / yellow / red states.
TIMID = np.array([40, 110, 230])
AGGRESSIVE = np.array([150, 40, 190])


def aggressiveness_color(aggressiveness: np.ndarray) -> np.ndarray:
    """RGB (n, 3) uint8 from blue (aggressiveness 0) to purple (1), clipped outside [0, 1]."""
    a = np.clip(np.asarray(aggressiveness, dtype=float), 0.0, 1.0)[..., None]
    return (TIMID * (1.0 - a) + AGGRESSIVE * a).astype(np.uint8)


class TrafficRenderer:
    """Draw a roundabout and vehicles into RGB arrays.

    :param roundabout: the scenario to draw.
    :param size: (width, height) of frames in pixels.
    :param scale: pixels per metre; by default the ring and ``view_radius`` metres around it fit the frame.
    :param center: world point at the frame centre; by default the roundabout's centre.
    :param view_radius: metres around the ring shown when ``scale`` is not given.
    """

    def __init__(
        self,
        roundabout: Roundabout,
        size: tuple[int, int] = (720, 720),
        scale: float | None = None,
        center: np.ndarray | None = None,
        view_radius: float = 40.0,
    ) -> None:
        # Surfaces and drawing need no pygame.init(): that would open audio and display devices.
        self.roundabout = roundabout
        self.size = size
        _xmin, _ymin, _xmax, _ymax = roundabout.bounds
        ring = np.array(roundabout.ring_centers)
        self.center = np.asarray(center if center is not None else ring.mean(axis=0), dtype=float)
        if scale is None:
            extent = roundabout.outer_radius + view_radius + np.abs(ring - self.center).max()
            scale = min(size) / (2.0 * extent)
        self.scale = float(scale)
        self._surface = WorldSurface(size, 0, pygame.Surface(size))
        self._surface.scaling = self.scale
        self._surface.origin = self.center - np.array(size) / (2.0 * self.scale)
        self._background = self._draw_road()

    def world_to_pixel(self, xy: np.ndarray) -> np.ndarray:
        """Pixel (column, row) of world points (n, 2)."""
        return ((np.atleast_2d(xy) - self._surface.origin) * self.scale).astype(int)

    def _draw_road(self) -> pygame.Surface:
        surf = self._surface
        surf.fill(GRASS)
        for lane in self.roundabout.lanes:
            pts, heading = lane.centerline()
            normal = np.stack([-np.sin(heading), np.cos(heading)], axis=1) * (lane.width / 2 + 0.05)
            polygon = np.concatenate([pts + normal, (pts - normal)[::-1]])
            pygame.draw.polygon(surf, ASPHALT, [tuple(p) for p in self.world_to_pixel(polygon)])
        network = self.roundabout.road_network()
        for _from, tos in network.graph.items():
            for _to, lanes in tos.items():
                for lane in lanes:
                    LaneGraphics.display(lane, surf)
        width = max(2, int(0.4 * self.scale))
        for stop in self.roundabout.stop_lines:
            a, b = self.world_to_pixel(stop.endpoints)
            pygame.draw.line(surf, MARKING, tuple(a), tuple(b), width)
        return surf.copy()

    def render(
        self,
        xy: np.ndarray,
        cos_sin: np.ndarray,
        length: np.ndarray,
        width: np.ndarray,
        colors: np.ndarray,
    ) -> np.ndarray:
        """A frame (height, width, 3) uint8 with vehicles as filled rectangles of the given colours."""
        surf = self._surface
        surf.blit(self._background, (0, 0))
        if len(xy):
            corners = box_corners(np.asarray(xy), np.asarray(cos_sin), np.asarray(length), np.asarray(width))
            pixels = ((corners - self._surface.origin) * self.scale).astype(int)
            for poly, color in zip(pixels, colors):
                points = [tuple(p) for p in poly]
                pygame.draw.polygon(surf, tuple(int(c) for c in color), points)
                pygame.draw.polygon(surf, OUTLINE, points, 1)
        return np.transpose(pygame.surfarray.array3d(surf), (1, 0, 2)).copy()

    def render_traffic(self, sim, colors: np.ndarray | None = None) -> np.ndarray:
        """A frame of a :class:`~hwround.traffic.TrafficSimulator`'s current state (``colors``: per row)."""
        live = sim.live()
        if colors is None:
            colors = aggressiveness_color(live.aggressiveness)
            colors[live.external] = EXTERNAL
        return self.render(sim.view.xy, sim.view.cos_sin, live.length, live.width, colors)

    @property
    def surface(self) -> pygame.Surface:
        """The surface of the last frame (for overlays)."""
        return self._surface


def save_png(frame: np.ndarray, path) -> None:
    """Write an RGB frame to a PNG file."""
    surface = pygame.surfarray.make_surface(np.transpose(frame, (1, 0, 2)))
    pygame.image.save(surface, str(path))
