"""rclpy QoS profiles for :class:`a1_robot.interfaces.QosKind`."""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from a1_robot.interfaces import QosKind, Topic

_PROFILES = {
    QosKind.SENSOR: QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=5,
        reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE,
    ),
    QosKind.LATCHED: QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=1,
        reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
    ),
    QosKind.RELIABLE: QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=10,
        reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
    ),
    QosKind.RELIABLE_STREAM: QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=50,
        reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
    ),
}


def qos_profile(topic: Topic) -> QoSProfile:
    """Return the rclpy QoS profile of ``topic``."""
    return _PROFILES[topic.qos]
