"""Videos of the replay's disagreements: for the decision sequences where a policy matched the reference least, the
recorded scene around the waiting car with both decisions written on every frame (``hwround replay --video``)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import imageio.v2 as imageio
import numpy as np

from hwround.replay.decisions import DecisionSequence, ReplayResult
from hwround.replay.labels import EGO_COLOR, VIEW_RADIUS
from hwround.replay.replay import ReplayInsertionEnv

#: Colours of the two decisions on the frames.
ENTER_COLOR, STAY_COLOR = (60, 220, 90), (235, 80, 70)
OTHER_COLOR = (90, 140, 230)


def disagreement_videos(
    env: ReplayInsertionEnv,
    result: ReplayResult,
    sequences: Sequence[DecisionSequence],
    out: str | Path,
    count: int = 3,
    size: tuple[int, int] = (480, 480),
) -> list[Path]:
    """One MP4 for each of the ``count`` sequences with the lowest match in ``result`` (frames at the decision
    rate, every simulation step drawn), named by recording, track id and match; returns the paths."""
    import pygame

    from hwround.rendering import TrafficRenderer

    pygame.font.init()
    font = pygame.font.Font(None, max(18, size[1] // 22))
    by_vehicle = {s.vehicle: s for s in sequences}
    worst = sorted(result.per_sequence, key=lambda r: r["match"])[:count]
    fps = env.task.simulation.frequency
    substeps = max(1, int(round(fps / env.task.policy_frequency)))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for row in worst:
        seq = by_vehicle[row["vehicle"]]
        env.start(seq.vehicle, seq.times[0], result.aggressiveness)
        center = env.sim.view.xy[env.row(env.actives[0])]
        renderer = TrafficRenderer(env.roundabout, size, scale=min(size) / (2 * VIEW_RADIUS), center=center)
        reference = "recorded" if result.reference == "recorded drivers" else result.reference
        frames = []
        for k in range(row["frames"]):
            lines = ((reference, row["human_enters"][k]), (Path(result.policy).stem, row["agent_enters"][k]))
            for _ in range(substeps):  # the recording moves between decisions; the ego is held at its own
                frames.append(_frame(env, renderer, font, lines, seq.times[k] - seq.times[0]))
                env.sim.step()
                env.sync()
        stem = Path(row["recording"]).stem
        path = out / f"disagreement_{stem}_track{row['track_id']}_match{100 * row['match']:.0f}.mp4"
        with imageio.get_writer(path, fps=fps, codec="libx264", macro_block_size=16, ffmpeg_log_level="error") as w:
            for frame in frames:
                w.append_data(frame)
        paths.append(path)
    return paths


def _frame(env: ReplayInsertionEnv, renderer, font, lines, elapsed: float) -> np.ndarray:
    """The scene now, the waiting car green, each (who, enters) line written in its decision's colour."""
    import pygame

    colors = np.tile(np.array([OTHER_COLOR]), (env.sim.n, 1))
    colors[env.row(env.actives[0])] = EGO_COLOR
    renderer.render_traffic(env.sim, colors)
    surf = renderer.surface
    step = font.get_linesize()
    for k, (who, enters) in enumerate(lines):
        text = f"{who}: {'ENTER' if enters else 'stay'}"
        surf.blit(font.render(text, True, ENTER_COLOR if enters else STAY_COLOR), (8, 8 + k * step))
    surf.blit(font.render(f"t {elapsed:4.1f} s", True, (255, 255, 255)), (8, surf.get_height() - step - 4))
    return np.transpose(pygame.surfarray.array3d(surf), (1, 0, 2)).copy()
