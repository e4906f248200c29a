"""One active's observation (paper, section Observation): its semantic bird's-eye frames and its vector.

:class:`ActiveObserver` holds what never changes for a scenario and an observation config (the world raster, the
ego view, each route's static layers) and turns the simulator's state into one active's frame;
:func:`observation_vector` is the vector beside the image stack.
"""

from __future__ import annotations

import numpy as np

from hwround.config.schema import ObservationConfig, PerceptionNoiseConfig
from hwround.scenarios import Roundabout
from hwround.scenarios.roundabout import StopLine
from hwround.task.layers import resolve_layers
from hwround.task.observation import EgoView, WorldRaster, perceive
from hwround.traffic import TrafficSimulator

#: Length of the vector observation: speed, target speed, aggressiveness, last action (one-hot of 3).
VECTOR_SIZE = 6
#: The vector's entries are clipped to +-this (aggressiveness may lie outside [0, 1]; speeds are scaled to ~1).
VECTOR_BOUND = 10.0


class ActiveObserver:
    """Rasterizes what an active sees, for every active of one scenario and observation config.

    Built once per scenario and config and never changed after (but for its cache of each route's static
    layers, which only ever gains the same arrays), so copies of an env share it.

    :param roundabout: the scenario.
    :param config: the observation settings (``task.observation``: layers, size, resolution, frames).
    """

    def __init__(self, roundabout: Roundabout, config: ObservationConfig) -> None:
        layers = resolve_layers(config.layers)
        self.config = config
        self.raster = WorldRaster(roundabout, config, layers)
        self.view = EgoView(self.raster, config, layers)
        self._static: dict[int, np.ndarray] = {}  # route index -> its packed static layers (no path noise)

    def static_layers(self, route: int, path: np.ndarray, stop_line: StopLine | None, noised: bool) -> np.ndarray:
        """The packed static layers (navigable space, path, stop line by default) of an episode on ``route``
        driving ``path``: drawn for a path noised this episode, else drawn once per route and kept."""
        if noised:
            return self.raster.draw_episode(path, stop_line, self.config)
        if route not in self._static:
            self._static[route] = self.raster.draw_episode(path, stop_line, self.config)
        return self._static[route]

    def blank_frame(self) -> np.ndarray:
        """A frame of zeros (for policies that read privileged state instead of images)."""
        return np.zeros((len(self.config.layers), self.config.size, self.config.size), dtype=np.uint8)

    def frame(
        self,
        sim: TrafficSimulator,
        vehicle_id: int,
        static: np.ndarray,
        noise: PerceptionNoiseConfig,
        rng: np.random.Generator,
        noise_scale: float,
    ) -> np.ndarray:
        """The frame vehicle ``vehicle_id`` sees now: the static layers around it, and every other vehicle as
        perceived (with perception noise, ``noise_scale`` times its sigmas, drawn from ``rng``, when enabled)."""
        boxes = sim.boxes()
        if noise.enabled and noise_scale > 0.0:
            boxes = perceive(boxes, sim.row_of(vehicle_id), noise, rng, noise_scale)
        position, heading = sim.pose_of(vehicle_id)
        return self.view.frame(position, heading, boxes, static)


def observation_vector(
    speed: float, target_speed: float, aggressiveness: float, last_action: int | None, speed_scale: float
) -> np.ndarray:
    """The vector observation: speed and target speed over ``speed_scale``, aggressiveness, and the last output
    state one-hot (zeros before the first decision), clipped to +-:data:`VECTOR_BOUND`."""
    vector = np.zeros(VECTOR_SIZE, dtype=np.float32)
    vector[0] = speed / speed_scale
    vector[1] = target_speed / speed_scale
    vector[2] = aggressiveness
    if last_action is not None:
        vector[3 + last_action] = 1.0
    return np.clip(vector, -VECTOR_BOUND, VECTOR_BOUND)
