"""The layers of the active's observation (paper, section Input Space), one small definition each.

A layer is **static** (it does not change during an episode: drawn into the world-aligned raster, once per
roundabout or once per episode, then sampled at each step in one gather for all static layers) or **dynamic**
(drawn at each step in the ego frame). ``task.observation.layers`` lists the layers in channel order; the image
has ``len(layers)`` channels per frame. The paper's four: navigable space, the active's path, obstacles (every
vehicle, the active included) and the active's stop line.

Add a layer: a drawing function and one :func:`register_layer` call, then name it in
``task.observation.layers``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from hwround.config.registry import Registry
from hwround.config.schema import ObservationConfig
from hwround.scenarios.roundabout import Roundabout, StopLine

if TYPE_CHECKING:
    from hwround.task.observation import Canvas, EgoView

#: Metres added to each lane's width in the navigable layer, so the bands of adjoining lanes overlap (no seam).
LANE_OVERLAP = 0.1
#: Static layers are packed as the bits of one byte per raster cell.
MAX_STATIC_LAYERS = 8


@dataclass(frozen=True)
class Scene:
    """What static layers are drawn from: the roundabout, and the active's path (polyline, world frame) and
    stop line (None for a roundabout-wide layer, or an active with no line ahead)."""

    roundabout: Roundabout
    path: np.ndarray | None = None
    stop_line: StopLine | None = None


@dataclass(frozen=True)
class StaticLayer:
    """A layer drawn into the world raster: ``draw(canvas, scene, config)`` paints the cells that are on.

    ``per_episode``: drawn for each active's path (else once per roundabout, from ``Scene(roundabout)``).
    """

    name: str
    colour: tuple[int, int, int]
    per_episode: bool
    draw: Callable[[Canvas, Scene, ObservationConfig], None]


@dataclass(frozen=True)
class DynamicLayer:
    """A layer drawn at each step: ``draw(view, position, heading, boxes) -> (size, size) uint8``, with
    ``boxes`` (m, 5) the perceived vehicles (centre x, y, heading angle, length, width; world frame)."""

    name: str
    colour: tuple[int, int, int]
    draw: Callable[[EgoView, np.ndarray, np.ndarray, np.ndarray], np.ndarray]


Layer = StaticLayer | DynamicLayer
#: The layers by name; ``task.observation.layers`` picks from these.
LAYERS: Registry[Layer] = Registry("observation layer", "task.observation.layers")


def register_layer(layer: Layer) -> None:
    """Make ``layer`` available by its name in ``task.observation.layers``."""
    if not isinstance(layer, (StaticLayer, DynamicLayer)):
        raise TypeError(f"a layer is a StaticLayer or a DynamicLayer, not {type(layer).__name__}")
    LAYERS.register(layer.name, layer)


def resolve_layers(names: Sequence[str]) -> tuple[Layer, ...]:
    """The layers ``names`` lists, in order; an error names an unknown or repeated one and what is allowed."""
    if not names:
        raise ValueError(f"task.observation.layers is empty; allowed: a list of {LAYERS.allowed()}")
    out = []
    for name in names:
        layer = LAYERS[name]  # NotRegistered (a ValueError) names every layer
        if names.count(name) > 1:
            raise ValueError(f"observation layer {name!r} is listed twice in {list(names)}")
        out.append(layer)
    static = [layer.name for layer in out if isinstance(layer, StaticLayer)]
    if len(static) > MAX_STATIC_LAYERS:
        raise ValueError(f"{len(static)} static layers {static}; allowed: at most {MAX_STATIC_LAYERS}")
    return tuple(out)


# ------------------------------------------------------------------------------------------ the paper's layers


def draw_navigable(canvas: Canvas, scene: Scene, config: ObservationConfig) -> None:
    """Navigable space: every lane of the roundabout as a band of its width."""
    for lane in scene.roundabout.lanes:
        canvas.band(lane.centerline()[0], lane.width + LANE_OVERLAP)


def draw_path(canvas: Canvas, scene: Scene, config: ObservationConfig) -> None:
    """The active's path, as wide as a car (``observation.path_width``); none for a roundabout-wide layer."""
    if scene.path is not None:
        canvas.band(scene.path, config.path_width)


def draw_stop_line(canvas: Canvas, scene: Scene, config: ObservationConfig) -> None:
    """The active's stop line (``observation.stop_line_width`` thick)."""
    if scene.stop_line is not None:
        canvas.band(scene.stop_line.endpoints, config.stop_line_width)


def draw_obstacles(view: EgoView, position: np.ndarray, heading: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Obstacles: the pixels inside any perceived vehicle's rectangle."""
    return view.obstacles(position, heading, boxes)


for _layer in (
    StaticLayer("navigable", (200, 200, 200), per_episode=False, draw=draw_navigable),
    StaticLayer("path", (60, 200, 60), per_episode=True, draw=draw_path),
    DynamicLayer("obstacles", (230, 60, 60), draw=draw_obstacles),
    StaticLayer("stop_line", (240, 240, 60), per_episode=True, draw=draw_stop_line),
):
    register_layer(_layer)
