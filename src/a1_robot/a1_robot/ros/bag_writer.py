"""The bag's writer process with subscriptions of its own: the graph's topics, in another process.

Started by :class:`a1_robot.bag_process.BagProcess` (``python -m a1_robot.ros.bag_writer SPEC``)
when pd_node records: an rclpy node, :data:`NODE_NAME`, with a raw subscription to each topic of
``SPEC["subscribe"]`` (:func:`a1_robot.ros.recording.record_topics`: the CDR bytes as received,
each subscription matching its topic's reliability and durability), spun in a thread of this
process. Each message goes to :class:`a1_robot.bag_process.Arrivals` with its arrival time, and
:func:`a1_robot.bag_process.run_child` logs it at the robot time of the loop's newest tick then.
The subscriptions exist before the process says it is ready: latched topics (transient-local)
published before still arrive. The node installs no signal handler: the process ends when
pd_node closes the pipe, or dies.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import Any

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from a1_robot import interfaces
from a1_robot.bag_process import Arrivals, child_main, run_child
from a1_robot.ros.recording import record_topics

NODE_NAME = "pd_node_bag_writer"


def run_with_subscriptions(spec: dict[str, Any], stream: Any) -> int:
    """:func:`a1_robot.bag_process.run_child` with this process's subscriptions feeding it."""
    by_name = {t.name: t for t in interfaces.ALL_TOPICS}
    topics = [by_name[name] for name in spec.get("subscribe", [])]
    context = rclpy.Context()
    rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(NODE_NAME, context=context)
    arrivals = Arrivals()
    record_topics(node, arrivals, topics, time.monotonic_ns)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, name="bag_subscriptions", daemon=True)
    spinner.start()
    try:
        return run_child(spec, stream, arrivals)
    finally:
        executor.shutdown(timeout_sec=5.0)
        spinner.join(timeout=5.0)
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def main(argv: list[str] | None = None) -> int:
    """``python -m a1_robot.ros.bag_writer SPEC`` (SPEC: JSON, from BagProcess)."""
    return child_main(argv, run_with_subscriptions)


if __name__ == "__main__":
    sys.exit(main())
