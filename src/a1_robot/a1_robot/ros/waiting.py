"""Say what a node is waiting for: once when it changes, then every few seconds of wall time.

A node that sits silent while it waits (for a command, a topic, an activation) looks hung; with
:class:`WaitingLog` it logs ``waiting for ...`` when the reason first appears or changes, again
every ``repeat_s`` while it lasts, and ``no longer waiting`` when it ends. The repeat runs on the
steady clock: with ``use_sim_time`` the ROS clock stands still exactly while a graph waits.
"""

from __future__ import annotations

from collections.abc import Callable

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

WAITING_REPEAT_S = 5.0


class WaitingLog:
    """Logs ``reason()`` (``None``: not waiting) on changes and every ``repeat_s``.

    Args:
        node: the node whose logger and timers are used.
        reason: what the node waits for now, or ``None``.
        repeat_s: repeat period while the reason lasts (steady clock).
    """

    def __init__(
        self, node: Node, reason: Callable[[], str | None], repeat_s: float = WAITING_REPEAT_S
    ) -> None:
        self._node = node
        self._reason = reason
        self._last: str | None = None
        self._timer = node.create_timer(repeat_s, self._repeat,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))
        node.create_timer(0.1, self.update, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def update(self) -> None:
        """Log the reason if it changed since the last call."""
        reason = self._reason()
        if reason != self._last:
            if reason is not None:
                self._node.get_logger().info(reason)
                self._timer.reset()
            elif self._last is not None:
                self._node.get_logger().info(f"no longer {self._last}")
            self._last = reason

    def _repeat(self) -> None:
        if self._last is not None:
            self._node.get_logger().info(f"still {self._last}")
