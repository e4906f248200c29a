"""Find and load YAML config files."""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path
from typing import Any

import yaml

from hwround.config.schema import ScenarioConfig, TrafficExperimentConfig
from hwround.config.validation import ConfigError, from_mapping, with_overrides
from hwround.config.yaml_text import DuplicateKey, TooLarge, load_yaml_text

#: The shipped configs (package data, so an installed wheel has them too); ``HWROUND_CONFIG_DIR`` points elsewhere.
PACKAGE_CONFIG_DIR = Path(__file__).resolve().parents[1] / "configs"
CONFIG_DIR = Path(os.environ.get("HWROUND_CONFIG_DIR", PACKAGE_CONFIG_DIR))


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Parse a YAML file into a mapping, with errors that name the file.

    Refused: a missing file, a file that is not UTF-8 text, invalid YAML, a key given twice, a document whose
    aliases expand it beyond :data:`~hwround.config.yaml_text.MAX_VALUES` values, a file with no settings
    (empty, or only comments), and a top level that is not a mapping. Merge keys (``<<: *base``) are taken.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"config file not found: {path}")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as err:
        raise ConfigError(
            str(path),
            "<file>",
            f"bytes that are not UTF-8 ({err.reason} at byte {err.start})",
            "a UTF-8 YAML text file",
        ) from err
    try:
        data = load_yaml_text(text.removeprefix("\ufeff"))
    except DuplicateKey as err:
        raise ConfigError(
            str(path), str(err.key), f"given twice (lines {err.first_line} and {err.line})", "each key once"
        ) from err
    except TooLarge as err:
        raise ConfigError(
            str(path),
            "<file>",
            f"a document whose aliases expand it to more than {err.limit:,} values",
            "a config without alias chains (refused before it is expanded)",
        ) from None
    except yaml.YAMLError as err:
        raise ConfigError(str(path), "<file>", "invalid YAML", f"valid YAML ({err})") from err
    if data is None:
        raise ConfigError(
            str(path), "<file>", "no settings (the file is empty or holds only comments)", "a mapping of keys to values"
        )
    if not isinstance(data, dict):
        raise ConfigError(str(path), "<root>", data, "a mapping of keys to values")
    return data


def scenario_names() -> list[str]:
    """Names of the scenarios shipped in ``configs/scenarios``."""
    return sorted(p.stem for p in (CONFIG_DIR / "scenarios").glob("*.yaml"))


#: The suffix of lanelet2 map files: a scenario given as such a path is that map with :data:`MAP_DEFAULTS`.
MAP_SUFFIX = ".osm"
#: Traffic levels, time limit and description of a map given without a scenario YAML of its own.
MAP_DEFAULTS = "map_defaults.yaml"


#: A scenario named ``interaction:<map>`` is that INTERACTION map in the dataset folder this variable names.
DATA_VARIABLE = "HWROUND_INTERACTION"
#: The prefix of such names; ``<map>`` is a map's file stem (``DR_USA_Roundabout_SR``) or its last part (``SR``).
INTERACTION_PREFIX = "interaction:"


def interaction_map(name: str, root: str | Path | None = None) -> Path:
    """The map file of ``interaction:<map>`` in the dataset folder ``root`` (default ``$HWROUND_INTERACTION``),
    in INTERACTION's own layout (``maps/<map>.osm``); the dataset is never shipped, so a missing copy is named."""
    code = name[len(INTERACTION_PREFIX) :] if name.startswith(INTERACTION_PREFIX) else name
    if root is None:
        root = os.environ.get(DATA_VARIABLE)
        if not root:
            raise ConfigError(
                "<arguments>", "scenario", name, f"a copy of the INTERACTION dataset named by ${DATA_VARIABLE}"
            )
    maps = Path(root) / "maps"
    found = sorted(maps.glob(f"*{MAP_SUFFIX}"))
    for path in found:
        if code and (path.stem == code or path.stem.endswith("_" + code)):
            return path
    raise ConfigError(
        "<arguments>", "scenario", name, f"{INTERACTION_PREFIX}<map> of the maps in {maps}: {[p.stem for p in found]}"
    )


def _scenario_path(name_or_path: str | Path) -> Path:
    if isinstance(name_or_path, str) and name_or_path.startswith(INTERACTION_PREFIX):
        return interaction_map(name_or_path)
    candidate = Path(name_or_path)
    if candidate.suffix in (".yaml", ".yml", MAP_SUFFIX):
        return candidate
    path = CONFIG_DIR / "scenarios" / f"{name_or_path}.yaml"
    if not path.is_file():
        raise ConfigError(
            "<arguments>",
            "scenario",
            str(name_or_path),
            f"one of {scenario_names()}, a .yaml or a {MAP_SUFFIX} path, or {INTERACTION_PREFIX}<map>",
        )
    return path


def load_scenario_config(name_or_path: str | Path) -> ScenarioConfig:
    """Load a scenario by name (``train``, ``campus``, ``random``), from a YAML path, a lanelet2 map's path
    (``.osm``: the map with the traffic levels and time limit of ``configs/map_defaults.yaml``), or an INTERACTION
    map by name (``interaction:SR``: :func:`interaction_map`, the same defaults).

    A YAML's ``map`` is relative to the YAML's folder, or ``interaction:<map>``."""
    path = _scenario_path(name_or_path)
    if path.suffix == MAP_SUFFIX:
        if not path.is_file():
            raise FileNotFoundError(f"map file not found: {path}")
        defaults = CONFIG_DIR / MAP_DEFAULTS
        data = {**load_yaml(defaults), "name": path.stem, "map": str(path)}
        return from_mapping(ScenarioConfig, data, source=str(defaults))
    config = from_mapping(ScenarioConfig, load_yaml(path), source=str(path))
    if config.map is not None and config.map.startswith(INTERACTION_PREFIX):
        config = replace(config, map=str(interaction_map(config.map)))
    elif config.map is not None and not Path(config.map).is_absolute():
        config = replace(config, map=str(path.parent / config.map))
    return config


def load_experiment(
    path: str | Path | None = None, sets: tuple[str, ...] | list[str] = (), **overrides: Any
) -> TrafficExperimentConfig:
    """Load a traffic experiment config (defaults when ``path`` is None); ``overrides`` replace top-level keys
    (None: keep), then ``sets`` (``KEY=VALUE``, dotted: ``drivers.aggressiveness=[0, 1]``) are merged in order,
    all checked by the schema."""
    data: dict[str, Any] = load_yaml(path) if path is not None else {}
    data.update({k: v for k, v in overrides.items() if v is not None})
    data = with_overrides(data, list(sets))
    source = (str(path) if path else "<arguments>") + (f" with --set {' '.join(sets)}" if sets else "")
    config = from_mapping(TrafficExperimentConfig, data, source=source)
    try:
        scenario = load_scenario_config(config.scenario)
    except ConfigError as err:
        if err.key != "scenario":
            raise  # a problem inside the scenario's own file: that file is named
        raise ConfigError(source, "scenario", err.value, err.allowed) from None
    if config.level not in scenario.levels:
        raise ConfigError(source, "level", config.level, f"one of {list(scenario.levels)}")
    return config
