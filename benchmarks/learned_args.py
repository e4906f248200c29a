"""The command-line options the traffic benchmarks share for the learned passives (``--learned MODEL`` and its
shield), and the label their reports print."""

from __future__ import annotations

import argparse

from hwround.config import DriverConfig
from hwround.traffic.drivers.learned import learned_drivers


def add_learned_arguments(parser: argparse.ArgumentParser, what: str) -> None:
    """``--learned MODEL`` (help: ``what``), ``--no-shield``, ``--shield-gap`` and ``--aggressive-gap``."""
    parser.add_argument("--learned", help=what)
    parser.add_argument("--no-shield", action="store_true", help="learned passives without their safety shield")
    parser.add_argument("--shield-gap", type=float, help="the learned passives' shield gap (s; default: the config's)")
    parser.add_argument(
        "--aggressive-gap",
        type=float,
        help="the gap an aggressive (1) learned passive accepts (s; default: the config's, else --shield-gap)",
    )
    parser.add_argument(
        "--yield-to-entrants",
        action=argparse.BooleanOptionalAction,
        help="the shield's crossing protocol: circulating learned passives yield to entrants that cross (default: "
        "the config's)",
    )


def learned_from_args(args: argparse.Namespace) -> DriverConfig | None:
    """The learned drivers the options ask for; None without ``--learned``."""
    if not args.learned:
        return None
    return learned_drivers(
        args.learned,
        shield=not args.no_shield,
        gap=args.shield_gap,
        aggressive_gap=args.aggressive_gap,
        yield_to_entrants=args.yield_to_entrants,
    )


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
