"""YAML text read safely: PyYAML's safe loader, with a key given twice refused, merge keys (``<<: *base``)
taken, and a document whose aliases expand it beyond :data:`MAX_VALUES` values refused before it is built.

An alias costs a few bytes and stands for its whole anchored value, so nested anchors ("billion laughs") make a
465-byte file stand for hundreds of millions of values: building them, or printing them in an error, takes
gigabytes. The composed node graph shares each anchored node, so it is counted as it would expand, stopping at
the cap, before anything is constructed.
"""

from __future__ import annotations

from typing import Any

import yaml

#: The most values (scalars, lists, mappings) one document may expand to; configs hold a few hundred.
MAX_VALUES = 100_000
MERGE_TAG = "tag:yaml.org,2002:merge"


class DuplicateKey(yaml.YAMLError):
    """A key given twice in one mapping (PyYAML would keep the last silently)."""

    def __init__(self, key: Any, first_line: int, line: int) -> None:
        super().__init__(f"key {key!r} on lines {first_line} and {line}")
        self.key, self.first_line, self.line = key, first_line, line


class TooLarge(yaml.YAMLError):
    """A document whose aliases expand it beyond :data:`MAX_VALUES` values."""

    def __init__(self, limit: int) -> None:
        super().__init__(f"its aliases expand it to more than {limit:,} values")
        self.limit = limit


class _StrictLoader(yaml.SafeLoader):
    """PyYAML's safe loader, except that a key given twice in one mapping is an error (PyYAML keeps the last);
    keys merged in by ``<<`` are not duplicates (the mapping's own keys override them, as YAML says)."""


def _mapping_without_duplicates(loader: _StrictLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    seen: dict[Any, int] = {}
    for key_node, _ in node.value:
        if key_node.tag == MERGE_TAG:
            continue
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise DuplicateKey(key, seen[key] + 1, key_node.start_mark.line + 1)
        seen[key] = key_node.start_mark.line
    return loader.construct_mapping(node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping_without_duplicates)


def expanded_size(node: yaml.Node, limit: int = MAX_VALUES) -> int:
    """How many values ``node`` stands for with every alias expanded, counted up to ``limit + 1``."""
    count, stack = 0, [node]
    while stack and count <= limit:
        current = stack.pop()
        count += 1
        if isinstance(current, yaml.SequenceNode):
            stack.extend(current.value)
        elif isinstance(current, yaml.MappingNode):
            for key, value in current.value:
                stack.extend((key, value))
    return count


def load_yaml_text(text: str, limit: int = MAX_VALUES) -> Any:
    """The value of one YAML document (None for an empty one).

    :raises DuplicateKey: a key given twice in one mapping.
    :raises TooLarge: the document expands to more than ``limit`` values.
    :raises yaml.YAMLError: invalid YAML.
    """
    loader = _StrictLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        if expanded_size(node, limit) > limit:
            raise TooLarge(limit)
        return loader.construct_document(node)
    finally:
        loader.dispose()
