"""Per-vehicle state as typed arrays: one row per vehicle, live rows packed at ``0..n-1``.

A removed row is filled with the last live row (a swap-remove), so every per-step computation is a numpy
operation on arrays of length ``n``. :class:`PackedRows` gives any dataclass of same-length arrays that
behaviour; :class:`VehicleState` is the simulator's, and a driver keeps its own memory the same way.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import ClassVar

import numpy as np


class PackedRows:
    """A dataclass of equal-length 1-d arrays whose rows move together.

    Fields named in ``INT_FIELDS`` are int64 (empty: -1), in ``BOOL_FIELDS`` bool (False), the rest float64 (0).
    """

    INT_FIELDS: ClassVar[tuple[str, ...]] = ()
    BOOL_FIELDS: ClassVar[tuple[str, ...]] = ()
    #: The field names, set per class by names() (not inherited: each subclass has its own fields).
    _names: ClassVar[tuple[str, ...]]

    @classmethod
    def empty(cls, capacity: int):
        """Arrays of ``capacity`` rows, each at its empty value."""
        made: dict[str, np.ndarray] = {}
        for name in cls.names():
            if name in cls.INT_FIELDS:
                made[name] = np.full(capacity, -1, dtype=np.int64)
            elif name in cls.BOOL_FIELDS:
                made[name] = np.zeros(capacity, dtype=bool)
            else:
                made[name] = np.zeros(capacity)
        return cls(**made)

    def arrays(self) -> list[np.ndarray]:
        return [getattr(self, name) for name in self.names()]

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The field names, in declaration order (looked up once per class: swap-removes run often)."""
        if "_names" not in cls.__dict__:
            cls._names = tuple(f.name for f in fields(cls))  # type: ignore[arg-type]
        return cls._names

    def __getstate__(self) -> dict:
        # The cached row views share memory with the arrays; a copy (deepcopy, pickle) would turn them into
        # arrays of their own and read stale rows. They are made again on the copy's first use.
        state = self.__dict__.copy()
        state.pop("_views", None)
        return state

    def swap_remove(self, row: int, last: int) -> None:
        """Free ``row`` by copying row ``last`` (the last live row) into it."""
        if row != last:
            for arr in self.arrays():
                arr[row] = arr[last]

    def rows(self, n: int, read_only: bool = False):
        """The same dataclass over the first ``n`` rows (views; ``read_only`` ones refuse writes).

        Views of fixed-capacity arrays stay valid, so they are made once per ``n`` (this runs every step).
        """
        cache = self.__dict__.setdefault("_views", {})
        key = (n, read_only)
        if key not in cache:
            cache[key] = self._make_rows(n, read_only)
        return cache[key]

    def _make_rows(self, n: int, read_only: bool):
        views = {}
        for name in self.names():
            view = getattr(self, name)[:n]
            if read_only:
                view = view.view()
                view.flags.writeable = False
            views[name] = view
        return type(self)(**views)


@dataclass
class VehicleState(PackedRows):
    """What the simulator knows of every vehicle. Style parameters follow from the aggressiveness
    (:mod:`hwround.traffic.style`); times are simulation seconds."""

    id: np.ndarray  # int: unique for the simulator's lifetime
    route: np.ndarray  # int: index into the route table
    s: np.ndarray  # arc length of the centre along the route (m)
    v: np.ndarray  # speed (m/s), never negative
    a: np.ndarray  # acceleration applied last step (m/s^2)
    length: np.ndarray  # m
    width: np.ndarray  # m
    aggressiveness: np.ndarray
    target_speed: np.ndarray  # m/s
    time_headway: np.ndarray  # s (IDM)
    min_gap: np.ndarray  # m (IDM jam distance)
    max_acceleration: np.ndarray  # m/s^2 (IDM)
    comfort_deceleration: np.ndarray  # m/s^2 (IDM)
    lateral_acceleration: np.ndarray  # m/s^2 accepted in curves
    critical_gap: np.ndarray  # s (gap acceptance)
    creep_distance: np.ndarray  # m past the yield line a waiting driver noses in
    courtesy_probability: np.ndarray
    spawn_time: np.ndarray  # s
    stop_time: np.ndarray  # s at which the front crossed the yield line (NaN before)
    free_time: np.ndarray  # s to the yield line alone on the road
    external_acceleration: np.ndarray  # m/s^2, applied to external vehicles instead of the driver's
    committed: np.ndarray  # bool: entering (others treat it as such)
    external: np.ndarray  # bool: driven from outside (the active, a replayed recording)

    INT_FIELDS: ClassVar[tuple[str, ...]] = ("id", "route")
    BOOL_FIELDS: ClassVar[tuple[str, ...]] = ("committed", "external")
