"""``--set task.KEY=VALUE``: the one override syntax of every command and benchmark that runs the task.

A key is dotted as in a training YAML's ``task:`` (``task.drivers.learned.shield.gap=3``), its value read as YAML,
and each override is checked by the schema when it is given, so a typo or a value out of range fails before any
episode, with the same message a YAML file would get.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from hwround.config.schema import TaskConfig
from hwround.config.validation import ConfigError, deep_merge, from_mapping, parse_override, to_mapping

#: The prefix every task override starts with.
TASK_PREFIX = "task."


def check_task_override(text: str) -> str:
    """``text`` when it is a ``task.KEY=VALUE`` the schema accepts over the default task.

    :raises ValueError: not ``KEY=VALUE``, a key outside ``task.``, or a key or value the schema refuses (its
        message names the key and what is allowed).
    """
    parse_override(text)
    if not text.startswith(TASK_PREFIX):
        raise ValueError(
            f"{text!r} is not allowed; allowed: task.KEY=VALUE (a key of the task, e.g. task.time_limit=60)"
        )
    task_config(task_overrides([text]), source=text)
    return text


def task_overrides(texts: Iterable[str] | None) -> dict[str, Any]:
    """The task mapping that ``task.KEY=VALUE ...`` stands for, merged in order (later keys win)."""
    out: dict[str, Any] = {}
    for text in texts or ():
        out = deep_merge(out, parse_override(text))
    return out.get("task", {})


def task_config(task: Mapping[str, Any], source: str = "--set") -> TaskConfig:
    """The default :class:`TaskConfig` with ``task`` (a task mapping, as in YAML) merged over it, checked;
    ``source`` names where the mapping came from in an error.

    :raises ValueError: a key or value the schema refuses (a :class:`ConfigError`).
    """
    return from_mapping(TaskConfig, deep_merge(to_mapping(TaskConfig()), task), source=source)


def dotted_keys(mapping: Mapping[str, Any], prefix: str = "") -> list[str]:
    """The dotted keys of a nested mapping's leaves (``{"a": {"b": 1}}`` -> ``["a.b"]``)."""
    out: list[str] = []
    for key, value in mapping.items():
        if isinstance(value, Mapping) and value:
            out += dotted_keys(value, f"{prefix}{key}.")
        else:
            out.append(f"{prefix}{key}")
    return out


__all__ = ["TASK_PREFIX", "ConfigError", "check_task_override", "dotted_keys", "task_config", "task_overrides"]
