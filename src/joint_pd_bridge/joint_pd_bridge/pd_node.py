"""The PD bridge node: 1 kHz joint PD + feed-forward over the A1 low-level UDP protocol.

It will run the loop of DESIGN.md (eq. 8-10) and the state estimator publishing ``/a1/odom``,
``/a1/contacts`` and ``/joint_states``.

Skeleton: it declares its parameters from ``config/pd_node.yaml`` (the simulator's loopback
address; ``config/hardware.yaml`` overrides it for the real robot) and spins. It opens no socket
and sends nothing yet; the loop, the UDP client and the topics come with the PD issue.
"""

from __future__ import annotations

from rclpy.node import Node

from a1_robot.param_schema import ipv4_address_problem
from a1_robot.ros.node_main import run_node
from a1_robot.ros.params import ParamSpec, declare_node_parameters

NODE_NAME = "pd_node"

LOOP_RATE_HZ = 1000.0
"""The only loop rate the low level supports: the simulator advances a fixed 1 ms of physics per
LowCmd (another rate would make simulated time run slower or faster than wall time), and the
A1's motor controller expects commands at about 1 kHz. The parameter exists to be visible in
``ros2 param``, not to be changed."""


def _is_the_low_level_rate(value: object) -> str | None:
    """Must be 1000.0 Hz: the simulator steps 1 ms per command; the A1 expects ~1 kHz."""
    if value == LOOP_RATE_HZ:
        return None
    return (
        f"must be {LOOP_RATE_HZ} Hz: the simulator steps 1 ms of physics per command (another "
        "rate would desynchronise simulated and wall time) and the A1's motor controller "
        "expects about 1 kHz"
    )


PARAM_SPECS: dict[str, ParamSpec] = {
    "loop_rate_hz": ParamSpec(
        "joint PD loop rate [Hz], wall clock with absolute deadlines; only 1000.0 is accepted",
        read_only=True, check=_is_the_low_level_rate,
    ),
    "robot_host": ParamSpec(
        "IPv4 address of the A1 low-level UDP endpoint: the simulator or the robot",
        read_only=True, check=ipv4_address_problem,
    ),
    "robot_port": ParamSpec(
        "UDP port of that endpoint", read_only=True, min_value=1, max_value=65535,
    ),
    "local_port": ParamSpec(
        "UDP port this node binds (0: any free port)", read_only=True, min_value=0,
        max_value=65535,
    ),
    "dtau_timeout_s": ParamSpec(
        "an MPC torque older than this [s] is dropped; PD + feed-forward run alone",
        min_value=0.0, max_value=1.0,
    ),
    "publish_decimation": ParamSpec(
        "publish ROS state topics every N-th loop tick", min_value=1, max_value=1000,
    ),
}
"""Description, range and read-only flag of each parameter; defaults live in the YAML file."""


class PdNode(Node):
    """Thin ROS adapter around the joint PD loop (parameters only, for now)."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        self.params = declare_node_parameters(self, NODE_NAME, PARAM_SPECS)
        self.get_logger().info(
            f"started: loop {self.params['loop_rate_hz']} Hz, robot "
            f"{self.params['robot_host']}:{self.params['robot_port']}, local port "
            f"{self.params['local_port']}"
        )


def main(args: list[str] | None = None) -> None:
    """Console-script entry point (``ros2 run joint_pd_bridge pd_node``)."""
    run_node(PdNode, args)


if __name__ == "__main__":
    main()
