"""The config reference: every field of the training config's schema, with its default, bounds, unit and meaning,
as markdown (``docs/config_reference.md``), generated from ``param(doc=...)`` so the docs cannot drift from the
code.

    python -m hwround.config.reference > docs/config_reference.md
"""

from __future__ import annotations

import dataclasses
import typing

from hwround.config import schema
from hwround.config.validation import bounds_text, type_name

#: The schemas a user writes, in the order of the page: each section lists its fields, nested ones by dotted key.
ROOTS = (
    ("Training config (`hwround train --config`, `hwround/configs/train/*.yaml`)", schema.TrainConfig),
    ("Scenario (`hwround/configs/scenarios/*.yaml`)", schema.ScenarioConfig),
    ("Traffic experiment (`hwround simulate --config`)", schema.TrafficExperimentConfig),
)


def _default(field: dataclasses.Field) -> str:
    if field.default is dataclasses.MISSING:
        return "required"
    value = field.default
    if isinstance(value, tuple):
        return "[" + ", ".join(str(v) for v in value) + "]"
    return "null" if value is None else str(value).lower() if isinstance(value, bool) else str(value)


def rows(cls: type, prefix: str = "") -> list[tuple[str, str, str, str]]:
    """(dotted key, default, allowed, meaning) of every leaf field of ``cls``, nested dataclasses flattened."""
    out = []
    hints = typing.get_type_hints(cls)
    for field in dataclasses.fields(cls):
        key = f"{prefix}{field.name}"
        tp = hints[field.name]
        if isinstance(tp, type) and dataclasses.is_dataclass(tp):
            out.extend(rows(tp, key + "."))
            continue
        meta = field.metadata
        allowed = " ".join(part for part in (type_name(tp), bounds_text(meta)) if part)
        if meta.get("unit"):
            allowed = f"{allowed} {meta['unit']}".strip()
        out.append((key, _default(field), allowed, " ".join(str(meta.get("doc", "")).split())))
    return out


def reference() -> str:
    """The whole page."""
    lines = [
        "# Config reference",
        "",
        "Generated from the schema (`hwround/config/schema.py`, each field's `param(doc=...)`) by "
        "`python -m hwround.config.reference > docs/config_reference.md`; a test checks it is current. Keys are "
        "dotted as in the YAML, and as `hwround train --set KEY=VALUE` takes them; `hwround evaluate`, `hwround "
        "render` and the traffic benchmarks take the task's keys the same way (`--set task.KEY=VALUE`, e.g. "
        "`--set task.drivers.learned.shield.gap=3`).",
        "",
    ]
    for title, cls in ROOTS:
        lines += [f"## {title}", "", "| key | default | allowed | meaning |", "|---|---|---|---|"]
        for key, default, allowed, doc in rows(cls):
            lines.append(f"| `{key}` | {default.replace('|', '/')} | {allowed} | {doc.replace('|', '/')} |")
        lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    print(reference(), end="")
