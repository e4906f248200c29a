"""Roundabout geometry: lanes, routes, yield lines and conflict zones, as highway-env road networks."""

from hwround.scenarios.library import describe_roundabout, generate_roundabout, make_scenario
from hwround.scenarios.roundabout import (
    ConflictSpan,
    ConflictZone,
    GeometryError,
    LanePiece,
    Roundabout,
    Route,
    StopLine,
    build_roundabout,
)

__all__ = [
    "ConflictSpan",
    "ConflictZone",
    "GeometryError",
    "LanePiece",
    "Roundabout",
    "Route",
    "StopLine",
    "build_roundabout",
    "describe_roundabout",
    "generate_roundabout",
    "make_scenario",
]
