"""The driver contract (see :mod:`hwround.traffic.drivers`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from hwround.traffic.view import DriverView


@dataclass(frozen=True)
class DriverDecision:
    """What a driver returns for the live rows ``0..n-1`` of a :class:`DriverView`.

    :param acceleration: (n,) m/s^2; rows of external vehicles are ignored (they are driven from outside).
    :param commit: (n,) bool, the drivers that commit to enter now (others treat them as entering from then on);
        None: nobody does.
    :param yields: rows of drivers that start to yield to an entrant now (logged as courtesy); None: nobody.
    """

    acceleration: np.ndarray
    commit: np.ndarray | None = None
    yields: np.ndarray | None = None


class Driver(Protocol):
    """What drives the passives: the rule-based driver implements it; a learned shared policy can too.

    Optional: a ``braking`` attribute (m/s^2, positive), the strongest deceleration the driver uses; a new
    vehicle then enters at a speed it can stop from at that rate, after one decision period, both behind the
    last vehicle of its approach and before its yield line (without it: behind the last vehicle, at its
    style's comfortable deceleration, as the rule-based driver can).
    """

    def reset(self, capacity: int) -> None:
        """Forget everything: the simulator starts empty with room for ``capacity`` rows."""

    def spawned(self, row: int) -> None:
        """A vehicle now occupies ``row`` (set up its memory)."""

    def removed(self, row: int, last: int) -> None:
        """The vehicle of ``row`` left; the one of row ``last`` (the last live row) moved into it."""

    def act(self, view: DriverView) -> DriverDecision:
        """Accelerations and decisions for the live rows of ``view``."""
