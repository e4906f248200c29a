"""Named scenarios: ``train`` and ``campus`` from their YAML, ``random`` from a seeded generator."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from hwround.config.loader import load_scenario_config
from hwround.config.schema import EntryConfig, GeneratorConfig, RingConfig, ScenarioConfig
from hwround.scenarios.roundabout import GeometryError, Roundabout, build_roundabout

#: How many draws the generator may reject (legs overlapping on the ring) before giving up.
MAX_GENERATOR_ATTEMPTS = 200


def make_scenario(scenario: str | Path | ScenarioConfig, seed: int = 0) -> Roundabout:
    """Build a roundabout by name (``train``, ``campus``, ``random``), YAML path, lanelet2 map path (``.osm``), or
    config object.

    ``seed`` only matters for generator scenarios: the same seed gives the same roundabout.
    """
    config = scenario if isinstance(scenario, ScenarioConfig) else load_scenario_config(scenario)
    if config.map is not None:
        from hwround.scenarios.lanelet import load_lanelet_roundabout  # lanelet2 only where a map is read

        return load_lanelet_roundabout(config.map, config)
    if config.generator is None:
        return build_roundabout(config)
    return generate_roundabout(config, seed)


def generate_roundabout(config: ScenarioConfig, seed: int) -> Roundabout:
    """Draw a valid roundabout from ``config.generator``'s ranges with ``numpy.random.default_rng(seed)``."""
    gen = config.generator
    assert gen is not None
    rng = np.random.default_rng(seed)
    last_error: Exception | None = None
    for _ in range(MAX_GENERATOR_ATTEMPTS):
        ring, entries = _draw(gen, rng)
        try:
            return build_roundabout(config, ring, entries, name=f"{config.name}-{seed}")
        except GeometryError as err:
            last_error = err
    raise GeometryError(f"generator found no valid roundabout in {MAX_GENERATOR_ATTEMPTS} draws: {last_error}")


def _uniform(rng: np.random.Generator, bounds: tuple[float, ...]) -> float:
    return float(rng.uniform(bounds[0], bounds[1]))


def _draw(gen: GeneratorConfig, rng: np.random.Generator) -> tuple[RingConfig, tuple[EntryConfig, ...]]:
    n = int(rng.integers(gen.entries[0], gen.entries[1] + 1))
    diameter = _uniform(rng, gen.inscribed_diameter)
    ring = RingConfig(
        shape="circle",
        inscribed_diameter=diameter,
        circulatory_width=min(_uniform(rng, gen.circulatory_width), diameter / 2 - 1.0),
    )
    # Angles: evenly spread slack above the minimum separation, in random order around the ring.
    slack = 360.0 - n * gen.min_separation_deg
    if slack < 0:
        raise GeometryError(f"{n} legs cannot be {gen.min_separation_deg} deg apart")
    gaps = gen.min_separation_deg + slack * rng.dirichlet(np.ones(n))
    angles = (float(rng.uniform(0.0, 360.0)) + np.concatenate([[0.0], np.cumsum(gaps)[:-1]])) % 360.0
    entries = []
    for angle in angles:
        bend = float(rng.uniform(-gen.bend_deg, gen.bend_deg))
        entries.append(
            EntryConfig(
                angle_deg=float(angle) if angle <= 180 else float(angle) - 360.0,
                approach_length=_uniform(rng, gen.approach_length),
                exit_length=_uniform(rng, gen.approach_length),
                entry_radius=_uniform(rng, gen.entry_radius),
                exit_radius=_uniform(rng, gen.exit_radius),
                bend_deg=bend if abs(bend) > gen.min_bend_deg else 0.0,
                bend_radius=_uniform(rng, gen.bend_radius),
                bend_start=_uniform(rng, gen.bend_start),
            )
        )
    entries.sort(key=lambda e: e.angle_deg % 360.0)
    return ring, tuple(entries)


def describe_roundabout(r: Roundabout) -> str:
    """A one-paragraph human summary of a built roundabout."""
    center = r.ring_centers[0]
    # World y points down the screen: negate it to report map angles (counter-clockwise from east).
    angles = [math.degrees(math.atan2(center[1] - sl.center[1], sl.center[0] - center[0])) % 360 for sl in r.stop_lines]
    legs = ", ".join(f"{a:.0f}" for a in angles)
    return (
        f"{r.name}: {r.n_legs} legs (yield lines at {legs} deg), inscribed diameter {2 * r.outer_radius:.1f} m, "
        f"circulatory width {r.outer_radius - r.inner_radius:.1f} m, {len(r.routes)} routes"
    )
