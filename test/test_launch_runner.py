"""`a1-jump launch sim` (the venv runner) starts the sim graph's real nodes and stops them all:
on Ctrl-C with status 0, and when one node dies with that node's status.
"""

import os
import signal
import sys
from pathlib import Path

import pytest

from a1_jump_bringup.graphs import GRAPHS

pytestmark = pytest.mark.integration

SIM_NODES = [node.name for node in GRAPHS["sim"].nodes]
GRAPH_START_TIMEOUT_S = 60.0
"""Four Python processes importing rclpy, MuJoCo and CasADi at once on two shared cores."""


def start_runner(node_runner, tmp_path, udp_port):
    env = {k: v for k, v in node_runner.env.items() if k != "A1_JUMP_CONFIG_DIR"}
    # The simulator and the PD node meet on a port of this test's own.
    ports = tmp_path / "ports.yaml"
    ports.write_text(
        f"sim_node:\n  ros__parameters:\n    udp_port: {udp_port}\n"
        f"pd_node:\n  ros__parameters:\n    robot_port: {udp_port}\n"
    )
    argv = [str(Path(sys.prefix) / "bin" / "a1-jump"), "launch", "sim", "--params-file", str(ports)]
    started = node_runner.start(argv, tmp_path, "runner", env=env)
    node_runner.wait_for_nodes(SIM_NODES, [started], timeout_s=GRAPH_START_TIMEOUT_S)
    # Every node has declared its parameters (its first log line) before the test goes on.
    node_runner.wait_for_output(
        started, [f"[{name}]: parameters: " for name in SIM_NODES],
        timeout_s=GRAPH_START_TIMEOUT_S,
    )
    return started


def child_pids(pid: int) -> dict[str, int]:
    """The runner's children by executable name (from /proc)."""
    children = {}
    for task in Path(f"/proc/{pid}/task").iterdir():
        for child in (task / "children").read_text().split():
            argv = Path(f"/proc/{child}/cmdline").read_bytes().split(b"\0")
            children[Path(argv[1].decode()).name] = int(child)
    return children


def test_ctrl_c_stops_the_whole_graph_cleanly(node_runner, tmp_path, udp_port):
    started = start_runner(node_runner, tmp_path, udp_port)
    status = node_runner.interrupt(started, timeout_s=30)
    output = started.output()
    assert status == 0, output
    for name in SIM_NODES:
        assert f"[{name}] " in output, output
        assert f"[runner] {name} exited with 0" in output, output
    assert "Traceback" not in output, output


def test_one_node_dying_stops_the_others(node_runner, tmp_path, udp_port):
    started = start_runner(node_runner, tmp_path, udp_port)
    children = child_pids(started.process.pid)
    assert sorted(children) == sorted(SIM_NODES)
    os.kill(children["mpc_node"], signal.SIGKILL)
    status = node_runner.wait_exit(started, timeout_s=30)
    output = started.output()
    assert status == 128 + signal.SIGKILL, output
    for name in SIM_NODES:
        if name != "mpc_node":
            assert f"[runner] {name} exited with 0" in output, output
    # The runner waited for every child before exiting: none may still exist.
    survivors = [name for name, pid in children.items() if Path(f"/proc/{pid}").exists()]
    assert not survivors, f"nodes outlived the runner: {survivors}"
