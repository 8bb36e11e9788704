"""The strict YAML reader behind every file the project reads (settings, courses, parameters).

:func:`load_yaml_file` is PyYAML's safe loader, except that a key given twice in one mapping is
an error (PyYAML keeps the last silently), and a problem is named as ``<file>: cannot read
<what>: line <n>...``. What the document must hold is :mod:`a1_robot.settings`' job (or
:mod:`a1_robot.param_schema`'s for a node's parameters); both read numbers by
:func:`is_number`: a YAML boolean is not a number (Python's ``bool`` is an ``int``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, TypeVar

import yaml
from yaml.constructor import ConstructorError
from yaml.nodes import MappingNode

ErrorT = TypeVar("ErrorT", bound=ValueError)

_MERGE_TAG = "tag:yaml.org,2002:merge"


class DuplicateKeyError(ConstructorError):
    """A YAML mapping gives the same key twice (``problem_mark``: the second one)."""


class StrictSafeLoader(yaml.SafeLoader):
    """PyYAML's ``SafeLoader``, except that a mapping naming a key twice raises.

    Raises (from ``yaml.load``):
        DuplicateKeyError: naming the key, the line of the repeat and of its first use. Keys
            merged in with ``<<`` may still be overridden, as YAML intends.
    """

    def construct_mapping(self, node: MappingNode, deep: bool = False) -> dict[Any, Any]:
        """Build the mapping of ``node`` after checking that no key repeats."""
        if isinstance(node, MappingNode):
            first_line: dict[Any, int] = {}
            for key_node, _ in node.value:
                if key_node.tag == _MERGE_TAG:
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    seen = key in first_line
                except TypeError:
                    continue  # unhashable: the base class names it
                if seen:
                    raise DuplicateKeyError(
                        None, None,
                        f"key {key!r} given twice (first at line {first_line[key] + 1})",
                        key_node.start_mark,
                    )
                first_line[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


def yaml_error_reason(error: yaml.YAMLError) -> str:
    """Return one line saying where and why PyYAML refused a document (without the file name).

    ``"line 3: key 'a' given twice (first at line 1)"`` for a repeated key,
    ``"not valid YAML: line 2, column 2: expected ',' or ']', but got ':' (while parsing a flow
    sequence at line 1)"`` for a syntax error.
    """
    if isinstance(error, DuplicateKeyError) and error.problem_mark is not None:
        return f"line {error.problem_mark.line + 1}: {error.problem}"
    if isinstance(error, yaml.MarkedYAMLError) and error.problem_mark is not None:
        mark = error.problem_mark
        reason = f"not valid YAML: line {mark.line + 1}, column {mark.column + 1}: {error.problem}"
        if error.context and error.context_mark is not None:
            reason += f" ({error.context} at line {error.context_mark.line + 1})"
        return reason
    return "not valid YAML: " + " ".join(str(error).split())


def load_yaml_file(path: str | Path, error: type[ErrorT], what: str) -> Any:
    """Return the YAML document of ``path`` (``None`` if empty), read by :class:`StrictSafeLoader`.

    Args:
        path: the file.
        error: the ``ValueError`` subclass raised.
        what: what the file is, for the message (``"course"``, ``"robot config"``).

    Raises:
        error: ``<path>: cannot read <what>: <reason>`` for a missing or unreadable file, a
            syntax error (its line and column), or a key given twice in one mapping (the key
            and both lines).
    """
    try:
        with open(path, "rb") as stream:  # a named stream: PyYAML's own marks name the file too
            return yaml.load(stream, Loader=StrictSafeLoader)
    except OSError as exc:
        raise error(f"{path}: cannot read {what}: {exc}") from exc
    except yaml.YAMLError as exc:
        raise error(f"{path}: cannot read {what}: {yaml_error_reason(exc)}") from exc


def is_number(value: object) -> bool:
    """Return whether a parsed YAML value is an int or a float (booleans are not)."""
    return not isinstance(value, bool) and isinstance(value, int | float)


def is_finite_number(value: object) -> bool:
    """Return whether a parsed YAML value is a finite int or float (booleans are not)."""
    return is_number(value) and math.isfinite(value)
