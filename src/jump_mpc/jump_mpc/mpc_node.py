"""The MPC node, a skeleton for now: the single-rigid-body MPC of DESIGN.md (eq. 7) is to come.

What exists: it declares its parameters from ``config/mpc_node.yaml`` (solve rate, horizon) and
spins. To come with the MPC issue: the MPC core, the state subscriptions and the publisher of the
force-compensation torques.

Scheduling (planned): its own wall-clock timer at ``rate_hz``, in its own process, on the newest
state received, so nothing will require the PD loop rate / ``rate_hz`` to be an integer. A
lockstep harness stepping the simulator and the MPC on one clock is to come and will state its
own rule.
"""

from __future__ import annotations

from rclpy.node import Node

from a1_robot.ros.node_main import run_node
from a1_robot.ros.params import ParamSpec, declare_node_parameters

NODE_NAME = "mpc_node"

PARAM_SPECS: dict[str, ParamSpec] = {
    "rate_hz": ParamSpec(
        "MPC solve rate [Hz]; the solve timer is built from it at startup",
        read_only=True, min_value=1.0, max_value=1000.0,
    ),
    "horizon_steps": ParamSpec(
        "prediction horizon N in MPC steps of 1/rate_hz; fixes the QP's sparsity",
        read_only=True, min_value=1, max_value=100,
    ),
}
"""Description, range and read-only flag of each parameter; defaults live in the YAML file."""


class MpcNode(Node):
    """Thin ROS adapter around the jump MPC (parameters only, for now)."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        self.params = declare_node_parameters(self, NODE_NAME, PARAM_SPECS)
        self.get_logger().info(
            f"started: rate {self.params['rate_hz']} Hz, horizon {self.params['horizon_steps']} "
            "steps"
        )


def main(args: list[str] | None = None) -> None:
    """Console-script entry point (``ros2 run jump_mpc mpc_node``)."""
    run_node(MpcNode, args)


if __name__ == "__main__":
    main()
