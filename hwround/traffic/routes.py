"""Routes as flat, uniformly sampled arrays, and the tables that relate pairs of routes.

The simulator never searches lanes: a vehicle is ``(route, s)``, its pose is a gather from these samples,
and whether vehicle B is ahead of vehicle A comes from precomputed *shared runs*: stretches of lanes two
routes have in common, with the offset between their arc lengths.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from hwround.scenarios.roundabout import Roundabout
from hwround.traffic.kernels import route_pose


@dataclass(frozen=True, eq=False)
class RouteTable:
    """All routes of a roundabout, sampled for the simulator.

    Attributes (R routes, L legs, K most shared runs between two routes, M samples in all):
        xy, cos_sin: (M, 2) sample positions and heading unit vectors; route r owns
            ``offset[r] : offset[r] + count[r]``, spaced ``1 / inv_ds[r]`` metres.
        kappa_ahead: (M,) largest |curvature| within the lookahead ahead of each sample.
        length, stop_s, merge_s, inv_ds: (R,) per route; ``entry``, ``exit``, ``offset``, ``count`` ints.
        run_a, run_b, run_len: (R, R, K) shared run k of routes (a, b) starts at ``run_a`` on a and ``run_b`` on b
            and lasts ``run_len`` metres (``run_len < 0``: no such run).
        run_tail: (R, R, K) how far past the run's end the two routes' centre lines stay closer than the
            separation distance (a diverging lane leaves the ring slowly).
        span_start, span_end: (R, L) the route's stretch in leg l's conflict zone (NaN: does not pass it);
        span_entering: (R, L) true where the route enters at that leg.
    """

    xy: np.ndarray
    cos_sin: np.ndarray
    kappa_ahead: np.ndarray
    offset: np.ndarray
    count: np.ndarray
    inv_ds: np.ndarray
    length: np.ndarray
    stop_s: np.ndarray
    merge_s: np.ndarray
    entry: np.ndarray
    exit: np.ndarray
    run_a: np.ndarray
    run_b: np.ndarray
    run_len: np.ndarray
    run_tail: np.ndarray
    span_start: np.ndarray
    span_end: np.ndarray
    span_entering: np.ndarray

    @cached_property
    def runs(self) -> np.ndarray:
        """(R, R, 3, K) stack of ``run_a``, ``run_b``, ``run_len + run_tail``: one gather fetches all three.

        Missing runs start at +inf on b, so no position can fall inside them.
        """
        run_b = np.where(self.run_len >= 0.0, self.run_b, np.inf)
        return np.ascontiguousarray(np.stack([self.run_a, run_b, self.run_len + self.run_tail], axis=2))

    @property
    def n_routes(self) -> int:
        return len(self.length)

    def pose(self, route: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions (n, 2) and heading unit vectors (n, 2) of vehicles at arc length ``s`` on ``route``."""
        # Samples <= 0.5 m apart on radii >= 5 m: the interpolated heading vector's norm is within 1e-3 of 1.
        return route_pose(self.xy, self.cos_sin, self.length, self.inv_ds, self.count, self.offset, route, s)

    def kappa_at(self, route: np.ndarray, s: np.ndarray) -> np.ndarray:
        x = np.maximum(np.minimum(s, self.length[route]), 0.0) * self.inv_ds[route]
        k = np.minimum(x.astype(np.int64), self.count[route] - 1)
        return self.kappa_ahead[self.offset[route] + k]


def build_route_table(
    roundabout: Roundabout, spacing: float, curvature_lookahead: float, separation: float
) -> RouteTable:
    """Sample every route of ``roundabout`` every ~``spacing`` metres and relate every pair of routes."""
    routes = roundabout.routes
    xy, cs, kappa, offsets, counts, inv_ds = [], [], [], [], [], []
    total = 0
    for r in routes:
        n = int(np.ceil(r.length / spacing)) + 1
        s = np.linspace(0.0, r.length, n)
        pts = r.path.points(s)
        heading = r.path.headings(s)
        curv = np.abs(r.path.curvatures(s))
        # Exact curvature on each side of segment joints: take the larger of the two neighbours.
        window = max(int(np.ceil(curvature_lookahead / (s[1] - s[0]))), 0)
        ahead = np.array([curv[k : k + window + 1].max() for k in range(n)])
        xy.append(pts)
        cs.append(np.stack([np.cos(heading), np.sin(heading)], axis=1))
        kappa.append(ahead)
        offsets.append(total)
        counts.append(n)
        inv_ds.append((n - 1) / r.length)
        total += n

    n_routes, n_legs = len(routes), roundabout.n_legs
    runs = [[_shared_runs(roundabout, a, b) for b in routes] for a in routes]
    k_max = max(1, max(len(x) for row in runs for x in row))
    run_a = np.zeros((n_routes, n_routes, k_max))
    run_b = np.zeros((n_routes, n_routes, k_max))
    run_len = np.full((n_routes, n_routes, k_max), -1.0)
    run_tail = np.zeros((n_routes, n_routes, k_max))
    for ia, row in enumerate(runs):
        for ib, pair in enumerate(row):
            for k, (sa, sb, ln) in enumerate(pair):
                run_a[ia, ib, k], run_b[ia, ib, k], run_len[ia, ib, k] = sa, sb, ln
                run_tail[ia, ib, k] = _tail(routes[ia], routes[ib], sa + ln, sb + ln, separation)

    span_start = np.full((n_routes, n_legs), np.nan)
    span_end = np.full((n_routes, n_legs), np.nan)
    span_entering = np.zeros((n_routes, n_legs), dtype=bool)
    for r in routes:
        for span in r.conflicts:
            span_start[r.index, span.leg] = span.s_start
            span_end[r.index, span.leg] = span.s_end
            span_entering[r.index, span.leg] = span.entering

    return RouteTable(
        xy=np.concatenate(xy),
        cos_sin=np.concatenate(cs),
        kappa_ahead=np.concatenate(kappa),
        offset=np.array(offsets),
        count=np.array(counts),
        inv_ds=np.array(inv_ds),
        length=np.array([r.length for r in routes]),
        stop_s=np.array([r.stop_s for r in routes]),
        merge_s=np.array([r.merge_s for r in routes]),
        entry=np.array([r.entry for r in routes]),
        exit=np.array([r.exit for r in routes]),
        run_a=run_a,
        run_b=run_b,
        run_len=run_len,
        run_tail=run_tail,
        span_start=span_start,
        span_end=span_end,
        span_entering=span_entering,
    )


def _shared_runs(roundabout: Roundabout, a, b) -> list[tuple[float, float, float]]:
    """Maximal stretches of consecutive lanes common to routes ``a`` and ``b``: (start on a, start on b, length)."""
    lanes = roundabout.lanes
    pos_b = {lane: k for k, lane in enumerate(b.lanes)}
    runs = []
    k = 0
    while k < len(a.lanes):
        if a.lanes[k] not in pos_b:
            k += 1
            continue
        j = pos_b[a.lanes[k]]
        start_a, start_b, length = a.lane_starts[k], b.lane_starts[j], 0.0
        while k < len(a.lanes) and j < len(b.lanes) and a.lanes[k] == b.lanes[j]:
            length += lanes[a.lanes[k]].segment.length
            k += 1
            j += 1
        runs.append((float(start_a), float(start_b), length))
    return runs


def _tail(a, b, end_a: float, end_b: float, separation: float, step: float = 0.25, limit: float = 40.0) -> float:
    """Distance past a shared run's end until routes ``a`` and ``b`` are ``separation`` metres apart."""
    if end_a >= a.length - 1e-6 or end_b >= b.length - 1e-6:
        return 0.0
    d = np.arange(0.0, limit, step)
    pa = a.path.points(np.minimum(end_a + d, a.length))
    pb = b.path.points(np.minimum(end_b + d, b.length))
    apart = np.hypot(*(pa - pb).T) >= separation
    return float(d[np.argmax(apart)]) if apart.any() else limit
