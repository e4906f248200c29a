"""Drivers of the passives: the contract a driver fills, and the registry that picks one by name.

A driver is asked, at every simulation step, for one acceleration per live vehicle and for its decisions
(who commits to enter, who yields); it sees the traffic only through a read-only
:class:`~hwround.traffic.view.DriverView` and keeps its own per-vehicle memory, told of every spawn and
swap-remove. The simulator asks the driver; the driver never reaches into the simulator.

Add a driver: write a class with the four methods of :class:`Driver` and call
``register_driver("name", factory)``; ``drivers.policy: name`` in a config then selects it.
"""

from __future__ import annotations

from collections.abc import Callable

from hwround.config.registry import Registry
from hwround.config.schema import DriverConfig
from hwround.traffic.drivers.base import Driver, DriverDecision
from hwround.traffic.drivers.learned import LearnedDriver
from hwround.traffic.drivers.rule import RuleBasedDriver
from hwround.traffic.view import DriverView

#: Driver factories by name: ``factory(config) -> Driver``.
DRIVERS: Registry[Callable[[DriverConfig], Driver]] = Registry("driver", "drivers.policy")


def register_driver(name: str, factory: Callable[[DriverConfig], Driver]) -> None:
    """Make ``drivers.policy: name`` select ``factory`` (a class taking a :class:`DriverConfig`)."""
    DRIVERS.register(name, factory)


def make_driver(config: DriverConfig) -> Driver:
    """The driver ``config.policy`` names, built from ``config`` (:class:`NotRegistered`, a ValueError, for a
    name no driver has)."""
    return DRIVERS[config.policy](config)


register_driver("rule", RuleBasedDriver)
register_driver("learned", LearnedDriver)

__all__ = [
    "DRIVERS",
    "Driver",
    "DriverDecision",
    "DriverView",
    "LearnedDriver",
    "RuleBasedDriver",
    "make_driver",
    "register_driver",
]
