"""message_class / create_publisher / create_subscription: a topic alone fixes type and QoS."""

import time

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import String

from a1_robot import interfaces
from a1_robot.interfaces import QosKind, Topic
from a1_robot.ros.qos import qos_profile
from a1_robot.ros.topics import (
    MessageTypeError,
    create_publisher,
    create_subscription,
    message_class,
)


@pytest.mark.parametrize("topic", interfaces.ALL_TOPICS, ids=lambda t: t.name)
def test_every_topic_resolves_to_its_message_class(topic):
    cls = message_class(topic)
    package, _, name = topic.msg_type.split("/")
    assert cls.__name__ == name
    assert cls.__module__.split(".")[:2] == [package, "msg"]
    assert isinstance(cls(), cls)  # constructible: the type support loaded


@pytest.mark.parametrize(("msg_type", "named"), [
    ("std_msgs/String", "not of the form"),
    ("std_msgs/srv/String", "not of the form"),
    ("std_msgs/msg/String/extra", "not of the form"),
    ("std_msgs/msg/", "not of the form"),
    ("no_such_package_xyz/msg/Thing", "cannot import no_such_package_xyz.msg"),
    ("std_msgs/msg/NoSuchType", "has no message class 'NoSuchType'"),
    ("std_msgs/msg/_string", "has no message class '_string'"),  # a module, not a class
])
def test_a_bad_type_name_is_a_typed_error_naming_topic_and_type(msg_type, named):
    topic = Topic("/probe/bad", msg_type, QosKind.RELIABLE, "test")
    with pytest.raises(MessageTypeError, match="topic /probe/bad") as error:
        message_class(topic)
    assert named in str(error.value)


@pytest.fixture
def node(monkeypatch):
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("topics_probe", context=context)
    yield node
    node.destroy_node()
    rclpy.try_shutdown(context=context)


@pytest.mark.parametrize("topic", interfaces.ALL_TOPICS, ids=lambda t: t.name)
def test_publisher_and_subscription_take_type_and_qos_from_the_topic(node, topic):
    publisher = create_publisher(node, topic)
    subscription = create_subscription(node, topic, lambda msg: None)
    for endpoint in (publisher, subscription):
        assert endpoint.msg_type is message_class(topic)
        assert endpoint.topic_name == topic.name
        assert endpoint.qos_profile == qos_profile(topic)


def test_a_published_message_reaches_the_subscription(node):
    topic = interfaces.JUMP_PLANNER_EVENTS
    received = []
    create_subscription(node, topic, lambda msg: received.append(msg.data))
    publisher = create_publisher(node, topic)
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    deadline = time.monotonic() + 5.0
    while not received and time.monotonic() < deadline:
        publisher.publish(String(data="stone 3 out of range"))
        executor.spin_once(timeout_sec=0.05)
    executor.shutdown()
    assert received and received[0] == "stone 3 out of range"


def test_publishing_from_a_thread_after_ctrl_c_is_skipped_not_raised():
    # rclpy's SIGINT handler shuts the context down while a node's own thread still publishes
    import rclpy
    from std_msgs.msg import Empty

    from a1_robot.ros.topics import publish_from_thread

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("publish_from_thread_probe", context=context)
    publisher = node.create_publisher(Empty, "/probe", 1)
    assert publish_from_thread(node, publisher, Empty())
    rclpy.shutdown(context=context)
    assert not publish_from_thread(node, publisher, Empty())
    node.destroy_node()
