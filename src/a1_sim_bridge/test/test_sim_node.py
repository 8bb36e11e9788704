"""sim_node's conversions: odometry in the nav_msgs convention, diagnostics levels."""

import dataclasses

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus

from a1_robot.interfaces import BASE_FRAME, WORLD_FRAME
from a1_sim_bridge.sim_core import MUJOCO_WARNING_NAMES, GroundTruth, SimHealth, rotation_matrix
from a1_sim_bridge.sim_node import diagnostic_status, odometry_message
from a1_sim_bridge.udp_server import ServerCounters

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
    np.testing.assert_allclose(rotation @ linear, truth.linear_velocity_mps, atol=1e-12)
    np.testing.assert_allclose(rotation @ angular, truth.angular_velocity_radps, atol=1e-12)
    assert abs(linear[2] - 0.5) > 0.1  # really rotated, not the world-frame values


def test_diagnostics_are_ok_while_serving_cleanly():
    counters = ServerCounters(received=10, steps=10, clients=1)
    status = diagnostic_status(counters, ServerCounters(), CLIENT, 0.01, ADDRESS, healthy(),
                               healthy(), serving=True)
    values = {kv.key: kv.value for kv in status.values}
    assert as_int(status.level) == as_int(DiagnosticStatus.OK)
    assert status.message == "serving"
    assert values["serving_thread"] == "alive" and values["sim_fault"] == "none"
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
    }
    arguments.update(change)
    status = diagnostic_status(**arguments)
    assert as_int(status.level) == as_int(getattr(DiagnosticStatus, expected))
    assert words in status.message
