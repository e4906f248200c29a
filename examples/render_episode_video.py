"""Write offscreen MP4 videos (and optionally GIFs) of insertion episodes, every simulated frame.

    .venv/bin/python examples/render_episode_video.py --policy rule:20 --scenario train --level high \\
        --episodes 3 --seed 0 --out videos/ --layers

The same as ``hwround render``; this script shows the Python API.
"""

from __future__ import annotations

import argparse

from hwround.evaluation.videos import record_episodes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", default="gap:5")
    parser.add_argument("--scenario", default="train")
    parser.add_argument("--level", default="high")
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="videos")
    parser.add_argument("--layers", action="store_true")
    parser.add_argument("--gif", action="store_true")
    parser.add_argument("--actives", type=int, default=1)
    parser.add_argument("--noise", help="a noise spec of hwround.task.noise, e.g. camera or camera@0.5")
    args = parser.parse_args()
    for result in record_episodes(
        args.policy,
        scenario=args.scenario,
        level=args.level,
        episodes=args.episodes,
        seed=args.seed,
        out=args.out,
        layers=args.layers,
        gif=args.gif,
        actives=args.actives,
        noise=args.noise,
    ):
        print(result["paths"], f"{result['seconds']:.1f} s", result["outcome"])


if __name__ == "__main__":
    main()
