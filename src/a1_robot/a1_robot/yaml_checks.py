"""Checks shared by the loaders of hand-written YAML files (courses, robot config, trajopt).

Every loader reads its file with :func:`load_yaml_file`: PyYAML's safe loader, except that a key
given twice in one mapping is an error (PyYAML keeps the last silently), and a problem is named
as ``<file>: cannot read <what>: line <n>...``. Every loader reports a problem of the content as
``<file>: key '<key>': <problem>`` in its own ``ValueError`` subclass, and all of them read
numbers the same way: a YAML boolean is not a number (Python's ``bool`` is an ``int``), NaN and
infinities are refused. :class:`YamlChecks` holds that format
and those rules once; each loader keeps its own wording of the number problems.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Generic, TypeVar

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


class YamlChecks(Generic[ErrorT]):
    """Typed-error checks of one parsed YAML document.

    Args:
        source: the file (or a ``<description>``) named at the start of every message.
        error: the ``ValueError`` subclass raised.
        not_number: message for a value that is not a number; ``{value}`` is its ``repr``.
        not_finite: message for NaN or an infinity; ``{value}`` is its ``repr``.
    """

    def __init__(
        self,
        source: str | Path,
        error: type[ErrorT],
        not_number: str = "not a number: {value}",
        not_finite: str = "not a finite number: {value}",
    ) -> None:
        self.source = str(source)
        self.error = error
        self._not_number = not_number
        self._not_finite = not_finite

    def fail(self, key: str, problem: str) -> ErrorT:
        """Return (for the caller to raise) the error ``<source>: key '<key>': <problem>``."""
        return self.error(f"{self.source}: key '{key}': {problem}")

    def number(self, value: Any, key: str) -> float:
        """Return ``value`` as a float; raise unless it is a finite number."""
        if not is_number(value):
            raise self.fail(key, self._not_number.format(value=repr(value)))
        if not math.isfinite(value):
            raise self.fail(key, self._not_finite.format(value=repr(value)))
        return float(value)

    def number_list(self, value: Any, key: str) -> list[float]:
        """Return a YAML list of finite numbers; items are named ``key[i]`` in messages."""
        if not isinstance(value, list):
            raise self.fail(key, f"must be a list of numbers, got {type(value).__name__}")
        return [self.number(v, f"{key}[{i}]") for i, v in enumerate(value)]

    def exact_mapping(self, value: Any, key: str, known: set[str]) -> dict[str, Any]:
        """Return a mapping that has exactly the keys ``known`` (``key`` "" for the top level).

        The first unknown, else the first missing key (sorted) is named as ``key.sub``.
        """
        if not isinstance(value, dict):
            raise self.fail(key, f"must be a mapping, got {type(value).__name__}")

        def full(sub: str) -> str:
            return f"{key}.{sub}" if key else sub

        unknown = sorted(set(value) - known)
        if unknown:
            raise self.fail(full(unknown[0]), "unknown key")
        missing = sorted(known - set(value))
        if missing:
            raise self.fail(full(missing[0]), "missing")
        return value

    def lookup(self, root: Any, dotted_key: str) -> Any:
        """Return ``root[a][b]...`` for ``dotted_key`` ``"a.b..."``.

        A level that is not a mapping is named as "must be a mapping", an absent key as
        "missing" (with the whole dotted key).
        """
        node = root
        walked: list[str] = []
        for part in dotted_key.split("."):
            if not isinstance(node, dict):
                raise self.fail(".".join(walked) or dotted_key, "must be a mapping")
            if part not in node:
                raise self.fail(dotted_key, "missing")
            node = node[part]
            walked.append(part)
        return node
