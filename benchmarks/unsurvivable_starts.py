"""No start that no policy survives, over the protocol's own 3,000 episodes per level: an active that always
waits never crashes (4 s available time), and critical-gap acceptance (``gap:5``) never crashes in the first 2 s
of an episode. ``tests/task/test_unsurvivable_starts.py`` checks the first 300 episodes of each level; this is the full
count. The episodes are cut short because what an unsurvivable start does (an overlap, a follower too close or
too fast, a start too fast to stop at the line) happens in the first seconds.

    .venv/bin/python -m benchmarks.unsurvivable_starts                        # train and campus, 3,000 per level
    .venv/bin/python -m benchmarks.unsurvivable_starts --episodes 500 --scenarios train

Writes ``benchmarks/results/unsurvivable_starts.md``; exits 1 if any episode crashed.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from hwround.evaluation import evaluate
from hwround.outputs import made_by
from hwround.reporting import table

ROOT = Path(__file__).resolve().parents[1]
#: (policy, available time in s): the two checks.
CHECKS = (("wait", 4.0), ("gap:5", 2.0))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=3000, help="episodes per traffic level (default 3000)")
    parser.add_argument("--scenarios", nargs="+", default=["train", "campus"], help="default: train campus")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results", help="folder of the report")
    args = parser.parse_args()
    rows, crashed = [], []
    for scenario in args.scenarios:
        for policy, time_limit in CHECKS:
            _, records = evaluate([policy], scenario, args.episodes, progress=True, task={"time_limit": time_limit})
            crashes = [(r.level, r.episode) for r in records if r.outcome == "crash"]
            crashed += [(scenario, policy, *c) for c in crashes]
            rows.append([scenario, policy, f"{time_limit:.0f} s", len(records), len(crashes)])
    command = shlex.join(["python", *sys.argv])
    text = table(["scenario", "policy", "available time", "episodes", "crashes"], rows)
    first = ", ".join(f"{s} {p} {lvl} #{e}" for s, p, lvl, e in crashed[:10]) or "none"
    args.out.mkdir(parents=True, exist_ok=True)
    report = args.out / "unsurvivable_starts.md"
    report.write_text(
        f"# Unsurvivable starts\n\n{made_by(command)}.\n\n{text}\n\nCrashed episodes (first 10): {first}\n"
    )
    print(text, f"\ncrashed episodes (first 10): {first}\nwrote {report}", sep="\n")
    return 1 if crashed else 0


if __name__ == "__main__":
    sys.exit(main())
