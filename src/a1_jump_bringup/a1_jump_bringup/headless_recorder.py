"""A headless run's bag: the graph's topics, names and types, stamped in simulated time.

:class:`HeadlessRecorder` is the harness's optional per-tick ``recorder``
(:meth:`a1_jump_bringup.harness.LockstepHarness.run`). Each tick it records what pd_node's loop
records (:class:`a1_robot.recording.LoopRecorder`: LowCmd, LowState, undecimated tracker state,
timing, ``/tf``) and what the graph's nodes would have published at their rates: the tracker
state every ``tracker_state_decimation`` ticks and at each jump reference's start, ``/a1/odom``,
``/a1/contacts``, ``/joint_states`` one per tick in turn every ``publish_decimation`` ticks
(``config/pd_node.yaml``), each reference and correction as it is released, the ground truth at
``odom_rate_hz`` and ``/clock`` every 10 ms (``config/sim_node.yaml``), the stones once.

Not in a headless bag: ``/diagnostics`` (no nodes), ``/mocap/pose``, ``/jump/planner_events``,
``/terrain/true_course`` and ``/evaluation/summary`` (the run's summary is in the bag's
``custom_data`` instead), and the timing's compute time (NaN; the period is the harness's wall
time per tick).
"""

from __future__ import annotations

import functools
import json
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from a1_robot import interfaces
from a1_robot.config_paths import config_dir
from a1_robot.joint_order import NUM_MOTORS, SDK_JOINT_NAMES
from a1_robot.jump_reference import JumpReference
from a1_robot.lowlevel import LowState
from a1_robot.orientation import rotation_from_quaternion
from a1_robot.param_schema import load_param_file
from a1_robot.recording import (
    BagWriter,
    ChannelSerializer,
    LoopRecorder,
    serialize,
    stamp_ns,
    time_msg,
    typestore,
)
from joint_pd_bridge.control_loop import LoopOutput
from joint_pd_bridge.jump_controller import TorqueCorrection

CLOCK_PERIOD_S = 0.01
"""``/clock`` in a headless bag: every 10 ms of simulated time (sim_node: of wall time)."""
STONE_RGBA = (0.55, 0.55, 0.55, 1.0)
"""The stones' colour in a headless bag."""
MPC_TRACKER_TOPIC_KEY = "mpc_tracker_topic"
"""``custom_data`` key: the recorded topic whose samples are the tracker states the run's MPC was
stepped on, in order (``a1-jump replay --mpc`` steps its MPC on the same). A bag without it is
a graph bag: mpc_node subscribes to ``/jump/tracker_state``."""
HEADLESS_MPC_TRACKER_TOPIC = interfaces.LOOP_TRACKER_STATE.name
"""The harness steps its MPC runner on every tick's tracker state, undecimated: the loop's
topic, not the decimated ``/jump/tracker_state`` a headless bag carries for the graph's rates."""


def _pose(types: dict, position: np.ndarray, quaternion_wxyz: np.ndarray) -> Any:
    w, x, y, z = (float(c) for c in quaternion_wxyz)
    return types["geometry_msgs/msg/Pose"](
        position=types["geometry_msgs/msg/Point"](x=float(position[0]), y=float(position[1]),
                                                  z=float(position[2])),
        orientation=types["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w))


def odometry(time_s: float, position: np.ndarray, quaternion_wxyz: np.ndarray,
             linear_world_m_s: np.ndarray, angular_body_rad_s: np.ndarray) -> Any:
    """Return a nav_msgs/Odometry (rosbags): pose in ``world``, twist in ``base`` (as pd_node's)."""
    types = typestore().types
    vector = types["geometry_msgs/msg/Vector3"]
    linear = rotation_from_quaternion(quaternion_wxyz).T @ np.asarray(linear_world_m_s)
    covariance = np.zeros(36)
    return types["nav_msgs/msg/Odometry"](
        header=types["std_msgs/msg/Header"](stamp=time_msg(time_s),
                                            frame_id=interfaces.WORLD_FRAME),
        child_frame_id=interfaces.BASE_FRAME,
        pose=types["geometry_msgs/msg/PoseWithCovariance"](
            pose=_pose(types, position, quaternion_wxyz), covariance=covariance),
        twist=types["geometry_msgs/msg/TwistWithCovariance"](
            twist=types["geometry_msgs/msg/Twist"](
                linear=vector(*(float(v) for v in linear)),
                angular=vector(*(float(v) for v in angular_body_rad_s))),
            covariance=covariance))


def joint_states(time_s: float, low_state: LowState) -> Any:
    """Return sensor_msgs/JointState (rosbags): measured q, dq, tauEst, URDF names."""
    types = typestore().types
    return types["sensor_msgs/msg/JointState"](
        header=types["std_msgs/msg/Header"](stamp=time_msg(time_s), frame_id=""),
        name=list(SDK_JOINT_NAMES), position=low_state.q[:NUM_MOTORS].astype(float),
        velocity=low_state.dq[:NUM_MOTORS].astype(float),
        effort=low_state.tau_est[:NUM_MOTORS].astype(float))


def stone_markers(boxes: tuple, time_s: float) -> Any:
    """Return visualization_msgs/MarkerArray (rosbags): one CUBE per stone, as sim_node's."""
    types = typestore().types
    marker = types["visualization_msgs/msg/Marker"]
    markers = []
    for box in boxes:
        markers.append(marker(
            header=types["std_msgs/msg/Header"](stamp=time_msg(time_s),
                                                frame_id=interfaces.WORLD_FRAME),
            ns="stones", id=int(box.index), type=marker.CUBE, action=marker.ADD,
            pose=_pose(types, np.asarray(box.center_m), np.array([1.0, 0.0, 0.0, 0.0])),
            scale=types["geometry_msgs/msg/Vector3"](*(float(v) for v in box.size_m)),
            color=types["std_msgs/msg/ColorRGBA"](*STONE_RGBA),
            lifetime=types["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
            frame_locked=False, points=[], colors=[], texture_resource="",
            texture=types["sensor_msgs/msg/CompressedImage"](
                header=types["std_msgs/msg/Header"](stamp=time_msg(0.0), frame_id=""),
                format="", data=np.zeros(0, dtype=np.uint8)),
            uv_coordinates=[], text="", mesh_resource="",
            mesh_file=types["visualization_msgs/msg/MeshFile"](
                filename="", data=np.zeros(0, dtype=np.uint8)),
            mesh_use_embedded_materials=False))
    return types["visualization_msgs/msg/MarkerArray"](markers=markers)


def multi_array(dims: list[interfaces.MultiArrayDim], offset: int, data: np.ndarray) -> Any:
    """Return a std_msgs/Float64MultiArray (rosbags) from ``interfaces`` encoder parts."""
    types = typestore().types
    return types["std_msgs/msg/Float64MultiArray"](
        layout=types["std_msgs/msg/MultiArrayLayout"](
            dim=[types["std_msgs/msg/MultiArrayDimension"](label=d.label, size=d.size,
                                                           stride=d.stride) for d in dims],
            data_offset=offset),
        data=np.asarray(data, dtype=np.float64))


class HeadlessRecorder:
    """The harness's per-tick recorder into ``bag`` (module docstring)."""

    def __init__(self, bag: BagWriter) -> None:
        pd = load_param_file(config_dir() / "pd_node.yaml", "pd_node")
        sim = load_param_file(config_dir() / "sim_node.yaml", "sim_node")
        self.bag = bag
        self.loop = LoopRecorder(bag)
        self.publish_decimation = int(pd["publish_decimation"])
        self.tracker_decimation = int(pd["tracker_state_decimation"])
        self.odom_period_s = 1.0 / float(sim["odom_rate_hz"])
        self._tracker = ChannelSerializer(interfaces.TRACKER_STATE_LAYOUT)
        self._contacts = ChannelSerializer(interfaces.A1_CONTACTS_LAYOUT)
        self._mpc = ChannelSerializer(interfaces.MPC_TORQUE_LAYOUT)
        self._payload = ChannelSerializer(interfaces.PAYLOAD_ESTIMATE_LAYOUT)
        self._tick = 0
        self._last_serial = -1
        self._reference: JumpReference | None = None
        self._correction: TorqueCorrection | None = None
        self._next_clock_s = 0.0
        self._next_odom_s = 0.0
        self._previous_wall: float | None = None

    def __call__(self, harness: Any, now_s: float, low_state: LowState | None,
                 output: LoopOutput, reference: JumpReference | None,
                 correction: TorqueCorrection | None) -> None:
        """Record the tick at ``now_s`` (simulated) that produced ``output``."""
        bag, ns, tick = self.bag, stamp_ns(now_s), self._tick
        if tick == 0:
            bag.put_message(interfaces.TERRAIN_STONES.name, ns,
                            stone_markers(harness.core.stone_boxes(), now_s))
        wall = time.perf_counter()
        period = math.nan if self._previous_wall is None else wall - self._previous_wall
        self._previous_wall = wall
        state = output.state
        pose = None
        if state is not None and low_state is not None:
            lateral_y = 0.0 if state.lateral is None else state.lateral.y_m
            pose = (np.array([state.q[0], lateral_y, state.q[1]]), _quaternion(harness, low_state))
        self.loop.tick(now_s, output.cmd, low_state, output.tracker, period, math.nan, pose)
        tracker = output.tracker
        if tracker is not None and (tick % self.tracker_decimation == 0
                                    or tracker.serial != self._last_serial):
            self._last_serial = tracker.serial
            bag.put_call(interfaces.JUMP_TRACKER_STATE.name, ns, self._tracker,
                         tracker.to_array())
        if output.payload is not None:
            bag.put_call(interfaces.JUMP_PAYLOAD_ESTIMATE.name, ns, self._payload,
                         output.payload.to_array())
        if output.new_state and state is not None and low_state is not None:
            self._state_topics(harness, now_s, output, low_state, tick % self.publish_decimation)
        if reference is not None and reference is not self._reference:
            self._reference = reference
            bag.put_message(interfaces.JUMP_REFERENCE.name, ns,
                            multi_array(*reference.encode()))
        if correction is not None and correction is not self._correction:
            self._correction = correction
            values = interfaces.MpcTorque(correction.stamp_s, correction.serial,
                                          correction.delta_tau_nm).to_array()
            bag.put_call(interfaces.JUMP_MPC_TORQUE.name, ns, self._mpc, values)
        if now_s >= self._next_odom_s - 1e-9:
            self._next_odom_s = now_s + self.odom_period_s
            truth = harness.core.ground_truth()
            angular_body = rotation_from_quaternion(truth.quaternion_wxyz).T @ (
                truth.angular_velocity_rad_s)
            bag.put_call(interfaces.GROUND_TRUTH_ODOM.name, ns, _serialized(odometry), now_s,
                         truth.position_m, truth.quaternion_wxyz, truth.linear_velocity_m_s,
                         angular_body)
        if now_s >= self._next_clock_s - 1e-9:
            self._next_clock_s = now_s + CLOCK_PERIOD_S
            bag.put_message(interfaces.CLOCK.name, ns,
                            typestore().types["rosgraph_msgs/msg/Clock"](clock=time_msg(now_s)))
        self._tick += 1

    def _state_topics(self, harness: Any, now_s: float, output: LoopOutput,
                      low_state: LowState, phase: int) -> None:
        """pd_node's ``_publish_state``: one state topic per tick, in turn."""
        bag, ns, state = self.bag, stamp_ns(now_s), output.state
        assert state is not None
        if phase == 0:
            lateral_y = 0.0 if state.lateral is None else state.lateral.y_m
            bag.put_call(interfaces.A1_ODOM.name, ns, _serialized(odometry), now_s,
                         np.array([state.q[0], lateral_y, state.q[1]]),
                         _quaternion(harness, low_state).copy(),
                         np.array([state.v[0], 0.0, state.v[1]]), low_state.imu_gyroscope)
        elif phase == 1:
            contact = state.foot_contact.astype(np.float64)
            bag.put_call(interfaces.A1_CONTACTS.name, ns, self._contacts, np.concatenate(
                ([output.now_s], contact, low_state.foot_force[:4])))
        elif phase == 2:
            bag.put_call(interfaces.JOINT_STATES.name, ns, _serialized(joint_states), now_s,
                         low_state)

    def finish(self, summary: dict) -> dict[str, int]:
        """Close the bag with the run's summary in its ``custom_data``; returns the counts."""
        return self.bag.close({"loop_ticks": str(self.loop.ticks),
                               "summary": json.dumps(summary),
                               MPC_TRACKER_TOPIC_KEY: HEADLESS_MPC_TRACKER_TOPIC})


@functools.cache
def _serialized(build: Callable[..., Any]) -> Callable[..., bytes]:
    """``build``'s message as CDR bytes: built and serialized in the bag's writer thread."""
    def make(*args: Any) -> bytes:
        return serialize(build(*args))
    return make


def _quaternion(harness: Any, low_state: LowState) -> np.ndarray:
    source = harness.state_source
    last = getattr(source, "last", None)
    quaternion = getattr(last, "quaternion_wxyz", None)
    return low_state.imu_quaternion if quaternion is None else quaternion

