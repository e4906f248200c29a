"""Find and load YAML config files."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import yaml

from hwround.config.schema import ScenarioConfig, TrafficExperimentConfig
from hwround.config.validation import ConfigError, from_mapping

#: The repository's configs/ folder; ``HWROUND_CONFIG_DIR`` points elsewhere.
CONFIG_DIR = Path(os.environ.get("HWROUND_CONFIG_DIR", Path(__file__).resolve().parents[2] / "configs"))


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Parse a YAML file into a mapping, with errors that name the file."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"config file not found: {path}")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise ConfigError(str(path), "<file>", "invalid YAML", f"valid YAML ({err})") from err
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(str(path), "<root>", data, "a mapping of keys to values")
    return data


def scenario_names() -> list[str]:
    """Names of the scenarios shipped in ``configs/scenarios``."""
    return sorted(p.stem for p in (CONFIG_DIR / "scenarios").glob("*.yaml"))


def _scenario_path(name_or_path: str | Path) -> Path:
    candidate = Path(name_or_path)
    if candidate.suffix in (".yaml", ".yml"):
        return candidate
    path = CONFIG_DIR / "scenarios" / f"{name_or_path}.yaml"
    if not path.is_file():
        raise ConfigError("<arguments>", "scenario", str(name_or_path), f"one of {scenario_names()} or a .yaml path")
    return path


def load_scenario_config(name_or_path: str | Path) -> ScenarioConfig:
    """Load a scenario by name (``train``, ``campus``, ``random``) or from a YAML path."""
    path = _scenario_path(name_or_path)
    return from_mapping(ScenarioConfig, load_yaml(path), source=str(path))


def load_experiment(path: str | Path | None = None, **overrides: Any) -> TrafficExperimentConfig:
    """Load a traffic experiment config (defaults when ``path`` is None); ``overrides`` replace top-level keys."""
    data: dict[str, Any] = load_yaml(path) if path is not None else {}
    data.update({k: v for k, v in overrides.items() if v is not None})
    config = from_mapping(TrafficExperimentConfig, data, source=str(path) if path else "<arguments>")
    scenario = load_scenario_config(config.scenario)
    if config.level not in scenario.levels:
        raise ConfigError(
            str(path) if path else "<arguments>", "level", config.level, f"one of {list(scenario.levels)}"
        )
    return config
