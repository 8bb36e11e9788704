"""One loader for every hand-written settings file: the dataclass says what the file holds.

A settings dataclass declares each value it reads with :func:`setting`: the YAML key (default:
the field's name; dotted for a nested mapping, ``"grf.normal_max_n"``), the bounds, and a
default when the key may be left out. The field's annotation is its type:

- ``float``: a finite number (an integer is promoted; a boolean is not a number);
- ``int``: an integer (``2.0`` and ``true`` are not); ``bool``: ``true`` or ``false``;
  ``str``: a string;
- ``tuple[float, ...]``, ``tuple[float, float]`` and ``np.ndarray`` (read-only, float): a list
  of finite numbers, each within the bounds (named ``key[i]``); ``length`` fixes the length of an
  array or a ``tuple[float, ...]``; ``keys=`` gathers several numbers into the tuple instead;
- a settings dataclass: a mapping read by the same rules (``key=""``: its keys at this level);
- ``dict``: a mapping whose keys the program does not know (IPOPT's options);
- anything else through ``parse=``: a function of the YAML value that raises ``ValueError``
  (or :class:`SettingError` for a key below this one) with the problem.

:func:`read_settings` checks, in this order: the whole key tree (every mapping holds exactly
the keys the fields name: the first unknown, else the first missing key, sorted), then each
field's type and bounds in field order, then the class's own cross-field rules (an optional
method ``setting_problems(self)`` yielding ``(field name or key, problem)``). Every problem is
raised as ``<file>: key '<a.b>': <problem>`` in the caller's ``ValueError`` subclass. Fields
declared without :func:`setting` (a file's path) are not read; the caller passes them.
"""

from __future__ import annotations

import dataclasses
import math
import operator
import typing
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from a1_robot.param_schema import ParamSpec
from a1_robot.yaml_checks import is_number, load_yaml_file

SettingsT = TypeVar("SettingsT")
ErrorT = TypeVar("ErrorT", bound=ValueError)

_METADATA_KEY = "a1_setting"


class SettingError(ValueError):
    """A problem at one key, before the loader names the file in the caller's error class.

    A ``parse`` function raises it for a key below its field's (a plain ``ValueError`` names
    the field's own key).

    Args:
        key: the key, relative to the field's (``""``: the field's own key).
        problem: what is wrong, for the message.
    """

    def __init__(self, key: str, problem: str) -> None:
        super().__init__(problem)
        self.key = key
        self.problem = problem


@dataclasses.dataclass(frozen=True)
class SettingSpec:
    """What :func:`setting` records on a field (see there)."""

    key: str | None
    keys: tuple[str, ...] | None
    ge: float | None
    gt: float | None
    le: float | None
    lt: float | None
    length: int | None
    min_length: int
    optional: bool
    parse: Callable[[Any], Any] | None
    note: str
    doc: str


def setting(
    key: str | None = None,
    *,
    keys: tuple[str, ...] | None = None,
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
    length: int | None = None,
    min_length: int = 0,
    default: Any = dataclasses.MISSING,
    parse: Callable[[Any], Any] | None = None,
    note: str = "",
    doc: str = "",
    compare: bool = True,
) -> Any:
    """Return a dataclass field read from the settings file (module docstring).

    Args:
        key: the YAML key (dotted below the class's mapping); default the field's name; ``""``
            for a nested settings dataclass whose keys sit at this level.
        keys: instead of ``key``, several keys whose numbers make the field's tuple, in order.
        ge: lower bound of a number (of each number of a list), inclusive.
        gt: lower bound, strict.
        le: upper bound, inclusive.
        lt: upper bound, strict.
        length: the length of a list (for ``np.ndarray`` and ``tuple[float, ...]``).
        min_length: the least length of a list or a string.
        default: the value when the key is absent; without one the key is required.
        parse: turns the YAML value into the field's value (raises ``ValueError``).
        note: why the bounds are what they are, added to a bound's message.
        doc: one line for a ROS parameter's description (:func:`parameter_specs`).
        compare: as :func:`dataclasses.field`.
    """
    spec = SettingSpec(key, keys, ge, gt, le, lt, length, min_length,
                       default is not dataclasses.MISSING, parse, note, doc)
    return dataclasses.field(default=default, compare=compare, metadata={_METADATA_KEY: spec})


@dataclasses.dataclass(frozen=True)
class _Leaf:
    optional: bool


def load_settings(
    settings_type: type[SettingsT],
    file: str | Path,
    error: type[ErrorT],
    what: str,
    **unread: Any,
) -> SettingsT:
    """Read ``file`` strictly (:func:`a1_robot.yaml_checks.load_yaml_file`) into ``settings_type``.

    Args:
        settings_type: the settings dataclass.
        file: the YAML file.
        error: the ``ValueError`` subclass raised.
        what: what the file is, for an unreadable file's message (``"MPC config"``).
        unread: the fields not read from the file (``path``).

    Raises:
        error: the file cannot be read, repeats a key, or breaks a rule of ``settings_type``.
    """
    document = load_yaml_file(file, error, what)
    return read_settings(settings_type, document, str(file), error, **unread)


def read_settings(
    settings_type: type[SettingsT],
    document: Any,
    source: str,
    error: type[ErrorT],
    **unread: Any,
) -> SettingsT:
    """Return ``settings_type`` read from a parsed YAML ``document`` (module docstring).

    Args:
        settings_type: the settings dataclass.
        document: the parsed YAML (a mapping).
        source: the file (or a ``<description>``) named at the start of every message.
        error: the ``ValueError`` subclass raised.
        unread: the fields not read from the document (``path``).

    Raises:
        error: ``<source>: key '<key>': <problem>`` for the first problem found.
    """
    if not isinstance(document, dict):
        raise error(f"{source}: must be a YAML mapping at the top level, got "
                    f"{type(document).__name__}")
    try:
        _check_tree(document, _key_tree(settings_type), "")
        return _read(settings_type, document, "", unread)
    except SettingError as problem:
        raise error(f"{source}: key '{problem.key}': {problem.problem}") from None


def nest_dotted(flat: Mapping[str, Any]) -> dict[str, Any]:
    """Return ``{"a": {"b": v}}`` for ``{"a.b": v}``: ROS parameters as the file's tree."""
    tree: dict[str, Any] = {}
    for name, value in flat.items():
        *parents, leaf = name.split(".")
        node = tree
        for parent in parents:
            node = node.setdefault(parent, {})
        node[leaf] = value
    return tree


def parameter_specs(settings_type: type, read_only: bool) -> dict[str, ParamSpec]:
    """Return the ROS :class:`ParamSpec` of each leaf key of ``settings_type``, by dotted name.

    The bounds become the parameter's range (a strict bound as an inclusive one: the node still
    reads its values with :func:`read_settings`, which holds the exact rules); the description
    is the field's ``doc``, else the field it fills, with its bounds.
    """
    specs: dict[str, ParamSpec] = {}
    for key, owner, item in _leaves(settings_type, ""):
        spec = _spec(item)
        bounds = ", ".join(f"{sign} {bound}" for sign, bound in _bounds(spec))
        text = spec.doc or f"{owner.__module__}.{owner.__qualname__}.{item.name}"
        specs[key] = ParamSpec(
            f"{text}{f' ({bounds})' if bounds else ''}", read_only=read_only,
            min_value=spec.ge if spec.ge is not None else spec.gt,
            max_value=spec.le if spec.le is not None else spec.lt,
        )
    return specs


# ---- the key tree


def _spec(item: dataclasses.Field) -> SettingSpec:
    return item.metadata[_METADATA_KEY]


def _setting_fields(settings_type: type) -> list[dataclasses.Field]:
    return [item for item in dataclasses.fields(settings_type) if _METADATA_KEY in item.metadata]


def _hints(settings_type: type) -> dict[str, Any]:
    return typing.get_type_hints(settings_type)


def _own_keys(item: dataclasses.Field) -> tuple[str, ...]:
    spec = _spec(item)
    if spec.keys is not None:
        return spec.keys
    return (item.name if spec.key is None else spec.key,)


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix and key else prefix or key


def _is_settings(annotation: Any) -> bool:
    """Whether ``annotation`` is a settings dataclass (one with a :func:`setting` field)."""
    return (isinstance(annotation, type) and dataclasses.is_dataclass(annotation)
            and bool(_setting_fields(annotation)))


def _key_tree(settings_type: type) -> dict[str, Any]:
    """Return the mapping tree the file must have: ``{key: subtree or _Leaf}``."""
    tree: dict[str, Any] = {}
    hints = _hints(settings_type)
    for item in _setting_fields(settings_type):
        annotation = hints[item.name]
        for key in _own_keys(item):
            node = _key_tree(annotation) if _is_settings(annotation) else _Leaf(
                _spec(item).optional)
            if key == "":
                tree.update(node)
                continue
            *parents, last = key.split(".")
            level = tree
            for parent in parents:
                level = level.setdefault(parent, {})
            level[last] = node
    return tree


def _leaves(settings_type: type, prefix: str) -> Iterator[tuple[str, type, dataclasses.Field]]:
    hints = _hints(settings_type)
    for item in _setting_fields(settings_type):
        for key in _own_keys(item):
            if _is_settings(hints[item.name]):
                yield from _leaves(hints[item.name], _join(prefix, key))
            else:
                yield _join(prefix, key), settings_type, item


def _check_tree(mapping: dict[Any, Any], tree: dict[str, Any], prefix: str) -> None:
    unknown = sorted(str(key) for key in mapping if key not in tree)
    if unknown:
        raise SettingError(_join(prefix, unknown[0]),
                           f"unknown key (known: {', '.join(tree)})")
    missing = sorted(key for key, node in tree.items() if key not in mapping
                     and not (isinstance(node, _Leaf) and node.optional))
    if missing:
        raise SettingError(_join(prefix, missing[0]), "missing")
    for key in sorted(key for key, node in tree.items() if isinstance(node, dict)):
        value = mapping[key]
        if not isinstance(value, dict):
            raise SettingError(_join(prefix, key),
                               f"must be a mapping, got {type(value).__name__}")
        _check_tree(value, tree[key], _join(prefix, key))


# ---- the values


def _lookup(mapping: dict[str, Any], key: str) -> Any:
    for part in key.split("."):
        mapping = mapping[part]
    return mapping


def _read(settings_type: type, mapping: dict[str, Any], prefix: str, unread: dict[str, Any]
          ) -> Any:
    hints = _hints(settings_type)
    names: dict[str, str] = {}
    values: dict[str, Any] = {}
    for item in _setting_fields(settings_type):
        spec = _spec(item)
        annotation = hints[item.name]
        keys = _own_keys(item)
        names[item.name] = _join(prefix, keys[0])
        if spec.keys is not None:
            values[item.name] = tuple(
                _number(_lookup(mapping, key), _join(prefix, key), spec) for key in keys)
        elif _is_settings(annotation):
            nested = mapping if keys[0] == "" else _lookup(mapping, keys[0])
            values[item.name] = _read(annotation, nested, names[item.name], {})
        else:
            try:
                raw = _lookup(mapping, keys[0])
            except KeyError:  # optional: the tree check let it be absent
                continue
            values[item.name] = _value(raw, annotation, names[item.name], spec)
    settings = settings_type(**values, **unread)
    problems = getattr(settings, "setting_problems", None)
    for name, problem in problems() if problems is not None else ():
        field_name, _, below = name.partition(".")
        key = names[field_name] if field_name in names else _join(prefix, field_name)
        raise SettingError(_join(key, below), problem)
    return settings


def _value(raw: Any, annotation: Any, key: str, spec: SettingSpec) -> Any:
    if spec.parse is not None:
        try:
            return spec.parse(raw)
        except SettingError as problem:
            raise SettingError(_join(key, problem.key), problem.problem) from None
        except ValueError as problem:
            raise SettingError(key, str(problem)) from None
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if annotation is float:
        return _number(raw, key, spec)
    if annotation is int:
        if isinstance(raw, bool) or not isinstance(raw, int):
            raise SettingError(key, f"must be an integer, got {raw!r}")
        _check_bounds(raw, key, spec)
        return raw
    if annotation is bool:
        if not isinstance(raw, bool):
            raise SettingError(key, f"must be true or false, got {raw!r}")
        return raw
    if annotation is str:
        if not isinstance(raw, str) or len(raw) < spec.min_length:
            kind = "a non-empty string" if spec.min_length else "a string"
            raise SettingError(key, f"must be {kind}, got {raw!r}")
        return raw
    if annotation is dict or origin is dict:
        if not isinstance(raw, dict):
            raise SettingError(key, f"must be a mapping, got {type(raw).__name__}")
        return {str(name): value for name, value in raw.items()}
    if annotation is np.ndarray or origin is tuple:
        fixed = None if annotation is np.ndarray or args[-1] is Ellipsis else len(args)
        numbers = _numbers(raw, key, spec, fixed if fixed is not None else spec.length)
        if origin is tuple:
            return tuple(numbers)
        array = np.array(numbers)
        array.flags.writeable = False
        return array
    raise TypeError(f"{key}: no reader for a setting of type {annotation!r}; give parse=")


def _numbers(raw: Any, key: str, spec: SettingSpec, length: int | None) -> list[float]:
    if length is not None and (not isinstance(raw, list) or len(raw) != length):
        got = f"{len(raw)}" if isinstance(raw, list) else type(raw).__name__
        raise SettingError(key, f"must be a list of {length} numbers, got {got}")
    if not isinstance(raw, list):
        raise SettingError(key, f"must be a list of numbers, got {type(raw).__name__}")
    if len(raw) < spec.min_length:
        raise SettingError(key, f"must be a list of at least {spec.min_length} number(s), "
                                f"got {len(raw)}")
    return [_number(value, f"{key}[{i}]", spec) for i, value in enumerate(raw)]


def _number(raw: Any, key: str, spec: SettingSpec) -> float:
    if not is_number(raw) or not math.isfinite(raw):
        raise SettingError(key, f"must be a finite number, got {raw!r}")
    value = float(raw)
    _check_bounds(value, key, spec)
    return value


def _bounds(spec: SettingSpec) -> Iterator[tuple[str, float]]:
    for sign, bound in ((">=", spec.ge), (">", spec.gt), ("<=", spec.le), ("<", spec.lt)):
        if bound is not None:
            yield sign, bound


_HOLDS: dict[str, Callable[[float, float], bool]] = {
    ">=": operator.ge, ">": operator.gt, "<=": operator.le, "<": operator.lt}


def _check_bounds(value: float, key: str, spec: SettingSpec) -> None:
    for sign, bound in _bounds(spec):
        if not _HOLDS[sign](value, bound):
            note = f" ({spec.note})" if spec.note else ""
            raise SettingError(key, f"must be {sign} {bound}{note}, got {value!r}")
