"""The PD bridge node: the 1 kHz loop over the A1 low-level UDP protocol, a managed node.

Thin adapter around :class:`joint_pd_bridge.control_loop.ControlLoop` (the tick, the modes and
the safety checks are documented there) and :class:`joint_pd_bridge.udp_client.A1UdpClient`.

Lifecycle (``rclpy.lifecycle``, the ros2_control convention):

- **configure**: load the robot, controller and estimator settings, open the UDP socket, build the
  loop and start its thread: from now on a command goes out every 1 ms, damping;
- **activate**: the loop stands the robot up from its measured pose to the stance, then follows
  the references; **deactivate**: damping (a tripped loop is reset, an estopped one is not);
- **cleanup** / **shutdown**: damping is sent, the thread stops, the socket closes.
- ``arm_on_start`` configures and activates at startup; ``a1-jump lifecycle`` drives the
  transitions from the venv (``ros2 lifecycle`` on a Jazzy install).
- ``/a1/estop`` (std_msgs/Empty): damping at the next tick, latched until the node is
  reconfigured (cleanup, configure).

Threads: the loop runs in its own thread with absolute 1 ms deadlines and never waits on DDS:
newest LowState -> :meth:`ControlLoop.tick` -> LowCmd out. With ``lockstep`` (the simulator,
which steps once per command) each tick first waits for the LowState answering the previous
command (up to :data:`LOCKSTEP_RESEND_S`, then the held command goes again; the watchdog's
timeout is ``lockstep_timeout_s``): a loop slower than 1 ms then slows simulated time instead of
commanding stale states, and never runs faster than the deadlines; without it (the robot) a
tick takes whatever arrived, and a tick without a new LowState holds the previous command.
Subscription callbacks (the executor thread) only decode and hand over the newest reference and
correction (one reference each: an attribute swap under the GIL) and queue transitions. The
loop thread publishes the tracker state (every ``tracker_state_decimation`` ticks and at each
jump reference's start), the weighing of the standing robot (``/jump/payload_estimate``, every
``payload_weighing.publish_period_s`` while it stands still: :mod:`joint_pd_bridge.
payload_estimate`) and the state topics (every ``publish_decimation`` ticks, one topic per
tick in turn), after the command is sent, so publishing never delays a command. Timing (period;
compute: LowState received to command sent) goes to ``/diagnostics`` once a second, with every
safety event's count.

Clock: with ``use_sim_time`` (the simulator's graph) robot time is the LowState tick itself,
which is simulated time; on hardware the tick is offset to the ROS clock at the first LowState.

Recording (``record_path``, set by ``a1-jump run``): the run's rosbag2 bag is written by a
process of its own (:mod:`a1_robot.bag_process`), so its serialization never takes the GIL from
the loop: that process takes every other graph topic through raw subscriptions of its own
(:mod:`a1_robot.ros.bag_writer`), and the loop thread hands it this node's publications as the
bytes it publishes and each tick as one fixed-size float64 row (LowCmd, LowState, tracker state,
timing, pose: :func:`a1_robot.recording.pack_loop_tick`, the arrays' bytes concatenated), with
one non-blocking pipe write every 5 ms. The bag is closed (its
``metadata.yaml`` written) when the node is destroyed, after the loop thread stopped: Ctrl-C and
SIGTERM included; should the node die, the writer process closes the bag itself with what it
received.

Motion capture (``/mocap/pose``, with the estimator): each pose goes to the estimator with its
capture stamp put on the tick clock, fused with its latency (the mocap frame must be the
course's: x along the stones from the first stone's centre, z up from its top).
"""

from __future__ import annotations

import dataclasses
import math
import queue
import sys
import threading
import time
from pathlib import Path

import numpy as np
from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.time import Time
from sensor_msgs.msg import JointState
from std_msgs.msg import Empty, Float64MultiArray

from a1_robot import interfaces
from a1_robot.bag_process import BagProcess
from a1_robot.config_paths import config_dir
from a1_robot.joint_order import NUM_MOTORS, SDK_JOINT_NAMES
from a1_robot.jump_reference import JumpReference, JumpReferenceError
from a1_robot.lowlevel import CommandValueError, LowState
from a1_robot.orientation import rotation_from_quaternion
from a1_robot.param_schema import ipv4_address_problem
from a1_robot.planar_model import PlanarModel
from a1_robot.recording import BagError, pack_loop_tick, stamp_ns
from a1_robot.robot_config import RobotConfigError, load_robot_config
from a1_robot.ros.arrays import channels_message, channels_of, multi_array_parts
from a1_robot.ros.diagnostics import diagnostic_array
from a1_robot.ros.node_main import run_node
from a1_robot.ros.params import ParameterConfigError, ParamSpec, declare_node_parameters
from a1_robot.ros.recording import publish_recorded
from a1_robot.ros.topics import create_publisher, create_subscription, publish_from_thread
from a1_robot.ros.waiting import WaitingLog
from joint_pd_bridge.control_loop import ControlLoop, LoopOutput, LoopSettings, TickClock
from joint_pd_bridge.controller_config import ControllerConfigError, load_controller_config
from joint_pd_bridge.estimated_state import EstimatedStateSource
from joint_pd_bridge.estimator_settings import EstimatorSettingsError, load_estimator_settings
from joint_pd_bridge.jump_controller import JumpController, TorqueCorrection
from joint_pd_bridge.loop_timing import LoopTiming
from joint_pd_bridge.odometry_state import OdometryStateSource
from joint_pd_bridge.state_estimator import StateEstimator
from joint_pd_bridge.udp_client import A1UdpClient

NODE_NAME = "pd_node"
HARDWARE_ID = "a1_lowlevel"

LOOP_RATE_HZ = 1000.0
"""The only loop rate the low level supports: the simulator advances a fixed 1 ms of physics per
LowCmd (another rate would make simulated time run slower or faster than wall time), and the
A1's motor controller expects commands at about 1 kHz. The parameter exists to be visible in
``ros2 param``, not to be changed."""
STATE_SOURCES = ("estimator", "ground_truth")
LOCKSTEP_RESEND_S = 0.02
"""In lockstep, a tick waits this long for the answer to its command, then sends again (the
held command: a datagram lost on the way costs one extra physics step, not a trip)."""
SHUTDOWN_DAMPING_TICKS = 20
"""Damping commands sent when the loop stops, so the robot's last command is a safe one."""
SWITCH_INTERVAL_S = 2e-4
"""The interpreter's thread switch interval: a thread waiting for the GIL asks for it after
this long (default 5 ms, five loop periods)."""


def _is_the_low_level_rate(value: object) -> str | None:
    """Must be 1000.0 Hz: the simulator steps 1 ms per command; the A1 expects ~1 kHz."""
    if value == LOOP_RATE_HZ:
        return None
    return (
        f"must be {LOOP_RATE_HZ} Hz: the simulator steps 1 ms of physics per command (another "
        "rate would desynchronise simulated and wall time) and the A1's motor controller "
        "expects about 1 kHz"
    )


def _is_a_state_source(value: object) -> str | None:
    """One of estimator, ground_truth."""
    return None if value in STATE_SOURCES else f"must be one of {STATE_SOURCES}"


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
        read_only=True, min_value=0.0, max_value=1.0,
    ),
    "publish_decimation": ParamSpec(
        "publish /a1/odom, /a1/contacts, /joint_states every N-th loop tick", read_only=True,
        min_value=3, max_value=1000,
    ),
    "tracker_state_decimation": ParamSpec(
        "publish /jump/tracker_state every N-th loop tick (and at each jump reference's start)",
        read_only=True, min_value=1, max_value=1000,
    ),
    "state_timeout_s": ParamSpec(
        "no valid LowState this long [s] while commanding torque: damping, latched",
        read_only=True, min_value=0.002, max_value=1.0,
    ),
    "damping_kd_nm_s_per_rad": ParamSpec(
        "velocity gain of the damping command [N m s/rad]", read_only=True, min_value=0.0,
        max_value=10.0,
    ),
    "position_protect_margin_rad": ParamSpec(
        "PositionProtect margin inside the joint ranges [rad]; negative: beyond them",
        read_only=True, min_value=-0.5, max_value=0.3,
    ),
    "power_limit_w": ParamSpec(
        "PowerProtect limit on sum |tauEst dq| [W]", read_only=True, min_value=100.0,
        max_value=10000.0,
    ),
    "power_protect_ticks": ParamSpec(
        "net ticks over the power limit that trip PowerProtect", read_only=True, min_value=1,
        max_value=1000,
    ),
    "stand_up_speed_rad_s": ParamSpec(
        "stand-up ramp speed of the joint that moves most [rad/s]", read_only=True,
        min_value=0.05, max_value=5.0,
    ),
    "lockstep_timeout_s": ParamSpec(
        "with lockstep: no LowState this long [s] means the simulator is gone (damping, "
        "latched); a late answer is no stale state there, simulated time waits for it",
        read_only=True, min_value=0.002, max_value=10.0,
    ),
    "arm_on_start": ParamSpec("configure and activate at startup", read_only=True),
    "lockstep": ParamSpec(
        "wait for each command's LowState before the next tick (the simulator, which steps "
        "once per command); false: 1 kHz deadlines whatever arrives (the robot)",
        read_only=True,
    ),
    "state_source": ParamSpec(
        "the controller's state: estimator (the robot's) or ground_truth "
        "(/a1/ground_truth/odom, simulation only, for comparison)",
        read_only=True, check=_is_a_state_source,
    ),
    "record_path": ParamSpec(
        "write the run's rosbag2 MCAP bag into this new directory (empty: no recording)",
        read_only=True,
    ),
}
"""Description, range and read-only flag of each parameter; defaults live in the YAML file."""


def odometry_message(
    output: LoopOutput, low_state: LowState, stamp: TimeMsg, quaternion_wxyz: np.ndarray
) -> Odometry:
    """Return ``/a1/odom``: the state's pose in ``world``, its twist in ``base`` (nav_msgs)."""
    state = output.state
    assert state is not None
    msg = Odometry()
    msg.header.stamp = stamp
    msg.header.frame_id = interfaces.WORLD_FRAME
    msg.child_frame_id = interfaces.BASE_FRAME
    pose = msg.pose.pose
    lateral_y = 0.0 if state.lateral is None else state.lateral.y_m
    pose.position.x, pose.position.y, pose.position.z = (
        float(state.q[0]), float(lateral_y), float(state.q[1]))
    w, x, y, z = (float(c) for c in quaternion_wxyz)
    pose.orientation.w, pose.orientation.x, pose.orientation.y, pose.orientation.z = w, x, y, z
    linear = rotation_from_quaternion(quaternion_wxyz).T @ np.array(
        [state.v[0], 0.0, state.v[1]])
    twist = msg.twist.twist
    twist.linear.x, twist.linear.y, twist.linear.z = (float(v) for v in linear)
    gyro = low_state.imu_gyroscope
    twist.angular.x, twist.angular.y, twist.angular.z = (float(v) for v in gyro)
    return msg


def joint_state_message(low_state: LowState, stamp: TimeMsg) -> JointState:
    """Return ``/joint_states``: measured q, dq and tauEst of the 12 motors (URDF names)."""
    msg = JointState()
    msg.header.stamp = stamp
    msg.name = list(SDK_JOINT_NAMES)
    msg.position = low_state.q[:NUM_MOTORS].astype(float).tolist()
    msg.velocity = low_state.dq[:NUM_MOTORS].astype(float).tolist()
    msg.effort = low_state.tau_est[:NUM_MOTORS].astype(float).tolist()
    return msg


def contacts_values(output: LoopOutput, low_state: LowState) -> np.ndarray:
    """Return ``/a1/contacts``'s values (:data:`a1_robot.interfaces.A1_CONTACTS_LAYOUT`)."""
    contact = (np.zeros(4) if output.state is None
               else output.state.foot_contact.astype(np.float64))
    return np.concatenate(([output.now_s], contact, low_state.foot_force[:4]))


OWN_TOPICS = (interfaces.A1_ODOM, interfaces.A1_CONTACTS, interfaces.JOINT_STATES,
              interfaces.JUMP_TRACKER_STATE)
"""What this node publishes and records as it publishes (the bag's writer process takes every
other graph topic through raw subscriptions of its own)."""


def base_quaternion(loop: ControlLoop, low_state: LowState) -> np.ndarray:
    """The trunk's orientation (w x y z) as the loop sees it: the estimator's, else the IMU's."""
    source = loop.state_source
    if isinstance(source, EstimatedStateSource) and source.last is not None:
        return source.last.quaternion_wxyz
    return low_state.imu_quaternion


class PdNode(LifecycleNode):
    """The managed PD node (module docstring)."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        self.params = declare_node_parameters(self, NODE_NAME, PARAM_SPECS)
        self._loop: ControlLoop | None = None
        self._client: A1UdpClient | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._transitions: queue.SimpleQueue[str] = queue.SimpleQueue()
        self._loop_failure: str | None = None
        """Why the loop thread died (it sent damping last), or ``None``."""
        self._reference: JumpReference | None = None
        self._correction: TorqueCorrection | None = None
        self._odometry_source: OdometryStateSource | None = None
        self._timing = LoopTiming()
        self._rejected = {"reference": 0, "correction": 0, "send": 0}
        self._messages: queue.SimpleQueue[str] = queue.SimpleQueue()
        self._ticks = 0
        """Loop ticks since configure (the loop thread writes it)."""
        self._estop_requested_tick: int | None = None
        self._estop_latency_ticks: int | None = None
        """Ticks from the estop's arrival to the first damping command it caused."""
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._odom_pub = create_publisher(self, interfaces.A1_ODOM)
        self._contacts_pub = create_publisher(self, interfaces.A1_CONTACTS)
        self._joints_pub = create_publisher(self, interfaces.JOINT_STATES)
        self._tracker_pub = create_publisher(self, interfaces.JUMP_TRACKER_STATE)
        self._payload_pub = create_publisher(self, interfaces.JUMP_PAYLOAD_ESTIMATE)
        self._diagnostics_pub = create_publisher(self, interfaces.DIAGNOSTICS)
        create_subscription(self, interfaces.JUMP_REFERENCE, self._on_reference)
        create_subscription(self, interfaces.JUMP_MPC_TORQUE, self._on_correction)
        create_subscription(self, interfaces.A1_ESTOP, self._on_estop)
        if self.params["state_source"] == "ground_truth":
            create_subscription(self, interfaces.GROUND_TRUTH_ODOM, self._on_ground_truth)
        else:
            create_subscription(self, interfaces.MOCAP_POSE, self._on_pose)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        self.create_timer(0.05, self._log_loop_messages, clock=steady)
        self._waiting = WaitingLog(self, self._waiting_for)
        self._bag: BagProcess | None = None
        self._recording_failure: str | None = None
        """Why recording the loop's ticks stopped (``None``: it did not)."""
        if self.params["record_path"]:
            self._open_bag(Path(str(self.params["record_path"])))
        self.get_logger().info(
            f"unconfigured: robot {self.params['robot_host']}:{self.params['robot_port']}, "
            f"state {self.params['state_source']}; configure, then activate, to arm"
        )
        if self.params["arm_on_start"]:
            self.trigger_configure()
            self.trigger_activate()

    # ---- lifecycle
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Load the settings, open the socket, start the loop thread (damping)."""
        try:
            self._loop = self._build_loop()
            self._client = A1UdpClient(str(self.params["robot_host"]),
                                       int(self.params["robot_port"]),
                                       int(self.params["local_port"]))
        except (RobotConfigError, ControllerConfigError, EstimatorSettingsError,
                ParameterConfigError, ValueError, OSError) as error:
            self.get_logger().error(f"configure failed: {error}")
            self._loop = None
            return TransitionCallbackReturn.FAILURE
        self._reference = self._correction = None
        self._transitions = queue.SimpleQueue()  # nothing from a previous configuration
        self._loop_failure = None
        self._timing = LoopTiming()
        self._estop_requested_tick = self._estop_latency_ticks = None
        self._stop.clear()
        self._thread = threading.Thread(target=self._run_loop, name="pd_loop", daemon=True)
        self._thread.start()
        host, port = self._client.local_address
        self.get_logger().info(f"configured: inactive, damping; UDP {host}:{port} -> "
                               f"{self.params['robot_host']}:{self.params['robot_port']}")
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stand up, then follow the references."""
        self._transitions.put("activate")
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Damping."""
        self._transitions.put("deactivate")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Damping, stop the loop, close the socket."""
        self._stop_loop()
        self._loop = None
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """As cleanup."""
        self._stop_loop()
        return TransitionCallbackReturn.SUCCESS

    def destroy_node(self) -> None:
        """Stop the loop (damping last) and close the bag before the node goes."""
        self._stop_loop()
        self._close_bag()
        super().destroy_node()

    # ---- the bag
    def _open_bag(self, path: Path) -> None:
        try:
            self._bag = BagProcess(path, custom_data={
                "recorded_by": NODE_NAME, "state_source": str(self.params["state_source"])},
                subscribe=tuple(t for t in interfaces.ALL_TOPICS if t not in OWN_TOPICS))
        except BagError as error:
            raise ParameterConfigError(f"parameter 'record_path': {error}") from None
        self.get_logger().info(f"recording the run to {path}")

    def _close_bag(self) -> None:
        bag = self._bag
        if bag is None:
            return
        self._bag = None
        try:
            counts = bag.close({"loop_ticks": str(bag.ticks_sent),
                                "loop_recording_failure": self._recording_failure or ""})
        except BagError as error:
            print(f"[pd_node] bag incomplete: {error}", file=sys.stderr, flush=True)
            return
        print(f"[pd_node] bag {bag.path}: {sum(counts.values())} messages, "
              f"{bag.ticks_sent} loop ticks", file=sys.stderr, flush=True)

    def _build_loop(self) -> ControlLoop:
        robot = load_robot_config()
        model = PlanarModel()
        settings = LoopSettings.from_params(self.params)
        if self.params["lockstep"]:
            settings = dataclasses.replace(
                settings, state_timeout_s=float(self.params["lockstep_timeout_s"]))
        controller = JumpController(model, robot, load_controller_config(),
                                    settings.correction_timeout_s)
        if self.params["state_source"] == "ground_truth":
            self._odometry_source = OdometryStateSource()
            source = self._odometry_source
        else:
            source = EstimatedStateSource(StateEstimator(
                load_estimator_settings(config_dir() / "estimator.yaml"),
                1.0 / LOOP_RATE_HZ, model))
        use_sim_time = bool(self.get_parameter("use_sim_time").value)
        clock = TickClock(None if use_sim_time else self._ros_now_s)
        loop = ControlLoop(controller, source, robot, settings, clock)
        source.robot_time = lambda: loop.now_s
        if isinstance(source, EstimatedStateSource):
            source.expected_contact = loop.expected_contact
        return loop

    def _stop_loop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            # a lockstep tick waits up to its timeout for a LowState, then damping is sent
            self._thread.join(timeout=float(self.params["lockstep_timeout_s"]) + 2.0)
            self._thread = None
        if self._client is not None:
            self._client.close()
            self._client = None

    # ---- inputs (executor thread): decode, hand over
    def _on_reference(self, msg: Float64MultiArray) -> None:
        try:
            self._reference = JumpReference.decode(*multi_array_parts(msg))
        except JumpReferenceError as error:  # layout, header or samples
            self._rejected["reference"] += 1
            self.get_logger().error(f"reference refused (never commanded): {error}")

    def _on_correction(self, msg: Float64MultiArray) -> None:
        try:
            torque = interfaces.MpcTorque.from_array(
                channels_of(interfaces.MPC_TORQUE_LAYOUT, msg))
        except interfaces.ArrayLayoutError as error:
            self._rejected["correction"] += 1
            self.get_logger().error(f"MPC torque refused: {error}", throttle_duration_sec=5.0)
            return
        self._correction = TorqueCorrection(torque.delta_tau_nm, torque.stamp_s, torque.serial)

    def _on_estop(self, msg: Empty) -> None:
        if self._estop_requested_tick is None:
            self._estop_requested_tick = self._ticks
        self._transitions.put("estop")
        self.get_logger().warning("estop received: damping at the next tick")

    def _on_pose(self, msg: PoseStamped) -> None:
        """Motion capture: queued for the estimator, its stamp put on the loop's tick clock."""
        loop = self._loop
        if loop is None or not isinstance(loop.state_source, EstimatedStateSource):
            return
        stamp_s = Time.from_msg(msg.header.stamp).nanoseconds * 1e-9
        position = msg.pose.position
        loop.state_source.add_pose(stamp_s - loop.clock.offset_s,
                                   np.array([position.x, position.y, position.z]))

    def _on_ground_truth(self, msg: Odometry) -> None:
        source = self._odometry_source
        if source is None:
            return
        pose, twist = msg.pose.pose, msg.twist.twist
        loop = self._loop
        stamp_s = Time.from_msg(msg.header.stamp).nanoseconds * 1e-9
        source.set_odometry(
            np.array([pose.position.x, pose.position.y, pose.position.z]),
            np.array([pose.orientation.w, pose.orientation.x, pose.orientation.y,
                      pose.orientation.z]),
            np.array([twist.linear.x, twist.linear.y, twist.linear.z]),
            np.array([twist.angular.x, twist.angular.y, twist.angular.z]),
            stamp_s - loop.clock.offset_s if loop is not None else None)

    # ---- the loop thread
    def _run_loop(self) -> None:
        """The loop thread: ticks until stopped; whatever ends it, damping is sent last."""
        loop, client = self._loop, self._client
        assert loop is not None and client is not None
        try:
            self._ticks_until_stopped(loop, client)
        except Exception as error:  # noqa: BLE001 - the thread boundary: damp, report, stop
            self._loop_failure = f"{type(error).__name__}: {error}"
            self._messages.put(f"the loop thread failed, damping: {self._loop_failure}")
        finally:
            damping = loop.damping_cmd()
            for _ in range(SHUTDOWN_DAMPING_TICKS):
                client.send(damping)
                time.sleep(1.0 / LOOP_RATE_HZ)

    def _ticks_until_stopped(self, loop: ControlLoop, client: A1UdpClient) -> None:
        period = 1.0 / LOOP_RATE_HZ
        decimation = int(self.params["publish_decimation"])
        tracker_decimation = int(self.params["tracker_state_decimation"])
        lockstep = bool(self.params["lockstep"])
        # a lost command or answer is recovered by sending again: the simulator answers each one
        answer_wait_s = min(loop.settings.state_timeout_s, LOCKSTEP_RESEND_S)
        sent = False
        deadline = time.monotonic()
        previous_start: float | None = None
        last_serial = -1
        tick = 0
        self._ticks = 0
        while not self._stop.is_set():
            start = time.perf_counter()
            while True:
                try:
                    transition = self._transitions.get_nowait()
                except queue.Empty:
                    break
                getattr(loop, transition)()
            low_state = (client.wait_for_state(answer_wait_s) if lockstep and sent
                         else client.receive())
            received = time.perf_counter()
            output = loop.tick(low_state, time.monotonic(), self._reference, self._correction)
            try:
                sent = client.send(output.cmd)
            except CommandValueError as error:  # the loop checks its commands: a last guard
                self._rejected["send"] += 1
                for message in loop.trip(f"command refused by the encoder: {error}"):
                    self._messages.put(message)
                sent = client.send(loop.damping_cmd())
            compute = time.perf_counter() - received
            if previous_start is not None:
                self._timing.record(start - previous_start, compute, period)
            if self._bag is not None and self._recording_failure is None:
                try:
                    self._record_tick(loop, output, low_state, compute, math.nan
                                      if previous_start is None else start - previous_start)
                except Exception as error:  # noqa: BLE001 - a recording bug never stops the loop
                    self._recording_failure = f"{type(error).__name__}: {error}"
                    self._messages.put("recording the loop stopped (the loop goes on): "
                                       f"{self._recording_failure}")
            previous_start = start
            for message in output.messages:
                self._messages.put(message)
            if (output.mode == "estopped" and self._estop_latency_ticks is None
                    and self._estop_requested_tick is not None):
                self._estop_latency_ticks = tick + 1 - self._estop_requested_tick
            tracker = output.tracker
            if tracker is not None and (tick % tracker_decimation == 0
                                        or tracker.serial != last_serial):
                last_serial = tracker.serial
                self._publish(self._tracker_pub, interfaces.JUMP_TRACKER_STATE, channels_message(
                    interfaces.TRACKER_STATE_LAYOUT, tracker.to_array()))
            if output.payload is not None:
                self._publish(self._payload_pub, interfaces.JUMP_PAYLOAD_ESTIMATE,
                              channels_message(interfaces.PAYLOAD_ESTIMATE_LAYOUT,
                                               output.payload.to_array()))
            if output.new_state and output.state is not None:
                self._publish_state(output, tick % decimation)
            tick += 1
            self._ticks = tick
            deadline += period
            delay = deadline - time.monotonic()
            if delay > 0.0:
                time.sleep(delay)
            elif delay < -period:
                deadline = time.monotonic()  # far behind: restart the grid, no burst

    def _record_tick(self, loop: ControlLoop, output: LoopOutput, low_state: LowState | None,
                     compute_s: float, period_s: float) -> None:
        """Queue the tick for the bag: one packed row (the writer process slices it)."""
        state = output.state
        pose = None
        if state is not None and low_state is not None:
            lateral_y = 0.0 if state.lateral is None else state.lateral.y_m
            pose = (np.array([state.q[0], lateral_y, state.q[1]]),
                    base_quaternion(loop, low_state))
        bag = self._bag
        if bag is not None:
            bag.put_loop_tick(pack_loop_tick(output.now_s, output.cmd, low_state, output.tracker,
                                            period_s, compute_s, pose))

    def _publish(self, publisher: object, topic: interfaces.Topic, msg: object) -> None:
        """Publish from the loop thread, and queue the same bytes for the bag."""
        bag, loop = self._bag, self._loop
        if bag is not None and loop is not None:
            publish_recorded(self, publisher, topic, msg, bag, stamp_ns(loop.now_s))
        else:
            publish_from_thread(self, publisher, msg)

    def _publish_state(self, output: LoopOutput, phase: int) -> None:
        """One state topic per tick, in turn, at ``publish_decimation`` each."""
        loop = self._loop
        if loop is None or phase > 2:
            return
        low_state = loop.last_low_state
        assert low_state is not None
        stamp = self.get_clock().now().to_msg()
        if phase == 0:
            self._publish(self._odom_pub, interfaces.A1_ODOM, odometry_message(
                output, low_state, stamp, base_quaternion(loop, low_state)))
        elif phase == 1:
            self._publish(self._contacts_pub, interfaces.A1_CONTACTS, channels_message(
                interfaces.A1_CONTACTS_LAYOUT, contacts_values(output, low_state)))
        else:
            self._publish(self._joints_pub, interfaces.JOINT_STATES,
                          joint_state_message(low_state, stamp))

    # ---- the executor's timers
    def _log_loop_messages(self) -> None:
        while True:
            try:
                message = self._messages.get_nowait()
            except queue.Empty:
                return
            self.get_logger().info(message)

    def _waiting_for(self) -> str | None:
        loop, client = self._loop, self._client
        if loop is None or client is None:
            return "unconfigured: waiting for configure (a1-jump lifecycle pd_node configure)"
        if loop.last_low_state is None:
            return (f"waiting for the first LowState from {client.robot_address[0]}:"
                    f"{client.robot_address[1]} (is the simulator or the robot up?)")
        if loop.mode == "inactive":
            return "inactive (damping): waiting for activate (a1-jump lifecycle pd_node activate)"
        return None

    def _publish_diagnostics(self) -> None:
        loop, client = self._loop, self._client
        values: dict[str, object] = {"lifecycle": self._state_machine_label()}
        level, message = "ok", "unconfigured"
        if loop is not None:
            values.update(mode=loop.mode, robot_time_s=f"{loop.now_s:.3f}",
                          segments_received=loop.references_received)
            # copies: the loop thread may add a key meanwhile
            values.update({f"ticks_{k}": v for k, v in loop.events.ticks.copy().items()})
            values.update({f"events_{k}": v for k, v in loop.events.streaks.copy().items()})
            message = loop.mode
            if loop.mode in ("tripped", "estopped"):
                level = "error"
            if self._loop_failure is not None:
                level, message = "error", f"loop thread dead: {self._loop_failure}"
        if client is not None:
            counters = client.counters
            values.update({f"udp_{k}": v for k, v in vars(counters).items()})
        values.update({f"rejected_{k}": v for k, v in self._rejected.items()})
        if loop is not None and isinstance(loop.state_source, EstimatedStateSource):
            values.update(poses_fused=loop.state_source.poses_fused,
                          poses_dropped=loop.state_source.poses_dropped)
        if self._estop_latency_ticks is not None:
            values["estop_latency_ticks"] = self._estop_latency_ticks
        if self._bag is not None:
            values.update(bag_backlog=self._bag.backlog(), bag_failure=(
                self._bag.failure or self._recording_failure or ""))
        window, run = self._timing.window(), self._timing.run()
        if window is not None and run is not None:
            for name, (last, whole) in zip(("period", "compute"), zip(window, run, strict=True),
                                           strict=True):
                values.update({
                    f"{name}_p50_us": f"{last.p50_us:.0f}", f"{name}_p99_us": f"{last.p99_us:.0f}",
                    f"{name}_max_us": f"{last.max_us:.0f}",
                    f"run_{name}_p50_us": f"{whole.p50_us:.0f}",
                    f"run_{name}_p99_us": f"{whole.p99_us:.0f}",
                    f"run_{name}_max_us": f"{whole.max_us:.0f}"})
            values["ticks"] = self._timing.ticks
            values["overruns"] = self._timing.overruns
        self._diagnostics_pub.publish(diagnostic_array(self, HARDWARE_ID, level, message, values))

    def _state_machine_label(self) -> str:
        try:
            return str(self._state_machine.current_state[1])
        except AttributeError:
            return "unknown"

    def _ros_now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9


def main(args: list[str] | None = None) -> None:
    """Console-script entry point (``ros2 run joint_pd_bridge pd_node``)."""
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    run_node(PdNode, args)


if __name__ == "__main__":
    main()

