"""Every node of the venv install (.venv/bin/<exe>) starts, joins the graph, stops cleanly on
Ctrl-C, and refuses a wrong parameter override with exit status 2 and a message naming it.
"""

import os
import sys
from pathlib import Path

import pytest

from a1_jump_bringup.graphs import GRAPHS

pytestmark = pytest.mark.integration

REPO = Path(__file__).resolve().parents[1]
NODES = [node for node in GRAPHS["sim"].nodes]
"""The sim graph holds every node executable of the project."""


def venv_executable(name: str) -> str:
    return str(Path(sys.prefix) / "bin" / name)


def clean_env(env: dict[str, str]) -> dict[str, str]:
    """Without a config override: the node finds the source tree's config/ itself."""
    return {k: v for k, v in env.items() if k != "A1_JUMP_CONFIG_DIR"}


@pytest.mark.parametrize("node", NODES, ids=lambda n: n.executable)
def test_node_starts_and_stops_cleanly(node_runner, tmp_path, isolating_args, node):
    started = node_runner.start(
        [venv_executable(node.executable), *isolating_args(node.executable)],
        tmp_path, node.executable,
        env=clean_env(node_runner.env),
    )
    node_runner.wait_for_nodes([node.name], [started])
    node_runner.wait_for_output(started, ["parameters: "])
    output = node_runner.stop_cleanly(started)
    # The start log says which values are not the defaults file's (sim_node: this test's port).
    overrides = "overridden: udp_port" if node.executable == "sim_node" else "no overrides"
    defaults = REPO / "config" / f"{node.executable}.yaml"
    assert f"parameters: defaults from {defaults}; {overrides}" in output, output


@pytest.mark.parametrize(("executable", "override", "named"), [
    ("mpc_node", "rate_hz:=-5", "'rate_hz' (override): -5.0 is below its minimum"),
    ("mpc_node", "rate_hz:=fast", "'rate_hz' (override): expected double, got 'fast'"),
    ("mpc_node", "ratehz:=5.0", "unknown parameter override(s) ['ratehz']"),
    ("pd_node", "robot_port:=70000", "'robot_port' (override): 70000 is above its maximum"),
    ("pd_node", "robot_host:=robot.local", "'robot_host' (override): 'robot.local': not a dotted"),
    ("pd_node", "loop_rate_hz:=500.0", "'loop_rate_hz' (override): 500.0: must be 1000.0 Hz"),
])
def test_wrong_override_exits_nonzero_naming_the_parameter(
    node_runner, tmp_path, executable, override, named
):
    started = node_runner.start(
        [venv_executable(executable), "--ros-args", "-p", override], tmp_path, executable,
        env=clean_env(node_runner.env),
    )
    status = node_runner.wait_exit(started)
    output = started.output()
    assert status == 2, output
    assert f"{executable}: parameter" in output or f"{executable}: unknown" in output, output
    assert named in output, output
    assert "Traceback" not in output, output


def test_editable_install_reads_the_source_tree_config(node_runner, tmp_path):
    started = node_runner.start(
        [venv_executable("mpc_node")], tmp_path, "mpc_node", env=clean_env(node_runner.env)
    )
    node_runner.wait_for_nodes(["mpc_node"], [started])
    node_runner.wait_for_output(started, ["parameters: "])
    assert node_runner.interrupt(started) == 0
    assert f"defaults from {REPO / 'config' / 'mpc_node.yaml'}" in started.output()
    assert os.path.isfile(REPO / "config" / "mpc_node.yaml")


def test_a_params_file_repeating_a_key_exits_2_naming_file_key_and_lines(node_runner, tmp_path):
    # rcl alone would keep the last value silently.
    duplicate = tmp_path / "mine.yaml"
    duplicate.write_text("mpc_node:\n  ros__parameters:\n    rate_hz: 20.0\n    rate_hz: 25.0\n")
    started = node_runner.start(
        [venv_executable("mpc_node"), "--ros-args", "--params-file", str(duplicate)], tmp_path,
        "mpc_node", env=clean_env(node_runner.env),
    )
    status = node_runner.wait_exit(started)
    output = started.output()
    assert status == 2, output
    assert (f"{duplicate}: cannot read parameter file: line 4: key 'rate_hz' given twice "
            "(first at line 3)") in output, output
    assert "Traceback" not in output, output


def test_an_mpc_setting_is_a_parameter_of_mpc_node(node_runner, tmp_path):
    # One home: the MPC's settings are mpc_node's read-only parameters, checked by its loader.
    started = node_runner.start(
        [venv_executable("mpc_node"), "--ros-args", "-p", "grf.normal_min_n:=600.0"], tmp_path,
        "mpc_node", env=clean_env(node_runner.env),
    )
    status = node_runner.wait_exit(started)
    output = started.output()
    assert status == 2, output
    assert "key 'grf.normal_max_n': must be > grf.normal_min_n (600.0), got 500.0" in output
    assert "overridden: grf.normal_min_n" in output, output
