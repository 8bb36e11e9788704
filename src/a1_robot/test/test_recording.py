"""The recording core: the fast array serializer, the loop's value layouts, the writer's counts."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from a1_robot import interfaces
from a1_robot.lowlevel import LowCmd, LowState
from a1_robot.recording import (
    LAYOUT_OF,
    BagError,
    BagWriter,
    ChannelSerializer,
    LoopRecorder,
    TfBuilder,
    low_cmd_from_values,
    low_cmd_values,
    low_state_from_values,
    low_state_values,
    serialize,
)


@pytest.mark.parametrize("topic", sorted(LAYOUT_OF))
def test_the_fast_serializer_gives_rosbags_bytes(topic):
    serializer = ChannelSerializer(LAYOUT_OF[topic])
    values = np.random.default_rng(0).normal(size=LAYOUT_OF[topic].size)
    assert serializer(values) == serialize(serializer.message(values))
    with pytest.raises(interfaces.ArrayLayoutError):
        serializer(values[:-1])


def test_low_cmd_and_low_state_values_round_trip():
    rng = np.random.default_rng(1)
    cmd = LowCmd()
    for name in ("q", "dq", "kp", "kd", "tau"):
        getattr(cmd, name)[:12] = rng.normal(size=12)
    values = low_cmd_values(0.25, cmd)
    assert values.shape == (interfaces.LOW_CMD_LAYOUT.size,)
    back = low_cmd_from_values(values)
    for name in ("q", "dq", "kp", "kd", "tau"):
        np.testing.assert_array_equal(getattr(back, name)[:12], getattr(cmd, name)[:12])
    state = LowState()
    state.tick = 12345000
    state.q[:12] = rng.normal(size=12)
    state.foot_force[:] = (10, 20, 30, 40)
    state.imu_quaternion[:] = (1.0, 0.0, 0.0, 0.0)
    values = low_state_values(0.5, state)
    assert values.shape == (interfaces.LOW_STATE_LAYOUT.size,)
    back = low_state_from_values(values)
    assert back.tick == state.tick
    np.testing.assert_array_equal(back.q[:12], state.q[:12])
    np.testing.assert_array_equal(back.foot_force, state.foot_force)


def test_the_writer_counts_every_message_and_refuses_an_existing_bag(tmp_path):
    bag = BagWriter(tmp_path / "bag")
    recorder = LoopRecorder(bag)
    for tick in range(50):
        recorder.tick(tick * 1e-3, LowCmd(), LowState() if tick % 2 else None, None, 1e-3,
                      2e-4, (np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])))
    counts = bag.close({"loop_ticks": str(recorder.ticks)})
    assert counts[interfaces.LOOP_LOW_CMD.name] == 50
    assert counts[interfaces.LOOP_LOW_STATE.name] == 25
    assert counts[interfaces.TF.name] == 5  # 100 Hz of robot time over 50 ms (ticks 1, 11, ...)
    meta = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())
    assert meta["rosbag2_bagfile_information"]["message_count"] == sum(counts.values())
    assert bag.close() == counts  # idempotent
    with pytest.raises(BagError, match="exists"):
        BagWriter(tmp_path / "bag")


def test_the_fast_tf_bytes_are_rosbags_bytes():
    rng = np.random.default_rng(5)
    tf = TfBuilder()
    quaternion = rng.normal(size=4)
    quaternion /= np.linalg.norm(quaternion)
    for time_s in (0.0, 1.25, 3601.000123):
        args = (time_s, rng.normal(size=3), quaternion, rng.uniform(-1.0, 1.0, size=12))
        assert tf.message_cdr(*args) == serialize(tf.message(*args))
