"""Build typed, frozen config objects from plain mappings (parsed YAML), validating as they are built.

A config dataclass declares each field with :func:`param`: its default, its allowed range or choices, and a
one-line meaning. :func:`from_mapping` rejects unknown keys, wrong types and out-of-range values with a
:class:`ConfigError` naming the source file, the dotted key, the bad value and what is allowed.
"""

from __future__ import annotations

import dataclasses
import reprlib
import types
import typing
from collections.abc import Mapping
from typing import Any, Literal, TypeVar, Union, get_args, get_origin

import numpy as np

T = TypeVar("T")
_MISSING = dataclasses.MISSING


#: The most characters of a value an error message shows.
SHOWN_CHARACTERS = 200


#: Names a user may not give as a plain file name: they mean a folder, not a file in it.
_NOT_NAMES = ("", ".", "..")


def plain_name(value: Any, what: str) -> str:
    """``value`` when it is one plain file name (no folder part, not ``.``/``..``, not empty, no NUL): a run
    name, ``--name``, a labeller's name. Such a name is joined to the folder the user chose, so a name that is
    a path would write (or, with ``--force``, delete) outside it.

    :param what: how the value is named in the message (``"--name"``, ``"the run's name"``).
    :raises ValueError: naming the value and what is allowed.
    """
    text = value if isinstance(value, str) else None
    if text is None or text.strip() in _NOT_NAMES or any(c in text for c in "/\\\0") or text != text.strip():
        raise ValueError(
            f"{what} = {shown(value)} is not allowed; allowed: a plain file name (letters, digits, '_', '-', '.'; "
            "no '/', not '.' or '..', not empty, no leading or trailing spaces)"
        )
    return text


def _bounded_repr() -> reprlib.Repr:
    short = reprlib.Repr()
    short.maxlevel, short.maxstring, short.maxother = 4, SHOWN_CHARACTERS, SHOWN_CHARACTERS
    short.maxlist = short.maxtuple = short.maxdict = short.maxset = short.maxfrozenset = 10
    return short


_SHORT_REPR = _bounded_repr()


def cut(text: str, limit: int = SHOWN_CHARACTERS) -> str:
    """``text`` cut to ``limit`` characters, saying so."""
    return text if len(text) <= limit else f"{text[: limit - 5]} ..."


def shown(value: Any, limit: int = SHOWN_CHARACTERS) -> str:
    """``repr(value)``, bounded: at most ``limit`` characters however large or deep the value (an error
    message never grows with the value it shows; nested containers are elided with ``...``)."""
    return cut(_SHORT_REPR.repr(value), limit)


class ConfigError(ValueError):
    """A config file or mapping holds a key, type or value that is not allowed (the value shown is cut to
    :data:`SHOWN_CHARACTERS`: a message never grows with the value)."""

    def __init__(self, source: str, key: str, value: Any, allowed: str) -> None:
        self.source, self.key, self.value, self.allowed = source, key, value, allowed
        super().__init__(f"{cut(str(source))}: '{cut(str(key))}' = {shown(value)} is not allowed; allowed: {allowed}")


def param(
    default: Any = _MISSING,
    *,
    doc: str,
    ge: float | None = None,
    le: float | None = None,
    gt: float | None = None,
    lt: float | None = None,
    unit: str = "",
) -> Any:
    """Declare a config field with its default, bounds and meaning (the meaning is also the docs)."""
    metadata = {"doc": doc, "ge": ge, "le": le, "gt": gt, "lt": lt, "unit": unit}
    if isinstance(default, (list, dict, set)):
        raise TypeError("use a tuple or a default_factory-free immutable default")
    if default is _MISSING:
        return dataclasses.field(metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def bounds_text(meta: Mapping[str, Any]) -> str:
    parts = []
    for key, symbol in (("ge", ">="), ("gt", ">"), ("le", "<="), ("lt", "<")):
        if meta.get(key) is not None:
            parts.append(f"{symbol} {meta[key]}")
    return " and ".join(parts)


def type_name(tp: Any) -> str:
    origin = get_origin(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(tp))
    if origin in (Union, types.UnionType):
        return " or ".join(type_name(a) for a in get_args(tp))
    if origin is tuple:
        return f"a list of {type_name(get_args(tp)[0])}"
    if origin is dict:
        return f"a mapping of {type_name(get_args(tp)[1])}"
    if dataclasses.is_dataclass(tp):
        return f"a mapping with keys {', '.join(f.name for f in dataclasses.fields(tp))}"
    if tp is type(None):
        return "null"
    return {float: "a number", int: "an integer", bool: "true or false", str: "a string"}.get(tp, str(tp))


def _convert(tp: Any, value: Any, source: str, key: str, meta: Mapping[str, Any]) -> Any:
    """``value`` checked and converted to the annotated type ``tp`` of the field ``key`` (its bounds in ``meta``)."""
    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        return _convert_union(tp, value, source, key, meta)
    if origin is Literal:
        if value not in get_args(tp):
            raise ConfigError(source, key, value, type_name(tp))
        return value
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(source, key, value, type_name(tp))
        inner = get_args(tp)[0]
        return tuple(_convert(inner, v, source, f"{key}[{i}]", meta) for i, v in enumerate(value))
    if origin is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(source, key, value, type_name(tp))
        inner = get_args(tp)[1]
        return {str(k): _convert(inner, v, source, f"{key}.{k}", meta) for k, v in value.items()}
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        if not isinstance(value, Mapping):
            raise ConfigError(source, key, value, type_name(tp))
        return from_mapping(tp, value, source=source, prefix=key)
    if tp in _SCALARS:
        return _SCALARS[tp](value, source, key, meta)
    raise TypeError(f"unsupported config type {tp!r} for '{key}'")


def _convert_union(tp: Any, value: Any, source: str, key: str, meta: Mapping[str, Any]) -> Any:
    args = get_args(tp)
    if value is None and type(None) in args:
        return None
    concrete = [a for a in args if a is not type(None)]
    if len(concrete) == 1:  # Optional[X]: X's own, more precise, error
        return _convert(concrete[0], value, source, key, meta)
    errors = []
    for arg in concrete:
        try:
            return _convert(arg, value, source, key, meta)
        except ConfigError as err:
            errors.append(err)
    raise ConfigError(source, key, value, type_name(tp)) from errors[-1] if errors else None


def _bool(value: Any, source: str, key: str, meta: Mapping[str, Any]) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(source, key, value, "true or false")
    return value


def _int(value: Any, source: str, key: str, meta: Mapping[str, Any]) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(source, key, value, _with_bounds("an integer", meta) + _text_number_hint(value, int))
    _check_bounds(value, source, key, meta, "an integer")
    return value


def _float(value: Any, source: str, key: str, meta: Mapping[str, Any]) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(source, key, value, _with_bounds("a number", meta) + _text_number_hint(value))
    value = float(value)
    if value != value:  # NaN
        raise ConfigError(source, key, value, _with_bounds("a number", meta))
    _check_bounds(value, source, key, meta, "a number")
    return value


def _str(value: Any, source: str, key: str, meta: Mapping[str, Any]) -> str:
    if not isinstance(value, str):
        raise ConfigError(source, key, value, "a string")
    return value


#: The converter of each scalar type a config field may have.
_SCALARS = {bool: _bool, int: _int, float: _float, str: _str}


def _text_number_hint(value: Any, kind: type = float) -> str:
    """Why a number written in a YAML file can arrive as text: YAML 1.1 reads ``1e3`` (no dot) as a string. The
    spelling it suggests is one the field takes (``1000`` for an integer, ``1000.0`` for a number)."""
    if isinstance(value, str):
        try:
            number = float(value)
        except ValueError:
            return ""
        if kind is int:
            if not number.is_integer():
                return f" (YAML reads {value!r} as text; it is not a whole number either)"
            return f" (YAML reads {value!r} as text, not a number: write it as {int(number)})"
        return f" (YAML reads {value!r} as text, not a number: write it as {number!r})"
    return ""


def _with_bounds(kind: str, meta: Mapping[str, Any]) -> str:
    bounds = bounds_text(meta)
    unit = f" {meta['unit']}" if meta.get("unit") else ""
    return f"{kind} {bounds}{unit}" if bounds else kind


def _check_bounds(value: float, source: str, key: str, meta: Mapping[str, Any], kind: str) -> None:
    ok = (
        (meta.get("ge") is None or value >= meta["ge"])
        and (meta.get("gt") is None or value > meta["gt"])
        and (meta.get("le") is None or value <= meta["le"])
        and (meta.get("lt") is None or value < meta["lt"])
    )
    if not ok:
        raise ConfigError(source, key, value, _with_bounds(kind, meta))


def from_mapping(cls: type[T], data: Mapping[str, Any], *, source: str = "<config>", prefix: str = "") -> T:
    """Build the config dataclass ``cls`` from ``data``, validating every key and value."""
    if not isinstance(data, Mapping):
        raise ConfigError(source, prefix or "<root>", data, type_name(cls))
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]  # T: a config dataclass
    dotted = (prefix + ".") if prefix else ""
    for key in data:
        if key not in fields:
            raise ConfigError(source, dotted + str(key), data[key], f"one of the keys {', '.join(fields)}")
    kwargs = {}
    for name, f in fields.items():
        if name in data:
            kwargs[name] = _convert(hints[name], data[name], source, dotted + name, f.metadata)
        elif f.default is _MISSING and f.default_factory is _MISSING:
            raise ConfigError(source, dotted + name, "<missing>", f"a required {type_name(hints[name])}")
    obj = cls(**kwargs)
    check = getattr(obj, "check", None)
    if check is not None:
        problem = check()
        if problem is not None:
            key, value, allowed = problem
            raise ConfigError(source, dotted + key, value, allowed)
    return obj


def check_scalar(cls: type, name: str, value: Any, kind: type = float, *, source: str = "<arguments>") -> Any:
    """``value`` checked against the bounds of field ``name`` of config class ``cls`` (for a pair, the bounds
    of each element), as ``kind`` (float or int; numpy scalars accepted); raises :class:`ConfigError`."""
    meta = {f.name: f for f in dataclasses.fields(cls)}[name].metadata
    if kind is int and isinstance(value, np.integer):
        value = int(value)
    if kind is float and isinstance(value, (np.floating, np.integer)):
        value = float(value)
    return _convert(kind, value, source, name, meta)


def deep_merge(base: Mapping[str, Any], override: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``override`` merged in: nested mappings key by key, any other value replaced."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def parse_override(text: str) -> dict[str, Any]:
    """``KEY=VALUE`` with a dotted key (``algorithm.ent_coef=0.03``, ``task.drivers.learned.shield.gap=3``) as
    the nested mapping it stands for; the value is read as YAML (``[1, 8]``, ``true``, ``null``, numbers).

    :raises ValueError: no ``=``, or an empty key part.
    """
    import yaml

    from hwround.config.yaml_text import TooLarge, load_yaml_text

    key, sep, raw = text.partition("=")
    parts = key.strip().split(".")
    if not sep or not all(parts):
        raise ValueError(
            f"{shown(text)} is not allowed; allowed: KEY=VALUE with a dotted KEY, e.g. algorithm.ent_coef=0.03"
        )
    try:
        value = load_yaml_text(raw)
    except TooLarge as err:
        raise ValueError(f"{shown(text)}: its value is refused: {err}") from None
    except yaml.YAMLError as err:
        raise ValueError(f"{shown(text)}: its value is not YAML ({getattr(err, 'problem', err)})") from None
    for part in reversed(parts):
        value = {part: value}
    return value


def with_overrides(base: Mapping[str, Any], overrides: list[str] | tuple[str, ...]) -> dict[str, Any]:
    """``base`` (a config mapping, as read from YAML) with each ``KEY=VALUE`` of ``overrides`` merged in, in
    order; the schema checks the result where the mapping is read (``from_mapping``), as it checks YAML."""
    out = dict(base)
    for text in overrides:
        out = deep_merge(out, parse_override(text))
    return out


def config_differences(saved: Any, current: Any, prefix: str = "") -> list[str]:
    """The dotted keys whose values differ between two config mappings (a key one of them lacks counts)."""
    if isinstance(saved, dict) and isinstance(current, dict):
        out: list[str] = []
        for key in list(saved) + [k for k in current if k not in saved]:
            out += config_differences(saved.get(key), current.get(key), f"{prefix}{key}.")
        return out
    return [] if saved == current else [prefix.rstrip(".")]


def to_mapping(obj: Any) -> Any:
    """Plain (YAML-serializable) form of a config object."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_mapping(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple):
        return [to_mapping(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_mapping(v) for k, v in obj.items()}
    return obj
