"""``hwround render`` and ``demo``: offscreen videos of episodes, and the main job."""

from __future__ import annotations

import argparse

from hwround.baselines.policies import SPECS
from hwround.cli.options import (
    MAX_VIDEOS,
    NOISE_HELP,
    PASSIVES_HELP,
    add_traffic_options,
    bounded,
    evaluation_noise,
    force_argument,
    noise_spec,
    policy_spec,
    refuse_flag_keys,
    traffic_overrides,
    trust_argument,
    writable_dir,
)
from hwround.config import CONFIG_DIR
from hwround.outputs import refuse_overwrite


def _render(args: argparse.Namespace) -> int:
    from hwround.evaluation.videos import record_episodes, video_paths

    writable_dir(args.out)
    refuse_flag_keys(args.set, {"task.scenario": "--scenario", "task.level": "--level"})
    task = traffic_overrides(args)  # bad options are named before any refusal
    # Which episodes, and where their files go: the paths refused before anything runs are the ones recorded.
    episodes = {
        "scenario": args.scenario,
        "level": args.level,
        "episodes": args.episodes,
        "seed": args.seed,
        "out": args.out,
        "gif": args.gif,
    }
    refuse_overwrite(video_paths(args.policy, **episodes), None, args.force, "choose another --out or --seed")
    results = record_episodes(
        args.policy, **episodes, layers=args.layers, actives=args.actives, noise=args.noise, task=task
    )
    for r in results:
        for path in r["paths"]:
            print(
                f"wrote {path}  ({path.stat().st_size / 1e6:.2f} MB, {r['frames']} frames, "
                f"{r['seconds']:.1f} s, outcome: {r['outcome']})"
            )
    return 0


def _demo(args: argparse.Namespace) -> int:
    from hwround.demo import run_demo

    writable_dir(args.out)
    run_demo(args.config, args.out)
    return 0


def register(sub) -> None:
    """Add ``render`` and ``demo`` to the ``hwround`` command's subparsers ``sub``."""
    rd = sub.add_parser("render", help="offscreen MP4 videos of episodes, every simulated frame")
    rd.add_argument("--policy", type=policy_spec, default="gap:5", help=SPECS)
    rd.add_argument("--scenario", default="train")
    rd.add_argument("--level", default="high")
    rd.add_argument(
        "--episodes", type=bounded(int, 1, high=MAX_VIDEOS), default=1, help=f"videos to write (at most {MAX_VIDEOS})"
    )
    rd.add_argument("--seed", type=bounded(int, 0), default=0)
    rd.add_argument("--out", default="videos")
    force_argument(rd)
    rd.add_argument("--layers", action="store_true", help="add the 4 semantic layers of the observation")
    rd.add_argument("--gif", action="store_true", help="write a GIF beside each MP4")
    rd.add_argument("--actives", type=bounded(int, 1), default=1, help="actives in the roundabout at once")
    rd.add_argument(
        "--noise",
        nargs="?",
        const=evaluation_noise(),
        type=noise_spec,
        help=f"{NOISE_HELP}; --noise alone: the evaluation preset",
    )
    add_traffic_options(rd, f"{PASSIVES_HELP}; learned passives show their chosen actions")
    trust_argument(rd)
    rd.set_defaults(func=_render)
    demo = sub.add_parser("demo", help="the main job on the embedded default (what `make demo` runs)")
    demo.add_argument("--config", default=str(CONFIG_DIR / "demo.yaml"))
    demo.add_argument("--out", default="out")
    demo.set_defaults(func=_demo)
