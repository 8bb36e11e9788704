"""Every ROS topic of the graph: name, message type, QoS kind, and multi-channel array layouts.

This module is the single source of truth for the graph's wiring. It is pure (no rclpy): message
types are named as ``"package/msg/Type"`` strings and QoS as a :class:`QosKind` whose
:attr:`QosKind.policy` holds depth, reliability and durability as plain data;
:mod:`a1_robot.ros.qos` and :mod:`a1_robot.ros.topics` turn them into rclpy objects.

QoS policy: references are latched so late joiners get them; state streams use sensor
QoS (newest wins); a stream whose every sample an evaluation needs (the simulator's ground truth)
is a reliable stream. The numbers are in :data:`QOS_POLICIES` only.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from a1_robot.finite import all_finite


class Reliability(enum.Enum):
    """Whether lost samples are resent (the DDS reliability policy)."""

    RELIABLE = "reliable"
    BEST_EFFORT = "best_effort"


class Durability(enum.Enum):
    """Whether a late-joining subscriber gets samples published before it joined."""

    VOLATILE = "volatile"
    TRANSIENT_LOCAL = "transient_local"


@dataclass(frozen=True)
class QosPolicy:
    """The delivery of one :class:`QosKind` as plain data (history is always keep-last).

    Attributes:
        depth: samples kept per topic, by the publisher (for late joiners, resends) and by each
            subscriber (until its callback takes them).
        reliability: resend lost samples or not.
        durability: keep samples for late joiners or not.
    """

    depth: int
    reliability: Reliability
    durability: Durability


class QosKind(enum.Enum):
    """How a topic is delivered; its value is the name the README's topic table uses."""

    SENSOR = "sensor"
    """High-rate state, newest wins."""
    LATCHED = "latched"
    """References and static data, kept for late joiners."""
    RELIABLE = "reliable"
    """Events and diagnostics."""
    RELIABLE_STREAM = "reliable_stream"
    """A high-rate stream whose every sample matters (ground truth for evaluation); the depth
    holds a burst of samples published at once."""

    @property
    def policy(self) -> QosPolicy:
        """Depth, reliability and durability of this kind (from :data:`QOS_POLICIES`)."""
        return QOS_POLICIES[self]


QOS_POLICIES: dict[QosKind, QosPolicy] = {
    QosKind.SENSOR: QosPolicy(5, Reliability.BEST_EFFORT, Durability.VOLATILE),
    QosKind.LATCHED: QosPolicy(1, Reliability.RELIABLE, Durability.TRANSIENT_LOCAL),
    QosKind.RELIABLE: QosPolicy(10, Reliability.RELIABLE, Durability.VOLATILE),
    QosKind.RELIABLE_STREAM: QosPolicy(50, Reliability.RELIABLE, Durability.VOLATILE),
}
"""The one table of QoS numbers; every :class:`QosKind` has an entry (tested)."""


@dataclass(frozen=True)
class Topic:
    """One topic of the graph."""

    name: str
    msg_type: str
    qos: QosKind
    description: str


@dataclass(frozen=True)
class ArrayLayout:
    """Channel names of a multi-channel ``std_msgs/Float64MultiArray``-style message.

    The labels travel in ``layout.dim[*].label`` so a recorded bag is self-describing.
    """

    channels: tuple[str, ...]

    @property
    def size(self) -> int:
        """Number of channels."""
        return len(self.channels)

    @property
    def label(self) -> str:
        """The ``dim[0].label`` of a one-sample message of this layout (built once)."""
        label = _LABELS.get(self.channels)
        if label is None:
            label = _LABELS[self.channels] = f"{CHANNEL_LABEL_PREFIX}{','.join(self.channels)}"
        return label

    def index(self, channel: str) -> int:
        """Return the position of ``channel``; raises ``KeyError`` naming the layout."""
        try:
            return self.channels.index(channel)
        except ValueError:
            raise KeyError(f"channel {channel!r} not in layout {self.channels}") from None


GROUND_TRUTH_ODOM = Topic(
    "/a1/ground_truth/odom", "nav_msgs/msg/Odometry", QosKind.RELIABLE_STREAM,
    "Simulator only, for evaluation: trunk pose in the world frame, twist in the trunk frame "
    "(child_frame_id, the nav_msgs convention).",
)
TERRAIN_STONES = Topic(
    "/terrain/stones", "visualization_msgs/msg/MarkerArray", QosKind.LATCHED,
    "True stone geometry (one CUBE marker per stone, world frame).",
)
TERRAIN_TRUE_COURSE = Topic(
    "/terrain/true_course", "std_msgs/msg/String", QosKind.LATCHED,
    "Simulator only, for evaluation; controllers must not read it: the course as built (JSON: "
    "distances, heights, payload, front box, robot variant, stones).",
)
DIAGNOSTICS = Topic(
    "/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", QosKind.RELIABLE,
    "Node health, the ROS convention's topic; sim_node: UDP lockstep steps and dropped frames.",
)

WORLD_FRAME = "world"
"""Frame id of the world (REP-103: x forward along the course, z up; stone 0 at the origin)."""
BASE_FRAME = "base"
"""Frame id of the trunk: the URDF's root link ``base`` (``trunk`` is fixed to it at identity)."""

A1_ODOM = Topic(
    "/a1/odom", "nav_msgs/msg/Odometry", QosKind.SENSOR,
    "State estimate: trunk pose and twist, world frame (REP-103).",
)
JUMP_REFERENCE = Topic(
    "/jump/reference", "std_msgs/msg/Float64MultiArray", QosKind.LATCHED,
    "The next jump reference (start, periodic cycle or stop), eq. (3); layout: "
    "JUMP_REFERENCE_HEADER and JUMP_REFERENCE_CHANNELS, see a1_robot.jump_reference.",
)
JUMP_PLANNER_EVENTS = Topic(
    "/jump/planner_events", "std_msgs/msg/String", QosKind.RELIABLE,
    "The gait library node's reports, e.g. a stone it cannot serve (one line of text each).",
)

JUMP_REFERENCE_KINDS: tuple[str, ...] = ("start", "periodic", "stop")
"""Jump reference kinds, and the kinds of gait files (jump_planner has no other list); the header's
``kind`` is the index into this tuple, so its order is part of the wire format."""
JUMP_REFERENCE_HEADER = ArrayLayout(("jump_index", "distance_m", "start_time_s", "kind"))
"""Scalars before the samples (``layout.data_offset`` of them).

``jump_index``: the stone the jump reference starts on (0 = the first stone; a periodic one
``i`` starts at the touchdown on stone ``i`` and ends at the touchdown on stone ``i + 1``; a stop
``i`` ends standing on stone ``i``). ``distance_m``: the D used (its jump's, for a stop the jump
that landed). ``start_time_s``: ROS time (s) at which its ``t_s = 0`` is planned (the nominal
touchdown, or the take-off push for a start). ``kind``: index into :data:`JUMP_REFERENCE_KINDS`.
The content as one type, its encoding and its checks: :class:`a1_robot.jump_reference.
JumpReference`.
"""
JUMP_REFERENCE_CHANNELS = ArrayLayout(
    (
        "t_s",
        "x_m", "z_m", "pitch_rad",
        "front_thigh_rad", "front_calf_rad", "rear_thigh_rad", "rear_calf_rad",
        "vx_m_s", "vz_m_s", "pitch_rate_rad_s",
        "front_thigh_rad_s", "front_calf_rad_s", "rear_thigh_rad_s", "rear_calf_rad_s",
        "tau_front_thigh_nm", "tau_front_calf_nm", "tau_rear_thigh_nm", "tau_rear_calf_nm",
        "f_front_x_n", "f_front_z_n", "f_rear_x_n", "f_rear_z_n",
        "contact_front", "contact_rear",
    )
)
"""Columns of each sample: the gait file's ``t, q, dq, tau, f, contact`` (jump_planner's
``gaits/README.md``) in the world frame (x shifted to the course; z as planned: stone heights are
unknown to the controllers); ``tau`` per motor; ``f`` per leg pair; contacts 0.0 / 1.0."""

JUMP_REFERENCE_SAMPLE_LABEL = "sample"
"""``/jump/reference``'s ``dim[0].label`` begins with it (then ``|`` and the header's label)."""
HEADER_LABEL_PREFIX = "header:"
"""A label naming header scalars: this, then the names, comma-separated."""
CHANNEL_LABEL_PREFIX = "channel:"
"""A label naming channels (:attr:`ArrayLayout.label`): this, then the names, comma-separated."""
_LABELS: dict[tuple[str, ...], str] = {}
""":attr:`ArrayLayout.label` by channels: encoding and decoding run per message, at 1 kHz in
the lockstep harness, and the join of a layout's names costs more than the rest."""


class ArrayLayoutError(ValueError):
    """A multi-channel array message does not have the layout of this module."""


@dataclass(frozen=True)
class MultiArrayDim:
    """One ``std_msgs/MultiArrayDimension`` as plain data (label, size, stride)."""

    label: str
    size: int
    stride: int


CLOCK = Topic(
    "/clock", "rosgraph_msgs/msg/Clock", QosKind.SENSOR,
    "Simulator only: simulated time, every clock_period_s of it; every node of the sim graph "
    "runs with use_sim_time, so the graph's time is the robot's.",
)
A1_CONTACTS = Topic(
    "/a1/contacts", "std_msgs/msg/Float64MultiArray", QosKind.SENSOR,
    "The estimator's foot contacts and the measured foot forces; layout A1_CONTACTS_LAYOUT.",
)
JOINT_STATES = Topic(
    "/joint_states", "sensor_msgs/msg/JointState", QosKind.SENSOR,
    "Measured joint positions, velocities and estimated torques (URDF joint names).",
)
A1_ESTOP = Topic(
    "/a1/estop", "std_msgs/msg/Empty", QosKind.RELIABLE,
    "Emergency stop: pd_node puts the motors in damping at its next tick, latched until it is "
    "reconfigured.",
)
JUMP_TRACKER_STATE = Topic(
    "/jump/tracker_state", "std_msgs/msg/Float64MultiArray", QosKind.SENSOR,
    "pd_node's loop: its mode, the jump reference it follows (serial, phase clock, support "
    "height), measured contacts and the state estimate; the MPC's input and the planner's "
    "release clock; layout TRACKER_STATE_LAYOUT.",
)
JUMP_MPC_TORQUE = Topic(
    "/jump/mpc_torque", "std_msgs/msg/Float64MultiArray", QosKind.SENSOR,
    "The MPC's torque correction (eq. 7), stamped on the robot clock with the reference serial "
    "it was solved for; layout MPC_TORQUE_LAYOUT.",
)
JUMP_PAYLOAD_ESTIMATE = Topic(
    "/jump/payload_estimate", "std_msgs/msg/Float64MultiArray", QosKind.LATCHED,
    "pd_node's weighing of the standing robot (the mass its feet carry from the motors' "
    "torques, minus the model's), every 0.1 s while it stands still; the MPC's weights at each "
    "run's start; layout PAYLOAD_ESTIMATE_LAYOUT.",
)
MOCAP_POSE = Topic(
    "/mocap/pose", "geometry_msgs/msg/PoseStamped", QosKind.SENSOR,
    "Motion capture: the trunk's pose in the world, stamped with its capture time (the "
    "simulator's simulated system: rate, latency, noise, dropouts; or a lab's).",
)
EVALUATION_SUMMARY = Topic(
    "/evaluation/summary", "std_msgs/msg/String", QosKind.LATCHED,
    "Simulator only, for evaluation; controllers must not read it: the run as judged from the "
    "ground truth (JSON: jumps, landings, body contacts, torque, drift, falls).",
)

ALL_TOPICS: tuple[Topic, ...] = (
    GROUND_TRUTH_ODOM, TERRAIN_STONES, TERRAIN_TRUE_COURSE, DIAGNOSTICS, CLOCK,
    A1_ODOM, A1_CONTACTS, JOINT_STATES, A1_ESTOP, JUMP_TRACKER_STATE, JUMP_MPC_TORQUE,
    JUMP_REFERENCE, JUMP_PLANNER_EVENTS, EVALUATION_SUMMARY, MOCAP_POSE, JUMP_PAYLOAD_ESTIMATE,
)
"""Every topic of the graph; modules that add topics append them here (keep it the only list)."""

# ---- topics only in a run's bag (a1_robot.recording): never on DDS

LOOP_LOW_CMD = Topic(
    "/a1/loop/low_cmd", "std_msgs/msg/Float64MultiArray", QosKind.RELIABLE_STREAM,
    "Bag only: every LowCmd pd_node's loop sent, decoded (LOW_CMD_LAYOUT), at the loop's rate.",
)
LOOP_LOW_STATE = Topic(
    "/a1/loop/low_state", "std_msgs/msg/Float64MultiArray", QosKind.RELIABLE_STREAM,
    "Bag only: every valid LowState the loop read, decoded (LOW_STATE_LAYOUT).",
)
LOOP_TRACKER_STATE = Topic(
    "/a1/loop/tracker_state", "std_msgs/msg/Float64MultiArray", QosKind.RELIABLE_STREAM,
    "Bag only: the tracker state (estimator state, phase; TRACKER_STATE_LAYOUT) of every tick "
    "with a LowState, undecimated.",
)
LOOP_TIMING = Topic(
    "/a1/loop/timing", "std_msgs/msg/Float64MultiArray", QosKind.RELIABLE_STREAM,
    "Bag only: each tick's period and compute time (LOOP_TIMING_LAYOUT).",
)
TF = Topic(
    "/tf", "tf2_msgs/msg/TFMessage", QosKind.RELIABLE_STREAM,
    "Bag only: world -> base (the loop's state) and every moving joint's transform (measured "
    "angles), at TF_RATE_HZ of robot time, for Foxglove's 3D panel.",
)
TF_STATIC = Topic(
    "/tf_static", "tf2_msgs/msg/TFMessage", QosKind.LATCHED,
    "Bag only: the URDF's fixed joints, once.",
)
ROBOT_DESCRIPTION = Topic(
    "/robot_description", "std_msgs/msg/String", QosKind.LATCHED,
    "Bag only: the A1 URDF (example-robot-data's), once.",
)
BAG_ONLY_TOPICS: tuple[Topic, ...] = (
    LOOP_LOW_CMD, LOOP_LOW_STATE, LOOP_TRACKER_STATE, LOOP_TIMING, TF, TF_STATIC,
    ROBOT_DESCRIPTION,
)
"""Topics a run's bag holds beside :data:`ALL_TOPICS`: written from the loop without DDS."""
TF_RATE_HZ = 100.0
"""``/tf``'s rate in a bag (robot time): enough to draw the robot; 1 kHz would be 10x the data."""


# ---- flat labelled arrays: /a1/contacts, /jump/tracker_state, /jump/mpc_torque

_PLANAR_Q = ("x_m", "z_m", "pitch_rad", "front_thigh_rad", "front_calf_rad", "rear_thigh_rad",
             "rear_calf_rad")
_PLANAR_V = ("vx_m_s", "vz_m_s", "pitch_rate_rad_s", "front_thigh_rad_s", "front_calf_rad_s",
             "rear_thigh_rad_s", "rear_calf_rad_s")
_SDK_LEGS = ("FR", "FL", "RR", "RL")

A1_CONTACTS_LAYOUT = ArrayLayout((
    "stamp_s", *(f"contact_{leg}" for leg in _SDK_LEGS),
    *(f"foot_force_{leg}_n" for leg in _SDK_LEGS),
))
"""``/a1/contacts``: robot time, the estimator's contact per foot (0 / 1), the LowState's foot
force per foot (N; the simulator's 1 count = 1 N)."""

LOOP_MODES: tuple[str, ...] = ("inactive", "standing_up", "active", "estopped", "tripped")
"""pd_node's loop modes (``loop_mode`` is the index; the order is part of the wire format):
``inactive`` damping (lifecycle inactive), ``standing_up`` the ramp to the stance, ``active``
following the references, ``estopped`` damping latched by ``/a1/estop``, ``tripped`` damping
latched by a safety check (watchdog, position or power protection)."""
TRACKER_PHASES: tuple[str, ...] = ("waiting", "jumping", "standing")
"""The reference tracker's phases (``phase`` is the index)."""

TRACKER_STATE_LAYOUT = ArrayLayout((
    "stamp_s", "loop_mode", "state_valid", "phase", "segments_received", "pending_segments",
    "serial", "jump_index", "kind", "nominal_start_s", "time_in_segment_s",
    "takeoff_time_s", "support_z_m", "mpc_active", "contact_front", "contact_rear",
    *_PLANAR_Q, *_PLANAR_V,
))
"""``/jump/tracker_state``, one sample of pd_node's loop:

- ``stamp_s``: robot time (the LowState tick's clock); ``loop_mode``: index into
  :data:`LOOP_MODES`; ``state_valid``: 1 if the state below is a trusted estimate;
- ``phase``: index into :data:`TRACKER_PHASES`; ``segments_received``: jump references the loop
  has taken (a planner knows whether its last release arrived); ``pending_segments``: taken, not
  started;
- the active jump reference (``serial`` -1 and the rest 0 when none): ``serial`` (0 for the run's
  first),
  ``jump_index``, ``kind`` (index into :data:`JUMP_REFERENCE_KINDS`), ``nominal_start_s``
  (the planner's), ``time_in_segment_s`` (its phase clock: 0 at the measured start),
  ``takeoff_time_s`` (-1: no flight), ``support_z_m`` (measured height of the surface it
  started on: the reference's z = 0);
- ``mpc_active``: 1 while the reference is in a contact phase (the MPC has forces to correct);
- ``contact_front``, ``contact_rear``: measured, at least one foot of the pair down;
- ``q`` (7, world frame: ``z`` over the first stone's top) and ``v`` (7), planar coordinates
  (:data:`JUMP_REFERENCE_CHANNELS`' names).

"segment" in ``segments_received``, ``pending_segments`` and ``time_in_segment_s`` is a jump
reference: the names are the recorded bags' channels, kept so that every bag replays."""

_SDK_MOTORS = tuple(f"{leg}_{joint}" for leg in _SDK_LEGS for joint in ("hip", "thigh", "calf"))

LOW_CMD_LAYOUT = ArrayLayout((
    "stamp_s",
    *(f"q_des_{m}_rad" for m in _SDK_MOTORS), *(f"dq_des_{m}_rad_s" for m in _SDK_MOTORS),
    *(f"kp_{m}_nm_per_rad" for m in _SDK_MOTORS), *(f"kd_{m}_nm_s_per_rad" for m in _SDK_MOTORS),
    *(f"tau_ff_{m}_nm" for m in _SDK_MOTORS),
))
"""``/a1/loop/low_cmd``: the robot time of the tick that sent it, then the 12 motors' (SDK
order) commanded position, velocity, gains and feed-forward torque as the loop computed them
(PosStopF / VelStopF as sent; the wire quantizes torques and gains, so these values encode to
exactly the frame sent)."""
LOW_STATE_LAYOUT = ArrayLayout((
    "stamp_s", "tick_us",
    *(f"q_{m}_rad" for m in _SDK_MOTORS), *(f"dq_{m}_rad_s" for m in _SDK_MOTORS),
    *(f"tau_est_{m}_nm" for m in _SDK_MOTORS),
    "imu_qw", "imu_qx", "imu_qy", "imu_qz", "imu_gyro_x_rad_s", "imu_gyro_y_rad_s",
    "imu_gyro_z_rad_s", "imu_acc_x_m_s2", "imu_acc_y_m_s2", "imu_acc_z_m_s2", "imu_roll_rad",
    "imu_pitch_rad", "imu_yaw_rad",
    *(f"foot_force_{leg}_n" for leg in _SDK_LEGS),
))
"""``/a1/loop/low_state``: robot time, the LowState's ``tick`` (us), the 12 motors' measured
q, dq, tauEst (SDK order), the IMU (quaternion w x y z, body gyroscope, specific force, rpy) and
the foot forces (N): every field the loop reads."""
LOOP_TIMING_LAYOUT = ArrayLayout(("stamp_s", "period_us", "compute_us", "new_state"))
"""``/a1/loop/timing``: a tick's start-to-start period (NaN on the first), its compute time
(LowState received to command sent; headless: the tick's own time) and whether it read a new
LowState (1 / 0)."""

MPC_TORQUE_LAYOUT = ArrayLayout(
    ("stamp_s", "serial", "dtau_front_thigh_nm", "dtau_front_calf_nm", "dtau_rear_thigh_nm",
     "dtau_rear_calf_nm")
)
"""``/jump/mpc_torque``: the robot time of the tracker state it was solved from, the serial of
that jump reference, and ``delta_tau`` per motor of each pair (eq. 7; both motors of a pair
get it)."""

PAYLOAD_ESTIMATE_LAYOUT = ArrayLayout(("stamp_s", "payload_kg", "window_s"))
"""``/jump/payload_estimate``: the robot time of the weighing's newest sample, the payload (kg:
the mass the feet carry minus the model's) and the time its samples span (s)."""


def encode_channels(layout: ArrayLayout, values: np.ndarray) -> tuple[list[MultiArrayDim], int,
                                                                       np.ndarray]:
    """Return ``(dims, data_offset, data)`` of a one-sample Float64MultiArray of ``layout``.

    Raises:
        ArrayLayoutError: ``values`` is not ``(layout.size,)``.
    """
    data = np.asarray(values, dtype=np.float64)
    if data.shape != (layout.size,):
        raise ArrayLayoutError(f"values must be ({layout.size},), got {data.shape}")
    return [MultiArrayDim(layout.label, layout.size, layout.size)], 0, data


def decode_channels(
    layout: ArrayLayout, dims: list[MultiArrayDim], data_offset: int, data: np.ndarray
) -> np.ndarray:
    """Inverse of :func:`encode_channels`: the ``(layout.size,)`` values.

    Raises:
        ArrayLayoutError: labels, sizes, offset or length not ``layout``'s.
    """
    values = np.asarray(data, dtype=np.float64)
    if len(dims) != 1 or dims[0].label != layout.label:
        raise ArrayLayoutError(
            f"labels {[d.label for d in dims]} are not the layout {layout.channels}")
    if data_offset != 0 or values.shape != (layout.size,) or dims[0].size != layout.size:
        raise ArrayLayoutError(
            f"data length {values.shape} / offset {data_offset} do not match {layout.size}")
    return values.copy()


@dataclass(frozen=True)
class TrackerState:
    """One ``/jump/tracker_state`` sample as plain data (:data:`TRACKER_STATE_LAYOUT`).

    Attributes:
        q, v: (7,) planar state, world frame (``z`` over the first stone's top).
        Scalars: as the layout's channels (their names, "segment" meaning a jump reference);
            ``serial`` -1 means no active reference.
    """

    stamp_s: float
    loop_mode: str
    state_valid: bool
    phase: str
    segments_received: int
    pending_segments: int
    serial: int
    jump_index: int
    kind: str
    nominal_start_s: float
    time_in_segment_s: float
    takeoff_time_s: float | None
    support_z_m: float
    mpc_active: bool
    contact_front: bool
    contact_rear: bool
    q: np.ndarray
    v: np.ndarray

    def scalars(self) -> list[float]:
        """Return the values before ``q`` and ``v``, in :data:`TRACKER_STATE_LAYOUT` order."""
        return [
            self.stamp_s, LOOP_MODES.index(self.loop_mode), float(self.state_valid),
            TRACKER_PHASES.index(self.phase), self.segments_received, self.pending_segments,
            self.serial, self.jump_index, JUMP_REFERENCE_KINDS.index(self.kind),
            self.nominal_start_s, self.time_in_segment_s,
            -1.0 if self.takeoff_time_s is None else self.takeoff_time_s, self.support_z_m,
            float(self.mpc_active), float(self.contact_front), float(self.contact_rear),
        ]

    def to_array(self) -> np.ndarray:
        """Return the values in :data:`TRACKER_STATE_LAYOUT` order."""
        return np.array(self.scalars() + self.q.tolist() + self.v.tolist(), dtype=np.float64)

    @classmethod
    def from_array(cls, values: np.ndarray) -> TrackerState:
        """Inverse of :meth:`to_array`.

        Raises:
            ArrayLayoutError: wrong length, a non-finite value, or an index that names no
                mode, phase or kind.
        """
        array = np.asarray(values, dtype=np.float64)
        # the scalars as plain floats: one conversion, then no numpy call per field
        v = array.tolist() if array.shape == (TRACKER_STATE_LAYOUT.size,) else None
        if v is None or not all_finite(v):
            raise ArrayLayoutError(
                f"tracker state must be {TRACKER_STATE_LAYOUT.size} finite values, got "
                f"{array.shape}")
        head = 16
        return cls(
            stamp_s=v[0], loop_mode=_named(LOOP_MODES, v[1], "loop_mode"),
            state_valid=v[2] > 0.5, phase=_named(TRACKER_PHASES, v[3], "phase"),
            segments_received=int(v[4]), pending_segments=int(v[5]), serial=int(v[6]),
            jump_index=int(v[7]), kind=_named(JUMP_REFERENCE_KINDS, v[8], "kind"),
            nominal_start_s=v[9], time_in_segment_s=v[10],
            takeoff_time_s=None if v[11] < 0.0 else v[11], support_z_m=v[12],
            mpc_active=v[13] > 0.5, contact_front=v[14] > 0.5,
            contact_rear=v[15] > 0.5, q=array[head:head + 7].copy(),
            v=array[head + 7:head + 14].copy(),
        )


@dataclass(frozen=True)
class MpcTorque:
    """One ``/jump/mpc_torque`` sample (:data:`MPC_TORQUE_LAYOUT`): ``delta_tau_nm`` (4,)."""

    stamp_s: float
    serial: int
    delta_tau_nm: np.ndarray

    def to_array(self) -> np.ndarray:
        """Return the values in :data:`MPC_TORQUE_LAYOUT` order."""
        return np.concatenate(([self.stamp_s, float(self.serial)], self.delta_tau_nm))

    @classmethod
    def from_array(cls, values: np.ndarray) -> MpcTorque:
        """Inverse of :meth:`to_array`; values are not checked for finiteness.

        The consumer's staleness and finiteness checks decide, and count what they drop.

        Raises:
            ArrayLayoutError: wrong length.
        """
        v = np.asarray(values, dtype=np.float64)
        if v.shape != (MPC_TORQUE_LAYOUT.size,):
            raise ArrayLayoutError(
                f"mpc torque must be {MPC_TORQUE_LAYOUT.size} values, got {v.shape}")
        serial = int(v[1]) if np.isfinite(v[1]) else -1
        return cls(stamp_s=float(v[0]), serial=serial, delta_tau_nm=v[2:6].copy())


@dataclass(frozen=True)
class PayloadEstimate:
    """One ``/jump/payload_estimate`` sample (:data:`PAYLOAD_ESTIMATE_LAYOUT`), SI units."""

    stamp_s: float
    payload_kg: float
    window_s: float

    def to_array(self) -> np.ndarray:
        """Return the values in :data:`PAYLOAD_ESTIMATE_LAYOUT` order."""
        return np.array([self.stamp_s, self.payload_kg, self.window_s])

    @classmethod
    def from_array(cls, values: np.ndarray) -> PayloadEstimate:
        """Inverse of :meth:`to_array`.

        Raises:
            ArrayLayoutError: wrong length or a non-finite value (no weight is chosen on it).
        """
        v = np.asarray(values, dtype=np.float64)
        if v.shape != (PAYLOAD_ESTIMATE_LAYOUT.size,) or not all_finite(v):
            raise ArrayLayoutError(f"payload estimate must be {PAYLOAD_ESTIMATE_LAYOUT.size} "
                                   f"finite values, got {v.tolist()}")
        return cls(stamp_s=float(v[0]), payload_kg=float(v[1]), window_s=float(v[2]))


def _named(names: tuple[str, ...], value: float, what: str) -> str:
    index = int(value)
    if index != value or not 0 <= index < len(names):
        raise ArrayLayoutError(f"{what} {value} is not an index into {names}")
    return names[index]
