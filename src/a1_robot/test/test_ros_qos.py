"""Each QoS kind of interfaces.py becomes the rclpy profile interfaces.py's QoS table asks for."""

import pytest
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

from a1_robot import interfaces
from a1_robot.interfaces import QOS_POLICIES, QosKind
from a1_robot.ros.qos import profile_of, qos_profile

EXPECTED = {
    QosKind.SENSOR: (5, ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE),
    QosKind.LATCHED: (1, ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL),
    QosKind.RELIABLE: (10, ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE),
    QosKind.RELIABLE_STREAM: (50, ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE),
}
"""The QoS contract of the graph, written out in rclpy's terms."""


def test_every_kind_has_exactly_one_policy():
    assert set(QOS_POLICIES) == set(QosKind)
    assert set(EXPECTED) == set(QosKind)


@pytest.mark.parametrize("kind", list(QosKind), ids=lambda k: k.value)
def test_each_kind_maps_to_the_expected_rclpy_profile(kind):
    depth, reliability, durability = EXPECTED[kind]
    expected = QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=reliability,
        durability=durability,
    )
    assert profile_of(kind.policy) == expected


def test_sensor_kind_is_rclpys_sensor_data_preset():
    # An independent reference: rclpy's own preset for high-rate sensor streams.
    assert profile_of(QosKind.SENSOR.policy) == qos_profile_sensor_data


@pytest.mark.parametrize("topic", interfaces.ALL_TOPICS, ids=lambda t: t.name)
def test_topic_profile_is_its_kinds_and_a_fresh_object(topic):
    first, second = qos_profile(topic), qos_profile(topic)
    assert first == profile_of(topic.qos.policy)
    assert first is not second
    first.depth += 1
    assert qos_profile(topic) == second


def test_latched_topics_are_kept_for_late_joiners():
    latched = [t for t in interfaces.ALL_TOPICS if t.qos is QosKind.LATCHED]
    assert interfaces.JUMP_REFERENCE in latched and interfaces.TERRAIN_STONES in latched
    for topic in latched:
        assert qos_profile(topic).durability == DurabilityPolicy.TRANSIENT_LOCAL
