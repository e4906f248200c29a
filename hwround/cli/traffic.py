"""``hwround simulate``, ``scenarios`` and ``validate``: passive traffic, the shipped scenarios, config files
checked."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hwround.cli.options import (
    bounded,
    override,
    refuse_flag_keys,
    writable_file,
)
from hwround.config import ConfigError, load_experiment, load_scenario_config, load_yaml, scenario_names
from hwround.config.loader import MAP_DEFAULTS
from hwround.config.schema import ScenarioConfig, TrafficExperimentConfig, TrainConfig
from hwround.config.validation import from_mapping
from hwround.outputs import FORCE_FLAG, refuse_overwrite


def _train_keys() -> frozenset[str]:
    """Keys only a training config has (a traffic experiment and a scenario have none of them), from the schema."""
    from dataclasses import fields

    def names(cls) -> set[str]:
        return {f.name for f in fields(cls)}

    return frozenset(names(TrainConfig) - names(TrafficExperimentConfig) - names(ScenarioConfig))


TRAIN_KEYS = _train_keys()


def _simulate(args: argparse.Namespace) -> int:
    from hwround.rendering import TrafficRenderer, save_png
    from hwround.reporting import capacity_table, figures_table
    from hwround.scenarios import describe_roundabout, make_scenario
    from hwround.traffic.metrics import capacity_curve, simulate_experiment

    refuse_flag_keys(args.set, {"scenario": "--scenario", "level": "--level", "seed": "--seed"})
    cfg = load_experiment(
        args.config,
        sets=args.set or (),
        scenario=args.scenario,
        level=args.level,
        seed=args.seed,
        duration=args.duration,
        warmup=args.warmup,
    )
    if args.png:
        writable_file(args.png)
        refuse_overwrite([args.png], None, args.force, "choose another --png")
    roundabout = make_scenario(cfg.scenario, cfg.seed)
    print(describe_roundabout(roundabout))
    sim, fig, _ = simulate_experiment(roundabout, cfg)
    print(figures_table([(roundabout.name, cfg.level, fig)]))
    if args.png:
        Path(args.png).parent.mkdir(parents=True, exist_ok=True)
        save_png(TrafficRenderer(roundabout).render_traffic(sim), args.png)
        print(f"wrote {args.png}")
    if args.capacity:
        points = capacity_curve(
            roundabout,
            [0.0, 300.0, 600.0, 900.0, 1200.0],
            seed=cfg.seed,
            drivers=cfg.drivers,
            simulation=cfg.simulation,
        )
        print(capacity_table(points))
    return 0


def _scenarios(args: argparse.Namespace) -> int:
    for name in scenario_names():
        cfg = load_scenario_config(name)
        levels = ", ".join(f"{k} (max {v.max_vehicles})" for k, v in cfg.levels.items())
        print(f"{name}: {cfg.description}\n    levels: {levels}")
    return 0


def validate_file(path: str | Path) -> str:
    """Check one config file as what it holds (scenario, training run or traffic experiment).

    Returns the kind's name; raises ConfigError (naming the file, key and what is allowed) on a problem.
    """
    from hwround.scenarios import make_scenario

    if str(path).endswith(".osm"):  # a lanelet2 map: it must load as a roundabout
        roundabout = make_scenario(load_scenario_config(str(path)))
        text = f"lanelet2 map of a roundabout ({roundabout.n_legs} legs, {len(roundabout.routes)} routes)"
        return text + "".join(f"; {line}" for line in roundabout.map_notes)
    data = load_yaml(path)
    if "presets" in data:
        from hwround.config.schema import NoisePresets

        from_mapping(NoisePresets, data, source=str(path))
        return NoisePresets.__name__
    if Path(path).name == MAP_DEFAULTS:  # a scenario without its map: the settings any bare map gets
        from_mapping(ScenarioConfig, {**data, "name": "map defaults", "map": "any.osm"}, source=str(path))
        return f"{ScenarioConfig.__name__} (defaults of lanelet2 maps)"
    if TRAIN_KEYS & set(data):
        from hwround.training.run import load_train_config

        load_train_config(path)  # also checks its scenario and levels exist
        return TrainConfig.__name__
    if "levels" in data:
        from_mapping(ScenarioConfig, data, source=str(path))
        make_scenario(str(path))  # the geometry must build, too
        return ScenarioConfig.__name__
    load_experiment(path)  # the scenario it names must exist, with the level it names
    return TrafficExperimentConfig.__name__


def _validate(args: argparse.Namespace) -> int:
    failed = 0
    for path in args.files:
        try:
            print(f"{path}: valid {validate_file(path)}")
        except (ConfigError, FileNotFoundError, ValueError) as err:
            print(f"error: {err}", file=sys.stderr)
            failed += 1
    return 2 if failed else 0


def register(sub) -> None:
    """Add ``simulate``, ``scenarios`` and ``validate`` to the ``hwround`` command's subparsers ``sub``."""
    sim = sub.add_parser("simulate", help="simulate passive traffic and print its figures")
    sim.add_argument("--config", help="experiment YAML (defaults: see hwround.config.schema)")
    sim.add_argument("--scenario", help="train, campus, random, or a scenario YAML path")
    sim.add_argument("--level", help="traffic level, e.g. low / medium / high")
    sim.add_argument("--seed", type=bounded(int, 0), help="seed of traffic (and of the geometry of random scenarios)")
    sim.add_argument("--duration", type=bounded(float, 0.0, strict=True), help="measured simulated seconds")
    sim.add_argument(
        "--warmup",
        type=bounded(float, 0.0),
        help=f"simulated seconds before measuring (default {TrafficExperimentConfig().warmup:g})",
    )
    sim.add_argument("--png", help="write a picture of the final state here")
    sim.add_argument("--capacity", action="store_true", help="also measure the entry-capacity curve of leg 0")
    sim.add_argument(FORCE_FLAG, action="store_true", help="replace an existing --png")
    sim.add_argument(
        "--set",
        nargs="+",
        action="extend",
        type=override,
        metavar="KEY=VALUE",
        help="override keys of the traffic experiment, dotted as in its YAML (e.g. drivers.aggressiveness='[0, 1]' "
        "simulation.frequency=20; docs/config_reference.md, TrafficExperimentConfig); checked by the schema",
    )
    sim.set_defaults(func=_simulate)

    sc = sub.add_parser("scenarios", help="list the shipped scenarios")
    sc.set_defaults(func=_scenarios)

    val = sub.add_parser("validate", help="check config files without running anything")
    val.add_argument("files", nargs="+")
    val.set_defaults(func=_validate)
