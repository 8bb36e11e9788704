"""declare_node_parameters on a real rclpy node (in-process, DDS discovery off)."""

import math

import pytest
import rclpy
from rclpy.parameter import Parameter

from a1_robot.ros.params import ParameterConfigError, ParamSpec, declare_node_parameters

SPECS = {
    "rate_hz": ParamSpec("rate [Hz]", read_only=True, min_value=1.0, max_value=1000.0),
    "horizon_steps": ParamSpec("steps", read_only=True, min_value=1, max_value=100),
    "timeout_s": ParamSpec("timeout [s]", min_value=0.0, max_value=1.0),
    "host": ParamSpec("host", check=lambda v: None if "." in v else "needs a dot"),
    "gains": ParamSpec("gains", min_value=0.0),
}
YAML = """\
probe_node:
  ros__parameters:
    rate_hz: 30.0
    horizon_steps: 10
    timeout_s: 0.1
    host: 127.0.0.1
    gains: [1.0, 2.0]
"""


@pytest.fixture
def context(monkeypatch):
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


@pytest.fixture
def config_file(tmp_path):
    path = tmp_path / "probe_node.yaml"
    path.write_text(YAML)
    return path


def make(context, config_file, *overrides):
    args = ["--ros-args", *[a for o in overrides for a in ("-p", o)]] if overrides else None
    node = rclpy.create_node("probe_node", context=context, cli_args=args)
    try:
        return node, declare_node_parameters(node, "probe_node", SPECS, config_file)
    except ParameterConfigError:
        node.destroy_node()
        raise


def test_defaults_declared_with_descriptors(context, config_file):
    node, params = make(context, config_file)
    assert dict(params) == {
        "rate_hz": 30.0, "horizon_steps": 10, "timeout_s": 0.1, "host": "127.0.0.1",
        "gains": [1.0, 2.0],
    }
    assert params.config_file == config_file
    assert params.overridden == ()
    assert params.origin() == f"defaults from {config_file}; no overrides"
    assert node.get_parameter("horizon_steps").value == 10
    rate = node.describe_parameter("rate_hz")
    assert rate.read_only and rate.description == "rate [Hz]"
    assert (rate.floating_point_range[0].from_value, rate.floating_point_range[0].to_value) == (
        1.0, 1000.0,
    )
    steps = node.describe_parameter("horizon_steps")
    assert (steps.integer_range[0].from_value, steps.integer_range[0].to_value) == (1, 100)
    gains = node.describe_parameter("gains")
    assert not gains.floating_point_range and gains.additional_constraints == "each element >= 0.0"
    timeout = node.describe_parameter("timeout_s")
    assert not timeout.read_only and math.isclose(timeout.floating_point_range[0].to_value, 1.0)
    node.destroy_node()


def test_overrides_apply_and_integers_become_doubles(context, config_file):
    node, params = make(context, config_file, "rate_hz:=20", "gains:=[3, 4]", "host:=10.0.0.2")
    assert params["rate_hz"] == 20.0 and isinstance(params["rate_hz"], float)
    assert node.get_parameter("rate_hz").type_ == Parameter.Type.DOUBLE
    assert params["gains"] == [3.0, 4.0]
    assert params["host"] == "10.0.0.2"
    assert params.overridden == ("gains", "host", "rate_hz")
    assert params.origin() == f"defaults from {config_file}; overridden: gains, host, rate_hz"
    node.destroy_node()


@pytest.mark.parametrize(("override", "message"), [
    ("rate_hz:=-5", "'rate_hz' (override): -5.0 is below its minimum 1.0"),
    ("rate_hz:=fast", "'rate_hz' (override): expected double, got 'fast' (string)"),
    ("horizon_steps:=2.5", "'horizon_steps' (override): expected integer, got 2.5"),
    ("host:=localhost", "'host' (override): 'localhost': needs a dot"),
    ("gains:=[1.0, -2.0]", "'gains' (override): [1.0, -2.0] is below its minimum 0.0"),
    ("rate_hzz:=5.0", "unknown parameter override(s) ['rate_hzz']"),
])
def test_bad_override_raises_naming_the_parameter(context, config_file, override, message):
    with pytest.raises(ParameterConfigError) as error:
        make(context, config_file, override)
    assert str(error.value).startswith("probe_node: ")
    assert message in str(error.value)


def test_params_file_override_and_unknown_key(context, config_file, tmp_path):
    extra = tmp_path / "extra.yaml"
    extra.write_text("probe_node:\n  ros__parameters:\n    timeout_s: 0.5\n    other: 1\n")
    node = rclpy.create_node(
        "probe_node", context=context, cli_args=["--ros-args", "--params-file", str(extra)]
    )
    with pytest.raises(ParameterConfigError, match=r"unknown parameter override\(s\) \['other'\]"):
        declare_node_parameters(node, "probe_node", SPECS, config_file)
    node.destroy_node()


def test_use_sim_time_override_is_not_unknown(context, config_file):
    node, _ = make(context, config_file, "use_sim_time:=true")
    assert node.get_parameter("use_sim_time").value is True
    node.destroy_node()


def test_runtime_sets_are_validated_and_update_the_live_values(context, config_file):
    node, params = make(context, config_file)
    [ok] = node.set_parameters([Parameter("timeout_s", value=0.5)])
    assert ok.successful and params["timeout_s"] == 0.5
    [promoted] = node.set_parameters([Parameter("timeout_s", value=1)])
    assert promoted.successful and params["timeout_s"] == 1.0
    [too_big] = node.set_parameters([Parameter("timeout_s", value=5.0)])
    assert not too_big.successful and "timeout_s" in too_big.reason
    [read_only] = node.set_parameters([Parameter("rate_hz", value=10.0)])
    assert not read_only.successful and "read-only" in read_only.reason
    [wrong_type] = node.set_parameters([Parameter("host", value=3)])
    assert not wrong_type.successful
    assert (params["timeout_s"], params["rate_hz"]) == (1.0, 30.0)
    assert params["host"] == "127.0.0.1"
    node.destroy_node()


def test_file_and_specs_must_agree(context, tmp_path):
    path = tmp_path / "probe_node.yaml"
    path.write_text("probe_node:\n  ros__parameters:\n    rate_hz: 30.0\n")
    node = rclpy.create_node("probe_node", context=context)
    with pytest.raises(ParameterConfigError, match="no default for declared parameter"):
        declare_node_parameters(node, "probe_node", SPECS, path)
    node.destroy_node()
