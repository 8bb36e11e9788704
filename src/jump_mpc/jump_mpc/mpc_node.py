"""The MPC node: the jump's single-rigid-body MPC (eqs. 4-7) at ``rate_hz`` on the robot clock.

Thin adapter around :class:`jump_mpc.mpc_runner.MpcRunner` (schedule, reference cache and
failure policy are documented there). Inputs: ``/jump/reference`` (each reference is prepared
when it arrives, before its touchdown), pd_node's ``/jump/payload_estimate`` (the weighing of the
standing robot: each run's weights) and its ``/jump/tracker_state`` (the reference
followed, its phase clock, the support height, the state estimate). The schedule runs on the
tracker states' robot-time stamps, not on a timer: when the loop runs slow, the MPC slows with
it. Output:
``/jump/mpc_torque`` (eq. 7's ``delta_tau``, stamped with the tracker state's robot time and
the reference serial it was solved for); a failed or skipped solve publishes nothing, and pd_node
then runs PD + feed-forward alone. Solve times, iterations and failures go to ``/diagnostics``
once a second.

One single-threaded executor: the reference and tracker-state callbacks never run concurrently,
so the runner needs no lock; a solve (about a millisecond) delays the next tracker state by
as much, which the schedule absorbs (the next one due is solved, stale ones are not).
"""

from __future__ import annotations

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from a1_robot import interfaces
from a1_robot.jump_reference import JumpReference, JumpReferenceError
from a1_robot.planar_model import PlanarModel
from a1_robot.ros.arrays import channels_message, channels_of, multi_array_parts
from a1_robot.ros.diagnostics import diagnostic_array
from a1_robot.ros.node_main import run_node
from a1_robot.ros.params import ParameterConfigError, ParamSpec, declare_node_parameters
from a1_robot.ros.topics import create_publisher, create_subscription
from a1_robot.ros.waiting import WaitingLog
from a1_robot.settings import nest_dotted, parameter_specs, read_settings
from jump_mpc.horizon_reference import HorizonError
from jump_mpc.jumping_mpc import JumpingMpc
from jump_mpc.mpc_runner import MpcRunner
from jump_mpc.mpc_settings import MPC_NODE_NAME, MpcNodeSettings

NODE_NAME = MPC_NODE_NAME
HARDWARE_ID = "jump_mpc"
RECENT_SOLVES = 30
"""Solves the diagnostics' recent figures cover (one second at 30 Hz)."""

PARAM_SPECS: dict[str, ParamSpec] = parameter_specs(MpcNodeSettings, read_only=True)
"""Every key of ``config/mpc_node.yaml``, read-only (the MPC is built once, at start); the
ranges and descriptions come from the fields of :class:`jump_mpc.mpc_settings.MpcNodeSettings`."""


def solve_stats_ms(times_s: list[float]) -> dict[str, str]:
    """Return p50, p99 and max [ms] of solve times, as diagnostic values."""
    if not times_s:
        return {}
    ms = 1e3 * np.asarray(times_s)
    return {"p50_ms": f"{np.percentile(ms, 50):.3f}", "p99_ms": f"{np.percentile(ms, 99):.3f}",
            "max_ms": f"{ms.max():.3f}"}


class MpcNode(Node):
    """Solves the jump MPC on pd_node's tracker states (module docstring)."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        self.params = declare_node_parameters(self, NODE_NAME, PARAM_SPECS)
        settings = read_settings(MpcNodeSettings, nest_dotted(self.params),
                                 f"{NODE_NAME} parameters ({self.params.origin()})",
                                 ParameterConfigError)
        model = PlanarModel()
        self.runner = MpcRunner(
            JumpingMpc(model, settings.mpc, rate_hz=settings.rate_hz,
                       horizon_steps=settings.horizon_steps), model)
        self._tracker: interfaces.TrackerState | None = None
        self._published = 0
        self._torque_pub = create_publisher(self, interfaces.JUMP_MPC_TORQUE)
        self._diagnostics_pub = create_publisher(self, interfaces.DIAGNOSTICS)
        create_subscription(self, interfaces.JUMP_REFERENCE, self._on_reference)
        create_subscription(self, interfaces.JUMP_TRACKER_STATE, self._on_tracker_state)
        create_subscription(self, interfaces.JUMP_PAYLOAD_ESTIMATE, self._on_payload_estimate)
        self.create_timer(1.0, self._publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._waiting = WaitingLog(self, self._waiting_for)
        self.get_logger().info(
            f"started: rate {self.params['rate_hz']} Hz, horizon {self.params['horizon_steps']} "
            "steps, on the robot clock of /jump/tracker_state"
        )

    def _on_reference(self, msg: Float64MultiArray) -> None:
        try:
            reference = JumpReference.decode(*multi_array_parts(msg))
        except JumpReferenceError as error:  # layout, header or samples
            self.runner.counters.rejected_references += 1
            self.get_logger().error(f"reference refused: {error}")
            return
        try:
            key = self.runner.add_reference(reference)
        except HorizonError as error:  # counted by the runner
            self.get_logger().error(f"reference refused: {error}")
            return
        self.get_logger().info(f"reference {key[1]} from stone {key[0]} prepared")

    def _on_tracker_state(self, msg: Float64MultiArray) -> None:
        try:
            tracker = interfaces.TrackerState.from_array(
                channels_of(interfaces.TRACKER_STATE_LAYOUT, msg))
        except interfaces.ArrayLayoutError as error:
            self.get_logger().error(f"tracker state refused: {error}", throttle_duration_sec=5.0)
            return
        self._tracker = tracker
        failures = self.runner.counters.failures + self.runner.counters.skipped
        torque = self.runner.step(tracker)
        if torque is not None:
            self._torque_pub.publish(channels_message(interfaces.MPC_TORQUE_LAYOUT,
                                                      torque.to_array()))
            self._published += 1
        elif self.runner.counters.failures + self.runner.counters.skipped > failures:
            self.get_logger().warning(f"no correction: {self.runner.counters.last_problem}",
                                      throttle_duration_sec=1.0)

    def _on_payload_estimate(self, msg: Float64MultiArray) -> None:
        try:
            estimate = interfaces.PayloadEstimate.from_array(
                channels_of(interfaces.PAYLOAD_ESTIMATE_LAYOUT, msg))
        except interfaces.ArrayLayoutError as error:
            self.get_logger().error(f"payload estimate refused: {error}",
                                    throttle_duration_sec=5.0)
            return
        self.runner.add_payload_estimate(estimate)

    def _waiting_for(self) -> str | None:
        if self._tracker is None:
            return f"waiting for pd_node's {interfaces.JUMP_TRACKER_STATE.name}"
        if self.runner.counters.references == 0:
            return f"waiting for a reference on {interfaces.JUMP_REFERENCE.name}"
        return None

    def _publish_diagnostics(self) -> None:
        counters = self.runner.counters
        values: dict[str, object] = {
            "solves": counters.solves, "failures": counters.failures,
            "skipped": counters.skipped, "published": self._published,
            "references": counters.references,
            "rejected_references": counters.rejected_references,
            "last_problem": counters.last_problem or "none",
            "max_friction_ratio": f"{counters.max_friction_ratio:.3f}",
            "runs": counters.runs, "payload_weight_runs": counters.payload_weight_runs,
            "unweighed_runs": counters.unweighed_runs,
            "run_payload_kg": ("none" if counters.run_payload_kg is None
                               else f"{counters.run_payload_kg:.3f}"),
        }
        values.update({f"solve_{k}": v
                       for k, v in solve_stats_ms(counters.solve_times_s[-RECENT_SOLVES:]).items()})
        values.update({f"run_solve_{k}": v
                       for k, v in solve_stats_ms(counters.solve_times_s).items()})
        values.update({f"run_osqp_{k}": v
                       for k, v in solve_stats_ms(counters.osqp_times_s).items()})
        if counters.iterations:
            values["run_iterations_median"] = int(np.median(counters.iterations))
        level = "warn" if counters.failures else "ok"
        self._diagnostics_pub.publish(diagnostic_array(
            self, HARDWARE_ID, level, f"{counters.solves} solves, {counters.failures} failed",
            values))


def main(args: list[str] | None = None) -> None:
    """Console-script entry point (``ros2 run jump_mpc mpc_node``)."""
    run_node(MpcNode, args)


if __name__ == "__main__":
    main()
