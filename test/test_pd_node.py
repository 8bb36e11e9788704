"""pd_node as a process: its lifecycle, its safety, and what reaches the wire.

The real ``pd_node`` executable talks the A1 UDP protocol to either the real ``sim_node`` (the
robot standing on its first stone, judged from ``/a1/ground_truth/odom``) or a fake robot in this
test (:class:`FakeRobot`: a loopback UDP endpoint that decodes every LowCmd with the project's
codec, records it, and answers with a standing robot's LowState), so the test sees exactly what
pd_node commands:

- inactive (configured, not activated) means damping: ``Kp = 0``, ``tau = 0``, ``Kd`` the
  damping gain, no position target, on every motor;
- active, the simulated robot stands on the first stone for 3 s with the trunk height within 1 cm
  of the designed stance;
- ``/a1/estop`` means damping within 2 ticks, and it stays latched through deactivate/activate;
- killing sim_node trips pd_node's watchdog into damping, with a logged event;
- a NaN reference is refused and never reaches the wire.
"""

from __future__ import annotations

import math
import socket
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from a1_robot import interfaces
from a1_robot.joint_order import NUM_MOTORS
from a1_robot.jump_reference import JumpReference
from a1_robot.lowlevel import (
    POS_STOP_F,
    FrameError,
    LowState,
    decode_lowcmd,
    encode_lowstate,
)
from a1_robot.param_schema import load_param_file
from a1_robot.robot_config import load_robot_config
from a1_robot.testing import wait_until

pytestmark = pytest.mark.integration

REPO = Path(__file__).resolve().parents[1]
PD_DEFAULTS = load_param_file(REPO / "config" / "pd_node.yaml", "pd_node")
DAMPING_KD = float(PD_DEFAULTS["damping_kd_nm_s_per_rad"])
DEADLINE_S = 60.0
STANCE_FORCE_N = 30
"""Foot force the fake robot reports on each foot (standing, 12 kg on four feet)."""
GRAVITY_M_S2 = 9.81


def venv_executable(name: str) -> str:
    return str(Path(sys.prefix) / "bin" / name)


class FakeRobot:
    """A loopback A1: records every LowCmd it receives, answers a standing robot's LowState."""

    def __init__(self) -> None:
        self.socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.socket.bind(("127.0.0.1", 0))
        self.socket.settimeout(0.05)
        self.port = self.socket.getsockname()[1]
        self.commands = []
        self.bad_frames = 0
        self._stop = threading.Event()
        self._state = LowState()
        self._state.q[:NUM_MOTORS] = load_robot_config().stance_joint_angles_sdk()
        self._state.imu_accelerometer[:] = (0.0, 0.0, GRAVITY_M_S2)
        self._state.foot_force[:] = STANCE_FORCE_N
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    def _serve(self) -> None:
        while not self._stop.is_set():
            try:
                frame, sender = self.socket.recvfrom(2048)
            except TimeoutError:
                continue
            try:
                cmd = decode_lowcmd(frame)
            except FrameError:
                self.bad_frames += 1
                continue
            self.commands.append(cmd)
            self._state.tick = (len(self.commands) * 1000) % 2**32
            self.socket.sendto(encode_lowstate(self._state), sender)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.socket.close()


@pytest.fixture
def fake_robot():
    robot = FakeRobot()
    yield robot
    robot.close()


def is_damping(cmd) -> bool:
    return bool(
        np.all(cmd.kp[:NUM_MOTORS] == 0.0) and np.all(cmd.tau[:NUM_MOTORS] == 0.0)
        and np.allclose(cmd.kd[:NUM_MOTORS], DAMPING_KD)
        and np.all(cmd.q[:NUM_MOTORS] == np.float32(POS_STOP_F))
    )


class RosClient:
    """This test's rclpy node: diagnostics, ground truth, and publishers for estop/reference."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from nav_msgs.msg import Odometry

        from a1_robot.ros.diagnostics import diagnostic_values
        from a1_robot.ros.topics import create_publisher, create_subscription

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("pd_node_test", context=self.context)
        self.diagnostics: dict[str, dict[str, str]] = {}
        self.odometry: list[tuple[float, float]] = []

        def on_diagnostics(msg: DiagnosticArray) -> None:
            self.diagnostics.update(diagnostic_values(msg))

        def on_odometry(msg: Odometry) -> None:
            stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            self.odometry.append((stamp, msg.pose.pose.position.z))

        create_subscription(self.node, interfaces.DIAGNOSTICS, on_diagnostics)
        create_subscription(self.node, interfaces.GROUND_TRUTH_ODOM, on_odometry)
        self.estop = create_publisher(self.node, interfaces.A1_ESTOP)
        self.reference = create_publisher(self.node, interfaces.JUMP_REFERENCE)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._spinning = True
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while self._spinning:
            self.executor.spin_once(timeout_sec=0.02)

    def pd(self) -> dict[str, str]:
        return self.diagnostics.get("pd_node", {})

    def close(self) -> None:
        self._spinning = False
        self._thread.join(timeout=2.0)
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


@pytest.fixture
def ros_client(ros_env, ros_domain_id):
    client = RosClient(ros_domain_id)
    yield client
    client.close()


def start_pd_node(node_runner, tmp_path, port: int, *extra: str):
    return node_runner.start(
        [venv_executable("pd_node"), "--ros-args", "-p", f"robot_port:={port}", *extra],
        tmp_path, "pd_node")


def lifecycle(node_runner, tmp_path, transition: str) -> None:
    done = node_runner.start([venv_executable("a1-jump"), "lifecycle", "pd_node", transition],
                             tmp_path, f"lifecycle-{transition}")
    status = node_runner.wait_exit(done)
    assert status == 0, done.output()


def test_inactive_means_damping_and_no_torque(node_runner, tmp_path, fake_robot, ros_client):
    pd = start_pd_node(node_runner, tmp_path, fake_robot.port)
    node_runner.wait_for_output(pd, ["unconfigured"])
    time.sleep(0.2)
    assert fake_robot.commands == []  # unconfigured: nothing on the wire
    lifecycle(node_runner, tmp_path, "configure")
    wait_until(lambda: len(fake_robot.commands) > 300, "300 commands", DEADLINE_S, watch=[pd])
    assert all(is_damping(cmd) for cmd in fake_robot.commands)
    assert fake_robot.bad_frames == 0
    wait_until(lambda: ros_client.pd().get("mode") == "inactive", "diagnostics",
               DEADLINE_S, watch=[pd])
    node_runner.stop_cleanly(pd)
    # the last commands before the node went were damping too
    assert is_damping(fake_robot.commands[-1])


def test_estop_damps_within_two_ticks_and_stays_latched(
    node_runner, tmp_path, fake_robot, ros_client
):
    from std_msgs.msg import Empty

    pd = start_pd_node(node_runner, tmp_path, fake_robot.port, "-p", "arm_on_start:=true")
    wait_until(lambda: ros_client.pd().get("mode") == "active", "pd_node active",
               DEADLINE_S, watch=[pd])
    active_from = len(fake_robot.commands)
    wait_until(lambda: len(fake_robot.commands) > active_from + 100, "active commands",
               DEADLINE_S, watch=[pd])
    assert not is_damping(fake_robot.commands[-1])  # the stance PD
    ros_client.estop.publish(Empty())
    wait_until(lambda: ros_client.pd().get("mode") == "estopped", "estopped",
               DEADLINE_S, watch=[pd])
    assert int(ros_client.pd()["estop_latency_ticks"]) <= 2
    latched_from = len(fake_robot.commands)
    lifecycle(node_runner, tmp_path, "deactivate")
    lifecycle(node_runner, tmp_path, "activate")
    wait_until(lambda: len(fake_robot.commands) > latched_from + 300, "commands",
               DEADLINE_S, watch=[pd])
    assert all(is_damping(cmd) for cmd in fake_robot.commands[latched_from:])
    assert "estop" in pd.output()
    node_runner.stop_cleanly(pd)


def test_a_nan_reference_is_refused_and_never_reaches_the_wire(
    node_runner, tmp_path, fake_robot, ros_client
):
    from a1_robot.ros.arrays import float64_multi_array

    pd = start_pd_node(node_runner, tmp_path, fake_robot.port, "-p", "arm_on_start:=true")
    wait_until(lambda: ros_client.pd().get("mode") == "active", "pd_node active",
               DEADLINE_S, watch=[pd])
    zeros = np.zeros((50, 7))
    reference = JumpReference(0, "start", 0.7, 1e6, np.arange(50) * 0.001, zeros, zeros,
                              zeros[:, :4], zeros[:, :4], np.ones((50, 2), dtype=bool))
    dims, offset, data = reference.encode()
    data[offset:].reshape(50, -1)[10:, interfaces.JUMP_REFERENCE_CHANNELS.index("x_m")] = math.nan
    ros_client.reference.publish(float64_multi_array(dims, offset, data))
    node_runner.wait_for_output(pd, ["reference refused"])
    wait_until(lambda: ros_client.pd().get("rejected_reference") == "1", "rejection count",
               DEADLINE_S, watch=[pd])
    count = len(fake_robot.commands)
    wait_until(lambda: len(fake_robot.commands) > count + 200, "more commands",
               DEADLINE_S, watch=[pd])
    for cmd in fake_robot.commands:
        assert all(np.isfinite(getattr(cmd, name)[:NUM_MOTORS]).all()
                   for name in ("q", "dq", "tau", "kp", "kd"))
    assert fake_robot.bad_frames == 0
    assert ros_client.pd().get("mode") == "active"
    node_runner.stop_cleanly(pd)


def test_active_robot_stands_on_the_first_stone_and_the_watchdog_trips_without_sim(
    node_runner, tmp_path, udp_port, ros_client
):
    sim = node_runner.start(
        [venv_executable("sim_node"), "--ros-args", "-p", f"udp_port:={udp_port}",
         "-p", "course_file:=case1"], tmp_path, "sim_node")
    node_runner.wait_for_output(sim, ["waiting for the first command"])
    pd = start_pd_node(node_runner, tmp_path, udp_port, "-p", "arm_on_start:=true",
                       "--params-file", str(REPO / "config" / "sim_time.yaml"))
    wait_until(lambda: ros_client.pd().get("mode") == "active", "pd_node active",
               DEADLINE_S, watch=[pd])
    start = wait_until(lambda: ros_client.odometry and ros_client.odometry[-1][0], "odometry",
                       DEADLINE_S)
    wait_until(lambda: ros_client.odometry[-1][0] > start + 3.0, "3 s of simulated time",
               120.0, watch=[pd])
    designed = load_robot_config().stance_trunk_height_m()
    heights = [z for t, z in ros_client.odometry if t >= start]
    assert max(abs(z - designed) for z in heights) < 0.01, (min(heights), max(heights))
    # the simulator dies: no LowState, the watchdog trips pd_node into damping
    node_runner.stop_cleanly(sim)
    wait_until(lambda: ros_client.pd().get("mode") == "tripped", "watchdog trip",
               DEADLINE_S, watch=[pd])
    output = node_runner.wait_for_output(pd, ["watchdog: no valid LowState"])
    assert output.count("watchdog: no valid LowState") == 1  # logged once, not every tick
    assert int(ros_client.pd()["events_watchdog"]) == 1
    node_runner.stop_cleanly(pd)
