"""A run's bag read back into arrays: what the plots and the replay need.

Reads with ``mcap-ros2-support`` (the decoder Foxglove's own Python tools use), so reading also
checks that the bag is readable by a tool other than its writer. Array topics are checked
against their :mod:`a1_robot.interfaces` layout by label: a bag of another layout is refused.
A ``/jump/reference`` that :meth:`JumpReference.decode` refuses is not: a graph bag records
what the planner published, also a reference the nodes refused, and the rest of the run is
still worth plotting and replaying; such references are skipped, counted and reported.
"""

from __future__ import annotations

import sys
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from a1_robot import interfaces
from a1_robot.interfaces import ArrayLayout, MultiArrayDim
from a1_robot.jump_reference import JumpReference, JumpReferenceError


class BagReadError(ValueError):
    """Not a readable bag of this project (the message says why)."""


ARRAY_LAYOUTS: dict[str, ArrayLayout] = {
    interfaces.LOOP_LOW_CMD.name: interfaces.LOW_CMD_LAYOUT,
    interfaces.LOOP_LOW_STATE.name: interfaces.LOW_STATE_LAYOUT,
    interfaces.LOOP_TRACKER_STATE.name: interfaces.TRACKER_STATE_LAYOUT,
    interfaces.LOOP_TIMING.name: interfaces.LOOP_TIMING_LAYOUT,
    interfaces.JUMP_TRACKER_STATE.name: interfaces.TRACKER_STATE_LAYOUT,
    interfaces.JUMP_MPC_TORQUE.name: interfaces.MPC_TORQUE_LAYOUT,
    interfaces.JUMP_PAYLOAD_ESTIMATE.name: interfaces.PAYLOAD_ESTIMATE_LAYOUT,
    interfaces.A1_CONTACTS.name: interfaces.A1_CONTACTS_LAYOUT,
}
"""The labelled one-sample array topics and their layouts."""


@dataclass
class BagData:
    """What a bag holds, by topic.

    Attributes:
        path: the bag's directory.
        metadata: ``metadata.yaml``'s ``rosbag2_bagfile_information``.
        arrays: per array topic (:data:`ARRAY_LAYOUTS`), ``(log time s (n,), values (n, C))``.
        references: each ``/jump/reference`` as ``(log time s, its jump reference)``.
        refused_references: each ``/jump/reference`` decoding refused, as ``(log time s, why)``
            (the nodes refused it too; not in ``references``).
        messages: every other topic's ``(log time s, decoded message)`` list.
    """

    path: Path
    metadata: dict
    arrays: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    references: list[tuple[float, JumpReference]] = field(default_factory=list)
    refused_references: list[tuple[float, str]] = field(default_factory=list)
    messages: dict[str, list[tuple[float, Any]]] = field(default_factory=dict)

    def array(self, topic: interfaces.Topic) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(times, values)`` of an array topic (empty if the bag has none)."""
        layout = ARRAY_LAYOUTS[topic.name]
        return self.arrays.get(topic.name, (np.zeros(0), np.zeros((0, layout.size))))

    def column(self, topic: interfaces.Topic, channel: str) -> np.ndarray:
        """Return one channel of an array topic."""
        return self.array(topic)[1][:, ARRAY_LAYOUTS[topic.name].index(channel)]

    def counts(self) -> dict[str, int]:
        """Return the messages read per topic."""
        out = {name: len(times) for name, (times, _) in self.arrays.items()}
        if self.references:
            out[interfaces.JUMP_REFERENCE.name] = len(self.references)
        out.update({name: len(items) for name, items in self.messages.items()})
        return out


def _dims(msg: Any) -> list[MultiArrayDim]:
    return [MultiArrayDim(d.label, int(d.size), int(d.stride)) for d in msg.layout.dim]


def bag_metadata(path: Path) -> dict:
    """Return the bag's ``metadata.yaml``'s ``rosbag2_bagfile_information``.

    Raises:
        BagReadError: no directory or no metadata.
    """
    meta_path = Path(path) / "metadata.yaml"
    if not meta_path.is_file():
        raise BagReadError(f"{path}: no metadata.yaml (not a rosbag2 bag, or not closed)")
    return yaml.safe_load(meta_path.read_text())["rosbag2_bagfile_information"]


def mcap_file(path: Path) -> Path:
    """Return the bag's ``.mcap`` file from its ``metadata.yaml``.

    Raises:
        BagReadError: no directory, no metadata, or not an MCAP bag.
    """
    info = bag_metadata(path)
    if info.get("storage_identifier") != "mcap":
        raise BagReadError(f"{path}: storage {info.get('storage_identifier')!r}, not mcap")
    return Path(path) / info["relative_file_paths"][0]


def _to_stderr(line: str) -> None:
    print(line, file=sys.stderr)


def read_bag(path: Path, topics: set[str] | None = None,
             report: Callable[[str], None] = _to_stderr) -> BagData:
    """Read a run's bag (every topic, or ``topics``).

    Refused jump references are skipped (:attr:`BagData.refused_references`) and reported in one
    line to ``report`` (default: stderr).

    Raises:
        BagReadError: see :func:`mcap_file`; an array topic of another layout.
    """
    file = mcap_file(path)
    data = BagData(Path(path), bag_metadata(path))
    rows: dict[str, list[tuple[float, np.ndarray]]] = defaultdict(list)
    messages: dict[str, list[tuple[float, Any]]] = defaultdict(list)
    with open(file, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, msg in reader.iter_decoded_messages(
                topics=sorted(topics) if topics else None, log_time_order=True):
            _add(data, rows, messages, channel.topic, message.log_time * 1e-9, msg, path)
    for name, items in rows.items():
        data.arrays[name] = (np.array([t for t, _ in items]), np.array([v for _, v in items]))
    data.messages = dict(messages)
    if data.refused_references:
        report(_refused_note(data))
    return data


def _refused_note(data: BagData) -> str:
    """One line saying how many references of ``data`` were refused, when and why."""
    each = "; ".join(f"at {time_s:.3f} s: {why}" for time_s, why in data.refused_references[:3])
    more = len(data.refused_references) - 3
    return (f"{data.path}: {len(data.refused_references)} {interfaces.JUMP_REFERENCE.name} "
            f"message(s) refused and skipped, as the nodes refused them ({each}"
            f"{f'; and {more} more' if more > 0 else ''})")


def _add(data: BagData, rows: dict, messages: dict, name: str, time_s: float, msg: Any,
         path: Path) -> None:
    """File one decoded message under its topic (arrays decoded by their layout)."""
    try:
        if name in ARRAY_LAYOUTS:
            rows[name].append((time_s, interfaces.decode_channels(
                ARRAY_LAYOUTS[name], _dims(msg), msg.layout.data_offset, msg.data)))
        elif name == interfaces.JUMP_REFERENCE.name:
            try:
                data.references.append((time_s, JumpReference.decode(
                    _dims(msg), msg.layout.data_offset, msg.data)))
            except JumpReferenceError as error:
                data.refused_references.append((time_s, str(error)))
        else:
            messages[name].append((time_s, msg))
    except interfaces.ArrayLayoutError as error:
        raise BagReadError(f"{path}: {name}: {error}") from None


def odometry_poses(data: BagData, topic: interfaces.Topic
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Return a nav_msgs/Odometry topic's poses, or ``None`` if the bag has none.

    ``(stamps (n,) s, positions (n, 3) m, quaternions (n, 4) w x y z)``, by header stamp
    (robot time: the log time of a subscribed topic is its arrival).
    """
    items = data.messages.get(topic.name, [])
    if not items:
        return None
    stamps, positions, quaternions = [], [], []
    for _, msg in items:
        pose = msg.pose.pose
        stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
        positions.append([pose.position.x, pose.position.y, pose.position.z])
        quaternions.append([pose.orientation.w, pose.orientation.x, pose.orientation.y,
                            pose.orientation.z])
    return np.array(stamps), np.array(positions), np.array(quaternions)
