"""A run's rosbag2 bag: a writer thread behind a queue, and the loop's messages as standard types.

Pure (no rclpy): pd_node and the headless harness both record through :class:`BagWriter`, so
the two compositions write the same topics, names and types. The bag is rosbag2's layout,
written by ``rosbags`` (a maintained pure-Python rosbag2 writer): one ``.mcap`` file (``ros2msg``
schemas from rosbags' Jazzy type store, CDR payloads) and ``metadata.yaml``, which ``ros2 bag
info`` / ``ros2 bag play``, Foxglove and ``mcap-ros2-support`` read. Every message is logged at
robot time (the loop's clock: simulated time in simulation).

Why a thread: producers only put references on an unbounded queue (well under a microsecond);
converting, serializing and writing happen in the writer thread, so a slow disk or a burst never
delays a producer and no sample is dropped. :meth:`BagWriter.close` drains the queue, writes
``metadata.yaml`` and checks that every topic wrote what was queued. In pd_node the
:class:`BagWriter` lives in a process of its own (:mod:`a1_robot.bag_process`): a thread of the
loop's interpreter would still take the GIL from the loop for every serialization.

One loop tick is one fixed-size float64 row (:data:`LOOP_TICK`, :func:`pack_loop_tick`: the
values of the loop's four topics and the trunk's pose, their arrays' bytes concatenated);
:meth:`LoopRecorder.record` slices a row into the loop's topics and ``/tf``. The row is all the
loop hands over, in process (headless) or through a pipe (pd_node).

Hand-written, and why: :class:`ChannelSerializer` serializes the labelled
``Float64MultiArray`` of a fixed layout by reusing the bytes rosbags produced for a template
message and appending the values (1-2 us instead of rosbags' 16 us per message; three such
messages a millisecond); a test checks it against rosbags' own serializer.
"""

from __future__ import annotations

import functools
import math
import queue
import struct
import threading
import xml.etree.ElementTree as ET
from collections import Counter
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from a1_robot import interfaces
from a1_robot.interfaces import ArrayLayout, Durability, Reliability, Topic
from a1_robot.joint_order import NUM_MOTORS
from a1_robot.lowlevel import LowCmd, LowState

BAG_VERSION = 9
"""rosbag2's metadata version (Jazzy writes 9)."""
LAYOUT_OF: dict[str, ArrayLayout] = {
    interfaces.LOOP_LOW_CMD.name: interfaces.LOW_CMD_LAYOUT,
    interfaces.LOOP_LOW_STATE.name: interfaces.LOW_STATE_LAYOUT,
    interfaces.LOOP_TRACKER_STATE.name: interfaces.TRACKER_STATE_LAYOUT,
    interfaces.LOOP_TIMING.name: interfaces.LOOP_TIMING_LAYOUT,
}
"""The layout of each bag-only array topic."""
_NO_TIME = QosTime(0, 0)


class BagError(RuntimeError):
    """The bag could not be written completely (its reason says what was lost)."""


@functools.cache
def typestore() -> Any:
    """Return rosbags' ROS 2 Jazzy type store (message classes, definitions, serializer)."""
    return get_typestore(Stores.ROS2_JAZZY)


def all_recorded_topics() -> tuple[Topic, ...]:
    """Return every topic a run's bag holds: the graph's and the bag-only ones."""
    return interfaces.ALL_TOPICS + interfaces.BAG_ONLY_TOPICS


def offered_qos(topic: Topic) -> list[Qos]:
    """Return the QoS the topic's publisher offers, as rosbag2 records it.

    ``ros2 bag play`` republishes with it: latched topics stay latched.
    """
    policy = topic.qos.policy
    return [Qos(
        history=QosHistory.KEEP_LAST, depth=policy.depth,
        reliability=(QosReliability.RELIABLE if policy.reliability is Reliability.RELIABLE
                     else QosReliability.BEST_EFFORT),
        durability=(QosDurability.TRANSIENT_LOCAL
                    if policy.durability is Durability.TRANSIENT_LOCAL
                    else QosDurability.VOLATILE),
        deadline=_NO_TIME, lifespan=_NO_TIME, liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=_NO_TIME, avoid_ros_namespace_conventions=False)]


def stamp_ns(seconds: float) -> int:
    """Return robot time in seconds as a bag timestamp (ns; never negative, 0 if not finite)."""
    return max(0, round(seconds * 1e9)) if math.isfinite(seconds) else 0


def time_msg(seconds: float) -> Any:
    """Return a ``builtin_interfaces/Time`` (rosbags class) for ``seconds``."""
    ns = stamp_ns(seconds)
    return typestore().types["builtin_interfaces/msg/Time"](sec=ns // 10**9,
                                                            nanosec=ns % 10**9)


def serialize(msg: Any) -> bytes:
    """Return ``msg`` (a rosbags message object) as CDR bytes."""
    return bytes(typestore().serialize_cdr(msg, msg.__msgtype__))


class ChannelSerializer:
    """CDR of a one-sample labelled ``Float64MultiArray`` of ``layout`` (module docstring).

    The layout's label and sizes come first and are the same in every message, so rosbags
    serializes them once, for a template with the right number of channels; a message is that
    prefix and its values as little-endian float64 (CDR's encapsulation here is little-endian,
    and the prefix ends 8-byte aligned: checked).
    """

    def __init__(self, layout: ArrayLayout) -> None:
        store = typestore()
        types = store.types
        dims, offset, _ = interfaces.encode_channels(layout, np.zeros(layout.size))
        self._layout_msg = types["std_msgs/msg/MultiArrayLayout"](
            dim=[types["std_msgs/msg/MultiArrayDimension"](label=d.label, size=d.size,
                                                           stride=d.stride) for d in dims],
            data_offset=offset)
        self.size = layout.size
        template = self.message(np.zeros(layout.size))
        full = serialize(template)
        self._prefix = full[:len(full) - 8 * layout.size]
        if full[:2] != b"\x00\x01" or (len(self._prefix) - 4) % 8:
            raise BagError(f"unexpected CDR for {layout.channels[:3]}...: cannot serialize fast")

    def message(self, values: np.ndarray) -> Any:
        """Return the rosbags message object (the slow, reference path)."""
        return typestore().types["std_msgs/msg/Float64MultiArray"](
            layout=self._layout_msg, data=np.asarray(values, dtype=np.float64))

    def __call__(self, values: np.ndarray) -> bytes:
        """Return the CDR bytes of one sample ``values`` (``(layout.size,)``)."""
        data = np.asarray(values, dtype="<f8")
        if data.shape != (self.size,):
            raise interfaces.ArrayLayoutError(f"values must be ({self.size},), got {data.shape}")
        return self._prefix + data.tobytes()


def _low_cmd_arrays(cmd: LowCmd) -> tuple[np.ndarray, ...]:
    n = NUM_MOTORS
    return cmd.q[:n], cmd.dq[:n], cmd.kp[:n], cmd.kd[:n], cmd.tau[:n]


def _low_state_arrays(state: LowState) -> tuple[np.ndarray, ...]:
    n = NUM_MOTORS
    return (state.q[:n], state.dq[:n], state.tau_est[:n], state.imu_quaternion,
            state.imu_gyroscope, state.imu_accelerometer, state.imu_rpy,
            state.foot_force[:4].astype(np.float64))


def low_cmd_values(stamp_s: float, cmd: LowCmd) -> np.ndarray:
    """Return ``/a1/loop/low_cmd``'s values (:data:`~a1_robot.interfaces.LOW_CMD_LAYOUT`)."""
    return np.concatenate(([stamp_s], *_low_cmd_arrays(cmd)))


def low_state_values(stamp_s: float, state: LowState) -> np.ndarray:
    """Return ``/a1/loop/low_state``'s values (:data:`~a1_robot.interfaces.LOW_STATE_LAYOUT`)."""
    return np.concatenate(([stamp_s, float(state.tick)], *_low_state_arrays(state)))


def low_state_from_values(values: np.ndarray) -> LowState:
    """Inverse of :func:`low_state_values` for the fields the loop reads (replays a bag)."""
    v = np.asarray(values, dtype=np.float64)
    n = NUM_MOTORS
    state = LowState()
    state.tick = int(v[1])
    for index, name in enumerate(("q", "dq", "tau_est")):
        getattr(state, name)[:n] = v[2 + index * n: 2 + (index + 1) * n]
    base = 2 + 3 * n
    state.imu_quaternion[:] = v[base:base + 4]
    state.imu_gyroscope[:] = v[base + 4:base + 7]
    state.imu_accelerometer[:] = v[base + 7:base + 10]
    state.imu_rpy[:] = v[base + 10:base + 13]
    state.foot_force[:] = np.round(v[base + 13:base + 17])
    return state


def low_cmd_from_values(values: np.ndarray) -> LowCmd:
    """Inverse of :func:`low_cmd_values` (the motor mode is not recorded)."""
    v = np.asarray(values, dtype=np.float64)
    n = NUM_MOTORS
    cmd = LowCmd()
    for index, name in enumerate(("q", "dq", "kp", "kd", "tau")):
        getattr(cmd, name)[:n] = v[1 + index * n: 1 + (index + 1) * n]
    return cmd


class BagWriter:
    """A rosbag2 MCAP bag of ``topics`` written by a thread from a queue (module docstring).

    Args:
        path: the bag's directory (must not exist: a bag is never overwritten).
        topics: the topics it may hold (a connection each, in this order).
        custom_data: rosbag2 ``custom_data`` strings for ``metadata.yaml``; more at close.

    Raises:
        BagError: the directory exists or cannot be created.
    """

    def __init__(self, path: Path, topics: Sequence[Topic] | None = None,
                 custom_data: dict[str, str] | None = None) -> None:
        self.path = Path(path)
        try:
            self._writer = Writer(self.path, version=BAG_VERSION,
                                  storage_plugin=StoragePlugin.MCAP)
            self._writer.open()
        except Exception as error:  # rosbags' WriterError, or an OSError creating the folder
            raise BagError(f"cannot create the bag {self.path}: {error}") from error
        self._connections = {}
        for topic in (all_recorded_topics() if topics is None else topics):
            self._connections[topic.name] = self._writer.add_connection(
                topic.name, topic.msg_type, typestore=typestore(),
                offered_qos_profiles=offered_qos(topic))
        for key, value in (custom_data or {}).items():
            self._writer.set_custom_data(key, str(value))
        self._serializers = {name: ChannelSerializer(layout) for name, layout in
                             LAYOUT_OF.items() if name in self._connections}
        self._queue: queue.SimpleQueue[tuple | None] = queue.SimpleQueue()
        self.queued: Counter[str] = Counter()
        """Messages put per topic (the putting threads count; each topic has one putter)."""
        self.written: Counter[str] = Counter()
        """Messages written per topic (the writer thread counts)."""
        self.failure: str | None = None
        """Why the writer thread stopped writing (``None``: it did not)."""
        self._closed = False
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._drain, name="bag_writer", daemon=True)
        self._thread.start()

    @property
    def topics(self) -> tuple[str, ...]:
        """The topics this bag holds."""
        return tuple(self._connections)

    # ---- producers (any thread; each call is a queue put)
    def put_bytes(self, topic: str, time_ns: int, data: bytes) -> None:
        """Queue an already serialized (CDR) message of ``topic`` logged at ``time_ns``."""
        self.queued[topic] += 1
        self._queue.put((topic, time_ns, None, data))

    def put_call(self, topic: str, time_ns: int, make: Callable[..., bytes], *args: Any) -> None:
        """Queue a message whose CDR bytes ``make(*args)`` returns in the writer thread.

        The caller pays for the put only; ``args`` must not change afterwards.
        """
        self.queued[topic] += 1
        self._queue.put((topic, time_ns, make, args))

    def put_channels(self, topic: str, time_ns: int, values: np.ndarray) -> None:
        """Queue one sample of a bag-only array topic (:data:`LAYOUT_OF`)."""
        self.put_call(topic, time_ns, self._serializers[topic], values)

    def put_message(self, topic: str, time_ns: int, msg: Any) -> None:
        """Queue a rosbags message object (serialized in the writer thread)."""
        self.put_call(topic, time_ns, serialize, msg)

    # ---- the writer thread
    def _drain(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            topic, time_ns, make, payload = item
            if self.failure is not None:
                continue
            try:
                data = payload if make is None else make(*payload)
                self._writer.write(self._connections[topic], int(time_ns), data)
                self.written[topic] += 1
            except Exception as error:  # noqa: BLE001 - the thread boundary: report at close
                self.failure = f"{topic}: {type(error).__name__}: {error}"

    def backlog(self) -> int:
        """Messages queued and not yet written (approximate)."""
        return self._queue.qsize()

    def close(self, custom_data: dict[str, str] | None = None) -> dict[str, int]:
        """Drain the queue, write ``metadata.yaml`` and return the messages written per topic.

        Idempotent (a second call returns the same counts). Raises:
            BagError: a message could not be written, or a topic wrote fewer than were queued.
        """
        with self._lock:
            if self._closed:
                return dict(self.written)
            self._closed = True
            self._queue.put(None)
            self._thread.join()
            queued = dict(self.queued)
            self._writer.set_custom_data("queued", _counts_text(queued))
            for key, value in (custom_data or {}).items():
                self._writer.set_custom_data(key, str(value))
            self._writer.close()
        if self.failure is not None:
            raise BagError(f"bag {self.path}: writing stopped at {self.failure}")
        lost = {t: n - self.written[t] for t, n in queued.items() if self.written[t] != n}
        if lost:
            raise BagError(f"bag {self.path}: messages lost per topic: {lost}")
        return dict(self.written)


def _counts_text(counts: dict[str, int]) -> str:
    return ",".join(f"{topic}={count}" for topic, count in sorted(counts.items()))


# ---- what Foxglove's 3D panel needs: the URDF, /tf and /tf_static


def robot_description_message(urdf_path: Path | None = None) -> Any:
    """Return ``/robot_description``: the A1 URDF as text (example-robot-data's file)."""
    from a1_robot.urdf import a1_urdf_path

    path = a1_urdf_path() if urdf_path is None else urdf_path
    return typestore().types["std_msgs/msg/String"](data=Path(path).read_text())


class TfBuilder:
    """``/tf`` and ``/tf_static`` of the A1 from its trunk pose and measured joint angles.

    The URDF's joint tree (parent and child link of each joint) is read from the file; each
    link's pose comes from Pinocchio's forward kinematics on the same URDF, so a transform is
    ``oMf[parent]^-1 oMf[child]``. Fixed joints go to ``/tf_static`` once, the 12 moving ones
    and ``world -> base`` to ``/tf``.
    """

    def __init__(self, urdf_path: Path | None = None) -> None:
        import pinocchio as pin

        from a1_robot.joint_order import SDK_JOINT_NAMES, permutation
        from a1_robot.urdf import a1_urdf_path

        path = a1_urdf_path() if urdf_path is None else urdf_path
        self._pin = pin
        self.model = pin.buildModelFromUrdf(str(path))
        self.data = self.model.createData()
        root = ET.parse(path).getroot()
        self.fixed: list[tuple[str, str]] = []
        self.moving: list[tuple[str, str]] = []
        for joint in root.iter("joint"):
            pair = (joint.find("parent").get("link"), joint.find("child").get("link"))
            (self.fixed if joint.get("type") == "fixed" else self.moving).append(pair)
        self._frames = {name: self.model.getFrameId(name)
                        for pair in self.fixed + self.moving for name in pair}
        names = [self.model.names[i] for i in range(1, self.model.njoints)]
        self._from_sdk = permutation(SDK_JOINT_NAMES, names)
        types = typestore().types
        self._msg = types["tf2_msgs/msg/TFMessage"]
        self._stamped = types["geometry_msgs/msg/TransformStamped"]
        self._header = types["std_msgs/msg/Header"]
        self._transform = types["geometry_msgs/msg/Transform"]
        self._vector = types["geometry_msgs/msg/Vector3"]
        self._quaternion = types["geometry_msgs/msg/Quaternion"]
        self._tf_pieces: list[bytes] | None = None
        self._forward(np.zeros(NUM_MOTORS))

    def _forward(self, q_sdk: np.ndarray) -> None:
        self._pin.framesForwardKinematics(self.model, self.data,
                                          np.asarray(q_sdk, dtype=float)[self._from_sdk])

    def _stamped_transform(self, stamp: Any, parent: str, child: str, position: np.ndarray,
                           quaternion_wxyz: np.ndarray) -> Any:
        w, x, y, z = (float(c) for c in quaternion_wxyz)
        return self._stamped(
            header=self._header(stamp=stamp, frame_id=parent), child_frame_id=child,
            transform=self._transform(
                translation=self._vector(x=float(position[0]), y=float(position[1]),
                                         z=float(position[2])),
                rotation=self._quaternion(x=x, y=y, z=z, w=w)))

    def _relative_poses(self, pairs: list[tuple[str, str]]) -> list[tuple[np.ndarray,
                                                                         np.ndarray]]:
        """Each pair's child link in its parent: translation (m), quaternion (x y z w)."""
        placements = self.data.oMf
        out = []
        for parent, child in pairs:
            relative = placements[self._frames[parent]].actInv(placements[self._frames[child]])
            out.append((relative.translation, self._pin.Quaternion(relative.rotation).coeffs()))
        return out

    def _link_transforms(self, stamp: Any, pairs: list[tuple[str, str]]) -> list[Any]:
        return [self._stamped_transform(stamp, parent, child, translation,
                                        np.array([xyzw[3], xyzw[0], xyzw[1], xyzw[2]]))
                for (parent, child), (translation, xyzw) in zip(
                    pairs, self._relative_poses(pairs), strict=True)]

    def static_message(self, time_s: float) -> Any:
        """Return ``/tf_static``: every fixed joint of the URDF."""
        return self._msg(transforms=self._link_transforms(time_msg(time_s), self.fixed))

    def message(self, time_s: float, base_position_m: np.ndarray,
                base_quaternion_wxyz: np.ndarray, q_sdk_rad: np.ndarray) -> Any:
        """Return ``/tf`` at ``time_s``: ``world -> base`` and the 12 joints at ``q_sdk_rad``."""
        stamp = time_msg(time_s)
        self._forward(q_sdk_rad)
        transforms = [self._stamped_transform(stamp, interfaces.WORLD_FRAME,
                                              interfaces.BASE_FRAME, base_position_m,
                                              base_quaternion_wxyz)]
        return self._msg(transforms=transforms + self._link_transforms(stamp, self.moving))

    def message_cdr(self, time_s: float, base_position_m: np.ndarray,
                    base_quaternion_wxyz: np.ndarray, q_sdk_rad: np.ndarray) -> bytes:
        """Return :meth:`message`'s CDR bytes without building rosbags objects.

        A bag takes ``/tf`` 100 times a second, and rosbags' objects and serializer cost
        ~0.8 ms a message here: the frame names and the CDR padding are the same in every
        message (:func:`_tf_cdr_pieces`), so only the stamp and the numbers are packed. A
        test compares it with ``serialize(message(...))``.
        """
        if self._tf_pieces is None:
            self._tf_pieces = _tf_cdr_pieces(
                [(interfaces.WORLD_FRAME, interfaces.BASE_FRAME), *self.moving])
        ns = stamp_ns(time_s)
        stamp = _CDR_STAMP.pack(ns // 10**9, ns % 10**9)
        self._forward(q_sdk_rad)
        w, x, y, z = base_quaternion_wxyz
        values = [_CDR_POSE.pack(*base_position_m, x, y, z, w)]
        values += [_CDR_POSE.pack(*translation, *xyzw)
                   for translation, xyzw in self._relative_poses(self.moving)]
        pieces = self._tf_pieces
        parts = [_CDR_LITTLE_ENDIAN]
        for index, pose in enumerate(values):
            parts += (pieces[2 * index], stamp, pieces[2 * index + 1], pose)
        parts.append(pieces[-1])
        return b"".join(parts)


_CDR_LITTLE_ENDIAN = b"\x00\x01\x00\x00"
"""CDR's encapsulation header (little-endian), as rosbags writes it."""
_CDR_STAMP = struct.Struct("<iI")
"""``builtin_interfaces/Time``: sec, nanosec."""
_CDR_POSE = struct.Struct("<7d")
"""``geometry_msgs/Transform``: translation x y z, rotation x y z w."""


def _tf_cdr_pieces(pairs: list[tuple[str, str]]) -> list[bytes]:
    """The fixed bytes of a ``tf2_msgs/TFMessage`` of ``pairs`` (parent, child frame), in CDR.

    Returned: for each transform the bytes before its stamp and between its stamp and its
    pose, then the end; alignment counts from after the encapsulation header.
    """
    pieces: list[bytes] = []
    chunk = bytearray()
    position = 0

    def put(data: bytes, align: int) -> None:
        nonlocal position
        padding = -position % align
        chunk.extend(bytes(padding) + data)
        position += padding + len(data)

    def slot(size: int, align: int) -> None:
        nonlocal chunk, position
        put(b"", align)
        pieces.append(bytes(chunk))
        chunk = bytearray()
        position += size

    put(struct.pack("<I", len(pairs)), 4)
    for parent, child in pairs:
        slot(_CDR_STAMP.size, 4)
        for name in (parent, child):
            text = name.encode() + b"\x00"
            put(struct.pack("<I", len(text)) + text, 4)
        slot(_CDR_POSE.size, 8)
    pieces.append(bytes(chunk))
    return pieces


LOOP_TICK_PARTS: tuple[tuple[str, int], ...] = (
    ("present", 2),
    ("low_cmd", interfaces.LOW_CMD_LAYOUT.size),
    ("timing", interfaces.LOOP_TIMING_LAYOUT.size),
    ("low_state", interfaces.LOW_STATE_LAYOUT.size),
    ("tracker", interfaces.TRACKER_STATE_LAYOUT.size),
    ("base_pose", 7),
)
"""One loop tick as it is handed over: a float64 row (native byte order: both ends are one
machine) of, in order, whether the tracker state and the trunk's pose are present (1 / 0), the
values of ``/a1/loop/low_cmd``, ``/a1/loop/timing`` (whose ``new_state`` says whether the
LowState is present), ``/a1/loop/low_state`` and ``/a1/loop/tracker_state`` in their layouts,
and the trunk's position (m) and quaternion (w x y z) in ``world`` for ``/tf``; absent parts
are zeros. Packing concatenates the arrays' bytes (a few microseconds): the loop converts
nothing, and the writer only slices."""
LOOP_TICK: dict[str, slice] = {}
"""Each part's slice of a row (:data:`LOOP_TICK_PARTS`)."""
_offset = 0
for _name, _size in LOOP_TICK_PARTS:
    LOOP_TICK[_name] = slice(_offset, _offset + _size)
    _offset += _size
LOOP_TICK_BYTES = 8 * _offset
"""One packed tick's size."""
_FLOAT = struct.Struct("=d")
_FLOATS2 = struct.Struct("=2d")
_TIMING = struct.Struct(f"={interfaces.LOOP_TIMING_LAYOUT.size}d")
_TRACKER_SCALARS = struct.Struct(f"={interfaces.TRACKER_STATE_LAYOUT.size - 14}d")
"""The tracker state's scalars (``TrackerState.scalars``; then ``q`` and ``v``, 7 each)."""
_NO_LOW_STATE = bytes(8 * interfaces.LOW_STATE_LAYOUT.size)
_NO_TRACKER = bytes(8 * interfaces.TRACKER_STATE_LAYOUT.size)
_NO_POSE = bytes(8 * 7)


def pack_loop_tick(time_s: float, cmd: LowCmd, low_state: LowState | None,
                   tracker: interfaces.TrackerState | None, period_s: float, compute_s: float,
                   base_pose: tuple[np.ndarray, np.ndarray] | None = None) -> bytes:
    """Return one tick as a :data:`LOOP_TICK` row's bytes (copies: nothing aliased).

    ``low_state`` ``None``: none read (then no tracker state or pose either); ``tracker``
    ``None``: none built; ``base_pose``: the trunk's position (m) and quaternion (w x y z) in
    ``world``. ``time_s`` may be NaN before the first LowState (:meth:`LoopRecorder.record`
    stamps such a tick at the last robot time). The same values as :func:`low_cmd_values`,
    :func:`low_state_values` and ``TrackerState.to_array``, from the same parts.

    Raises:
        BagError: an array is not float64 of its size.
    """
    has_state = low_state is not None
    has_tracker = has_state and tracker is not None
    has_pose = has_state and base_pose is not None
    parts = [_FLOATS2.pack(has_tracker, has_pose), _FLOAT.pack(time_s)]
    parts += [array.tobytes() for array in _low_cmd_arrays(cmd)]
    parts.append(_TIMING.pack(time_s, period_s * 1e6, compute_s * 1e6, has_state))
    if has_state:
        parts.append(_FLOATS2.pack(time_s, low_state.tick))
        parts += [array.tobytes() for array in _low_state_arrays(low_state)]
    else:
        parts.append(_NO_LOW_STATE)
    if has_tracker:  # TrackerState.to_array's values, without building its array
        parts += (_TRACKER_SCALARS.pack(*tracker.scalars()), tracker.q.tobytes(),
                  tracker.v.tobytes())
    else:
        parts.append(_NO_TRACKER)
    parts.append(base_pose[0].tobytes() + base_pose[1].tobytes() if has_pose else _NO_POSE)
    data = b"".join(parts)
    if len(data) != LOOP_TICK_BYTES:
        raise BagError(f"a loop tick packs to {len(data)} bytes, not {LOOP_TICK_BYTES}: an "
                       "array of the LowCmd, LowState, tracker state or pose is not float64 "
                       "of its size")
    return data


class LoopRecorder:
    """The 1 kHz loop's topics into a :class:`BagWriter`, one record per tick.

    :meth:`record` puts a :func:`pack_loop_tick` row's LowCmd and timing, and with a LowState
    its LowState, undecimated tracker state, and ``/tf`` at
    :data:`~a1_robot.interfaces.TF_RATE_HZ` of robot time (serialized in the bag's writer
    thread); the harness calls :meth:`tick` (pack, then record), pd_node's writer process
    :meth:`record` with the rows the loop sent.
    """

    def __init__(self, bag: BagWriter, tf: TfBuilder | None = None) -> None:
        self.bag = bag
        self.tf = TfBuilder() if tf is None else tf
        self.ticks = 0
        """Ticks recorded (one LowCmd each)."""
        self._next_tf_s = -math.inf
        self._started = False
        self._last_time_s = 0.0

    @property
    def last_time_s(self) -> float:
        """The robot time of the last tick recorded (0 before the first)."""
        return self._last_time_s

    def start(self, time_s: float) -> None:
        """Put the static topics (``/robot_description``, ``/tf_static``) at ``time_s``."""
        self._started = True
        ns = stamp_ns(time_s)
        self.bag.put_message(interfaces.ROBOT_DESCRIPTION.name, ns, robot_description_message())
        self.bag.put_message(interfaces.TF_STATIC.name, ns, self.tf.static_message(time_s))

    def tick(self, time_s: float, cmd: LowCmd, low_state: LowState | None,
             tracker: interfaces.TrackerState | None, period_s: float, compute_s: float,
             base_pose: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        """Record one tick (the arguments as :func:`pack_loop_tick`'s)."""
        self.record(pack_loop_tick(time_s, cmd, low_state, tracker, period_s, compute_s,
                                   base_pose))

    def record(self, packed: bytes) -> None:
        """Record one :data:`LOOP_TICK` row (:func:`pack_loop_tick`'s bytes).

        Raises:
            BagError: not one row's bytes.
        """
        if len(packed) != LOOP_TICK_BYTES:
            raise BagError(f"a loop tick is {LOOP_TICK_BYTES} bytes, got {len(packed)}")
        row = np.frombuffer(packed, dtype=np.float64)
        time_s = float(row[LOOP_TICK["low_cmd"].start])
        if not math.isfinite(time_s):  # no robot time yet (before the first LowState)
            time_s = self._last_time_s
            row = row.copy()
            row[LOOP_TICK["low_cmd"].start] = row[LOOP_TICK["timing"].start] = time_s
        self._last_time_s = time_s
        if not self._started:
            self.start(time_s)
        ns = stamp_ns(time_s)
        bag = self.bag
        timing = row[LOOP_TICK["timing"]]
        bag.put_channels(interfaces.LOOP_LOW_CMD.name, ns, row[LOOP_TICK["low_cmd"]])
        bag.put_channels(interfaces.LOOP_TIMING.name, ns, timing)
        self.ticks += 1
        if timing[-1] == 0.0:  # new_state: no LowState this tick
            return
        low_state = row[LOOP_TICK["low_state"]]
        bag.put_channels(interfaces.LOOP_LOW_STATE.name, ns, low_state)
        has_tracker, has_pose = row[LOOP_TICK["present"]]
        if has_tracker:
            bag.put_channels(interfaces.LOOP_TRACKER_STATE.name, ns, row[LOOP_TICK["tracker"]])
        if has_pose and time_s >= self._next_tf_s:
            self._next_tf_s = time_s + 1.0 / interfaces.TF_RATE_HZ - 1e-6
            pose = row[LOOP_TICK["base_pose"]]
            bag.put_call(interfaces.TF.name, ns, self._tf_bytes, time_s, pose[:3], pose[3:],
                         low_state[2:2 + NUM_MOTORS])

    def _tf_bytes(self, time_s: float, position: np.ndarray, quaternion: np.ndarray,
                  q: np.ndarray) -> bytes:
        return self.tf.message_cdr(time_s, position, quaternion, q)
