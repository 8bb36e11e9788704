"""One ``diagnostic_msgs/DiagnosticArray`` from a node's status: level, message, key-values."""

from __future__ import annotations

from collections.abc import Mapping

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node

LEVELS = {"ok": DiagnosticStatus.OK, "warn": DiagnosticStatus.WARN,
          "error": DiagnosticStatus.ERROR}


def diagnostic_array(
    node: Node, hardware_id: str, level: str, message: str, values: Mapping[str, object]
) -> DiagnosticArray:
    """Return the node's one-status array, stamped with its clock; ``level`` a key of LEVELS."""
    status = DiagnosticStatus(level=LEVELS[level], name=node.get_name(), message=message,
                              hardware_id=hardware_id)
    status.values = [KeyValue(key=str(key), value=str(value)) for key, value in values.items()]
    array = DiagnosticArray(status=[status])
    array.header.stamp = node.get_clock().now().to_msg()
    return array


def diagnostic_values(array: DiagnosticArray) -> dict[str, dict[str, str]]:
    """Return ``{status name: {key: value}}`` of a received array (for tools and tests)."""
    return {status.name: {kv.key: kv.value for kv in status.values} for status in array.status}
