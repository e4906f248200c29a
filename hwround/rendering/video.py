"""Offscreen episode videos: every simulated frame, the active coloured by its output state, and overlays.

The recorder hooks into :attr:`RoundaboutInsertionEnv.step_hooks`, so it sees every simulation step (15 Hz by
default), not one frame per decision. Colours: the active is green while Permitted, yellow under Caution, red
when Not Permitted (grey before its first decision); passives go from blue (timid) to purple (aggressive);
learned passives carry the action they chose last (+ accelerate, = keep speed, - brake).
"""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pygame

from hwround.rendering.renderer import TrafficRenderer, aggressiveness_color
from hwround.task.actions import OutputState
from hwround.task.layers import StaticLayer
from hwround.task.observation import layers_to_rgb
from hwround.traffic.drivers import LearnedDriver

#: The tile that fills a grid row of the layer panel when the layers are odd in number.
BLANK_LAYER = StaticLayer("blank", (0, 0, 0), per_episode=False, draw=lambda canvas, scene, config: None)

STATE_COLORS = {
    None: (150, 150, 150),
    int(OutputState.PERMITTED): (40, 200, 60),
    int(OutputState.CAUTION): (240, 200, 0),
    int(OutputState.NOT_PERMITTED): (220, 30, 30),
}
STATE_NAMES = {None: "-", 0: "Permitted", 1: "Not Permitted", 2: "Caution"}
#: How a learned passive's last action is marked on it: accelerate, keep speed, brake.
ACTION_MARKS = {0: ("+", (90, 255, 90)), 1: ("=", (255, 255, 255)), 2: ("-", (255, 80, 80))}
TEXT = (255, 255, 255)
SHADOW = (0, 0, 0)


class EpisodeRecorder:
    """Record the frames of an :class:`~hwround.envs.RoundaboutInsertionEnv` while it runs.

    :param env: the env (its ``step_hooks`` get the recorder).
    :param size: (width, height) of the scene in pixels; keep both multiples of 16 for MP4 encoders.
    :param layers: add a panel with the 4 semantic layers of the first active's current observation.
    """

    def __init__(self, env, size: tuple[int, int] = (720, 720), layers: bool = False) -> None:
        pygame.font.init()
        self.env = env.unwrapped
        self.size = size
        self.layers = layers
        self.frames: list[np.ndarray] = []
        self.states: list[list[int | None]] = []  # per frame: the state of each active
        self._renderer = TrafficRenderer(self.env.roundabout, size)
        self._font = pygame.font.Font(None, max(14, size[1] // 30))
        self._big = pygame.font.Font(None, max(24, size[1] // 12))
        self.env.step_hooks.append(self.capture)

    def close(self) -> None:
        if self.capture in self.env.step_hooks:
            self.env.step_hooks.remove(self.capture)

    def _colors(self) -> tuple[np.ndarray, list[int | None]]:
        sim = self.env.sim
        colors = aggressiveness_color(sim.live().aggressiveness)
        states = []
        for active in self.env.actives:
            row = self.env.row(active)
            states.append(active.last_action if active.outcome is None else None)
            if row is not None:
                colors[row] = STATE_COLORS[active.last_action]
        return colors, states

    def capture(self, env=None, outcome: str | None = None) -> None:
        """Draw the current state as one frame."""
        colors, states = self._colors()
        self._renderer.render_traffic(self.env.sim, colors)
        surf = self._renderer.surface
        self._overlay(surf, outcome)
        scene = np.transpose(pygame.surfarray.array3d(surf), (1, 0, 2))
        if self.layers:
            scene = np.concatenate([scene, self._layer_panel()], axis=1)
        self.frames.append(scene)
        self.states.append(states)

    def _text(self, surf, text: str, pos: tuple[int, int], font=None) -> None:
        font = font or self._font
        surf.blit(font.render(text, True, SHADOW), (pos[0] + 1, pos[1] + 1))
        surf.blit(font.render(text, True, TEXT), pos)

    def _passive_actions(self, surf) -> None:
        """Learned passives: the action each drives, written on it (+ accelerate, = keep, - brake; with ! where
        the safety shield replaced the policy's choice)."""
        sim = self.env.sim
        driver = sim.policy
        if not isinstance(driver, LearnedDriver):
            return
        n = sim.n
        pixels = self._renderer.world_to_pixel(sim.view.xy[:n])
        for row in np.flatnonzero(~sim.live().external):
            symbol, color = ACTION_MARKS[int(driver.last_action[row])]
            if driver.overridden[row]:
                symbol += "!"
            text = self._font.render(symbol, True, color)
            x, y = pixels[row]
            surf.blit(text, (x - text.get_width() // 2, y - text.get_height() // 2))

    def _overlay(self, surf, outcome: str | None) -> None:
        env, sim = self.env, self.env.sim
        self._passive_actions(surf)
        line = self._font.get_linesize()
        y = 6
        for k, active in enumerate(env.actives):
            row = env.row(active)
            speed = float(sim.live().v[row]) if row is not None else 0.0
            elapsed = sim.time - active.start_time
            label = f"#{k} " if len(env.actives) > 1 else ""
            self._text(
                surf,
                f"{label}{STATE_NAMES[active.last_action]}  {speed:4.1f} / {active.target_speed:4.1f} m/s"
                f"  aggr {active.aggressiveness:+.2f}  t {elapsed:4.1f} / {env.time_limit:.0f} s",
                (8, y),
            )
            y += line
        final = outcome or (env.actives[0].outcome if len(env.actives) == 1 else None)
        if final is not None:
            text = {"reach": "REACH", "crash": "CRASH", "time_over": "TIME OVER"}[final]
            w, h = self._big.size(text)
            self._text(surf, text, ((self.size[0] - w) // 2, self.size[1] - h - 20), self._big)

    def _layer_panel(self) -> np.ndarray:
        """The layers of the newest observed frame in a grid two wide (2 x 2 for the paper's four), as tall as
        the scene."""
        active = self.env.actives[0]
        frame = active.frames[-1]
        layers = self.env.observer.view.layers
        if len(layers) % 2:  # an empty tile completes the last row
            frame = np.concatenate([frame, np.zeros_like(frame[:1])])
            layers = (*layers, BLANK_LAYER)
        strip = layers_to_rgb(frame, layers)  # (84, k * 84, 3)
        s = frame.shape[1]
        rows = [strip[:, k * 2 * s : (k + 1) * 2 * s] for k in range(len(layers) // 2)]
        grid = np.concatenate(rows, axis=0)  # (k / 2 * 84, 168, 3)
        scale = max(1, self.size[1] // grid.shape[0])
        grid = np.kron(grid, np.ones((scale, scale, 1), dtype=np.uint8))
        panel = np.zeros((self.size[1], grid.shape[1] + (-grid.shape[1]) % 16, 3), dtype=np.uint8)
        panel[: grid.shape[0], : grid.shape[1]] = grid
        return panel

    def finish(self, outcome: str | None = None, hold: int = 0) -> None:
        """Mark the end: repeat the last frame ``hold`` times with the outcome written on it."""
        if hold and self.frames:
            self.capture(outcome=outcome)
            for _ in range(hold - 1):
                self.frames.append(self.frames[-1])
                self.states.append(self.states[-1])

    def write(self, path: str | Path, fps: float, gif: bool = False) -> list[Path]:
        """Write the frames as MP4 (H.264) at ``fps``, and as a GIF too when asked."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        written = []
        with imageio.get_writer(
            path, fps=fps, codec="libx264", quality=7, macro_block_size=16, ffmpeg_log_level="error"
        ) as writer:
            for frame in self.frames:
                writer.append_data(frame)
        written.append(path)
        if gif:
            gif_path = path.with_suffix(".gif")
            imageio.mimsave(gif_path, [f[::2, ::2] for f in self.frames], duration=1000.0 / fps, loop=0)
            written.append(gif_path)
        return written
