"""The one registry pattern (hwround.config.registry) behind every name a config or a command uses."""

import pytest

from hwround.baselines import BASELINES
from hwround.config.registry import NotRegistered, Registry
from hwround.task.layers import LAYERS
from hwround.traffic import DRIVERS
from hwround.training import ALGORITHMS


def test_a_registry_keeps_names_in_order_with_their_specs():
    reg: Registry[int] = Registry("widget", "widgets.name")
    reg.register("b", 2)
    reg.register("a", 1, "a:<n>")
    assert list(reg) == ["b", "a"] and reg["a"] == 1 and len(reg) == 2 and "b" in reg
    assert reg.allowed() == "b, a:<n>" and reg.spec("a") == "a:<n>"
    reg.register("b", 3)  # registered again: replaced, in its place
    assert reg["b"] == 3 and list(reg) == ["b", "a"]
    reg.unregister("b")
    assert list(reg) == ["a"] and reg.get("b") is None  # Mapping.get: a missing name is None


def test_an_unknown_name_is_refused_naming_the_kind_where_and_every_name():
    reg: Registry[int] = Registry("widget", "widgets.name")
    reg.register("cog", 1)
    with pytest.raises(NotRegistered) as err:
        reg["gear"]
    assert str(err.value) == "widget 'gear' is not registered (widgets.name); allowed: cog"
    assert isinstance(err.value, ValueError) and isinstance(err.value, KeyError)
    with pytest.raises(ValueError, match="non-empty string"):
        reg.register("", 2)
    with pytest.raises(NotRegistered):
        reg.unregister("gear")


def test_every_kind_of_extension_uses_the_one_pattern():
    for registry, kind, names in (
        (BASELINES, "baseline", {"rule", "gap", "oracle", "permitted"}),
        (DRIVERS, "driver", {"rule", "learned"}),
        (LAYERS, "observation layer", {"navigable", "path", "obstacles", "stop_line"}),
        (ALGORITHMS, "algorithm", {"da3c", "a3c", "a2c", "ppo"}),
    ):
        assert isinstance(registry, Registry) and registry.kind == kind and names <= set(registry)
    assert BASELINES.spec("gap").startswith("gap:<seconds>")
    with pytest.raises(ValueError, match="without ':'"):
        BASELINES.register("a:b", lambda arg, env, seed: None)
    assert ALGORITHMS["da3c"].learner_processes and not ALGORITHMS["ppo"].learner_processes
