"""Roundabout geometry: lanes, routes, yield lines and conflict zones, as highway-env road networks.

Segments (exact lines and arcs, or a map's polylines) make lanes; lanes make a lane graph whose paths are the
routes; conflict zones are ring sectors or polygons.
"""

from hwround.scenarios.geometry import Arc, Line, Path, Polyline, Segment
from hwround.scenarios.library import describe_roundabout, generate_roundabout, make_scenario
from hwround.scenarios.roundabout import (
    ConflictSpan,
    ConflictZone,
    GeometryError,
    LaneGraph,
    LanePiece,
    PolygonZone,
    RingSector,
    Roundabout,
    Route,
    StopLine,
    build_roundabout,
    conflict_span,
)

__all__ = [
    "Arc",
    "ConflictSpan",
    "ConflictZone",
    "GeometryError",
    "LaneGraph",
    "LanePiece",
    "Line",
    "Path",
    "PolygonZone",
    "Polyline",
    "RingSector",
    "Roundabout",
    "Route",
    "Segment",
    "StopLine",
    "build_roundabout",
    "conflict_span",
    "describe_roundabout",
    "generate_roundabout",
    "make_scenario",
]
