"""Episode videos: written, decodable, one frame per simulated step, not blank, the active in its state colour."""

import imageio.v2 as imageio
import numpy as np

from hwround.envs import RoundaboutInsertionEnv
from hwround.evaluation.videos import record_episodes
from hwround.rendering.video import STATE_COLORS, EpisodeRecorder


def test_short_episode_video(tmp_path):
    env = RoundaboutInsertionEnv(config={"task": {"scenario": "train", "level": "low", "time_limit": 4.0}})
    env.reset(seed=0)
    recorder = EpisodeRecorder(env, (320, 320))
    steps_before = env.sim.steps
    actions = [0, 0, 2, 2, 1, 1] * 5
    for a in actions:
        *_, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            break
    simulated = env.sim.steps - steps_before
    recorder.close()
    assert len(recorder.frames) == simulated > 0
    assert all(frame.std() > 10 for frame in recorder.frames[::5])  # not blank
    path = recorder.write(tmp_path / "ep.mp4", fps=15)[0]
    decoded = [f for f in imageio.get_reader(path)]  # (list() asks the stream its length: infinite)
    assert len(decoded) == simulated and decoded[0].shape == (320, 320, 3)


def test_active_colour_matches_its_state(tmp_path):
    env = RoundaboutInsertionEnv(config={"task": {"scenario": "train", "level": "low"}})
    env.reset(seed=1, options={"entry": 0, "exit": 1})
    recorder = EpisodeRecorder(env, (480, 480))
    checked = 0
    for a in [0, 0, 2, 2, 1, 1, 0, 2]:
        env.step(a)
        frame = recorder.frames[-1]
        row = env.row(env.actives[0])
        if row is None:
            break
        col, r = recorder._renderer.world_to_pixel(env.sim.view.xy[row])[0]
        assert tuple(frame[r, col]) == STATE_COLORS[a]
        checked += 1
    recorder.close()
    assert checked >= 4


def test_record_episodes_writes_mp4_and_gif(tmp_path):
    results = record_episodes(
        "permitted",
        "train",
        "low",
        episodes=1,
        seed=0,
        out=tmp_path,
        gif=True,
        layers=True,
        size=(320, 320),
        hold_seconds=0.2,
    )
    r = results[0]
    mp4, gif = r["paths"]
    assert mp4.stat().st_size > 1000 and gif.stat().st_size > 1000
    frames = [f for f in imageio.get_reader(mp4)]
    assert len(frames) == r["frames"] == r["simulated_frames"] + 3
    assert frames[0].shape[1] > 320  # the layers panel beside the scene
    assert r["outcome"] in ("reach", "crash", "time_over")
    assert np.asarray(frames[-1]).std() > 10


def test_several_actives_and_noise(tmp_path):
    results = record_episodes(
        "rule:20",
        "campus",
        "low",
        episodes=1,
        seed=0,
        out=tmp_path,
        actives=2,
        noise="camera",
        size=(320, 320),
        hold_seconds=0.0,
    )
    assert results[0]["paths"][0].exists() and "," in results[0]["outcome"]
