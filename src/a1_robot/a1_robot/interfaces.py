"""Every ROS topic of the graph: name, message type, QoS kind, and multi-channel array layouts.

This module is the single source of truth for the graph's wiring. It is pure (no rclpy): message
types are named as ``"package/msg/Type"`` strings and QoS as a :class:`QosKind` whose
:attr:`QosKind.policy` holds depth, reliability and durability as plain data;
:mod:`a1_robot.ros.qos` and :mod:`a1_robot.ros.topics` turn them into rclpy objects.

QoS policy (DESIGN.md): references are latched so late joiners get them; state streams use sensor
QoS (newest wins); a stream whose every sample an evaluation needs (the simulator's ground truth)
is a reliable stream. The numbers are in :data:`QOS_POLICIES` only.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np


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
    "The reference of the next jump segment (start, periodic cycle or stop), eq. (3); layout: "
    "JUMP_REFERENCE_HEADER and JUMP_REFERENCE_CHANNELS, see encode_jump_reference().",
)
JUMP_PLANNER_EVENTS = Topic(
    "/jump/planner_events", "std_msgs/msg/String", QosKind.RELIABLE,
    "The gait library node's reports, e.g. a stone it cannot serve (one line of text each).",
)

JUMP_REFERENCE_KINDS: tuple[str, ...] = ("start", "periodic", "stop")
"""Segment kinds, and the kinds of gait files (jump_planner has no other list); the header's
``kind`` is the index into this tuple, so its order is part of the wire format."""
JUMP_REFERENCE_HEADER = ArrayLayout(("jump_index", "distance_m", "start_time_s", "kind"))
"""Scalars before the samples (``layout.data_offset`` of them).

``jump_index``: the stone the segment starts on (0 = the first stone; a periodic segment ``i``
starts at the touchdown on stone ``i`` and ends at the touchdown on stone ``i + 1``; a stop ``i``
ends standing on stone ``i``). ``distance_m``: the D used (the segment's jump, for a stop the
jump that landed). ``start_time_s``: ROS time (s) at which the segment's ``t_s = 0`` is planned
(the nominal touchdown, or the take-off push for a start). ``kind``: index into
:data:`JUMP_REFERENCE_KINDS`.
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
_HEADER_PREFIX = "header:"
_CHANNEL_PREFIX = "channel:"


class JumpReferenceLayoutError(ValueError):
    """A ``/jump/reference`` message does not have the layout of this module."""


@dataclass(frozen=True)
class MultiArrayDim:
    """One ``std_msgs/MultiArrayDimension`` as plain data (label, size, stride)."""

    label: str
    size: int
    stride: int


def encode_jump_reference(
    header: dict[str, float], samples: np.ndarray
) -> tuple[list[MultiArrayDim], int, np.ndarray]:
    """Return ``(dims, data_offset, data)`` of a ``/jump/reference`` Float64MultiArray.

    ``data = [header values..., samples row-major]``, ``data_offset = len(header)``; ``dims[0]``
    (label ``"sample|header:<names>"``) spans the samples, ``dims[1]`` (label
    ``"channel:<names>"``) the channels, so the message names every number it carries.

    Raises:
        JumpReferenceLayoutError: header keys or sample columns not the layout's.
    """
    if set(header) != set(JUMP_REFERENCE_HEADER.channels):
        raise JumpReferenceLayoutError(
            f"header keys {sorted(header)} != {list(JUMP_REFERENCE_HEADER.channels)}"
        )
    samples = np.asarray(samples, dtype=np.float64)
    channels = JUMP_REFERENCE_CHANNELS.size
    if samples.ndim != 2 or samples.shape[1] != channels or samples.shape[0] < 1:
        raise JumpReferenceLayoutError(f"samples must be (N >= 1, {channels}), got {samples.shape}")
    head = np.array([float(header[name]) for name in JUMP_REFERENCE_HEADER.channels])
    dims = [
        MultiArrayDim(
            f"{JUMP_REFERENCE_SAMPLE_LABEL}|{_HEADER_PREFIX}{','.join(JUMP_REFERENCE_HEADER.channels)}",
            samples.shape[0],
            samples.size,
        ),
        MultiArrayDim(f"{_CHANNEL_PREFIX}{','.join(JUMP_REFERENCE_CHANNELS.channels)}", channels,
                      channels),
    ]
    return dims, len(head), np.concatenate((head, samples.ravel()))


def decode_jump_reference(
    dims: list[MultiArrayDim], data_offset: int, data: np.ndarray
) -> tuple[dict[str, float], np.ndarray]:
    """Inverse of :func:`encode_jump_reference`: ``(header, samples (N, C))``.

    Raises:
        JumpReferenceLayoutError: labels, sizes, offset or data length not this layout's.
    """
    data = np.asarray(data, dtype=np.float64)
    if len(dims) != 2:
        raise JumpReferenceLayoutError(f"expected 2 dimensions, got {len(dims)}")
    header_names = dims[0].label.partition("|")[2].removeprefix(_HEADER_PREFIX).split(",")
    channel_names = dims[1].label.removeprefix(_CHANNEL_PREFIX).split(",")
    if tuple(header_names) != JUMP_REFERENCE_HEADER.channels:
        raise JumpReferenceLayoutError(f"header labels {header_names} are not this layout's")
    if tuple(channel_names) != JUMP_REFERENCE_CHANNELS.channels:
        raise JumpReferenceLayoutError(f"channel labels {channel_names} are not this layout's")
    num, channels = dims[0].size, dims[1].size
    if data_offset != JUMP_REFERENCE_HEADER.size or len(data) != data_offset + num * channels:
        raise JumpReferenceLayoutError(
            f"data length {len(data)} / offset {data_offset} do not match {num} x {channels}"
        )
    header = dict(zip(JUMP_REFERENCE_HEADER.channels, data[:data_offset].tolist(), strict=True))
    return header, data[data_offset:].reshape(num, channels).copy()


ALL_TOPICS: tuple[Topic, ...] = (
    GROUND_TRUTH_ODOM, TERRAIN_STONES, TERRAIN_TRUE_COURSE, DIAGNOSTICS,
    A1_ODOM, JUMP_REFERENCE, JUMP_PLANNER_EVENTS,
)
"""Every topic of the graph; modules that add topics append them here (keep it the only list)."""
