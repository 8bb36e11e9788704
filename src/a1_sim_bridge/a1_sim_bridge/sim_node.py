"""sim_node: the MuJoCo A1 on a stepping-stone course, behind the A1 low-level UDP protocol.

The robot end of the wire for the PD node (``udp_host``:``udp_port``, loopback by default): a
:class:`~a1_sim_bridge.udp_server.LockstepUdpServer` steps a
:class:`~a1_sim_bridge.sim_core.SimCore` once per valid LowCmd in its own thread, so the 1 kHz
lockstep never waits on DDS. ROS is only for evaluation and monitoring:

- ``/a1/ground_truth/odom`` (nav_msgs/Odometry), the nav_msgs convention: the pose of the trunk
  (``child_frame_id`` base) in the world (``frame_id`` world), its twist in the trunk frame
  (``child_frame_id``): the velocity of the trunk origin and the angular velocity, both
  expressed in the trunk's axes (rotate by the pose's orientation for world-frame values).
  Sampled by the UDP thread every ``1 / odom_rate_hz`` of simulated time, stamped with the
  simulated time of that step, published by a ROS timer every :data:`ODOM_PUBLISH_PERIOD_S`;
  reliable, keep-last with the topic's QoS depth (50 in ``a1_robot.interfaces``). The node
  buffers at most that depth between two timer ticks (a longer burst would overflow the
  writer's history anyway), so no sample is lost while the timer keeps its period and
  ``odom_rate_hz`` x the lockstep's real-time factor x ``ODOM_PUBLISH_PERIOD_S`` stays at most
  the depth: with the default 200 Hz, up to 25 times real time (``SimCore.step`` alone runs
  about 16 times real time on the development machine, the UDP lockstep slower). Beyond that
  the oldest samples are dropped, counted (``odom_dropped``) and reported (WARN); a
  subscriber that falls more than the depth behind loses samples too (keep-last).
- ``/clock`` (rosgraph_msgs/Clock): simulated time, published with the odometry every
  :data:`ODOM_PUBLISH_PERIOD_S` of wall time; the graph's other nodes run with
  ``use_sim_time``. Every stamp this node writes is simulated time.
- ``/evaluation/summary`` (std_msgs/String, latched, JSON): the run as
  :class:`~a1_sim_bridge.run_judge.RunJudge` judges it from MuJoCo's truth after every step,
  fed by ``/jump/tracker_state`` and ``/jump/reference`` (which jump reference the loop follows, the
  reference pitch): jumps, landings, body contacts, torque, drift, falls; republished when it
  changes. ``a1-jump run`` reads it; evaluation only, controllers never do.
- ``/mocap/pose`` (geometry_msgs/PoseStamped): a simulated motion-capture system
  (:mod:`a1_sim_bridge.mocap`: ``mocap_rate_hz``, latency, noise, dropouts), stamped with the
  capture time, published by the UDP thread when each sample's latency has passed.
- ``/terrain/stones`` (visualization_msgs/MarkerArray, latched): one CUBE per stone column.
- ``/terrain/true_course`` (std_msgs/String, latched): the course as built, JSON; evaluation only.
- ``/diagnostics`` (diagnostic_msgs/DiagnosticArray): steps, dropped frames by reason, receive
  errors, client, dropped odometry samples, the simulation's health (MuJoCo warning counts,
  fault) and the serving thread's. ERROR when the simulation faulted (it then answers no
  command: see :mod:`a1_sim_bridge.sim_core`), when the serving thread is dead, or when it
  caught unexpected errors since the last report; WARN when frames or odometry samples were
  dropped, receives failed or MuJoCo warned since the last report.

MuJoCo's warnings (normally printed and appended to ``MUJOCO_LOG.TXT`` in the working
directory) go to this node's log instead: the handler is process-wide, installed by the node
and the previous one restored when the node is destroyed or its constructor fails.

The viewer (``viewer: true``) shows a :class:`~a1_sim_bridge.state_mirror.StateMirror` of the
simulation, refreshed at :data:`VIEWER_RATE_HZ`: the lockstep lock is held only to copy the
state, never while the viewer draws, and the viewer's mouse perturbations do not reach the
simulated robot.

Parameters: ``config/sim_node.yaml`` (defaults) with the descriptions and ranges below.
"""

from __future__ import annotations

import collections
import json
import math
import os
import sys
from collections.abc import Callable

import mujoco
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray, String
from visualization_msgs.msg import Marker, MarkerArray

from a1_robot import interfaces
from a1_robot.course import CourseError, load_course, resolve_course_path
from a1_robot.interfaces import (
    BASE_FRAME,
    DIAGNOSTICS,
    GROUND_TRUTH_ODOM,
    TERRAIN_STONES,
    TERRAIN_TRUE_COURSE,
    WORLD_FRAME,
)
from a1_robot.jump_reference import JumpReference, JumpReferenceError
from a1_robot.param_schema import ParamValue, ipv4_address_problem
from a1_robot.robot_description import VARIANTS
from a1_robot.ros.arrays import channels_of, multi_array_parts
from a1_robot.ros.node_main import run_node
from a1_robot.ros.params import ParameterConfigError, ParamSpec, declare_node_parameters
from a1_robot.ros.qos import qos_profile
from a1_robot.ros.topics import create_publisher, create_subscription, publish_from_thread
from a1_sim_bridge.mocap import MocapSample, MocapSimulator, mocap_settings
from a1_sim_bridge.mujoco_model import STONE_RGBA, TIMESTEP_S, build_sim_model
from a1_sim_bridge.run_judge import RunJudge
from a1_sim_bridge.sim_core import GroundTruth, SimCore, SimHealth, StoneBox, true_course
from a1_sim_bridge.state_mirror import StateMirror
from a1_sim_bridge.udp_server import LockstepUdpServer, ServerCounters

NODE_NAME = "sim_node"
VIEWER_RATE_HZ = 30.0
"""Wall-clock rate at which the viewer's mirror is refreshed."""
ODOM_PUBLISH_PERIOD_S = 0.01
"""Wall-clock period of the timer that publishes the buffered ground-truth samples; at most the
odometry topic's QoS depth is buffered in between (module docstring)."""
EVALUATION_PERIOD_S = 0.25
"""Wall-clock period of the check whether ``/evaluation/summary`` changed."""
DIAGNOSTIC_NAME = "sim_node: A1 low-level UDP lockstep"
DIAGNOSTIC_HARDWARE_ID = "mujoco_a1"
GIL_SWITCH_INTERVAL_S = 0.0002
"""Python's GIL hand-over interval in this process (default 5 ms): bounds how long the UDP
thread can wait for the ROS thread's Python code, e.g. a burst of odometry publishing."""


def _known_variant(value: ParamValue) -> str | None:
    """Empty (config/robot.yaml's) or a known robot variant."""
    if value == "" or value in VARIANTS:
        return None
    return f"unknown robot variant; known: {sorted(VARIANTS)}"


def odom_decimation(odom_rate_hz: float, timestep_s: float = TIMESTEP_S) -> int:
    """Return the physics steps per ground-truth sample.

    Raises:
        ValueError: if ``odom_rate_hz`` does not divide the physics rate.
    """
    steps = 1.0 / (odom_rate_hz * timestep_s)
    if abs(steps - round(steps)) > 1e-9 or round(steps) < 1:
        raise ValueError(
            f"odom rate {odom_rate_hz} Hz does not divide the physics rate {1.0 / timestep_s} Hz"
        )
    return round(steps)


def _divides_physics_rate(value: ParamValue) -> str | None:
    """Must divide the 1 kHz physics rate (1000, 500, 200, 100, ... Hz)."""
    try:
        odom_decimation(float(value))  # type: ignore[arg-type]
    except (ValueError, ZeroDivisionError) as error:
        return str(error)
    return None


def _off_or_divides_physics_rate(value: ParamValue) -> str | None:
    """0 (off), or a rate dividing the 1 kHz physics rate."""
    return None if value == 0.0 else _divides_physics_rate(value)


PARAM_SPECS: dict[str, ParamSpec] = {
    "mocap_rate_hz": ParamSpec(
        "simulated motion capture rate [Hz] on /mocap/pose (0: none); must divide 1000 Hz",
        read_only=True, min_value=0.0, max_value=1000.0, check=_off_or_divides_physics_rate,
    ),
    "mocap_latency_s": ParamSpec(
        "motion capture latency, capture to delivery [s]", read_only=True, min_value=0.0,
        max_value=0.5,
    ),
    "mocap_position_noise_m": ParamSpec(
        "std of the motion capture's position noise [m]", read_only=True, min_value=0.0,
        max_value=0.1,
    ),
    "mocap_orientation_noise_rad": ParamSpec(
        "std of the motion capture's orientation noise [rad]", read_only=True, min_value=0.0,
        max_value=0.2,
    ),
    "mocap_dropout": ParamSpec(
        "probability that a motion capture sample is lost", read_only=True, min_value=0.0,
        max_value=1.0,
    ),
    "mocap_seed": ParamSpec(
        "seed of the motion capture's noise and dropouts", read_only=True, min_value=0,
        max_value=2**31 - 1,
    ),
    "course_file": ParamSpec(
        "course file: a path, or a name in config/courses/ (e.g. case1)", read_only=True
    ),
    "robot_variant": ParamSpec(
        "trunk mass variant of the simulated robot; empty: config/robot.yaml's",
        read_only=True, check=_known_variant,
    ),
    "udp_host": ParamSpec(
        "IPv4 address the low-level UDP endpoint binds", read_only=True, check=ipv4_address_problem
    ),
    "udp_port": ParamSpec(
        "UDP port of the low-level endpoint (0: any free port)", read_only=True, min_value=0,
        max_value=65535,
    ),
    "client_timeout_s": ParamSpec(
        "a client silent this long [s] is released and another sender may take over",
        read_only=True, min_value=0.001, max_value=60.0,
    ),
    "busy_poll_s": ParamSpec(
        "spin this long [s] for the next command while the client keeps up (0: never spin)",
        read_only=True, min_value=0.0, max_value=0.01,
    ),
    "odom_rate_hz": ParamSpec(
        "ground-truth odometry rate [Hz] in simulated time", read_only=True, min_value=1.0,
        max_value=1000.0, check=_divides_physics_rate,
    ),
    "diagnostics_rate_hz": ParamSpec(
        "diagnostics rate [Hz], wall clock", read_only=True, min_value=0.1, max_value=100.0
    ),
    "viewer": ParamSpec("open MuJoCo's passive viewer (needs a display)", read_only=True),
}
"""Description, range and read-only flag of each parameter; defaults live in the YAML file."""


def _stamp(time_ns: int) -> Time:
    return Time(sec=time_ns // 1_000_000_000, nanosec=time_ns % 1_000_000_000)


def odometry_message(truth: GroundTruth, stamp_ns: int) -> Odometry:
    """Return the ground truth as nav_msgs/Odometry: pose in the world, twist in the trunk frame.

    The nav_msgs convention (module docstring): ``twist`` is expressed in ``child_frame_id``.
    """
    msg = Odometry()
    msg.header.stamp = _stamp(stamp_ns)
    msg.header.frame_id = WORLD_FRAME
    msg.child_frame_id = BASE_FRAME
    pose = msg.pose.pose
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in truth.position_m)
    w, x, y, z = (float(v) for v in truth.quaternion_wxyz)
    pose.orientation.w, pose.orientation.x, pose.orientation.y, pose.orientation.z = w, x, y, z
    linear, angular = truth.body_frame_twist()
    twist = msg.twist.twist
    twist.linear.x, twist.linear.y, twist.linear.z = (float(v) for v in linear)
    twist.angular.x, twist.angular.y, twist.angular.z = (float(v) for v in angular)
    return msg


def pose_message(sample: MocapSample) -> PoseStamped:
    """Return ``/mocap/pose``: the sample's pose in ``world``, stamped with its capture time."""
    msg = PoseStamped()
    msg.header.stamp = _stamp(round(sample.stamp_s * 1e9))
    msg.header.frame_id = WORLD_FRAME
    pose = msg.pose
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in sample.position_m)
    w, x, y, z = (float(v) for v in sample.quaternion_wxyz)
    pose.orientation.w, pose.orientation.x, pose.orientation.y, pose.orientation.z = w, x, y, z
    return msg


def evaluation_summary(judge: RunJudge, core: SimCore) -> dict[str, object]:
    """Return the judge's view of the run now (``/evaluation/summary``'s JSON; time-free)."""
    ended = judge.run_ended_s is not None
    standing = judge.standing_on_last_stone()
    failures = ([f"fault: {core.fault}"] if core.fault else []) + judge.failures(
        len(judge.stones) - 1, ended and standing and core.fault is None,
        "the run ended" if ended else "the run did not end")
    return {
        "failures": failures,
        "jumps": judge.jump_dicts(),
        "max_abs_law_nm": judge.max_abs_law_nm,
        "saturated_fraction": judge.saturated_fraction,
        "lateral_drift_m": judge.max_lateral_m,
        "pitch_rmse_rad": judge.pitch_rmse_rad if math.isfinite(judge.pitch_rmse_rad) else None,
        "fallen": judge.fallen,
        "fault": core.fault,
        "run_ended_s": judge.run_ended_s,
        "standing_on_last_stone": standing,
        "jumps_planned": len(judge.stones) - 1,
    }


def stone_markers(boxes: tuple[StoneBox, ...], stamp_ns: int) -> MarkerArray:
    """Return one CUBE marker per stone solid (world frame, namespace ``stones``, id = index)."""
    markers = MarkerArray()
    for box in boxes:
        marker = Marker()
        marker.header.stamp = _stamp(stamp_ns)
        marker.header.frame_id = WORLD_FRAME
        marker.ns = "stones"
        marker.id = box.index
        marker.type = Marker.CUBE
        marker.action = Marker.ADD
        marker.pose.position.x, marker.pose.position.y, marker.pose.position.z = (
            float(v) for v in box.center_m
        )
        marker.pose.orientation.w = 1.0
        marker.scale.x, marker.scale.y, marker.scale.z = (float(v) for v in box.size_m)
        marker.color.r, marker.color.g, marker.color.b, marker.color.a = STONE_RGBA
        markers.markers.append(marker)
    return markers


def diagnostic_status(
    counters: ServerCounters,
    previous: ServerCounters,
    client: tuple[str, int] | None,
    sim_time_s: float,
    address: tuple[str, int],
    health: SimHealth,
    previous_health: SimHealth,
    serving: bool,
    *,
    odom_dropped: int,
    previous_odom_dropped: int,
) -> DiagnosticStatus:
    """Return the lockstep's health since the previous report (levels: module docstring).

    ``odom_dropped`` counts the ground-truth samples dropped since the node started, beyond
    the buffer (module docstring); ``previous_*`` are the values of the previous report.
    """
    newly_dropped = counters.dropped - previous.dropped
    new_recv_errors = counters.recv_errors - previous.recv_errors
    new_odom_dropped = odom_dropped - previous_odom_dropped
    new_errors = counters.internal_errors - previous.internal_errors
    new_warnings = sum(health.mujoco_warnings.values()) - sum(
        previous_health.mujoco_warnings.values()
    )
    status = DiagnosticStatus()
    status.name = DIAGNOSTIC_NAME
    status.hardware_id = DIAGNOSTIC_HARDWARE_ID
    if not serving:
        status.level = DiagnosticStatus.ERROR
        status.message = "the UDP serving thread is dead: no command is answered"
    elif health.fault is not None:
        status.level = DiagnosticStatus.ERROR
        status.message = f"simulation fault, no command is answered: {health.fault}"
    elif new_errors > 0:
        status.level = DiagnosticStatus.ERROR
        status.message = f"{new_errors} unexpected errors in the serving thread (see the log)"
    elif newly_dropped > 0 or new_warnings > 0 or new_recv_errors > 0 or new_odom_dropped > 0:
        status.level = DiagnosticStatus.WARN
        status.message = (
            f"dropped {newly_dropped} frames, {new_warnings} MuJoCo warnings, "
            f"{new_recv_errors} receive errors, {new_odom_dropped} odometry samples dropped "
            "since the last report"
        )
    elif client is None:
        status.level = DiagnosticStatus.OK
        status.message = "waiting for the first command"
    else:
        status.level = DiagnosticStatus.OK
        status.message = "serving"
    values = {
        "address": f"{address[0]}:{address[1]}",
        "client": "none" if client is None else f"{client[0]}:{client[1]}",
        "sim_time_s": f"{sim_time_s:.3f}",
        "serving_thread": "alive" if serving else "dead",
        "sim_fault": health.fault or "none",
        "sim_faults": health.faults,
        "received": counters.received,
        "steps": counters.steps,
        "dropped": counters.dropped,
        "dropped_length": counters.dropped_length,
        "dropped_level_flag": counters.dropped_level_flag,
        "dropped_crc": counters.dropped_crc,
        "dropped_invalid_values": counters.dropped_invalid_values,
        "dropped_foreign": counters.dropped_foreign,
        "dropped_sim_fault": counters.dropped_sim_fault,
        "send_errors": counters.send_errors,
        "recv_errors": counters.recv_errors,
        "odom_dropped": odom_dropped,
        "clients": counters.clients,
        "internal_errors": counters.internal_errors,
        **{f"mujoco_warning_{name}": count for name, count in health.mujoco_warnings.items()},
    }
    status.values = [KeyValue(key=key, value=str(value)) for key, value in values.items()]
    return status


class SimNode(Node):
    """Thin ROS adapter: parameters, the UDP lockstep thread, ground-truth topics, viewer."""

    def __init__(self) -> None:
        """Build the simulation, bind the UDP endpoint and start serving.

        Raises:
            ParameterConfigError: a parameter is wrong or the UDP address cannot be bound.
                Whatever the constructor had set up by then (the MuJoCo warning handler
                included) is released first, as by :meth:`destroy_node`.
        """
        super().__init__(NODE_NAME)
        self._server: LockstepUdpServer | None = None
        self._viewer = None
        self._viewer_mirror: StateMirror | None = None
        self._previous_warning_handler: Callable[[str], None] | None = None
        self._mujoco_warning_handler = False
        try:
            self._start()
        except BaseException:
            self.destroy_node()
            raise

    def _start(self) -> None:
        sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)
        self.params = declare_node_parameters(self, NODE_NAME, PARAM_SPECS)
        p = self.params
        try:
            course_path = resolve_course_path(str(p["course_file"]))
            course = load_course(course_path)
            sim = build_sim_model(course, variant=str(p["robot_variant"]) or None)
        except CourseError as error:
            raise ParameterConfigError(f"parameter 'course_file': {error}") from None
        # Installed before the core stands the robot up (that may warn already); the
        # constructor restores the previous handler if anything after this fails.
        self._previous_warning_handler = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(self._log_mujoco_warning)
        self._mujoco_warning_handler = True
        self._core = SimCore(sim)
        self._decimation = odom_decimation(float(p["odom_rate_hz"]), self._core.timestep_s)
        odom_qos = qos_profile(GROUND_TRUTH_ODOM)
        self._odom_samples: collections.deque[tuple[int, GroundTruth]] = collections.deque(
            maxlen=odom_qos.depth
        )
        """Ground truth sampled by the UDP thread, not yet published; under the server lock."""
        self._odom_dropped = 0
        """Samples dropped from the full buffer (module docstring); under the server lock."""

        self._judge = RunJudge(sim, self._core)
        self._mocap = MocapSimulator(mocap_settings(p), self._core.timestep_s)
        self._mocap_pub = create_publisher(self, interfaces.MOCAP_POSE)
        self._evaluation_text = ""
        self._odom_pub = create_publisher(self, GROUND_TRUTH_ODOM)
        self._clock_pub = create_publisher(self, interfaces.CLOCK)
        self._evaluation_pub = create_publisher(self, interfaces.EVALUATION_SUMMARY)
        create_subscription(self, interfaces.JUMP_TRACKER_STATE, self._on_tracker_state)
        create_subscription(self, interfaces.JUMP_REFERENCE, self._on_reference)
        self._diagnostics_pub = create_publisher(self, DIAGNOSTICS)
        stones_pub = create_publisher(self, TERRAIN_STONES)
        course_pub = create_publisher(self, TERRAIN_TRUE_COURSE)
        now_ns = self._sim_time_ns()
        stones_pub.publish(stone_markers(self._core.stone_boxes(), now_ns))
        course_pub.publish(String(data=json.dumps(true_course(sim))))
        self._odom_samples.append((now_ns, self._core.ground_truth()))
        self._clock_pub.publish(Clock(clock=_stamp(now_ns)))

        try:
            self._server = LockstepUdpServer(
                self._core,
                str(p["udp_host"]),
                int(p["udp_port"]),
                client_timeout_s=float(p["client_timeout_s"]),
                busy_poll_s=float(p["busy_poll_s"]),
                on_step=self._on_step,
                log_error=self.get_logger().error,
            )
        except OSError as error:
            raise ParameterConfigError(
                f"parameters 'udp_host'/'udp_port': cannot bind {p['udp_host']}:{p['udp_port']}: "
                f"{error}"
            ) from None
        self._last_counters = ServerCounters()
        self._last_health = self._core.health()
        self._last_odom_dropped = 0
        # Threads: run_node spins this node on one SingleThreadedExecutor and these timers
        # stay in the node's default (mutually exclusive) callback group, so the ROS callbacks
        # (odometry, diagnostics, viewer) never run concurrently with each other and need no
        # locks among themselves; none of them is slow enough to need a thread of its own.
        # The physics runs in the UDP server's thread instead, so the lockstep never waits for
        # DDS or for these callbacks. What the two threads share (the core, the odometry
        # buffer) is touched only under the server lock, and only for copies.
        self.create_timer(ODOM_PUBLISH_PERIOD_S, self._publish_odom)
        self.create_timer(EVALUATION_PERIOD_S, self._publish_evaluation)
        self.create_timer(1.0 / float(p["diagnostics_rate_hz"]), self._publish_diagnostics)
        if p["viewer"]:
            self._open_viewer()
        self._server.start()
        self._address = self._server.address
        host, port = self._address
        self.get_logger().info(
            f"serving the A1 low-level UDP protocol on {host}:{port}, course {course.name} "
            f"({course_path}), robot {sim.variant.name}; waiting for the first command"
        )

    def _log_mujoco_warning(self, text: str) -> None:
        """MuJoCo's warning handler (any thread, usually the UDP one inside a step)."""
        self.get_logger().warning(f"MuJoCo: {text}")

    def _sim_time_ns(self) -> int:
        return round(self._core.sim_time_s * 1e9)

    def _on_step(self, core: SimCore) -> None:
        """In the UDP thread, under the server lock: judge the step; sample the ground truth."""
        self._judge.after_step()
        for sample in self._mocap.after_step(core.steps, core.sim_time_s, core.ground_truth):
            publish_from_thread(self, self._mocap_pub, pose_message(sample))
        if core.steps % self._decimation == 0:
            if len(self._odom_samples) == self._odom_samples.maxlen:
                self._odom_dropped += 1  # the append below drops the oldest
            self._odom_samples.append((self._sim_time_ns(), core.ground_truth()))

    def _publish_odom(self) -> None:
        if self._server is None:
            return
        with self._server.lock:
            samples = list(self._odom_samples)
            self._odom_samples.clear()
            now_ns = self._sim_time_ns()
        self._clock_pub.publish(Clock(clock=_stamp(now_ns)))
        for stamp_ns, truth in samples:
            self._odom_pub.publish(odometry_message(truth, stamp_ns))

    def _on_tracker_state(self, msg: Float64MultiArray) -> None:
        try:
            tracker = interfaces.TrackerState.from_array(
                channels_of(interfaces.TRACKER_STATE_LAYOUT, msg))
        except interfaces.ArrayLayoutError:
            return  # pd_node's; nothing here to judge it by
        if self._server is not None:
            with self._server.lock:
                self._judge.observe(tracker)

    def _on_reference(self, msg: Float64MultiArray) -> None:
        try:
            reference = JumpReference.decode(*multi_array_parts(msg))
        except JumpReferenceError:
            return  # the MPC and pd_node refuse it too, and log why
        if self._server is not None:
            with self._server.lock:
                self._judge.add_reference(reference)

    def _publish_evaluation(self) -> None:
        """Publish the judge's view of the run when it changed (latched)."""
        if self._server is None:
            return
        with self._server.lock:
            summary = evaluation_summary(self._judge, self._core)
        text = json.dumps(summary, sort_keys=True)
        if text != self._evaluation_text:
            self._evaluation_text = text
            self._evaluation_pub.publish(String(data=text))

    def _publish_diagnostics(self) -> None:
        if self._server is None:
            return
        counters = self._server.counters()
        with self._server.lock:
            sim_time_s = self._core.sim_time_s
            health = self._core.health()
            odom_dropped = self._odom_dropped
        message = DiagnosticArray()
        message.header.stamp = self.get_clock().now().to_msg()
        message.status = [
            diagnostic_status(
                counters, self._last_counters, self._server.client, sim_time_s, self._address,
                health, self._last_health, self._server.serving,
                odom_dropped=odom_dropped, previous_odom_dropped=self._last_odom_dropped,
            )
        ]
        self._last_counters = counters
        self._last_health = health
        self._last_odom_dropped = odom_dropped
        self._diagnostics_pub.publish(message)

    def _open_viewer(self) -> None:
        """Open the passive viewer on a mirror of the simulation (before the server starts)."""
        # Without a display MuJoCo's GLFW start-up ends the whole process: check first.
        if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            self.get_logger().error("viewer: no DISPLAY or WAYLAND_DISPLAY; running headless")
            return
        mirror = StateMirror(self._core.model)
        mirror.copy_from(self._core.data)  # no lock yet: the serving thread has not started
        mirror.refresh()
        try:
            import mujoco.viewer

            self._viewer = mujoco.viewer.launch_passive(mirror.model, mirror.data)
        except (ImportError, RuntimeError, OSError) as error:
            self.get_logger().error(f"viewer unavailable, running headless: {error}")
            return
        self._viewer_mirror = mirror
        self.create_timer(1.0 / VIEWER_RATE_HZ, self._sync_viewer)

    def _sync_viewer(self) -> None:
        """Copy the state under the lockstep lock; refresh and draw outside it (module doc)."""
        if self._viewer is None or self._viewer_mirror is None or self._server is None:
            return
        with self._server.lock:
            self._viewer_mirror.copy_from(self._core.data)
        self._viewer_mirror.refresh()
        self._viewer.sync()  # waits for the viewer's render thread: never under the lock

    def destroy_node(self) -> None:
        """Stop the UDP thread and the viewer, restore MuJoCo's warning handler, destroy."""
        if self._server is not None:
            self._server.stop()
            self._server = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
            self._viewer_mirror = None
        if self._mujoco_warning_handler:
            mujoco.set_mju_user_warning(self._previous_warning_handler)
            self._mujoco_warning_handler = False
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    """Console-script entry point (``ros2 run a1_sim_bridge sim_node``)."""
    run_node(SimNode, args)


if __name__ == "__main__":
    main()
