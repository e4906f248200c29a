"""Driving styles: every passive draws an aggressiveness and a target speed at spawn; the rest follows."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from hwround.config.schema import DriverConfig, ScenarioConfig
from hwround.config.validation import from_mapping

#: Style parameters interpolated between their aggressiveness-0 and aggressiveness-1 values.
STYLE_FIELDS = (
    "time_headway",
    "min_gap",
    "max_acceleration",
    "comfort_deceleration",
    "lateral_acceleration",
    "critical_gap",
    "creep_distance",
    "courtesy_probability",
)


def scenario_drivers(scenario: ScenarioConfig, drivers: DriverConfig) -> DriverConfig:
    """``drivers`` with the keys the scenario's own style sets (``ScenarioConfig.drivers``, e.g. a style
    calibrated to a real map) replaced: a scenario's style wins over the task's for the keys it names."""
    if not scenario.drivers:
        return drivers
    style = from_mapping(DriverConfig, scenario.drivers, source=scenario.name, prefix="drivers")
    return replace(drivers, **{key: getattr(style, key) for key in scenario.drivers})


def interpolate(pair: tuple[float, float], aggressiveness: np.ndarray) -> np.ndarray:
    """Linear interpolation ``x0 + (x1 - x0) * a`` with ``a`` clipped to [0, 1] (styles do not extrapolate)."""
    a = np.clip(aggressiveness, 0.0, 1.0)
    return pair[0] + (pair[1] - pair[0]) * a


@dataclass(frozen=True)
class Styles:
    """Per-vehicle style parameters for ``n`` vehicles (arrays of shape (n,))."""

    aggressiveness: np.ndarray
    target_speed: np.ndarray
    length: np.ndarray
    width: np.ndarray
    params: dict[str, np.ndarray]


def sample_styles(config: DriverConfig, n: int, rng: np.random.Generator) -> Styles:
    """Draw ``n`` driver styles.

    Aggressiveness is uniform on ``config.aggressiveness``; the target speed mixes it (share
    ``target_speed_style_weight``) with independent uniform noise, so aggressive drivers tend to go faster
    without all fast drivers being aggressive.
    """
    lo, hi = config.aggressiveness
    aggr = rng.uniform(lo, hi, n)
    w = config.target_speed_style_weight
    mix = w * np.clip(aggr, 0.0, 1.0) + (1.0 - w) * rng.uniform(0.0, 1.0, n)
    v_lo, v_hi = config.target_speed
    target = v_lo + (v_hi - v_lo) * mix
    length = rng.uniform(*config.length, n)
    width = rng.uniform(*config.width, n)
    params = {name: interpolate(getattr(config, name), aggr) for name in STYLE_FIELDS}
    return Styles(aggr, target, length, width, params)
