"""Checks shared by the loaders of hand-written YAML files (courses, robot config, trajopt).

Every loader reports a problem as ``<file>: key '<key>': <problem>`` in its own ``ValueError``
subclass, and all of them read numbers the same way: a YAML boolean is not a number (Python's
``bool`` is an ``int``), NaN and infinities are refused. :class:`YamlChecks` holds that format
and those rules once; each loader keeps its own wording of the number problems.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Generic, TypeVar

ErrorT = TypeVar("ErrorT", bound=ValueError)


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
