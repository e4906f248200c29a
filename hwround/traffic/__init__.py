"""Passive traffic: the vehicles' typed state, driver styles, the drivers (contract, registry, rule-based
driver) and the route-based simulator."""

from hwround.traffic.drivers import DRIVERS, Driver, DriverDecision, RuleBasedDriver, make_driver, register_driver
from hwround.traffic.routes import RouteTable, build_route_table
from hwround.traffic.simulator import TrafficLog, TrafficSimulator
from hwround.traffic.state import PackedRows, VehicleState
from hwround.traffic.style import Styles, interpolate, sample_styles
from hwround.traffic.view import DriverView, TrafficView

__all__ = [
    "DRIVERS",
    "Driver",
    "DriverDecision",
    "DriverView",
    "PackedRows",
    "RouteTable",
    "RuleBasedDriver",
    "Styles",
    "TrafficLog",
    "TrafficSimulator",
    "TrafficView",
    "VehicleState",
    "build_route_table",
    "interpolate",
    "make_driver",
    "register_driver",
    "sample_styles",
]
