"""sim_node: odometry in the nav_msgs convention, diagnostics levels, and the node in-process
(discovery off): what it installs, how it buffers odometry, how it feeds the viewer."""

import dataclasses
import socket
import sys

import mujoco
import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticStatus

from a1_robot.interfaces import BASE_FRAME, GROUND_TRUTH_ODOM, WORLD_FRAME
from a1_robot.lowlevel import LowCmd
from a1_robot.ros.params import ParameterConfigError
from a1_robot.ros.qos import qos_profile
from a1_sim_bridge.sim_core import MUJOCO_WARNING_NAMES, GroundTruth, SimHealth, rotation_matrix
from a1_sim_bridge.sim_node import SimNode, diagnostic_status, odometry_message
from a1_sim_bridge.state_mirror import StateMirror
from a1_sim_bridge.udp_server import ServerCounters
from joint_pd_bridge.udp_client import A1UdpClient

ADDRESS = ("127.0.0.1", 8007)
CLIENT = ("127.0.0.1", 40001)


def healthy(**warnings: int) -> SimHealth:
    counts = dict.fromkeys(MUJOCO_WARNING_NAMES, 0)
    counts.update(warnings)
    return SimHealth(fault=None, faults=0, mujoco_warnings=counts)


def as_int(level) -> int:
    """A DiagnosticStatus level (rclpy holds them as one byte) as an int."""
    return level[0] if isinstance(level, bytes) else int(level)


def test_odometry_pose_is_in_the_world_and_twist_in_the_child_frame():
    half = 0.5 * 0.7
    quaternion = np.array([np.cos(half), 0.0, np.sin(half), 0.0])  # pitch 0.7 rad
    truth = GroundTruth(1.5, np.array([0.2, 0.0, 0.3]), quaternion, np.array([1.0, 0.0, 0.5]),
                        np.array([0.0, 2.0, 0.0]))
    msg = odometry_message(truth, stamp_ns=3_000_000_123)
    assert (msg.header.frame_id, msg.child_frame_id) == (WORLD_FRAME, BASE_FRAME)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (3, 123)
    position = msg.pose.pose.position
    assert (position.x, position.y, position.z) == (0.2, 0.0, 0.3)
    orientation = msg.pose.pose.orientation
    assert (orientation.w, orientation.y) == pytest.approx((np.cos(half), np.sin(half)))
    twist = msg.twist.twist
    linear = np.array([twist.linear.x, twist.linear.y, twist.linear.z])
    angular = np.array([twist.angular.x, twist.angular.y, twist.angular.z])
    rotation = rotation_matrix(quaternion)
    np.testing.assert_allclose(rotation @ linear, truth.linear_velocity_m_s, atol=1e-12)
    np.testing.assert_allclose(rotation @ angular, truth.angular_velocity_rad_s, atol=1e-12)
    assert abs(linear[2] - 0.5) > 0.1  # really rotated, not the world-frame values


def test_diagnostics_are_ok_while_serving_cleanly():
    counters = ServerCounters(received=10, steps=10, clients=1)
    status = diagnostic_status(counters, ServerCounters(), CLIENT, 0.01, ADDRESS, healthy(),
                               healthy(), serving=True, odom_dropped=3, previous_odom_dropped=3)
    values = {kv.key: kv.value for kv in status.values}
    assert as_int(status.level) == as_int(DiagnosticStatus.OK)
    assert status.message == "serving"
    assert values["serving_thread"] == "alive" and values["sim_fault"] == "none"
    assert values["odom_dropped"] == "3" and values["recv_errors"] == "0"
    assert {f"mujoco_warning_{name}" for name in MUJOCO_WARNING_NAMES} <= set(values)


@pytest.mark.parametrize(
    ("change", "expected", "words"),
    [
        ({"serving": False}, "ERROR", "thread is dead"),
        ({"health": dataclasses.replace(healthy(badqacc=1), fault="MuJoCo badqacc", faults=1)},
         "ERROR", "simulation fault"),
        ({"counters": ServerCounters(received=10, steps=9, internal_errors=1)}, "ERROR",
         "unexpected errors"),
        ({"counters": ServerCounters(received=10, steps=9, dropped_crc=1)}, "WARN",
         "dropped 1 frames"),
        ({"health": healthy(contactfull=2)}, "WARN", "2 MuJoCo warnings"),
        ({"counters": ServerCounters(received=10, steps=10, clients=1, recv_errors=2)}, "WARN",
         "2 receive errors"),
        ({"odom_dropped": 7}, "WARN", "7 odometry samples dropped"),
        ({"odom_dropped": 7, "previous_odom_dropped": 7}, "OK", "serving"),
    ],
)
def test_diagnostics_levels(change, expected, words):
    arguments = {
        "counters": ServerCounters(received=10, steps=10, clients=1),
        "previous": ServerCounters(),
        "client": CLIENT,
        "sim_time_s": 0.01,
        "address": ADDRESS,
        "health": healthy(),
        "previous_health": healthy(),
        "serving": True,
        "odom_dropped": 0,
        "previous_odom_dropped": 0,
    }
    arguments.update(change)
    status = diagnostic_status(**arguments)
    assert as_int(status.level) == as_int(getattr(DiagnosticStatus, expected))
    assert words in status.message


@pytest.fixture
def ros(monkeypatch):
    """rclpy's default context, discovery off; call it with parameter overrides to init."""
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")
    monkeypatch.setattr(sys, "setswitchinterval", lambda _interval: None)  # process-wide

    def init(*overrides: str) -> None:
        rclpy.init(args=["sim_node", "--ros-args", *[a for o in overrides for a in ("-p", o)]])

    yield init
    rclpy.try_shutdown()


def test_a_failed_start_restores_the_mujoco_warning_handler(ros):
    before = mujoco.get_mju_user_warning()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        ros("udp_host:=127.0.0.1", f"udp_port:={taken.getsockname()[1]}")
        with pytest.raises(ParameterConfigError, match="cannot bind"):
            SimNode()
    assert mujoco.get_mju_user_warning() is before


def test_the_node_installs_its_handler_and_restores_the_previous_one(ros):
    before = mujoco.get_mju_user_warning()
    ros("udp_host:=127.0.0.1", "udp_port:=0")
    node = SimNode()
    try:
        assert mujoco.get_mju_user_warning() is not before
    finally:
        node.destroy_node()
    assert mujoco.get_mju_user_warning() is before


def test_odometry_buffers_at_most_the_topics_depth_and_counts_what_it_drops(ros):
    ros("udp_host:=127.0.0.1", "udp_port:=0")
    node = SimNode()
    try:
        depth = qos_profile(GROUND_TRUTH_ODOM).depth
        core = node._core
        with node._server.lock:
            for _ in range(depth + 10):  # the start sample is already buffered
                node._on_step(core)
            assert len(node._odom_samples) == depth and node._odom_dropped == 11
        node._publish_odom()
        assert not node._odom_samples
    finally:
        node.destroy_node()


class LockCheckingViewer:
    """Stands in for MuJoCo's passive viewer: records the mirror's state at each sync."""

    def __init__(self, lock, mirror):
        self.lock, self.mirror, self.synced_qpos, self.closed = lock, mirror, [], False

    def sync(self):
        assert self.lock.acquire(blocking=False), "viewer.sync() ran under the lockstep lock"
        self.lock.release()
        self.synced_qpos.append(self.mirror.data.qpos.copy())

    def close(self):
        self.closed = True


def test_the_viewer_is_synced_from_a_mirror_outside_the_lockstep_lock(ros):
    ros("udp_host:=127.0.0.1", "udp_port:=0")
    node = SimNode()
    try:
        mirror = StateMirror(node._core.model)
        viewer = LockCheckingViewer(node._server.lock, mirror)
        node._viewer, node._viewer_mirror = viewer, mirror  # what _open_viewer sets up
        with A1UdpClient(*node._server.address, local_host="127.0.0.1") as client:
            assert client.send(LowCmd())
            assert client.wait_for_state(2.0).tick == 1000
        node._sync_viewer()
        with node._server.lock:
            np.testing.assert_array_equal(viewer.synced_qpos[-1], node._core.data.qpos)
        assert mirror.model is not node._core.model
    finally:
        node.destroy_node()
    assert viewer.closed
