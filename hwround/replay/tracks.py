"""Recorded vehicle tracks in the INTERACTION dataset's CSV format, in the project's world frame.

A track file has one row per vehicle and frame (10 Hz):
``track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width`` (metres, m/s, radians; the map's
y-up frame). Reading mirrors it into the world frame the scenarios use (y -> -y, psi -> -psi, as
:mod:`hwround.scenarios.lanelet` mirrors the map), so a track lies on the roundabout read from its map.

Only what drives is kept (``agent_type`` car or truck by default); pedestrians and bicycles are left out.

Every recording has its own clock and its own track ids (INTERACTION's files each start at timestamp 0 and track
1), so a track remembers the file it came from by name (:attr:`Track.recording`): the replay puts only vehicles of one
recording on the road together, and a vehicle is named by (recording, track id).
"""

from __future__ import annotations

import csv
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hwround.outputs import atomic_file

#: The columns of an INTERACTION track file, in order.
COLUMNS = ("track_id", "frame_id", "timestamp_ms", "agent_type", "x", "y", "vx", "vy", "psi_rad", "length", "width")
#: Agent types replayed as vehicles.
VEHICLE_TYPES = ("car", "truck")
#: Fastest a recorded vehicle may move between two of its samples (m/s, ~200 km/h): faster is two vehicles
#: given one track id, not one vehicle.
MAX_JUMP_SPEED = 55.0
_MIRROR = np.array([1.0, -1.0])


@dataclass(frozen=True, eq=False)
class Track:
    """One recorded vehicle (world frame): its samples in time order."""

    track_id: int
    agent_type: str
    t: np.ndarray  # (n,) seconds
    xy: np.ndarray  # (n, 2) centre, metres
    velocity: np.ndarray  # (n, 2) m/s
    heading: np.ndarray  # (n,) rad
    length: float
    width: float
    recording: str = ""  # the file it was read from: its clock and its track ids are that file's

    @property
    def key(self) -> tuple[str, int]:
        """The vehicle's name across recordings: (recording, track id)."""
        return self.recording, self.track_id

    @property
    def start(self) -> float:
        return float(self.t[0])

    @property
    def end(self) -> float:
        return float(self.t[-1])

    @property
    def speed(self) -> np.ndarray:
        return np.hypot(self.velocity[:, 0], self.velocity[:, 1])

    def present(self, time: float) -> bool:
        return self.start - 1e-9 <= time <= self.end + 1e-9

    def pose_at(self, time: float) -> tuple[np.ndarray, float, float]:
        """Centre, heading and speed at ``time`` (linear between samples; headings the short way round)."""
        k = int(np.clip(np.searchsorted(self.t, time) - 1, 0, len(self.t) - 2)) if len(self.t) > 1 else 0
        if len(self.t) == 1:
            return self.xy[0], float(self.heading[0]), float(self.speed[0])
        w = float(np.clip((time - self.t[k]) / (self.t[k + 1] - self.t[k]), 0.0, 1.0))
        xy = self.xy[k] + w * (self.xy[k + 1] - self.xy[k])
        turn = (self.heading[k + 1] - self.heading[k] + np.pi) % (2 * np.pi) - np.pi
        speed = self.speed[k] + w * (self.speed[k + 1] - self.speed[k])
        return xy, float(self.heading[k] + w * turn), float(speed)


def load_tracks(path: str | Path, agent_types: Iterable[str] = VEHICLE_TYPES) -> list[Track]:
    """The vehicles of an INTERACTION-format track CSV, by track id, each with ``recording`` set to the file's name;
    errors name the file, line and column.

    Refused, as a file that would replay something else than what was recorded: a file that is not UTF-8 text
    (a byte-order mark is read past), missing columns, values that are not finite numbers, one track id with two
    agent types or sizes, or two samples at one time, timestamps that do not increase with ``frame_id``, and a
    track that moves faster than :data:`MAX_JUMP_SPEED` between two samples (two vehicles under one id).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"track file not found: {path}")
    try:
        return _read_tracks(path, set(agent_types))
    except UnicodeDecodeError as err:
        raise ValueError(
            f"{path} is not a UTF-8 text file (byte {err.start}: {err.reason}); a track file is an "
            "INTERACTION-format CSV"
        ) from None


def _read_tracks(path: Path, keep: set[str]) -> list[Track]:
    rows: dict[int, list[tuple]] = {}
    kinds: dict[int, tuple[str, float, float]] = {}
    first_line: dict[int, int] = {}
    with path.open(newline="", encoding="utf-8-sig") as fh:
        reader = csv.DictReader(fh)
        missing = [c for c in COLUMNS if c not in (reader.fieldnames or ())]
        if missing:
            raise ValueError(f"{path}: the columns {missing} are missing; a track file has {', '.join(COLUMNS)}")
        for line, row in enumerate(reader, start=2):
            if row["agent_type"] not in keep:
                continue
            try:
                tid = int(row["track_id"])
                sample = (
                    int(row["frame_id"]),
                    float(row["timestamp_ms"]) / 1000.0,
                    float(row["x"]),
                    float(row["y"]),
                    float(row["vx"]),
                    float(row["vy"]),
                    float(row["psi_rad"]),
                    line,
                )
                size = (float(row["length"]), float(row["width"]))
            except (TypeError, ValueError):
                raise ValueError(f"{path}, line {line}: a value is not a number: {row}") from None
            if not np.isfinite(sample[1:7]).all() or min(size) <= 0:
                raise ValueError(f"{path}, line {line}: values must be finite, length and width > 0: {row}")
            kind = (row["agent_type"], *size)
            if tid in kinds and kinds[tid] != kind:
                raise ValueError(
                    f"{path}, line {line}: track {tid} is a {kinds[tid][0]} of {kinds[tid][1]:g} x {kinds[tid][2]:g} m "
                    f"on line {first_line[tid]} and a {kind[0]} of {size[0]:g} x {size[1]:g} m here: one track id, "
                    "one vehicle"
                )
            rows.setdefault(tid, []).append(sample)
            kinds[tid] = kind
            first_line.setdefault(tid, line)
    tracks = []
    for tid, samples in sorted(rows.items()):
        a = np.array(sorted(samples))
        _check_track(path, tid, a)
        agent_type, length, width = kinds[tid]
        xy, velocity = a[:, 2:4] * _MIRROR, a[:, 4:6] * _MIRROR
        tracks.append(Track(tid, agent_type, a[:, 1], xy, velocity, -a[:, 6], length, width, path.name))
    return tracks


def _check_track(path: Path, tid: int, a: np.ndarray) -> None:
    """One track's samples (rows ``frame, t, x, y, vx, vy, psi, line``, sorted by frame) as one vehicle's: one
    sample a frame and a time, time increasing with the frame, no jump faster than :data:`MAX_JUMP_SPEED`."""
    frames, t, lines = a[:, 0], a[:, 1], a[:, 7].astype(int)
    for k in range(1, len(a)):
        where = f"{path}, lines {lines[k - 1]} and {lines[k]}: track {tid}"
        if frames[k] == frames[k - 1] or t[k] == t[k - 1]:
            raise ValueError(f"{where} has two samples at frame {int(frames[k])} (t = {t[k]:g} s): one sample each")
        if t[k] < t[k - 1]:
            raise ValueError(
                f"{where}: timestamps run against frame_id (frame {int(frames[k - 1])} at {t[k - 1]:g} s, frame "
                f"{int(frames[k])} at {t[k]:g} s); they must increase together"
            )
        speed = float(np.hypot(*(a[k, 2:4] - a[k - 1, 2:4]))) / (t[k] - t[k - 1])
        if speed > MAX_JUMP_SPEED:
            raise ValueError(
                f"{where} jumps {np.hypot(*(a[k, 2:4] - a[k - 1, 2:4])):.1f} m in {t[k] - t[k - 1]:g} s "
                f"({speed:.0f} m/s, more than {MAX_JUMP_SPEED:g}): two vehicles given one track id?"
            )


def write_tracks(tracks: Iterable[Track], path: str | Path, frame_dt: float = 0.1) -> Path:
    """Write ``tracks`` (world frame) as an INTERACTION-format CSV (map frame); frame ids count ``frame_dt``."""
    path = Path(path)
    with atomic_file(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(COLUMNS)
        for tr in tracks:
            xy, v = tr.xy * _MIRROR, tr.velocity * _MIRROR
            for k, t in enumerate(tr.t):
                writer.writerow(
                    [
                        tr.track_id,
                        int(round(t / frame_dt)) + 1,
                        int(round(t * 1000)),
                        tr.agent_type,
                        f"{xy[k, 0]:.3f}",
                        f"{xy[k, 1]:.3f}",
                        f"{v[k, 0]:.3f}",
                        f"{v[k, 1]:.3f}",
                        f"{-tr.heading[k]:.3f}",
                        f"{tr.length:.2f}",
                        f"{tr.width:.2f}",
                    ]
                )
    return path
