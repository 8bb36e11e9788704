"""Reading a bag back: a jump reference the nodes refused is skipped and reported, not fatal.

A graph bag records what the planner published, so it can hold a reference that pd_node and
mpc_node refused (here one with a NaN and one of 26 channels): the rest of the bag stays
readable (references, array topics), each refusal is counted with its time and reason and
reported in one line, and ``replay --mpc`` counts it among the references it could not use. An
array topic of another layout still refuses the whole bag.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from a1_jump_bringup.bag_data import BagReadError, read_bag
from a1_jump_bringup.headless_recorder import multi_array
from a1_robot import interfaces
from a1_robot.jump_reference import JumpReference
from a1_robot.recording import BagWriter, stamp_ns

TOPICS = (interfaces.JUMP_REFERENCE, interfaces.JUMP_TRACKER_STATE, interfaces.JUMP_MPC_TORQUE)
SAMPLES = 5


def _reference(jump_index: int) -> JumpReference:
    zeros = np.zeros((SAMPLES, 7))
    return JumpReference(jump_index, "periodic", 0.7, 1.0 + jump_index,
                         t=np.arange(SAMPLES) * 0.001, q=zeros, dq=zeros,
                         tau=zeros[:, :4], f=zeros[:, :4], contact=np.ones((SAMPLES, 2), bool))


def _with_nan_z(reference: JumpReference) -> tuple:
    dims, offset, data = reference.encode()
    data = data.copy()
    data[offset + interfaces.JUMP_REFERENCE_CHANNELS.index("z_m")] = np.nan
    return dims, offset, data


def _with_a_26th_channel(reference: JumpReference) -> tuple:
    dims, offset, data = reference.encode()
    wide = np.column_stack((reference.samples(), np.full(SAMPLES, np.nan)))
    channels = interfaces.JUMP_REFERENCE_CHANNELS.size + 1
    wider = [interfaces.MultiArrayDim(dims[0].label, SAMPLES, wide.size),
             interfaces.MultiArrayDim(dims[1].label, channels, channels)]
    return wider, offset, np.concatenate((data[:offset], wide.ravel()))


def _tracker_values(stamp_s: float) -> np.ndarray:
    """A tracker state the MPC does not solve on (no active reference)."""
    return interfaces.TrackerState(
        stamp_s, "active", True, "standing", 3, 0, -1, 0, "start", 0.0, 0.0, None, 0.0, False,
        True, True, np.zeros(7), np.zeros(7)).to_array()


def _bag(path: Path, tracker_layout: interfaces.ArrayLayout = interfaces.TRACKER_STATE_LAYOUT
         ) -> Path:
    """References at 1, 2, 3 and 4 s (the 2 s one with a NaN, the 3 s one 26 channels wide),
    tracker states at 1.5 and 2.5 s, one MPC correction at 1.6 s."""
    bag = BagWriter(path, TOPICS)
    messages = [
        (1.0, interfaces.JUMP_REFERENCE, _reference(0).encode()),
        (2.0, interfaces.JUMP_REFERENCE, _with_nan_z(_reference(1))),
        (3.0, interfaces.JUMP_REFERENCE, _with_a_26th_channel(_reference(2))),
        (4.0, interfaces.JUMP_REFERENCE, _reference(3).encode()),
        (1.6, interfaces.JUMP_MPC_TORQUE, interfaces.encode_channels(
            interfaces.MPC_TORQUE_LAYOUT,
            interfaces.MpcTorque(1.5, 0, np.ones(4)).to_array())),
    ]
    for stamp_s in (1.5, 2.5):
        values = _tracker_values(stamp_s)[:tracker_layout.size]
        messages.append((stamp_s, interfaces.JUMP_TRACKER_STATE,
                         interfaces.encode_channels(tracker_layout, values)))
    for time_s, topic, parts in sorted(messages, key=lambda item: item[0]):
        bag.put_message(topic.name, stamp_ns(time_s), multi_array(*parts))
    bag.close()
    return path


def test_a_refused_reference_is_skipped_counted_and_reported_and_the_rest_read(tmp_path,
                                                                                capsys):
    bag = _bag(tmp_path / "bag")
    lines: list[str] = []
    data = read_bag(bag, report=lines.append)
    assert [(t, r.jump_index) for t, r in data.references] == [(1.0, 0), (4.0, 3)]
    assert [t for t, _ in data.refused_references] == [2.0, 3.0]
    assert "q has a non-finite value at index [0, 1]" in data.refused_references[0][1]
    assert "dims[1] size 26" in data.refused_references[1][1]
    assert len(lines) == 1 and "2 /jump/reference message(s) refused and skipped" in lines[0]
    assert "at 2.000 s: reference q has a non-finite value" in lines[0]
    times, trackers = data.array(interfaces.JUMP_TRACKER_STATE)
    assert times.tolist() == [1.5, 2.5]
    assert trackers.shape == (2, interfaces.TRACKER_STATE_LAYOUT.size)
    read_bag(bag)  # by default the report goes to stderr
    assert "2 /jump/reference message(s) refused" in capsys.readouterr().err


def test_a_bag_without_refused_references_reports_nothing(tmp_path):
    bag = BagWriter(tmp_path / "bag", TOPICS)
    bag.put_message(interfaces.JUMP_REFERENCE.name, stamp_ns(1.0),
                    multi_array(*_reference(0).encode()))
    bag.close()
    lines: list[str] = []
    data = read_bag(tmp_path / "bag", report=lines.append)
    assert len(data.references) == 1 and data.refused_references == [] and lines == []


def test_an_array_topic_of_another_layout_still_refuses_the_bag(tmp_path):
    short = interfaces.ArrayLayout(interfaces.TRACKER_STATE_LAYOUT.channels[:-1])
    bag = _bag(tmp_path / "bag", tracker_layout=short)
    with pytest.raises(BagReadError, match="/jump/tracker_state"):
        read_bag(bag, report=lambda line: None)


def test_replay_mpc_counts_the_references_the_bag_refused(tmp_path):
    from a1_jump_bringup.replay_cli import replay_mpc

    report = replay_mpc(_bag(tmp_path / "bag"))
    assert report.references_refused == 2
    assert (report.recorded, report.matched) == (1, 0)
    assert "0 solves, 0 failed, 2 references refused" in report.format()
