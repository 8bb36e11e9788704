"""Publishers and subscriptions built from an :class:`a1_robot.interfaces.Topic` alone.

A node names the topic, nothing else: the message class comes from ``Topic.msg_type`` and the QoS
from ``Topic.qos``, so no node can pair a topic with another type or QoS than interfaces.py says::

    self._odom_pub = create_publisher(self, interfaces.A1_ODOM)
    create_subscription(self, interfaces.TERRAIN_STONES, self._on_stones)
"""

from __future__ import annotations

import functools
import importlib
from collections.abc import Callable
from typing import Any

from rclpy._rclpy_pybind11 import RCLError
from rclpy.callback_groups import CallbackGroup
from rclpy.exceptions import NoTypeSupportImportedException
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.subscription import Subscription
from rclpy.type_support import check_is_valid_msg_type

from a1_robot.interfaces import Topic
from a1_robot.ros.qos import qos_profile


class MessageTypeError(LookupError):
    """A ``"package/msg/Type"`` name is malformed or names no importable message class."""


def message_class(topic: Topic) -> type:
    """Return the rclpy message class of ``topic`` (``nav_msgs/msg/Odometry`` -> ``Odometry``).

    Raises:
        MessageTypeError: ``topic.msg_type`` is not ``package/msg/Type`` or cannot be imported;
            the message names the topic and the type.
    """
    try:
        return _resolve(topic.msg_type)
    except MessageTypeError as error:
        raise MessageTypeError(f"topic {topic.name}: {error}") from None


@functools.cache
def _resolve(msg_type: str) -> type:
    parts = msg_type.split("/")
    if len(parts) != 3 or parts[1] != "msg" or not all(p.isidentifier() for p in parts):
        raise MessageTypeError(f"{msg_type!r} is not of the form 'package/msg/Type'")
    package, _, name = parts
    try:
        module = importlib.import_module(f"{package}.msg")
    except ImportError as error:
        raise MessageTypeError(f"{msg_type!r}: cannot import {package}.msg ({error})") from None
    cls = getattr(module, name, None)
    if not isinstance(cls, type):
        raise MessageTypeError(f"{msg_type!r}: {package}.msg has no message class {name!r}")
    try:
        # What create_publisher checks too; it also loads the C type support now, not later.
        check_is_valid_msg_type(cls)
    except (AttributeError, RuntimeError, NoTypeSupportImportedException) as error:
        raise MessageTypeError(f"{msg_type!r}: not a usable ROS 2 message ({error})") from None
    return cls


def create_publisher(
    node: Node, topic: Topic, callback_group: CallbackGroup | None = None
) -> Publisher:
    """Create ``node``'s publisher on ``topic`` with its message class and QoS.

    Raises:
        MessageTypeError: see :func:`message_class`.
    """
    return node.create_publisher(
        message_class(topic), topic.name, qos_profile(topic), callback_group=callback_group
    )


def create_subscription(
    node: Node,
    topic: Topic,
    callback: Callable[[Any], None],
    callback_group: CallbackGroup | None = None,
) -> Subscription:
    """Create ``node``'s subscription to ``topic`` with its message class and QoS.

    Raises:
        MessageTypeError: see :func:`message_class`.
    """
    return node.create_subscription(
        message_class(topic), topic.name, callback, qos_profile(topic),
        callback_group=callback_group,
    )


def publish_from_thread(node: Node, publisher: Publisher, msg: object) -> bool:
    """Publish from a node's own thread (a 1 kHz loop, a UDP server); returns whether it did.

    Ctrl-C makes rclpy's signal handler shut the context down while such a thread still runs,
    before the node is destroyed and the thread stopped: a publish then fails. That is a
    shutdown, not an error: nothing is published, and the thread goes on to its own end. With
    the context alive, the failure propagates.
    """
    try:
        publisher.publish(msg)
    except RCLError:
        if node.context.ok():
            raise
        return False
    return True
