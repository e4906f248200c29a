"""Recorded traffic replayed as passives, and the insertion task in it (paper, section Test on Real Data: "recorded
traffic is projected into the synthetic environment").

* :func:`match_tracks` puts each recorded vehicle on the route of the roundabout it drove (the route whose centre
  line lies nearest its positions) and measures its progress along it (arc length at each sample);
* :class:`ReplayInsertionEnv` is the insertion env with no synthetic arrivals: every vehicle of the ego's recording
  (the track file it came from: each file has its own clock) but the ego is in the simulation while it is
  recorded, at its recorded pose and speed (non-reactive, interpolated to the simulation rate), so the renderer
  draws it, the observation sees it, and the baselines read it like a passive; the active is the remaining
  vehicle, the *ego*, held at its own recorded poses whatever the policy outputs, so a policy is asked what it
  would decide, frame by frame, where the recorded driver was.
* :func:`record_tracks` goes the other way: it records a simulation's passives as tracks (the tests' and the
  demos' recordings, since the real data may not be shipped).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hwround.envs.insertion import RoundaboutInsertionEnv
from hwround.replay.tracks import Track
from hwround.scenarios import Roundabout
from hwround.task.spawn import Start
from hwround.traffic import TrafficSimulator

#: Largest mean distance (m) of a track from the centre line of the route it is put on.
MAX_ROUTE_DISTANCE = 2.5
#: Spacing (m) of the route samples tracks are matched against.
MATCH_SPACING = 0.5
#: Samples of a track, spread over it, that choose its route.
MATCH_PROBES = 24
#: Spacing (m) of a replayed vehicle's pose grid (the simulator places it at the grid point below its progress).
POSE_SPACING = 0.1


@dataclass(frozen=True, eq=False)
class RecordedVehicle:
    """A track on a route: ``s`` (n,) is its centre's arc length along the route at each of its samples."""

    track: Track
    route: int
    s: np.ndarray
    distance: float  # mean distance of the track from the route's centre line

    def progress_at(self, time: float) -> tuple[float, float]:
        """Arc length and speed along the route at ``time`` (interpolated)."""
        t = self.track.t
        return float(np.interp(time, t, self.s)), float(np.interp(time, t, self.track.speed))

    def pose_grid(self, route_length: float, spacing: float = POSE_SPACING) -> np.ndarray:
        """The recorded centre at evenly spaced arc lengths of the route (for the simulator's pose grid)."""
        keep = np.concatenate([[True], np.diff(self.s) > 1e-3])  # a standing vehicle: one sample per place
        s, xy = self.s[keep], self.track.xy[keep]
        grid = np.linspace(0.0, route_length, max(2, int(route_length / spacing) + 1))
        return np.stack([np.interp(grid, s, xy[:, 0]), np.interp(grid, s, xy[:, 1])], axis=1)


def project(xy: np.ndarray, points: np.ndarray, arcs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Arc length and distance of each point ``xy`` (n, 2) at its projection on the polyline ``points`` (m, 2),
    whose vertices lie at arc lengths ``arcs`` (m,): the nearest of the projections on every segment."""
    a, b = points[:-1], points[1:]
    ab = b - a
    ab2 = np.maximum((ab**2).sum(axis=1), 1e-12)
    w = np.clip(((xy[:, None, :] - a[None]) * ab[None]).sum(axis=2) / ab2, 0.0, 1.0)  # (n, m - 1)
    foot = a[None] + w[..., None] * ab[None]
    d = np.hypot(*(xy[:, None, :] - foot).transpose(2, 0, 1))
    k = d.argmin(axis=1)
    rows = np.arange(len(xy))
    return arcs[k] + w[rows, k] * (arcs[k + 1] - arcs[k]), d[rows, k]


def match_tracks(
    roundabout: Roundabout, tracks: Sequence[Track], max_distance: float = MAX_ROUTE_DISTANCE
) -> list[RecordedVehicle]:
    """Each track on the route it drove; tracks farther than ``max_distance`` (mean) from every route (a car
    parked off the road, one on a road of the map that is not the roundabout's) are left out."""
    polylines = [r.polyline(MATCH_SPACING) for r in roundabout.routes]
    arcs = [np.linspace(0.0, r.length, len(p)) for r, p in zip(roundabout.routes, polylines)]
    out = []
    for track in tracks:
        # The route from a few samples spread over the track; then every sample projected on it.
        probe = track.xy[np.unique(np.linspace(0, len(track.xy) - 1, MATCH_PROBES).astype(int))]
        keys = []
        for k, (points, s) in enumerate(zip(polylines, arcs)):
            mean = float(project(probe, points, s)[1].mean())
            # Ties between routes that share the track's stretch: the shorter route (its exit comes first).
            keys.append((round(mean, 1), roundabout.routes[k].length, k))
        if not keys:
            continue
        k = min(keys)[2]
        along, distance = project(track.xy, polylines[k], arcs[k])
        if distance.mean() <= max_distance:
            out.append(RecordedVehicle(track, k, np.maximum.accumulate(along), float(distance.mean())))
    return out


class TrackRecorder:
    """Records vehicles of a simulation as tracks: call :meth:`sample` after every simulation step (or add
    ``lambda env: recorder.sample(env.sim)`` to an env's ``step_hooks``), then :meth:`tracks`.

    :param frame_dt: the tracks' sample period (INTERACTION's 0.1 s): the simulation's samples are interpolated
        onto it.
    :param external: record the external vehicles (actives) too, not only the passives.
    """

    def __init__(self, frame_dt: float = 0.1, external: bool = False) -> None:
        self.frame_dt, self.external = frame_dt, external
        self.samples: dict[int, list[tuple]] = {}
        self.sizes: dict[int, tuple[float, float]] = {}

    def sample(self, sim: TrafficSimulator) -> None:
        n, veh, view = sim.n, sim.live(), sim.view
        rows = np.arange(n) if self.external else np.flatnonzero(~veh.external[:n])
        for r in rows:
            vid = int(veh.id[r])
            c, s = view.cos_sin[r]
            v = float(veh.v[r])
            self.samples.setdefault(vid, []).append((sim.time, *view.xy[r], v * c, v * s, float(np.arctan2(s, c))))
            self.sizes[vid] = (float(veh.length[r]), float(veh.width[r]))

    def tracks(self) -> list[Track]:
        """One track per vehicle seen over two frames or more, on the ``frame_dt`` grid (ids: vehicle id + 1)."""
        out = []
        for vid, rows in sorted(self.samples.items()):
            a = np.array(rows)
            grid = np.arange(np.ceil(a[0, 0] / self.frame_dt - 1e-9), np.floor(a[-1, 0] / self.frame_dt + 1e-9) + 1)
            t = grid * self.frame_dt
            if len(t) < 2:
                continue
            cols = [np.interp(t, a[:, 0], a[:, k]) for k in range(1, 5)]
            heading = np.interp(t, a[:, 0], np.unwrap(a[:, 5]))
            xy, vel = np.stack(cols[:2], axis=1), np.stack(cols[2:], axis=1)
            out.append(Track(vid + 1, "car", t, xy, vel, (heading + np.pi) % (2 * np.pi) - np.pi, *self.sizes[vid]))
        return out


def record_tracks(sim: TrafficSimulator, duration: float, frame_dt: float = 0.1) -> list[Track]:
    """Run ``sim`` for ``duration`` s and record its passives every ``frame_dt`` s as tracks (world frame)."""
    recorder = TrackRecorder(frame_dt)
    for _ in range(int(round(duration / sim.dt))):
        sim.step()
        recorder.sample(sim)
    return recorder.tracks()


class ReplayInsertionEnv(RoundaboutInsertionEnv):
    """The insertion task in recorded traffic (see the module's docstring).

    :param recorded: the recorded vehicles (from :func:`match_tracks` on this env's scenario).
    :param config: the env's config (``task.scenario`` must be the roundabout the tracks were matched on).

    :meth:`start` begins an episode with one recorded vehicle as the ego at a recorded time; then :meth:`step` as
    usual. Synthetic arrivals are off and the warm-up is 0: the only traffic is the recording.
    """

    def __init__(self, recorded: Sequence[RecordedVehicle], config: dict | None = None) -> None:
        config = dict(config or {})
        task = dict(config.get("task", {}))
        task.update({"warmup": 0.0, "continuous_traffic": False, "time_limit": task.get("time_limit", 3600.0)})
        config["task"] = task
        self.recorded = list(recorded)
        self.ego: RecordedVehicle | None = None
        self.t0 = 0.0
        self._ids: dict[int, int] = {}  # recorded index -> vehicle id in the simulator
        self._by_recording: dict[str, list[int]] = {}  # recording -> its vehicles' indices
        for k, rv in enumerate(self.recorded):
            self._by_recording.setdefault(rv.track.recording, []).append(k)
        super().__init__(config)
        self.step_hooks.append(ReplayInsertionEnv.sync)

    def immutable_parts(self) -> list:
        return [*super().immutable_parts(), self.recorded, *self.recorded]  # the recording: shared by copies

    def start(self, ego: int, time: float, aggressiveness: float, target_speed: float | None = None, seed: int = 0):
        """Reset with recorded vehicle ``ego`` as the active, the recording at ``time``; returns reset()'s pair.
        ``target_speed`` (the policy's input) defaults to the middle of the task's range."""
        if target_speed is None:
            target_speed = float(np.mean(self.task.target_speed))
        self.ego, self.t0 = self.recorded[ego], float(time)
        route = self.roundabout.routes[self.ego.route]  # built by the reset highway-env's __init__ makes
        options = {"entry": route.entry, "exit": route.exit, "aggressiveness": aggressiveness}
        options["target_speed"] = target_speed
        _obs, info = self.reset(seed=seed, options=options)
        self.sim.set_pose_grid(self.actives[0].vehicle_id, self.ego.pose_grid(route.length))
        self.sync()
        self.actives[0].frames.clear()
        frame = self._frame(self.actives[0])  # the stack starts from the recording at ``time``
        for _ in range(self.task.observation.frames):
            self.actives[0].frames.append(frame)
        return self.observation(self.actives[0]), info

    def _make_road(self, seed: int | None) -> None:
        super()._make_road(seed)
        if self.sim.arrival_rates.any():  # the first build: the same road without arrivals, room for the recording
            task = self.task
            self.sim = TrafficSimulator(
                self.roundabout,
                task.level,
                task.drivers,
                task.simulation,
                seed=0,
                extra_capacity=len(self.recorded) + 1,
                arrival_rates=np.zeros(self.roundabout.n_legs),
            )
        self.sim.reset(0 if seed is None else seed)
        self._ids = {}
        if self.ego is not None:
            self.sync()

    def _fit_start(self, route, target_speed, rng, cfg, scan=None) -> Start | None:
        if self.ego is None:
            return super()._fit_start(route, target_speed=target_speed, rng=rng, cfg=cfg, scan=scan)
        s, v = self.ego.progress_at(self.t0)
        return Start(s, v)

    def recorded_index(self, vehicle_id: int) -> int | None:
        """Which recorded vehicle a simulated one replays (the ego's index for the active; None: neither)."""
        if self.actives and vehicle_id == self.actives[0].vehicle_id and self.ego is not None:
            return self.recorded.index(self.ego)
        return next((k for k, v in self._ids.items() if v == vehicle_id), None)

    def recording_time(self) -> float:
        """The recording's clock now."""
        return self.t0 + self.sim.time

    def sync(self) -> None:
        """Put every vehicle of the ego's recording where the recording has it now: added while it is recorded,
        removed after; the ego (the active) at its own recorded progress. Other recordings' vehicles never
        enter: their clocks are not this one."""
        sim, now = self.sim, self.recording_time()
        for k in self._by_recording.get(self.ego.track.recording, []) if self.ego is not None else []:
            rv = self.recorded[k]
            if rv is self.ego:
                continue
            vid = self._ids.get(k)
            present = rv.track.present(now)
            if vid is not None and not sim.has_vehicle(vid):
                vid = None  # left at the end of its route
            if present and vid is None and k not in self._ids:
                s, v = rv.progress_at(now)
                length = self.roundabout.routes[rv.route].length
                vid = sim.add_vehicle(rv.route, s, v, length=rv.track.length, width=rv.track.width, external=True)
                sim.set_pose_grid(vid, rv.pose_grid(length))
                self._ids[k] = vid
            elif vid is not None and not present:
                sim.remove_vehicle(vid)
            elif vid is not None:
                sim.set_progress(vid, *rv.progress_at(now))
        if self.actives and self.ego is not None and self.row(self.actives[0]) is not None:
            sim.set_progress(self.actives[0].vehicle_id, *self.ego.progress_at(now))
        sim.refresh_view()
