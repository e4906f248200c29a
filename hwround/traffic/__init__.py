"""Passive traffic: driver styles, the rule-based driver, and the route-based simulator."""

from hwround.traffic.drivers import RuleBasedDriver
from hwround.traffic.routes import RouteTable, build_route_table
from hwround.traffic.simulator import DriverPolicy, TrafficLog, TrafficSimulator, TrafficView
from hwround.traffic.style import Styles, interpolate, sample_styles

__all__ = [
    "DriverPolicy",
    "RouteTable",
    "RuleBasedDriver",
    "Styles",
    "TrafficLog",
    "TrafficSimulator",
    "TrafficView",
    "build_route_table",
    "interpolate",
    "sample_styles",
]
