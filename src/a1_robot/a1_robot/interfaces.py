"""Every ROS topic of the graph: name, message type, QoS kind, and multi-channel array layouts.

This module is the single source of truth for the graph's wiring. It is pure (no rclpy): message
types are named as ``"package/msg/Type"`` strings and QoS as a :class:`QosKind`;
:mod:`a1_robot.ros.qos` turns them into rclpy objects.

QoS policy (DESIGN.md): references are latched (reliable, transient_local, depth 1) so late
joiners get them; state streams use sensor QoS (best effort, volatile, shallow).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass


class QosKind(enum.Enum):
    """How a topic is delivered."""

    SENSOR = "sensor"
    """Best effort, volatile, depth 5: high-rate state, newest wins."""
    LATCHED = "latched"
    """Reliable, transient_local, depth 1: references and static data for late joiners."""
    RELIABLE = "reliable"
    """Reliable, volatile, depth 10: events and diagnostics."""


@dataclass(frozen=True)
class Topic:
    """One topic of the graph."""

    name: str
    msg_type: str
    qos: QosKind
    description: str


@dataclass(frozen=True)
class ArrayLayout:
    """Channel names of a multi-channel ``std_msgs/Float64MultiArray``-style message.

    The labels travel in ``layout.dim[*].label`` so a recorded bag is self-describing.
    """

    channels: tuple[str, ...]

    @property
    def size(self) -> int:
        """Number of channels."""
        return len(self.channels)

    def index(self, channel: str) -> int:
        """Return the position of ``channel``; raises ``KeyError`` naming the layout."""
        try:
            return self.channels.index(channel)
        except ValueError:
            raise KeyError(f"channel {channel!r} not in layout {self.channels}") from None


GROUND_TRUTH_ODOM = Topic(
    "/a1/ground_truth/odom", "nav_msgs/msg/Odometry", QosKind.SENSOR,
    "Simulator only: trunk pose and twist in the world frame, for evaluation.",
)
TERRAIN_STONES = Topic(
    "/terrain/stones", "visualization_msgs/msg/MarkerArray", QosKind.LATCHED,
    "True stone geometry (one CUBE marker per stone, world frame).",
)

ALL_TOPICS: tuple[Topic, ...] = (GROUND_TRUTH_ODOM, TERRAIN_STONES)
"""Every topic of the graph; modules that add topics append them here (keep it the only list)."""
