"""Videos of a policy's episodes: run it on the insertion env and record each episode with the renderer.

It sits above the envs and the baselines (it drives them); the frames themselves come from
:mod:`hwround.rendering`, which reads the state and imports neither.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from hwround.baselines import make_policy
from hwround.config.validation import deep_merge
from hwround.envs import RoundaboutInsertionEnv
from hwround.rendering.video import EpisodeRecorder
from hwround.task.noise import noise_task
from hwround.traffic.drivers.learned import traffic_task


def video_name(policy_spec: str, scenario: str, level: str, seed: int) -> str:
    """The MP4 file name of one episode's video."""
    label = Path(policy_spec).stem if policy_spec.endswith(".zip") else policy_spec.replace(":", "")
    return f"{scenario}_{level}_{label}_seed{seed}.mp4"


def video_paths(
    policy_spec: str, scenario: str, level: str, episodes: int, seed: int, out: str | Path, gif: bool = False
) -> list[Path]:
    """Every file :func:`record_episodes` writes for these arguments (checked before any episode runs)."""
    paths = [Path(out) / video_name(policy_spec, scenario, level, seed + k) for k in range(episodes)]
    return paths + ([p.with_suffix(".gif") for p in paths] if gif else [])


def record_episodes(
    policy_spec: str,
    scenario: str = "train",
    level: str = "high",
    episodes: int = 1,
    seed: int = 0,
    out: str | Path = "videos",
    layers: bool = False,
    gif: bool = False,
    actives: int = 1,
    noise: str | None = None,
    passives: str | None = None,
    task: Mapping[str, Any] | None = None,
    size: tuple[int, int] = (720, 720),
    hold_seconds: float = 1.0,
) -> list[dict]:
    """Run ``episodes`` episodes of a policy and write one video each; returns what was written.

    ``noise`` is a noise spec (:mod:`hwround.task.noise`, e.g. ``camera``): the observation layers then show the
    passives as perceived, and the active drives its perturbed path. ``passives``: ``rule`` or a learned-driver
    model; learned passives show the action each last chose. ``task``: further task keys merged last (the
    mapping of ``--set task.KEY=VALUE ...``, e.g. ``{"drivers": {"learned": {"shield": {"gap": 3}}}}``)."""
    overrides = {"scenario": scenario, "level": level, "actives": actives, **noise_task(noise)}
    env = RoundaboutInsertionEnv(config={"task": deep_merge(overrides, traffic_task(passives, task))})
    policy = make_policy(policy_spec, env, seed=seed)
    fps = env.task.simulation.frequency
    results = []
    for k in range(episodes):
        _obs, _ = env.reset(seed=seed + k)
        recorder = EpisodeRecorder(env, size, layers)
        steps = 0
        while any(a.outcome is None for a in env.actives):
            if hasattr(policy, "act"):
                actions = np.array([policy.act(i) if a.outcome is None else 0 for i, a in enumerate(env.actives)])
            else:
                actions = np.array(
                    [
                        int(np.asarray(policy.predict(env.observation(a), deterministic=True)[0]).ravel()[0])
                        for a in env.actives
                    ]
                )
            env.step_actives(actions)
            steps += 1
        recorder.close()
        simulated = len(recorder.frames)
        outcome = env.actives[0].outcome if actives == 1 else ", ".join(str(a.outcome) for a in env.actives)
        recorder.finish(env.actives[0].outcome if actives == 1 else None, hold=int(hold_seconds * fps))
        paths = recorder.write(Path(out) / video_name(policy_spec, scenario, level, seed + k), fps, gif)
        results.append(
            {
                "paths": paths,
                "simulated_frames": simulated,
                "frames": len(recorder.frames),
                "seconds": len(recorder.frames) / fps,
                "outcome": outcome,
                "decisions": steps,
            }
        )
    env.close()
    return results
