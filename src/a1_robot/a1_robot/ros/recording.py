"""Record a node's DDS topics into a :class:`a1_robot.recording.BagWriter`, serialized as received.

Subscriptions are ``raw``: rclpy hands over the CDR bytes it received, which are exactly what a
rosbag2 bag stores, so recording costs one take and one queue put per message (no decode, no
encode). Each subscription matches its topic's reliability and durability (a reliable reader
would never match a best-effort writer; a transient-local one gets the latched samples
published before it joined) and keeps :data:`RECORD_DEPTH` samples, so a busy executor does not
lose a burst.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

from rclpy.node import Node
from rclpy.serialization import serialize_message
from rclpy.subscription import Subscription

from a1_robot.interfaces import Topic
from a1_robot.recording import BagWriter
from a1_robot.ros.qos import qos_profile
from a1_robot.ros.topics import message_class

RECORD_DEPTH = 200
"""Samples a recording subscription keeps: 0.2 s of a 1 kHz stream."""


def record_topics(node: Node, bag: BagWriter, topics: Iterable[Topic],
                  now_ns: Callable[[], int]) -> list[Subscription]:
    """Subscribe ``node`` to ``topics`` raw; each message goes to ``bag`` at ``now_ns()``."""
    subscriptions = []
    for topic in topics:
        qos = qos_profile(topic)
        qos.depth = max(qos.depth, RECORD_DEPTH)

        def on_message(data: bytes, name: str = topic.name) -> None:
            bag.put_bytes(name, now_ns(), data)

        subscriptions.append(node.create_subscription(
            message_class(topic), topic.name, on_message, qos, raw=True))
    return subscriptions


def put_published(bag: BagWriter, topic: Topic, time_ns: int, msg: object) -> None:
    """Queue a message this node published itself (serialized in the bag's writer thread)."""
    bag.put_call(topic.name, time_ns, serialize_message, msg)
