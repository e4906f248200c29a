"""Compiled inner loops of the simulator step (numba), where numpy would spend its time in call overhead.

With about ten vehicles, a vectorized numpy expression over (n, n, K) pairs costs a few microseconds per
operation whatever its size; these loops do the same arithmetic in the same order, so results are identical
to the numpy formulation they replace (the traffic figures in ``benchmarks/results/`` did not move).
Compiled once per machine and cached next to this file (``cache=True``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hwround.traffic.idm import ballistic_rule


@njit(cache=True)
def leader_gaps(
    runs: np.ndarray,
    route: np.ndarray,
    s: np.ndarray,
    length: np.ndarray,
    committed: np.ndarray,
    v: np.ndarray,
    merge_lookahead: float,
    diverge_clearance: float,
    leader_horizon: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each vehicle's leader (row, -1 for none), bumper-to-bumper gap (inf for none) and the leader's speed.

    B (column) leads A (row) through a shared run of their routes (``runs``: (R, R, 3, K) run start on A,
    run start on B, run length with its tail) when B's position along the run, projected onto A's route, is
    ahead of A: while B is on the run, or up to ``merge_lookahead`` before its join if B has committed and A
    too is within that look-ahead of the join, or up to half B's length plus ``diverge_clearance`` past its
    end. The gap is the nearest such projection, bumper to bumper, within ``leader_horizon``. Where two
    vehicles would lead each other (projections through different runs), only the closer relation is kept
    (on a tie, the one whose follower has the lower row).
    """
    n = len(route)
    k_runs = runs.shape[3]
    gap = np.full((n, n), np.inf)
    for a in range(n):
        ra_route = route[a]
        sa = s[a]
        for b in range(n):
            if a == b:
                continue
            pre = merge_lookahead if committed[b] else 0.0
            post = length[b] / 2 + diverge_clearance
            best = np.inf
            for k in range(k_runs):
                ra = runs[ra_route, route[b], 0, k]
                rb = runs[ra_route, route[b], 1, k]
                rl = runs[ra_route, route[b], 2, k]
                u = s[b] - rb  # B's position along the shared run
                proj = ra + u
                joined_or_near = (u >= 0.0) or (sa >= ra - merge_lookahead)
                if u >= -pre and u <= rl + post and proj > sa and joined_or_near:
                    g = proj - sa - (length[a] + length[b]) / 2
                    if g < best:
                        best = g
            gap[a, b] = best if best <= leader_horizon else np.inf
    # Mutual leaders: decided on the gaps before any is dropped.
    drop = np.zeros((n, n), dtype=np.bool_)
    for a in range(n):
        for b in range(n):
            if np.isfinite(gap[a, b]) and np.isfinite(gap[b, a]):
                if gap[a, b] > gap[b, a] or (gap[a, b] == gap[b, a] and a > b):
                    drop[a, b] = True
    leader = np.full(n, -1, dtype=np.int64)
    lgap = np.full(n, np.inf)
    lspeed = v.copy()
    for a in range(n):
        for b in range(n):
            if not drop[a, b] and gap[a, b] < lgap[a]:  # first minimum, as argmin
                lgap[a] = gap[a, b]
                leader[a] = b
        if leader[a] >= 0:
            lspeed[a] = v[leader[a]]
    return leader, lgap, lspeed


@njit(cache=True)
def fill_boxes(
    layer: np.ndarray,
    forward: np.ndarray,
    right: np.ndarray,
    centre: float,
    pixel: float,
    box_forward: np.ndarray,
    box_right: np.ndarray,
    cos_rel: np.ndarray,
    sin_rel: np.ndarray,
    half_length: np.ndarray,
    half_width: np.ndarray,
    reach: np.ndarray,
    value: int,
) -> None:
    """Set to ``value`` the pixels of ``layer`` whose centre lies inside a rectangle (observation's obstacles).

    Pixel centres are at (``forward``, ``right``) metres in the ego frame; rectangle k is centred at
    (``box_forward[k]``, ``box_right[k]``), turned by the angle whose cosine and sine are given, with the given
    half sizes. Only the pixels within ``reach[k]`` (half the diagonal) of its centre are tested.
    """
    n = layer.shape[0]
    for k in range(len(box_forward)):
        row_c = centre - box_forward[k] / pixel
        col_c = centre + box_right[k] / pixel
        rad = reach[k] / pixel + 1
        r0, r1 = max(int(row_c - rad), 0), min(int(row_c + rad) + 2, n)
        c0, c1 = max(int(col_c - rad), 0), min(int(col_c + rad) + 2, n)
        c, s = cos_rel[k], sin_rel[k]
        for i in range(r0, r1):
            for j in range(c0, c1):
                pf = forward[i, j] - box_forward[k]
                pr = right[i, j] - box_right[k]
                along = pf * c + pr * s  # into the vehicle's frame
                across = -pf * s + pr * c
                if abs(along) <= half_length[k] and abs(across) <= half_width[k]:
                    layer[i, j] = value


@njit(cache=True)
def route_pose(
    xy_table: np.ndarray,
    cs_table: np.ndarray,
    length: np.ndarray,
    inv_ds: np.ndarray,
    count: np.ndarray,
    offset: np.ndarray,
    route: np.ndarray,
    s: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Positions and heading vectors (n, 2) at arc length ``s`` on ``route``, interpolated between samples."""
    n = len(route)
    xy = np.empty((n, 2))
    cs = np.empty((n, 2))
    for q in range(n):
        r = route[q]
        x = max(min(s[q], length[r]), 0.0) * inv_ds[r]
        k = min(np.int64(x), count[r] - 2)
        frac = x - k
        i = offset[r] + k
        for c in range(2):
            xy[q, c] = xy_table[i, c] + (xy_table[i + 1, c] - xy_table[i, c]) * frac
            cs[q, c] = cs_table[i, c] + (cs_table[i + 1, c] - cs_table[i, c]) * frac
    return xy, cs


@njit(cache=True)
def sample_static_layers(
    out: np.ndarray,
    packed: np.ndarray,
    channels: np.ndarray,
    forward: np.ndarray,
    right: np.ndarray,
    x: float,
    y: float,
    hx: float,
    hy: float,
    origin_x: float,
    origin_y: float,
    inv_resolution: float,
    rows: int,
    cols: int,
    on: int,
) -> None:
    """Fill the channels ``channels[b]`` of ``out`` (layers, n, n) from bit ``b`` of a packed world raster.

    Each output pixel's centre, at (``forward``, ``right``) metres in the frame of a vehicle at (x, y) with
    heading (hx, hy), is mapped into the world (whose y axis points down the screen: the vehicle's right is
    (-hy, hx)), then to the raster cell it falls in, clipped to the raster's edges.
    """
    n = out.shape[1]
    bits = np.empty((n, n), dtype=np.uint8)
    for i in range(n):
        for j in range(n):
            wx = x + forward[i, j] * hx - right[i, j] * hy
            wy = y + forward[i, j] * hy + right[i, j] * hx
            ix = min(max(np.int64((wx - origin_x) * inv_resolution), 0), rows - 1)
            iy = min(max(np.int64((wy - origin_y) * inv_resolution), 0), cols - 1)
            bits[i, j] = packed[ix * cols + iy]
    # One channel at a time: each pass writes one contiguous layer.
    for b in range(len(channels)):
        layer = out[channels[b]]
        for i in range(n):
            for j in range(n):
                layer[i, j] = ((bits[i, j] >> b) & 1) * on


@njit(cache=True)
def _minimum(a: float, b: float) -> float:
    # numpy's minimum: NaN wins.
    if a != a or b != b:
        return np.nan
    return min(a, b)


@njit(cache=True)
def car_following_targets(
    route: np.ndarray,
    s: np.ndarray,
    front: np.ndarray,
    target_speed: np.ndarray,
    lateral_acceleration: np.ndarray,
    committed: np.ndarray,
    creep_distance: np.ndarray,
    min_gap: np.ndarray,
    yield_leg: np.ndarray,
    leader_gap: np.ndarray,
    leader_speed: np.ndarray,
    kappa_ahead: np.ndarray,
    route_length: np.ndarray,
    inv_ds: np.ndarray,
    count: np.ndarray,
    offset: np.ndarray,
    stop_s: np.ndarray,
    span_start: np.ndarray,
    yield_setback: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What each passive's IDM follows (see :class:`hwround.traffic.drivers.RuleBasedDriver`): its desired
    speed, the gap to its obstacle and the obstacle's speed.

    Desired speed: ``min(target speed, curve speed sqrt(a_lat / |kappa|) at the sharpest curvature ahead)``,
    at least 0.1 m/s. The obstacle is the leader, or a virtual stopped one placed s0 beyond where the front
    should stop, whichever is nearer: past the yield line by the creep distance while not committed,
    ``yield_setback`` before the conflict zone while yielding.
    """
    n = len(route)
    desired = np.empty(n)
    gap = np.empty(n)
    speed = np.empty(n)
    for q in range(n):
        r = route[q]
        x = max(min(s[q], route_length[r]), 0.0) * inv_ds[r]
        kappa = kappa_ahead[offset[r] + min(np.int64(x), count[r] - 1)]
        curve = np.sqrt(lateral_acceleration[q] / max(abs(kappa), 1e-12))  # inf-like (> 1e6) on straights
        desired[q] = max(min(target_speed[q], curve), 0.1)
        s0 = min_gap[q]
        stop_gap = np.inf if committed[q] else stop_s[r] + creep_distance[q] - front[q] + s0
        if yield_leg[q] >= 0:
            stop_gap = _minimum(stop_gap, span_start[r, yield_leg[q]] - yield_setback - front[q] + s0)
        if stop_gap < leader_gap[q]:
            gap[q], speed[q] = stop_gap, 0.0
        else:
            gap[q], speed[q] = leader_gap[q], leader_speed[q]
    return desired, gap, speed


@njit(cache=True)
def advance_vehicles(
    s: np.ndarray,
    v: np.ndarray,
    a: np.ndarray,
    committed: np.ndarray,
    length: np.ndarray,
    route: np.ndarray,
    acceleration: np.ndarray,
    dt: float,
    stop_s: np.ndarray,
    span_start: np.ndarray,
    span_entering: np.ndarray,
    commit_distance: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Move every vehicle one step (:func:`~hwround.traffic.idm.ballistic_rule`), in place; mark commitments.

    Returns which fronts crossed their yield line during the step (n,) and which entered the conflict zone
    of each leg while circulating (n, legs), for the traffic log. A vehicle commits once its front is
    ``commit_distance`` past its yield line.
    """
    n = len(s)
    legs = span_start.shape[1]
    crossed = np.zeros(n, dtype=np.bool_)
    entered = np.zeros((n, legs), dtype=np.bool_)
    for q in range(n):
        new_speed, distance = ballistic_rule(v[q], acceleration[q], dt)
        half = length[q] / 2
        before = s[q] + half
        s[q] += distance
        v[q] = new_speed
        a[q] = acceleration[q]
        after = s[q] + half
        r = route[q]
        crossed[q] = before < stop_s[r] and after >= stop_s[r]
        if after > stop_s[r] + commit_distance:
            committed[q] = True
        for leg in range(legs):
            zone = span_start[r, leg]
            entered[q, leg] = before < zone and after >= zone and not span_entering[r, leg]
    return crossed, entered


@njit(cache=True)
def near_pairs(xy: np.ndarray, radius: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs ``i < j`` (in ``np.triu_indices`` order) whose circles of ``radius`` around ``xy`` overlap."""
    n = len(xy)
    first = np.empty(n * (n - 1) // 2, dtype=np.int64)
    second = np.empty(n * (n - 1) // 2, dtype=np.int64)
    m = 0
    for i in range(n):
        for j in range(i + 1, n):
            dx = xy[i, 0] - xy[j, 0]
            dy = xy[i, 1] - xy[j, 1]
            if dx**2 + dy**2 < (radius[i] + radius[j]) ** 2:
                first[m], second[m] = i, j
                m += 1
    return first[:m], second[:m]


@njit(cache=True)
def lane_leader(runs: np.ndarray, route: np.ndarray, s: np.ndarray, length: np.ndarray, a: int) -> tuple[int, float]:
    """The vehicle physically ahead of row ``a`` on its own lane, and the bumper-to-bumper gap (-1, inf: none).

    Unlike :func:`leader_gaps`, no virtual leaders: B leads A only through a shared run that both have already
    joined (a circulating vehicle ahead of A's merge point is not A's leader while A is still before it), B
    ahead of A, with a positive gap.
    """
    best_row = -1
    best = np.inf
    sa = s[a]
    for b in range(len(route)):
        if b == a:
            continue
        for k in range(runs.shape[3]):
            ra = runs[route[a], route[b], 0, k]
            rb = runs[route[a], route[b], 1, k]
            rl = runs[route[a], route[b], 2, k]
            u = s[b] - rb  # B along the run
            if u >= 0.0 and u <= rl and sa >= ra and sa - ra <= rl:
                g = (ra + u) - sa - (length[a] + length[b]) / 2
                if g > 0.0 and g < best:
                    best = g
                    best_row = b
    return best_row, best
