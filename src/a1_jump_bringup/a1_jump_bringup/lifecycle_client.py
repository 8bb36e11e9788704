"""A client of a managed node's lifecycle services (``~/get_state``, ``~/change_state``).

Used by ``a1-jump lifecycle`` and ``a1-jump run``, in their own rclpy context; every call
waits at most its timeout and raises :class:`LifecycleError` when the node does not answer.
"""

from __future__ import annotations

import rclpy
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

TRANSITIONS: dict[str, int] = {
    "configure": Transition.TRANSITION_CONFIGURE,
    "activate": Transition.TRANSITION_ACTIVATE,
    "deactivate": Transition.TRANSITION_DEACTIVATE,
    "cleanup": Transition.TRANSITION_CLEANUP,
    "shutdown": Transition.TRANSITION_INACTIVE_SHUTDOWN,
}
"""The transitions offered, by ``ros2 lifecycle set``'s names (shutdown: from inactive)."""


class LifecycleError(RuntimeError):
    """The node's lifecycle services did not answer in time."""


class LifecycleClient:
    """Get and change ``node_name``'s lifecycle state.

    Args:
        context: an initialized rclpy context (this client makes its own node in it).
        node_name: the managed node.
    """

    def __init__(self, context: Context, node_name: str) -> None:
        self.node_name = node_name
        self._node = rclpy.create_node(f"a1_jump_lifecycle_{node_name}", context=context)
        self._executor = SingleThreadedExecutor(context=context)
        self._executor.add_node(self._node)
        self._get = self._node.create_client(GetState, f"/{node_name}/get_state")
        self._change = self._node.create_client(ChangeState, f"/{node_name}/change_state")

    def _call(self, client: rclpy.client.Client, request: object, timeout_s: float) -> object:
        if not client.wait_for_service(timeout_sec=timeout_s):
            raise LifecycleError(f"{client.srv_name} not available after {timeout_s:.0f} s "
                                 f"(is {self.node_name} running, in this ROS domain?)")
        future = client.call_async(request)
        self._executor.spin_until_future_complete(future, timeout_sec=timeout_s)
        if not future.done() or future.result() is None:
            raise LifecycleError(f"{client.srv_name} did not answer within {timeout_s:.0f} s")
        return future.result()

    def state(self, timeout_s: float) -> str:
        """Return the node's current state label (``unconfigured``, ``inactive``, ...)."""
        return self._call(self._get, GetState.Request(), timeout_s).current_state.label

    def change(self, transition: str, timeout_s: float) -> bool:
        """Request ``transition`` (a key of :data:`TRANSITIONS`); returns whether it succeeded."""
        request = ChangeState.Request()
        request.transition.id = TRANSITIONS[transition]
        return bool(self._call(self._change, request, timeout_s).success)

    def close(self) -> None:
        """Destroy the client's node."""
        self._executor.shutdown()
        self._node.destroy_node()
