"""The traffic options the traffic benchmarks share, as every ``hwround`` command spells them: ``--passives
MODEL`` (learned passives) and ``--set task.drivers.learned.shield.gap=3 ...`` (any task key), and the label
their reports print. The flags they replaced (``--learned``, ``--no-shield``, ``--shield-gap``, ...) are still
read, so that the commands in older reports replay."""

from __future__ import annotations

import argparse

from hwround.cli import add_traffic_options, traffic_overrides
from hwround.config import DriverConfig
from hwround.config.overrides import task_config


def add_learned_arguments(parser: argparse.ArgumentParser, what: str) -> None:
    """``--passives MODEL`` (help: ``what``) and ``--set task.KEY=VALUE ...``."""
    add_traffic_options(parser, what, retired_benchmark_flags=True)


def learned_from_args(args: argparse.Namespace) -> DriverConfig | None:
    """The learned drivers the options ask for; None when the passives stay rule-based.

    :raises SystemExit: ``--set`` sets learned-driver options without a learned-driver model (the error names them).
    """
    try:
        drivers = task_config(traffic_overrides(args)).drivers
    except ValueError as err:
        raise SystemExit(f"error: {err}") from None
    return drivers if drivers.policy == "learned" else None


def shield_label(drivers: DriverConfig | None) -> str:
    """``""`` for rule-based drivers, else ``", shielded (gap ...)"`` or ``", bare policy"``."""
    if drivers is None:
        return ""
    shield = drivers.learned.shield
    if not shield.enabled:
        return ", bare policy"
    gap = f"gap {shield.gap:g} s" + (
        "" if shield.aggressive_gap is None else f" timid .. {shield.aggressive_gap:g} s aggressive"
    )
    return f", shielded ({gap}{', circulating yield to crossing entrants' if shield.yield_to_entrants else ''})"
