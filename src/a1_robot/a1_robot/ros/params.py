"""Declare a node's parameters from its ``config/<node_name>.yaml`` and keep them validated.

One call per node, in its constructor::

    SPECS = {"rate_hz": ParamSpec("MPC solve rate [Hz]", read_only=True, min_value=1.0)}
    self.params = declare_node_parameters(self, "mpc_node", SPECS)
    rate_hz = self.params["rate_hz"]

The defaults and types come from the YAML file (see :mod:`a1_robot.param_schema` for its shape);
descriptions, ranges and read-only flags from the specs. Overrides arrive the usual ROS way
(``--ros-args -p rate_hz:=20.0`` or ``--params-file extra.yaml``); an override of an unknown name,
of the wrong type or out of range raises :class:`ParameterConfigError` naming the parameter, which
:func:`a1_robot.ros.node_main.run_node` turns into a logged fatal error and exit status 2. Later
``ros2 param set`` calls go through the same checks and are refused with the same message.

Each node logs once where its start values came from: ``parameters: defaults from
<file>; overridden: <names>`` (or ``no overrides``), so a log shows which values are not the
file's.
"""

from __future__ import annotations

import array
import math
from collections.abc import Iterator, Mapping
from pathlib import Path

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from a1_robot.config_paths import ConfigDirNotFoundError, config_dir
from a1_robot.param_schema import (
    ParameterConfigError,
    ParamSpec,
    ParamValue,
    check_specs,
    check_value,
    coerce_value,
    load_param_file,
)

__all__ = ["NodeParameters", "ParamSpec", "ParameterConfigError", "declare_node_parameters"]

_INT64_MIN, _INT64_MAX = -(2**63), 2**63 - 1


class NodeParameters(Mapping[str, ParamValue]):
    """The current values of a node's declared parameters, updated after each accepted set.

    Reading is a dict lookup (safe from a node's real-time thread under the GIL); the node's own
    code never writes it.
    """

    def __init__(
        self, values: dict[str, ParamValue], config_file: Path, overridden: tuple[str, ...] = ()
    ) -> None:
        self._values = values
        self.config_file = config_file
        """The YAML file the defaults came from."""
        self.overridden = overridden
        """The parameters whose start value is an override (command line, params file), sorted."""

    def origin(self) -> str:
        """Return where the start values came from: the defaults file and the overridden names."""
        if not self.overridden:
            return f"defaults from {self.config_file}; no overrides"
        return f"defaults from {self.config_file}; overridden: {', '.join(self.overridden)}"

    def __getitem__(self, name: str) -> ParamValue:
        return self._values[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)


def declare_node_parameters(
    node: Node,
    config_name: str,
    specs: Mapping[str, ParamSpec],
    config_file: Path | None = None,
) -> NodeParameters:
    """Declare every parameter of ``config_file`` on ``node``, apply overrides, install checks.

    Args:
        node: the node, freshly constructed (its overrides are read from it).
        config_name: the top-level key of the file, normally the node's executable name; it stays
            the same when the node is renamed at launch.
        specs: description, range and read-only flag of every parameter, keyed by dotted name.
        config_file: defaults to ``config_dir() / f"{config_name}.yaml"``.

    Returns:
        The live parameter values. Logs :meth:`NodeParameters.origin` at info level.

    Raises:
        ParameterConfigError: the file and ``specs`` disagree, a default or an override is of the
            wrong type or out of range, or an override names no parameter of this node.
    """
    try:
        return _declare(node, config_name, specs, config_file)
    except ParameterConfigError as error:
        raise ParameterConfigError(f"{node.get_name()}: {error}") from None


def _declare(
    node: Node, config_name: str, specs: Mapping[str, ParamSpec], config_file: Path | None
) -> NodeParameters:
    if config_file is None:
        try:
            config_file = config_dir() / f"{config_name}.yaml"
        except ConfigDirNotFoundError as error:
            raise ParameterConfigError(str(error)) from None
    path = config_file
    defaults = load_param_file(path, config_name)
    check_specs(specs, defaults, str(path))
    values: dict[str, ParamValue] = {}

    def pre_set(parameters: list[Parameter]) -> list[Parameter]:
        # Promote integers to doubles where a double is declared (`ros2 param set ... 30`).
        promoted = []
        for parameter in parameters:
            if parameter.name in specs:
                try:
                    value = coerce_value(
                        parameter.name, _plain(parameter.value), defaults[parameter.name], "set"
                    )
                    parameter = Parameter(parameter.name, value=value)
                except ParameterConfigError:
                    pass  # left as it is: rclpy's type check refuses it with its own reason
            promoted.append(parameter)
        return promoted

    def on_set(parameters: list[Parameter]) -> SetParametersResult:
        for parameter in parameters:
            spec = specs.get(parameter.name)
            if spec is None:
                continue
            try:
                check_value(parameter.name, spec, _plain(parameter.value), "set")
            except ParameterConfigError as error:
                return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def post_set(parameters: list[Parameter]) -> None:
        for parameter in parameters:
            if parameter.name in specs:
                values[parameter.name] = _plain(parameter.value)

    node.add_pre_set_parameters_callback(pre_set)
    node.add_on_set_parameters_callback(on_set)
    node.add_post_set_parameters_callback(post_set)

    # rclpy keeps the command-line and params-file overrides of this node in a private dict; there
    # is no public accessor, and without it unknown names would be ignored silently.
    overrides: dict[str, Parameter] = dict(node._parameter_overrides)
    for name, spec in specs.items():
        value = defaults[name]
        if name in overrides:
            origin = "override"
            value = coerce_value(name, _plain(overrides[name].value), value, origin)
            check_value(name, spec, value, origin)
        node.declare_parameter(name, value, _descriptor(name, spec, value), ignore_override=True)

    unknown = sorted(name for name in overrides if not node.has_parameter(name))
    if unknown:
        raise ParameterConfigError(
            f"unknown parameter override(s) {unknown}; this node declares "
            f"{sorted(specs)} (defaults in {path})"
        )
    live = NodeParameters(values, path, tuple(sorted(name for name in specs if name in overrides)))
    node.get_logger().info(f"parameters: {live.origin()}")
    return live


def _descriptor(name: str, spec: ParamSpec, value: ParamValue) -> ParameterDescriptor:
    descriptor = ParameterDescriptor(
        name=name, description=spec.description, read_only=spec.read_only
    )
    has_range = spec.min_value is not None or spec.max_value is not None
    if has_range and isinstance(value, float):
        low = -math.inf if spec.min_value is None else float(spec.min_value)
        high = math.inf if spec.max_value is None else float(spec.max_value)
        descriptor.floating_point_range = [FloatingPointRange(from_value=low, to_value=high)]
    elif has_range and isinstance(value, int) and not isinstance(value, bool):
        low = _INT64_MIN if spec.min_value is None else math.ceil(spec.min_value)
        high = _INT64_MAX if spec.max_value is None else math.floor(spec.max_value)
        descriptor.integer_range = [IntegerRange(from_value=low, to_value=high)]
    elif has_range:
        bounds = [f">= {spec.min_value}"] if spec.min_value is not None else []
        bounds += [f"<= {spec.max_value}"] if spec.max_value is not None else []
        descriptor.additional_constraints = "each element " + " and ".join(bounds)
    if spec.check is not None and spec.check.__doc__:
        descriptor.additional_constraints = spec.check.__doc__.strip().splitlines()[0]
    return descriptor


def _plain(value: object) -> object:
    """Arrays arrive from rcl as tuples or ``array.array``; compare and store them as lists."""
    if isinstance(value, tuple | array.array):
        return list(value)
    return value
