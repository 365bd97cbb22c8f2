"""Reading YAML strictly: a repeated key is an error, and every error names its line and column.

PyYAML's ``safe_load`` keeps the last of two equal keys silently (a second
``sample:`` block drops the first one's ``seed``), and its messages do not say
that a tab is what broke the indentation. :func:`load` fixes both.
"""
from __future__ import annotations

import yaml


class YAMLInputError(ValueError):
    """YAML that cannot be read as a config (one line: where, what, what to do)."""


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that refuses a mapping holding the same key twice."""

    def construct_mapping(self, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                first = seen.get(key)
            except TypeError:  # an unhashable key: the base class says so
                break
            if first is not None:
                raise YAMLInputError(f"line {key_node.start_mark.line + 1}, column {key_node.start_mark.column + 1}: "
                                     f"key {key!r} is repeated (first at line {first + 1}); keep one of them")
            seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _UniqueKeyLoader.construct_mapping)


def load(text: str):
    """The YAML document ``text``; raises :class:`YAMLInputError` naming the line and column of a problem."""
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        problem = (e.problem or e.context or "not valid YAML").strip()
        if "'\\t'" in problem:
            problem = "a tab character; YAML indents with spaces only"
        raise YAMLInputError(f"{where}{problem}") from None
    except yaml.YAMLError as e:
        raise YAMLInputError(str(e).splitlines()[0]) from None
