"""Node parameter schemas and ROS 2 parameter files, without rclpy.

Every node's parameter defaults have one source: ``config/<node_name>.yaml`` in the ROS 2
parameter-file format, the same file ``--params-file`` accepts::

    mpc_node:                 # exactly one top-level key: the node's config name
      ros__parameters:
        rate_hz: 30.0         # the type of the default is the parameter's type
        horizon_steps: 10
        solver:               # nested mappings become dotted names: "solver.max_iter"
          max_iter: 50

Supported types are ROS's: bool, integer, double, string and non-empty homogeneous lists of them.
Write doubles with a dot (``30.0``, ``1.0e-3``): PyYAML reads ``1e-3`` as a string, so such a value
is rejected here instead of silently becoming a string parameter.

What YAML cannot carry (a description, a range, read-only) is a :class:`ParamSpec` in the node's
code; :func:`check_specs` insists that the file and the specs name the same parameters, so neither
can drift. :mod:`a1_robot.ros.params` turns both into declared, validated rclpy parameters.
"""

from __future__ import annotations

import ipaddress
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

from a1_robot.yaml_checks import load_yaml_file

ParamValue = bool | int | float | str | list[bool] | list[int] | list[float] | list[str]
"""A value a ROS 2 parameter can hold (``PARAMETER_NOT_SET`` and byte arrays are not used)."""


class ParameterConfigError(ValueError):
    """A parameter file, schema or override is wrong; the message names the parameter."""


@dataclass(frozen=True)
class ParamSpec:
    """What a node says about one parameter beyond its default value.

    Attributes:
        description: one line for ``ros2 param describe``, with the unit.
        read_only: true when something built at startup depends on the value (a QP's sparsity, a
            socket, a loop period), so it may only be set by overrides at launch.
        min_value: inclusive lower bound for numbers (each element of a numeric list).
        max_value: inclusive upper bound for numbers (each element of a numeric list).
        check: extra rule; returns ``None`` when the value is fine, else what is wrong with it.
    """

    description: str
    read_only: bool = False
    min_value: float | None = None
    max_value: float | None = None
    check: Callable[[ParamValue], str | None] | None = None


def type_name(value: object) -> str:
    """Return the ROS type name of ``value`` ("double", "integer[]", ...), or its Python type."""
    if isinstance(value, list):
        if value and len({type(v) for v in value}) == 1:
            inner = type_name(value[0])
            if not inner.endswith("[]") and inner in _SCALAR_NAMES.values():
                return inner + "[]"
        return "mixed or empty list"
    return _SCALAR_NAMES.get(type(value), type(value).__name__)


_SCALAR_NAMES: dict[type, str] = {bool: "bool", int: "integer", float: "double", str: "string"}


def load_param_file(
    path: Path, node_name: str, other_nodes: bool = False
) -> dict[str, ParamValue]:
    """Read the ``<node_name>: ros__parameters: {...}`` file at ``path`` into flat dotted names.

    Args:
        path: the file.
        node_name: the top-level key to read.
        other_nodes: whether the file may hold other nodes' sections too, as an overlay applied
            to several nodes does (``config/hardware.yaml``; ROS gives each node its own
            section). A node's defaults file holds its own section only.

    Raises:
        ParameterConfigError: the file is missing, is not that shape, repeats a key, or holds a
            value of no ROS type; the message names the file and the key.
    """
    document = load_yaml_file(path, ParameterConfigError, "parameter file")
    parameters = parameter_section(document, node_name, path, ParameterConfigError, other_nodes)
    flat: dict[str, ParamValue] = {}
    _flatten(parameters, "", flat, path)
    return flat


def parameter_section(
    document: object,
    node_name: str,
    path: Path,
    error: type[ValueError] = ParameterConfigError,
    other_nodes: bool = False,
) -> dict:
    """Return ``document[node_name]["ros__parameters"]`` of a parsed parameter file.

    Raises:
        error: the document is not that shape (see :func:`load_param_file`).
    """
    has_section = isinstance(document, dict) and node_name in document
    if not has_section or (not other_nodes and list(document) != [node_name]):
        keys = list(document) if isinstance(document, dict) else type(document).__name__
        expected = "a top-level key" if other_nodes else "exactly one top-level key"
        raise error(f"{path}: expected {expected} {node_name!r}, found {keys}")
    body = document[node_name]
    if not isinstance(body, dict) or list(body) != ["ros__parameters"]:
        raise error(f"{path}: {node_name!r} must hold only 'ros__parameters'")
    parameters = body["ros__parameters"]
    if not isinstance(parameters, dict):
        raise error(f"{path}: 'ros__parameters' must be a mapping")
    return parameters


def params_files_of(args: list[str]) -> list[Path]:
    """Return the ``--params-file`` paths of a command line's ``--ros-args`` sections, in order.

    A section runs from ``--ros-args`` to ``--`` or the end, as rcl parses it.
    """
    files: list[Path] = []
    in_ros_args = False
    for i, token in enumerate(args):
        if token == "--ros-args":
            in_ros_args = True
        elif token == "--":
            in_ros_args = False
        elif in_ros_args and token == "--params-file" and i + 1 < len(args):
            files.append(Path(args[i + 1]))
    return files


def check_params_files(args: list[str]) -> None:
    """Read every ``--params-file`` of ``args`` strictly, before rcl does.

    rcl's own parser keeps the last of a key given twice, silently; this one refuses it.

    Raises:
        ParameterConfigError: a file is missing, not valid YAML, or repeats a key in one
            mapping; the message names the file, the key and both lines.
    """
    for path in params_files_of(args):
        load_yaml_file(path, ParameterConfigError, "parameter file")


def _flatten(tree: dict, prefix: str, out: dict[str, ParamValue], path: Path) -> None:
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            _flatten(value, name + ".", out, path)
            continue
        if isinstance(value, str) and _looks_numeric(value):
            raise ParameterConfigError(
                f"{path}: parameter {name!r} = {value!r} is a string to PyYAML but a number to "
                "ROS; write doubles with a dot, e.g. 1.0e-3"
            )
        if type_name(value) not in _SCALAR_NAMES.values() and not type_name(value).endswith("[]"):
            raise ParameterConfigError(
                f"{path}: parameter {name!r} = {value!r} has no ROS parameter type "
                f"({type_name(value)}); use bool, integer, double, string or a non-empty list"
            )
        out[name] = value


def _looks_numeric(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return text.strip().lower() not in {"nan", "inf", "-inf", "+inf", "infinity"}


def check_specs(
    specs: Mapping[str, ParamSpec], defaults: Mapping[str, ParamValue], source: str
) -> None:
    """Check that ``specs`` and the ``defaults`` read from ``source`` describe the same parameters.

    Raises:
        ParameterConfigError: a parameter is in one but not the other, or a default breaks its
            own spec.
    """
    missing = sorted(set(specs) - set(defaults))
    if missing:
        raise ParameterConfigError(f"{source}: no default for declared parameter(s) {missing}")
    extra = sorted(set(defaults) - set(specs))
    if extra:
        raise ParameterConfigError(
            f"{source}: parameter(s) {extra} have no spec in the node (typo, or a spec to add)"
        )
    for name, spec in specs.items():
        check_value(name, spec, defaults[name], f"default in {source}")


def coerce_value(name: str, value: object, default: ParamValue, origin: str) -> ParamValue:
    """Return ``value`` as the type of ``default`` (an integer becomes a double where one is due).

    ``-p rate_hz:=30`` arrives as an integer; ROS would reject it for a double parameter, which is
    never what the user meant, so integers are promoted. Nothing else is converted.

    Raises:
        ParameterConfigError: the types differ otherwise; names the parameter and ``origin``.
    """
    want = type_name(default)
    if type_name(value) == want:
        return value  # type: ignore[return-value]
    if want == "double" and type_name(value) == "integer":
        return float(value)  # type: ignore[arg-type]
    if want == "double[]" and type_name(value) == "integer[]":
        return [float(v) for v in value]  # type: ignore[union-attr]
    raise ParameterConfigError(
        f"parameter {name!r} ({origin}): expected {want}, got {value!r} ({type_name(value)})"
    )


def check_value(name: str, spec: ParamSpec, value: ParamValue, origin: str) -> None:
    """Check ``value`` against the range and rule of ``spec``.

    Raises:
        ParameterConfigError: the value is out of range, not finite, or breaks ``spec.check``;
            names the parameter, the value, the bound and ``origin``.
    """
    numbers = value if isinstance(value, list) else [value]
    for number in numbers:
        if isinstance(number, bool) or not isinstance(number, int | float):
            continue
        if isinstance(number, float) and not math.isfinite(number):
            raise ParameterConfigError(f"parameter {name!r} ({origin}): {value!r} is not finite")
        if spec.min_value is not None and number < spec.min_value:
            raise ParameterConfigError(
                f"parameter {name!r} ({origin}): {value!r} is below its minimum {spec.min_value}"
            )
        if spec.max_value is not None and number > spec.max_value:
            raise ParameterConfigError(
                f"parameter {name!r} ({origin}): {value!r} is above its maximum {spec.max_value}"
            )
    if spec.check is not None:
        problem = spec.check(value)
        if problem is not None:
            raise ParameterConfigError(f"parameter {name!r} ({origin}): {value!r}: {problem}")


def ipv4_address_problem(value: ParamValue) -> str | None:
    """A :attr:`ParamSpec.check` for a dotted IPv4 address: ``None`` if it is one, else why not.

    Host names are refused: a node's UDP loop must never block on a DNS lookup.
    """
    try:
        ipaddress.IPv4Address(str(value))
    except ValueError:
        return "not a dotted IPv4 address"
    return None
