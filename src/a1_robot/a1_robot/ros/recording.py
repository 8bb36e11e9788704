"""Record a node's DDS topics into a bag, serialized as received.

The bag is a :class:`a1_robot.recording.BagWriter` or a :class:`a1_robot.bag_process.BagProcess`.
Subscriptions are ``raw``: rclpy hands over the CDR bytes it received, which are exactly what a
rosbag2 bag stores, so recording costs one take and one queue put per message (no decode, no
encode); a node's own publications are serialized once, and the same bytes are published and
recorded (:func:`publish_recorded`). Each subscription matches its topic's reliability and
durability (a reliable reader would never match a best-effort writer; a transient-local one
gets the latched samples published before it joined) and keeps :data:`RECORD_DEPTH` samples, so
a busy executor does not lose a burst.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Protocol

from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.serialization import serialize_message
from rclpy.subscription import Subscription

from a1_robot.interfaces import Topic
from a1_robot.ros.qos import qos_profile
from a1_robot.ros.topics import message_class, publish_from_thread


class BytesBag(Protocol):
    """What recording a topic needs of a bag: a put of CDR bytes."""

    def put_bytes(self, topic: str, time_ns: int, data: bytes) -> None:
        """Queue ``data`` (CDR) of ``topic`` logged at ``time_ns``."""


RECORD_DEPTH = 200
"""Samples a recording subscription keeps: 0.2 s of a 1 kHz stream."""


def record_topics(node: Node, bag: BytesBag, topics: Iterable[Topic],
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


def publish_recorded(node: Node, publisher: Publisher, topic: Topic, msg: object,
                     bag: BytesBag, time_ns: int) -> bool:
    """Publish ``msg`` from a node's own thread and put the same CDR bytes into ``bag``.

    One serialization for both (rclpy publishes bytes as they are); returns whether it was
    published (:func:`a1_robot.ros.topics.publish_from_thread`). Recorded either way: the bag
    holds what the node produced, also in the last ticks of a Ctrl-C.
    """
    data = serialize_message(msg)
    bag.put_bytes(topic.name, time_ns, data)
    return publish_from_thread(node, publisher, data)
