"""The parameter-file loader and schema checks (pure: no rclpy)."""

import re
from pathlib import Path

import pytest

from a1_robot.param_schema import (
    ParameterConfigError,
    ParamSpec,
    check_params_files,
    check_specs,
    check_value,
    coerce_value,
    ipv4_address_problem,
    load_param_file,
    params_files_of,
    type_name,
)

REPO = Path(__file__).resolve().parents[3]


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "node.yaml"
    path.write_text(text)
    return path


def test_loads_flat_and_nested_parameters(tmp_path):
    path = write(tmp_path, (
        "my_node:\n  ros__parameters:\n    rate_hz: 30.0\n    n: 3\n    host: a\n"
        "    flag: true\n    gains: [1.0, 2.0]\n    solver:\n      max_iter: 50\n"
    ))
    assert load_param_file(path, "my_node") == {
        "rate_hz": 30.0, "n": 3, "host": "a", "flag": True, "gains": [1.0, 2.0],
        "solver.max_iter": 50,
    }


@pytest.mark.parametrize(("text", "message"), [
    ("other:\n  ros__parameters: {a: 1}\n", "exactly one top-level key 'my_node'"),
    ("my_node:\n  ros__parameters: {a: 1}\nx: 2\n", "exactly one top-level key"),
    ("my_node:\n  params: {a: 1}\n", "only 'ros__parameters'"),
    ("my_node:\n  ros__parameters: [1]\n", "must be a mapping"),
    ("my_node:\n  ros__parameters: {tol: 1e-3}\n", "'tol' = '1e-3' is a string to PyYAML"),
    ("my_node:\n  ros__parameters: {v: [1, 2.0]}\n", "'v' = [1, 2.0] has no ROS parameter type"),
    ("my_node:\n  ros__parameters: {v: []}\n", "'v' = [] has no ROS parameter type"),
    ("my_node:\n  ros__parameters: {v: null}\n", "'v' = None has no ROS parameter type"),
    ("my_node: [\n", "not valid YAML"),
])
def test_malformed_file_names_file_and_key(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(ParameterConfigError, match=r"node\.yaml") as error:
        load_param_file(path, "my_node")
    assert message in str(error.value)


def test_missing_file_names_it(tmp_path):
    with pytest.raises(ParameterConfigError, match=r"absent\.yaml: cannot read"):
        load_param_file(tmp_path / "absent.yaml", "my_node")


def test_specs_and_defaults_must_name_the_same_parameters():
    specs = {"a": ParamSpec("a"), "b": ParamSpec("b")}
    with pytest.raises(ParameterConfigError, match=r"no default for declared parameter\(s\) \['b'"):
        check_specs(specs, {"a": 1}, "f.yaml")
    with pytest.raises(ParameterConfigError, match=r"\['c'\] have no spec"):
        check_specs(specs, {"a": 1, "b": 2, "c": 3}, "f.yaml")
    with pytest.raises(ParameterConfigError, match=r"'a' \(default in f\.yaml\): -1 is below"):
        check_specs({"a": ParamSpec("a", min_value=0)}, {"a": -1}, "f.yaml")


def test_coerce_promotes_integers_to_doubles_only():
    assert coerce_value("r", 30, 1.0, "override") == 30.0
    assert isinstance(coerce_value("r", 30, 1.0, "override"), float)
    assert coerce_value("g", [1, 2], [0.5], "override") == [1.0, 2.0]
    assert coerce_value("n", 3, 1, "override") == 3
    for wrong, default in [(2.5, 1), ("abc", 1.0), (True, 1), (1, True), ([1.0], 1.0), ("1", 1)]:
        expected = re.escape(f"'p' (override): expected {type_name(default)}")
        with pytest.raises(ParameterConfigError, match=expected):
            coerce_value("p", wrong, default, "override")


def test_check_value_ranges_rules_and_finiteness():
    spec = ParamSpec("x", min_value=0.0, max_value=1.0)
    check_value("x", spec, 0.0, "o")
    check_value("x", spec, 1.0, "o")
    check_value("x", spec, [0.2, 0.8], "o")
    with pytest.raises(ParameterConfigError, match=r"'x' \(o\): 1\.5 is above its maximum 1\.0"):
        check_value("x", spec, 1.5, "o")
    with pytest.raises(ParameterConfigError, match=r"\[0.5, -1.0\] is below its minimum 0.0"):
        check_value("x", spec, [0.5, -1.0], "o")
    with pytest.raises(ParameterConfigError, match="not finite"):
        check_value("x", ParamSpec("x"), float("nan"), "o")
    odd = ParamSpec("n", check=lambda v: None if v % 2 else "must be odd")
    check_value("n", odd, 3, "o")
    with pytest.raises(ParameterConfigError, match=r"'n' \(o\): 4: must be odd"):
        check_value("n", odd, 4, "o")


NODE_FILES = sorted((REPO / "config").glob("*_node.yaml"))


@pytest.mark.parametrize("path", NODE_FILES, ids=lambda p: p.name)
def test_shipped_node_files_load(path):
    assert load_param_file(path, path.stem)


@pytest.mark.parametrize("value", ["127.0.0.1", "192.168.123.10", "0.0.0.0"])
def test_a_dotted_ipv4_address_passes_the_address_check(value):
    assert ipv4_address_problem(value) is None


@pytest.mark.parametrize("value", ["robot.local", "localhost", "192.168.123", "::1", "", 8080])
def test_host_names_and_other_values_fail_the_address_check(value):
    assert ipv4_address_problem(value) == "not a dotted IPv4 address"
    with pytest.raises(ParameterConfigError, match="not a dotted IPv4 address"):
        check_value("robot_host", ParamSpec("x", check=ipv4_address_problem), value, "test")


def test_a_parameter_given_twice_is_refused_naming_file_key_and_line(tmp_path):
    path = write(tmp_path, "my_node:\n  ros__parameters:\n    a: 1\n    b: 2\n    a: 3\n")
    with pytest.raises(ParameterConfigError) as error:
        load_param_file(path, "my_node")
    assert str(error.value) == (f"{path}: cannot read parameter file: line 5: key 'a' given "
                                "twice (first at line 3)")


def test_an_overlay_may_hold_other_nodes_sections(tmp_path):
    path = write(tmp_path, (
        "other_node:\n  ros__parameters: {x: 1}\nmy_node:\n  ros__parameters: {a: 1}\n"
    ))
    assert load_param_file(path, "my_node", other_nodes=True) == {"a": 1}
    with pytest.raises(ParameterConfigError, match="exactly one top-level key 'my_node'"):
        load_param_file(path, "my_node")
    with pytest.raises(ParameterConfigError, match="expected a top-level key 'third_node'"):
        load_param_file(path, "third_node", other_nodes=True)


def test_params_files_are_those_of_the_ros_args_sections():
    args = ["node", "--params-file", "not_ros.yaml", "--ros-args", "-p", "a:=1",
            "--params-file", "one.yaml", "--", "--params-file", "app.yaml", "--ros-args",
            "--params-file", "two.yaml"]
    assert params_files_of(args) == [Path("one.yaml"), Path("two.yaml")]
    assert params_files_of(["node"]) == []


def test_a_params_file_repeating_a_key_is_refused(tmp_path):
    good = write(tmp_path, "my_node:\n  ros__parameters:\n    rate_hz: 20.0\n")
    check_params_files(["--ros-args", "--params-file", str(good)])
    bad = tmp_path / "dup.yaml"
    bad.write_text("my_node:\n  ros__parameters:\n    rate_hz: 20.0\n    rate_hz: 25.0\n")
    with pytest.raises(ParameterConfigError) as error:
        check_params_files(["--ros-args", "--params-file", str(good), "--params-file", str(bad)])
    assert str(error.value) == (f"{bad}: cannot read parameter file: line 4: key 'rate_hz' given "
                                "twice (first at line 3)")
