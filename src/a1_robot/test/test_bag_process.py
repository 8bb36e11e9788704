"""pd_node's bag writer process: every tick and message written, a drop or a crash reported.

- A packed loop tick records exactly the values of each loop topic (the layouts' functions).
- A burst of ticks and messages, put faster than the child writes them, is written completely:
  every count equals what was put, and the LowState ticks advance 1000 us each (no gap).
- A writer process killed mid-run makes ``close`` fail, naming the loss.
- A parent killed mid-run (SIGKILL) still leaves a complete bag, ``metadata.yaml`` included,
  with every tick it handed over.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader

from a1_robot import interfaces
from a1_robot.bag_process import BagProcess
from a1_robot.lowlevel import LowCmd, LowState
from a1_robot.recording import (
    BagError,
    LoopRecorder,
    TfBuilder,
    low_cmd_values,
    low_state_values,
    pack_loop_tick,
)
from a1_robot.testing import process_ended, wait_until


def _tracker(stamp_s: float, rng: np.random.Generator) -> interfaces.TrackerState:
    return interfaces.TrackerState(
        stamp_s, "active", True, "jumping", 3, 1, 2, 1, "periodic", 0.5, 0.12, 0.3, 0.01, True,
        False, True, rng.normal(size=7), rng.normal(size=7))


def _state(tick_us: int, rng: np.random.Generator) -> LowState:
    state = LowState()
    state.tick = tick_us
    for name in ("q", "dq", "tau_est", "imu_gyroscope", "imu_accelerometer", "imu_rpy"):
        getattr(state, name)[:] = rng.normal(size=getattr(state, name).shape)
    state.imu_quaternion[:] = (0.9, 0.1, 0.3, 0.3)
    state.foot_force[:] = (5, 60, -3, 31)
    return state


class _CapturingBag:
    """What LoopRecorder puts, without serializing."""

    def __init__(self) -> None:
        self.channels: dict[str, list[tuple[int, np.ndarray]]] = {}
        self.calls: dict[str, list[tuple]] = {}

    def put_channels(self, topic: str, time_ns: int, values: np.ndarray) -> None:
        self.channels.setdefault(topic, []).append((time_ns, np.array(values)))

    def put_call(self, topic: str, time_ns: int, make, *args) -> None:
        self.calls.setdefault(topic, []).append((time_ns, *args))

    def put_message(self, topic: str, time_ns: int, msg) -> None:
        self.calls.setdefault(topic, []).append((time_ns, msg))


def test_a_packed_tick_records_each_loop_topics_values():
    rng = np.random.default_rng(3)
    cmd = LowCmd()
    for name in ("q", "dq", "kp", "kd", "tau"):
        getattr(cmd, name)[:] = rng.normal(size=20)
    state, tracker = _state(7000, rng), _tracker(0.007, rng)
    pose = (rng.normal(size=3), np.array([0.5, 0.5, 0.5, 0.5]))
    bag = _CapturingBag()
    recorder = LoopRecorder(bag, TfBuilder())
    recorder.tick(float("nan"), cmd, None, None, float("nan"), 1e-4)  # before any LowState
    recorder.tick(0.007, cmd, state, tracker, 1.1e-3, 2.5e-4, pose)
    (ns0, cmd0), (ns1, cmd1) = bag.channels[interfaces.LOOP_LOW_CMD.name]
    assert ns0 == 0 and ns1 == 7_000_000
    np.testing.assert_array_equal(cmd0, low_cmd_values(0.0, cmd))
    np.testing.assert_array_equal(cmd1, low_cmd_values(0.007, cmd))
    [(_, low_state)] = bag.channels[interfaces.LOOP_LOW_STATE.name]
    np.testing.assert_array_equal(low_state, low_state_values(0.007, state))
    [(_, tracked)] = bag.channels[interfaces.LOOP_TRACKER_STATE.name]
    np.testing.assert_array_equal(tracked, tracker.to_array())
    timing = [values for _, values in bag.channels[interfaces.LOOP_TIMING.name]]
    np.testing.assert_array_equal(timing[0][[0, 2, 3]], [0.0, 100.0, 0.0])
    np.testing.assert_allclose(timing[1], [0.007, 1100.0, 250.0, 1.0])
    [(_, time_s, position, quaternion, q)] = bag.calls[interfaces.TF.name]
    assert time_s == 0.007
    np.testing.assert_array_equal(position, pose[0])
    np.testing.assert_array_equal(quaternion, pose[1])
    np.testing.assert_array_equal(q, state.q[:12])
    assert recorder.ticks == 2


def test_a_tick_with_an_array_of_another_size_or_dtype_is_refused():
    cmd = LowCmd()
    cmd.tau = np.zeros(8)
    with pytest.raises(BagError, match="packs to"):
        pack_loop_tick(0.0, cmd, None, None, 1e-3, 1e-4)
    cmd = LowCmd()
    cmd.q = cmd.q.astype(np.float32)
    with pytest.raises(BagError, match="float64"):
        pack_loop_tick(0.0, cmd, None, None, 1e-3, 1e-4)


def _read_counts(bag: Path) -> tuple[Counter, dict, list[float]]:
    """Each topic's messages in the .mcap, the metadata, and the LowStates' ticks (us)."""
    from mcap_ros2.decoder import DecoderFactory

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts: Counter = Counter()
    ticks: list[float] = []
    with open(bag / meta["relative_file_paths"][0], "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, _, decoded in reader.iter_decoded_messages():
            counts[channel.topic] += 1
            if channel.topic == interfaces.LOOP_LOW_STATE.name:
                ticks.append(float(decoded.data[1]))
    return counts, meta, ticks


TICKS = 6000


def test_a_burst_is_written_completely_and_the_counts_say_so(tmp_path):
    """Fails if a sample is dropped anywhere between the loop and the file."""
    rng = np.random.default_rng(4)
    bag = BagProcess(tmp_path / "bag", custom_data={"recorded_by": "test"})
    os.kill(bag.writer_pid, signal.SIGINT)  # a terminal's Ctrl-C: ignored, the parent decides
    cmd, pose = LowCmd(), (np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
    clock = bytes.fromhex("00010000") + bytes(8)
    start = time.perf_counter()
    for tick in range(TICKS):  # as fast as it goes: far faster than the child writes
        state = _state(1000 * (tick + 1), rng)
        bag.put_loop_tick(pack_loop_tick((tick + 1) * 1e-3, cmd, state,
                                         _tracker((tick + 1) * 1e-3, rng), 1e-3, 2e-4, pose))
        bag.put_bytes(interfaces.CLOCK.name, tick * 1_000_000, clock)
    put_s = time.perf_counter() - start
    counts = bag.close({"loop_ticks": str(TICKS)})
    assert bag.close() == counts  # idempotent
    read, meta, ticks = _read_counts(tmp_path / "bag")
    assert dict(read) == counts
    for topic in (interfaces.LOOP_LOW_CMD, interfaces.LOOP_LOW_STATE, interfaces.LOOP_TIMING,
                  interfaces.LOOP_TRACKER_STATE, interfaces.CLOCK):
        assert read[topic.name] == TICKS, (topic.name, read[topic.name], put_s)
    assert read[interfaces.TF.name] == TICKS // 10  # 100 Hz of robot time
    np.testing.assert_array_equal(np.diff(ticks), 1000.0)
    custom = meta["custom_data"]
    assert custom["loop_ticks_sent"] == custom["loop_ticks_received"] == str(TICKS)
    assert custom["sent"] == f"{interfaces.CLOCK.name}={TICKS}"
    assert custom["recorded_by"] == "test" and "problem" not in custom


def test_a_writer_process_that_dies_makes_close_fail(tmp_path):
    bag = BagProcess(tmp_path / "bag")
    cmd = LowCmd()
    for tick in range(100):
        bag.put_loop_tick(pack_loop_tick(tick * 1e-3, cmd, None, None, 1e-3, 2e-4))
    os.kill(bag.writer_pid, signal.SIGKILL)
    wait_until(lambda: process_ended(bag.writer_pid), "the writer to die", timeout_s=10.0)
    for tick in range(100, 200):
        bag.put_loop_tick(pack_loop_tick(tick * 1e-3, cmd, None, None, 1e-3, 2e-4))
    with pytest.raises(BagError, match=r"stopped reading|without a report"):
        bag.close()


def test_an_existing_directory_is_refused(tmp_path):
    (tmp_path / "bag").mkdir()
    with pytest.raises(BagError, match="cannot create the bag"):
        BagProcess(tmp_path / "bag")


CRASHING_PRODUCER = textwrap.dedent("""
    import os, signal, sys, time
    import numpy as np
    from a1_robot.bag_process import SEND_PERIOD_S, BagProcess
    from a1_robot.lowlevel import LowCmd, LowState
    from a1_robot.recording import pack_loop_tick
    bag = BagProcess(sys.argv[1])
    cmd, state = LowCmd(), LowState()
    for tick in range(int(sys.argv[2])):
        state.tick = 1000 * (tick + 1)
        bag.put_loop_tick(pack_loop_tick((tick + 1) * 1e-3, cmd, state, None, 1e-3, 2e-4))
    while bag.backlog():
        bag.hand_over()
        time.sleep(SEND_PERIOD_S)
    os.kill(os.getpid(), signal.SIGKILL)
""")


def test_a_producer_killed_mid_run_leaves_a_complete_bag(tmp_path):
    bag = tmp_path / "bag"
    producer = subprocess.run([sys.executable, "-c", CRASHING_PRODUCER, str(bag), "2500"],
                              capture_output=True, text=True, timeout=120)
    assert producer.returncode == -signal.SIGKILL, producer.stderr
    wait_until((bag / "metadata.yaml").is_file, "the orphaned writer's metadata.yaml",
               timeout_s=60.0)
    read, meta, ticks = _read_counts(bag)
    assert read[interfaces.LOOP_LOW_CMD.name] == 2500
    assert read[interfaces.LOOP_LOW_STATE.name] == 2500
    np.testing.assert_array_equal(np.diff(ticks), 1000.0)
    assert "without a close" in meta["custom_data"]["closed_by"]
    assert meta["message_count"] == sum(read.values())


def test_subscribed_messages_are_logged_at_the_newest_tick_before_their_arrival(tmp_path):
    import io

    from a1_robot.bag_process import HEADER, LOOP_TICK, Arrivals, run_child
    from a1_robot.recording import all_recorded_topics

    cmd, state = LowCmd(), LowState()
    stream = io.BytesIO()
    for tick, packed_ns in enumerate((1000, 2000, 3000)):  # CLOCK_MONOTONIC when packed
        state.tick = 1000 * (tick + 1)
        packed = pack_loop_tick((tick + 1) * 1e-3, cmd, state, None, 1e-3, 2e-4)
        stream.write(HEADER.pack(LOOP_TICK, 0, packed_ns, len(packed)) + packed)
    stream.seek(0)
    arrivals = Arrivals()
    clock = bytes.fromhex("00010000") + bytes(8)
    for arrival_ns in (500, 1500, 1999, 2000, 2500, 9999):
        arrivals.put_bytes(interfaces.CLOCK.name, arrival_ns, clock)
    spec = {"path": str(tmp_path / "bag"), "topics": [t.name for t in all_recorded_topics()],
            "subscribe": [interfaces.CLOCK.name]}
    assert run_child(spec, stream, arrivals) == 0  # the input's end without a close: complete
    meta = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())
    assert meta["rosbag2_bagfile_information"]["custom_data"]["subscribed_messages"] == "6"
    with open(next((tmp_path / "bag").glob("*.mcap")), "rb") as file:
        log_ms = [m.log_time / 1e6 for _, _, m in
                  make_reader(file).iter_messages(topics=[interfaces.CLOCK.name])]
    # before the first tick: the first's time; then the newest tick packed before the arrival
    assert sorted(log_ms) == [1.0, 1.0, 1.0, 2.0, 2.0, 3.0]
    arrivals.put_bytes(interfaces.CLOCK.name, 10_000, clock)  # after the end: not recorded
    assert arrivals.take_before(None) == []
