"""The learned passives' compact observation against the semantic raster: its cost, and what it carries.

1. **Cost**: microseconds per vehicle and decision of :func:`hwround.traffic.drivers.learned.observations` (every
   passive at once) against one ego-centred 4-layer 84x84 raster of the active's kind (``EgoView.frame``), on the
   train roundabout at high traffic.
2. **What it carries**: the compact observation of rule-based passives, labelled with the action class their
   rule (IDM, gap acceptance, courtesy) chose (accelerate: > +0.5 m/s^2, brake: < -0.5, else keep), and an MLP
   of the learned driver's size fitted to it: held-out accuracy and per-class recall. High accuracy says the
   features hold what the rule-based drivers decide from; it does not say that a raster would not hold more.

    .venv/bin/python -m benchmarks.passive_observation [--seconds 1800] \
        [--out out/studies/learned_passives/passive_observation.md]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from hwround.config.schema import LearnedDriverConfig
from hwround.envs import RoundaboutInsertionEnv
from hwround.outputs import made_by
from hwround.reporting import table
from hwround.scenarios import make_scenario
from hwround.traffic import TrafficSimulator
from hwround.traffic.drivers.learned import OBSERVATION_SIZE, observations

#: Acceleration thresholds (m/s^2) that turn a rule-based driver's acceleration into the learned actions.
ACCELERATE, BRAKE = 0.5, -0.5
CLASSES = ("accelerate", "keep", "brake")


def rule_dataset(seconds: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Compact observations of rule-based passives at every decision, and the class of what they did."""
    roundabout = make_scenario("train")
    sim = TrafficSimulator(roundabout, "high", seed=seed)
    sim.run(60.0)
    cfg = LearnedDriverConfig()
    longest = float(sim.table.length.max())
    xs, ys = [], []
    for _ in range(int(seconds / (sim.dt * sim.decision_every))):
        obs = observations(sim.driver_view(), cfg, longest)
        ids = sim.vehicles.id[: sim.n].copy()
        sim.step()
        rows = [sim.find_row(int(i)) for i in ids]
        for k, r in enumerate(rows):
            if r is None:
                continue
            a = sim.vehicles.a[r]
            xs.append(obs[k])
            ys.append(0 if a > ACCELERATE else 2 if a < BRAKE else 1)
        for _ in range(sim.decision_every - 1):
            sim.step()
    return np.array(xs, dtype=np.float32), np.array(ys, dtype=np.int64)


def probe(x: np.ndarray, y: np.ndarray, seed: int = 0, epochs: int = 20) -> tuple[float, list[float]]:
    """Held-out (last 20 %) accuracy and per-class recall of a 64x64 tanh MLP fitted to (x, y)."""
    torch.manual_seed(seed)
    split = int(0.8 * len(x))
    net = torch.nn.Sequential(
        torch.nn.Linear(OBSERVATION_SIZE, 64),
        torch.nn.Tanh(),
        torch.nn.Linear(64, 64),
        torch.nn.Tanh(),
        torch.nn.Linear(64, 3),
    )
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    xt, yt = torch.as_tensor(x[:split]), torch.as_tensor(y[:split])
    for _ in range(epochs):
        order = torch.randperm(split)
        for b in range(0, split, 256):
            idx = order[b : b + 256]
            loss = torch.nn.functional.cross_entropy(net(xt[idx]), yt[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
    with torch.no_grad():
        pred = net(torch.as_tensor(x[split:])).argmax(1).numpy()
    held = y[split:]
    recall = [float((pred[held == c] == c).mean()) if (held == c).any() else float("nan") for c in range(3)]
    return float((pred == held).mean()), recall


def compact_cost(repeats: int = 2000) -> tuple[float, int]:
    """Microseconds per vehicle of the compact observation of every passive at once (train, high, loaded)."""
    sim = TrafficSimulator(make_scenario("train"), "high", seed=0)
    sim.run(120.0)
    view, cfg, longest = sim.driver_view(), LearnedDriverConfig(), float(sim.table.length.max())
    start = time.perf_counter()
    for _ in range(repeats):
        observations(view, cfg, longest)
    return (time.perf_counter() - start) / repeats / max(sim.n, 1) * 1e6, sim.n


def raster_cost(repeats: int = 500) -> float:
    """Microseconds of one ego raster (the active's 4 layers, 84 x 84) in the same traffic."""
    env = RoundaboutInsertionEnv(config={"task": {"level": "high"}})
    env.reset(seed=0)
    active, sim = env.actives[0], env.sim
    position, heading = sim.pose_of(active.vehicle_id)
    boxes = sim.boxes()
    start = time.perf_counter()
    for _ in range(repeats):
        env.observer.view.frame(position, heading, boxes, active.static)
    env.close()
    return (time.perf_counter() - start) / repeats * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=1800.0, help="simulated seconds of rule-based traffic")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, help="also write the results to this markdown file")
    args = parser.parse_args()
    compact, n = compact_cost()
    raster = raster_cost()
    x, y = rule_dataset(args.seconds, args.seed)
    accuracy, recall = probe(x, y)
    shares = np.bincount(y, minlength=3) / len(y)
    text = "\n".join(
        [
            made_by(f"python -m benchmarks.passive_observation --seconds {args.seconds:.0f} --seed {args.seed}") + ".",
            "",
            table(
                ["observation", "us per vehicle and decision", "values"],
                [
                    [f"compact (learned passives, {n} vehicles at once)", f"{compact:.1f}", OBSERVATION_SIZE],
                    ["ego raster, 4 x 84 x 84 (the active's)", f"{raster:.1f}", 4 * 84 * 84],
                ],
            ),
            "",
            f"The compact observation costs {raster / compact:.0f}x less per vehicle.",
            "",
            f"Rule-based passives' actions from the compact observation ({len(y):,} decisions, "
            f"{args.seconds:.0f} simulated s at high traffic; classes accelerate / keep / brake "
            f"{shares[0]:.2f} / {shares[1]:.2f} / {shares[2]:.2f}): held-out accuracy {accuracy:.3f}, recall "
            + " / ".join(f"{c} {r:.3f}" for c, r in zip(CLASSES, recall))
            + f" (always the most common class: {shares.max():.3f}).",
        ]
    )
    print(text)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text("# The learned passives' observation\n\n" + text + "\n")


if __name__ == "__main__":
    main()
