"""Digests of what the simulator and the env do, to show that a refactor changed nothing observable.

Run it before and after a change; equal digests mean bit-identical behaviour on these runs:
  - traffic: 300 simulated seconds of each level of ``train`` and ``campus`` and of a procedural roundabout
    (seed 3), rule-based drivers: the traffic log (finished, entries, zone entries, collisions, deadlocks,
    courtesy yields, spawns) and every vehicle's pose and speed at each simulated second;
  - env: 4 episodes per level of ``train`` with gap:3 (reads the simulator) and 4 with seeded random output
    states, then 2 with perception and path noise on: every observation (image and vector), reward, reward
    term and outcome; and 2 episodes of 3 actives through ``MultiActiveVecEnv``.

    .venv/bin/python -m benchmarks.behaviour_hash [--out FILE] [--compare benchmarks/results/behaviour_hash.json]

``--compare`` checks the digests against a file written before (exit status 1 when any differs).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

from hwround.baselines import make_policy
from hwround.envs import MultiActiveVecEnv, RoundaboutInsertionEnv
from hwround.outputs import stamp_record, strict_json
from hwround.scenarios import make_scenario
from hwround.traffic import TrafficSimulator

TRAFFIC_SECONDS = 300
EPISODES = 4


class Digest:
    """sha256 over arrays and numbers, fed in order."""

    def __init__(self) -> None:
        self.h = hashlib.sha256()

    def add(self, *values) -> None:
        for value in values:
            self.h.update(np.ascontiguousarray(np.asarray(value)).tobytes())

    def hex(self) -> str:
        return self.h.hexdigest()[:16]


def traffic_digest(scenario: str, level: str, scenario_seed: int | None = None) -> str:
    roundabout = make_scenario(scenario, seed=scenario_seed or 0)
    sim = TrafficSimulator(roundabout, level, seed=0)
    d = Digest()
    steps_per_second = int(round(1.0 / sim.dt))
    for _ in range(TRAFFIC_SECONDS):
        for _ in range(steps_per_second):
            sim.step()
        n = sim.n
        d.add(sim.view.xy, sim.view.front, sim.view.leader, n)
    log = sim.log
    for events in (log.finished, log.entries, log.circulating, log.collisions, log.deadlocks, log.yields):
        d.add(np.asarray(events, dtype=float).reshape(-1))
    d.add(log.spawned)
    return d.hex()


def env_digest(level: str, policy: str, task: dict | None = None, episodes: int = EPISODES) -> str:
    env = RoundaboutInsertionEnv(config={"task": {"scenario": "train", "level": level, **(task or {})}})
    d = Digest()
    rng = np.random.default_rng(0)
    for episode in range(episodes):
        obs, _ = env.reset(seed=episode)
        baseline = make_policy(policy, env, seed=episode) if policy != "random" else None
        done = False
        while not done:
            d.add(obs["image"], obs["vector"])
            action = baseline.act() if baseline is not None else int(rng.integers(3))
            obs, reward, terminated, truncated, info = env.step(action)
            d.add(reward, *(info[k] for k in sorted(info) if k.startswith("r_")), info["output_state"])
            done = terminated or truncated
        d.add(obs["image"], obs["vector"], np.frombuffer(str(info["outcome"]).encode(), dtype=np.uint8))
    env.close()
    return d.hex()


def vec_digest() -> str:
    vec = MultiActiveVecEnv({"task": {"scenario": "train", "level": "medium", "actives": 3}})
    vec.seed(0)
    obs = vec.reset()
    d = Digest()
    rng = np.random.default_rng(1)
    for _ in range(400):
        d.add(obs["image"], obs["vector"])
        obs, rewards, dones, _ = vec.step(rng.integers(3, size=vec.num_envs))
        d.add(rewards, dones)
    vec.close()
    return d.hex()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=None, help="also write the digests to this JSON file")
    parser.add_argument("--compare", type=Path, default=None, help="digests written before (a JSON file)")
    args = parser.parse_args()
    if args.compare is not None and not args.compare.is_file():
        parser.error(f"--compare: no file at {args.compare}")
    digests: dict[str, str] = {}
    for scenario, seed in (("train", None), ("campus", None), ("random", 3)):
        for level in make_scenario(scenario, seed=seed or 0).levels:
            digests[f"traffic/{scenario}/{level}"] = traffic_digest(scenario, level, seed)
            print(f"traffic/{scenario}/{level}: {digests[f'traffic/{scenario}/{level}']}", flush=True)
    noisy = {"perception_noise": {"enabled": True}, "path_noise": {"enabled": True}}
    for level in ("low", "medium", "high"):
        for policy in ("gap:3", "random"):
            digests[f"env/{level}/{policy}"] = env_digest(level, policy)
            print(f"env/{level}/{policy}: {digests[f'env/{level}/{policy}']}", flush=True)
    digests["env/medium/noise"] = env_digest("medium", "random", noisy, episodes=2)
    digests["vec/medium/3 actives"] = vec_digest()
    for key in ("env/medium/noise", "vec/medium/3 actives"):
        print(f"{key}: {digests[key]}")
    if args.out is not None:
        args.out.write_text(strict_json(stamp_record(digests)) + "\n")
        print(f"wrote {args.out}")
    if args.compare is not None:
        before = json.loads(args.compare.read_text())
        before.pop("made_by", None)  # the stamp of the code that wrote them, not a digest
        changed = sorted(k for k in set(before) | set(digests) if before.get(k) != digests.get(k))
        if changed:
            print(f"differ from {args.compare}: {', '.join(changed)}")
            sys.exit(1)
        print(f"all {len(digests)} digests equal those of {args.compare}")


if __name__ == "__main__":
    main()
