"""An experiment on the measurement: does a map's conflict zone measured as a synthetic roundabout's explain the
recorded decisions better?

A synthetic roundabout's zone of a leg is a ring sector from the stop line's upstream end to the leg's merge point
(7.8 m of ring on ``train``, 8.2 m on ``campus``); a map's is where its RightOfWay lanelets lie (on SR 4.4 to 27 m
of ring, some ending 6-7 m before the merge point). This runs ``hwround replay`` with every circulating route's
span of a leg replaced by the ``--length`` metres of it that end at the leg's merge point (the map read as usual,
then its spans rewritten; nothing of the library changes), so its figures sit beside the same command's without
the rewrite.

    python -m studies.real_drivers.zone_length --length 8 -- replay \\
        --map $HWROUND_INTERACTION/maps/DR_USA_Roundabout_SR.osm --tracks ... \\
        --policy gap:3 --baselines --aggressiveness 0.5 --out out/real_drivers/zone8/SR
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

import hwround.scenarios.lanelet as lanelet
from hwround.cli import main as hwround
from hwround.scenarios import Roundabout

#: Sampling of a route around a span when its nearest point to a merge point is looked for (m).
SEARCH_MARGIN, SEARCH_POINTS = 20.0, 3000


def spans_of_length(roundabout: Roundabout, length: float) -> Roundabout:
    """``roundabout`` with each circulating span of a leg the ``length`` metres of the route ending at the point
    nearest the leg's merge point (never before the route's own merge)."""
    merge = {}
    for route in roundabout.routes:
        merge.setdefault(route.entry, route.path.points(np.array([route.merge_s]))[0])
    routes = []
    for route in roundabout.routes:
        spans = []
        for span in route.conflicts:
            if not span.entering:
                s = np.linspace(
                    max(route.merge_s, span.s_start - SEARCH_MARGIN), span.s_end + SEARCH_MARGIN, SEARCH_POINTS
                )
                at = float(s[np.argmin(np.hypot(*(route.path.points(s) - merge[span.leg]).T))])
                span = replace(span, s_start=max(at - length, route.merge_s), s_end=at)
            spans.append(span)
        routes.append(replace(route, conflicts=tuple(sorted(spans, key=lambda c: c.s_start))))
    return replace(roundabout, routes=tuple(routes))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--length", type=float, required=True, help="metres of ring a zone spans, ending at the merge")
    parser.add_argument("command", nargs=argparse.REMAINDER, help="the hwround command (after --)")
    args = parser.parse_args(argv)
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if args.length <= 0 or not command:
        parser.error("--length needs a positive number of metres, and an hwround command after --")
    read = lanelet.load_lanelet_roundabout
    lanelet.load_lanelet_roundabout = lambda path, config: spans_of_length(read(path, config), args.length)
    try:
        return hwround(command)
    finally:
        lanelet.load_lanelet_roundabout = read


if __name__ == "__main__":
    raise SystemExit(main())
