"""Fixtures for process-level tests: a private ROS domain, node processes, a graph probe.

Each test claims a ``ROS_DOMAIN_ID`` nobody else on this machine holds (a lock file per id, so
parallel runs and other sessions never cross-talk), discovery is limited to localhost, and every
process a test starts is stopped by its process group id at teardown, even when the test fails.
"""

from __future__ import annotations

import fcntl
import os
import signal
import socket
import subprocess
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from a1_robot.testing import wait_until

REPO = Path(__file__).resolve().parents[1]
DOMAIN_IDS = range(120, 220)
"""Domain ids the tests may claim (Fast DDS allows 0..232; low ids are left to developers)."""
DOMAIN_LOCK_DIR = Path(tempfile.gettempdir()) / "a1-jump-ros-domains"
NODE_START_TIMEOUT_S = 30.0
"""Generous: a node's Python start-up plus DDS discovery on a loaded 2-core machine."""
NODE_STOP_TIMEOUT_S = 15.0


@pytest.fixture
def ros_domain_id() -> Iterator[int]:
    """Claim a free ROS domain id for this test (released at teardown)."""
    DOMAIN_LOCK_DIR.mkdir(exist_ok=True)
    for domain_id in DOMAIN_IDS:
        handle = open(DOMAIN_LOCK_DIR / f"{domain_id}.lock", "w")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        try:
            yield domain_id
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
            handle.close()
        return
    pytest.fail(f"no free ROS domain id in {DOMAIN_IDS}")


@pytest.fixture
def udp_port() -> int:
    """A UDP port on 127.0.0.1 that was free a moment ago (for a simulator to bind)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.fixture
def isolating_args(udp_port) -> Callable[[str], list[str]]:
    """Return ``args(executable)``: ROS arguments that keep a node off resources another run
    may hold (the simulator's UDP port: ``sim_node`` gets this test's free port)."""

    def args(executable: str) -> list[str]:
        return ["--ros-args", "-p", f"udp_port:={udp_port}"] if executable == "sim_node" else []

    return args


@pytest.fixture
def ros_env(ros_domain_id, monkeypatch) -> dict[str, str]:
    """Environment for child processes, and this process, in the claimed domain (localhost)."""
    monkeypatch.setenv("ROS_DOMAIN_ID", str(ros_domain_id))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv("PYTHONUNBUFFERED", "1")
    return dict(os.environ)


@dataclass
class NodeProcess:
    """A started process; its stdout and stderr go to ``log_path``."""

    process: subprocess.Popen
    log_path: Path

    def output(self) -> str:
        """Everything the process printed so far."""
        return self.log_path.read_text(errors="replace")


class ProcessStarter:
    """Starts processes in their own process groups and stops all of them at teardown."""

    def __init__(self, log_dir: Path) -> None:
        self._log_dir = log_dir
        self._started: list[NodeProcess] = []

    def start(self, argv: list[str], env: dict[str, str], cwd: Path, label: str) -> NodeProcess:
        """Start ``argv``; ``label`` names its log file."""
        log_path = self._log_dir / f"{label}-{len(self._started)}.log"
        with open(log_path, "w") as log:
            process = subprocess.Popen(
                argv, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                env=env, cwd=cwd, start_new_session=True,
            )
        started = NodeProcess(process, log_path)
        self._started.append(started)
        return started

    def stop_all(self) -> None:
        """Kill every started process group that still runs."""
        for started in self._started:
            if started.process.poll() is None:
                os.killpg(started.process.pid, signal.SIGKILL)
                started.process.wait()


class GraphProbe:
    """An rclpy node in the test's domain that lists the node names of the ROS graph."""

    def __init__(self, domain_id: int) -> None:
        import rclpy

        self._rclpy = rclpy
        self._context = rclpy.Context()
        rclpy.init(context=self._context, domain_id=domain_id)
        self._node = rclpy.create_node("a1_jump_test_probe", context=self._context)

    def node_names(self) -> list[str]:
        """Names of the nodes discovered so far (this probe excluded)."""
        return [n for n in self._node.get_node_names() if n != "a1_jump_test_probe"]

    def close(self) -> None:
        """Destroy the probe and its context."""
        self._node.destroy_node()
        self._rclpy.try_shutdown(context=self._context)


class NodeRunner:
    """What a process-level test needs: start processes, watch the graph, stop them."""

    def __init__(self, starter: ProcessStarter, probe: GraphProbe, env: dict[str, str]) -> None:
        self._starter = starter
        self.probe = probe
        self.env = env
        """Environment of the test's private domain; pass a modified copy to start()."""

    def start(
        self, argv: list[str], cwd: Path, label: str, env: dict[str, str] | None = None
    ) -> NodeProcess:
        """Start ``argv`` in its own process group (killed at teardown if still running)."""
        return self._starter.start(argv, self.env if env is None else env, cwd, label)

    def wait_for_nodes(
        self, names: list[str], started: list[NodeProcess],
        timeout_s: float = NODE_START_TIMEOUT_S,
    ) -> None:
        """Return once all ``names`` are in the graph; fail if a process exits or time runs out."""
        wait_until(
            lambda: set(names) <= set(self.probe.node_names()), f"{names} to join the ROS graph",
            timeout_s, watch=started,
            details=lambda: f"missing {sorted(set(names) - set(self.probe.node_names()))}",
        )

    @staticmethod
    def wait_for_output(
        started: NodeProcess, needles: list[str], timeout_s: float = NODE_START_TIMEOUT_S
    ) -> str:
        """Return the output once it holds every needle; fail if the process exits or time runs out.

        A node joins the graph before it has declared its parameters: a test that judges its
        start log waits for that log, not for the graph, or a loaded machine makes it flaky.
        """

        def output_with_needles() -> str | None:
            output = started.output()
            return output if all(needle in output for needle in needles) else None

        return wait_until(
            output_with_needles, f"{started.log_path.name} to print {needles}", timeout_s,
            watch=[started],
        )

    @staticmethod
    def interrupt(started: NodeProcess, timeout_s: float = NODE_STOP_TIMEOUT_S) -> int:
        """Send SIGINT (Ctrl-C) to the process and return its exit status."""
        started.process.send_signal(signal.SIGINT)
        try:
            return started.process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            pytest.fail(f"no exit {timeout_s} s after SIGINT:\n{started.output()}")

    def stop_cleanly(self, started: NodeProcess) -> str:
        """Ctrl-C the process, require exit status 0 and no traceback; return its output."""
        status = self.interrupt(started)
        output = started.output()
        assert status == 0, output
        assert "Traceback" not in output, output
        return output

    @staticmethod
    def wait_exit(started: NodeProcess, timeout_s: float = NODE_START_TIMEOUT_S) -> int:
        """Wait for the process to end on its own and return its exit status."""
        try:
            return started.process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            pytest.fail(f"still running after {timeout_s} s:\n{started.output()}")


@pytest.fixture
def node_runner(ros_env, ros_domain_id, tmp_path) -> Iterator[NodeRunner]:
    """A :class:`NodeRunner` in a private ROS domain; stops everything it started."""
    starter = ProcessStarter(tmp_path)
    probe = GraphProbe(ros_domain_id)
    try:
        yield NodeRunner(starter, probe, ros_env)
    finally:
        starter.stop_all()
        probe.close()
