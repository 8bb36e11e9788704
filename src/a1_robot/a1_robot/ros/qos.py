"""rclpy QoS profiles for :class:`a1_robot.interfaces.QosKind`.

Only a mapping: the numbers and policies are :data:`a1_robot.interfaces.QOS_POLICIES`.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from a1_robot.interfaces import Durability, QosPolicy, Reliability, Topic

_RELIABILITY = {
    Reliability.RELIABLE: ReliabilityPolicy.RELIABLE,
    Reliability.BEST_EFFORT: ReliabilityPolicy.BEST_EFFORT,
}
_DURABILITY = {
    Durability.VOLATILE: DurabilityPolicy.VOLATILE,
    Durability.TRANSIENT_LOCAL: DurabilityPolicy.TRANSIENT_LOCAL,
}


def profile_of(policy: QosPolicy) -> QoSProfile:
    """Return a new keep-last rclpy profile with ``policy``'s depth, reliability, durability."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=policy.depth,
        reliability=_RELIABILITY[policy.reliability],
        durability=_DURABILITY[policy.durability],
    )


def qos_profile(topic: Topic) -> QoSProfile:
    """Return the rclpy QoS profile of ``topic``'s kind.

    A fresh object each call: a caller that changes its copy changes no other topic's QoS.
    """
    return profile_of(topic.qos.policy)
