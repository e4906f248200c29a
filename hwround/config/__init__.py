"""Typed, validated configuration: YAML files in ``configs/`` loaded into frozen dataclasses."""

from hwround.config.loader import (
    CONFIG_DIR,
    load_experiment,
    load_scenario_config,
    load_yaml,
    scenario_names,
)
from hwround.config.schema import (
    DriverConfig,
    EntryConfig,
    GeneratorConfig,
    RingConfig,
    ScenarioConfig,
    SimulationConfig,
    TrafficExperimentConfig,
    TrafficLevelConfig,
)
from hwround.config.validation import ConfigError, from_mapping, to_mapping

__all__ = [
    "CONFIG_DIR",
    "ConfigError",
    "DriverConfig",
    "EntryConfig",
    "GeneratorConfig",
    "RingConfig",
    "ScenarioConfig",
    "SimulationConfig",
    "TrafficExperimentConfig",
    "TrafficLevelConfig",
    "from_mapping",
    "load_experiment",
    "load_scenario_config",
    "load_yaml",
    "scenario_names",
    "to_mapping",
]
