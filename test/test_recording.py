"""Every run recorded: the bag pd_node writes, read back with mcap-ros2-support; replay --mpc.

- pd_node against the fake robot of ``test_pd_node`` (which decodes every LowCmd on the wire),
  stopped by SIGINT or SIGTERM mid-run: the bag is complete (``metadata.yaml`` written, its
  counts those of the ``.mcap``), one LowCmd per loop tick, each equal to the command the robot
  received (the controller's output as sent), one LowState per state the loop read.
- pd_node killed (SIGKILL) mid-run: its bag's writer process still closes the bag, with every
  tick up to the last few milliseconds, in order; a gap in its LowStates only where the client
  kept the newest of several answers that arrived within one tick (bounded).
- A short graph run (``a1-jump run``, the four processes) records every graph topic and the loop.
- ``a1-jump plot BAG --video`` renders an MP4 of a fresh headless bag (one frame per 1/30 s of
  robot time) where an offscreen GL exists, and says so (exit 3) where none does.
- ``a1-jump replay --mpc`` reproduces a fresh headless bag's corrections and fails after a
  deliberate change of an MPC weight; a longer run (more references than the MPC runner keeps)
  with failed solves replays bit for bit, and a correction with no counterpart either way fails.
- ``a1-jump replay BAG --rate R --topics ...`` republishes a fresh headless bag over DDS: an
  rclpy subscriber in this process (the test's private loopback domain) receives every recorded
  message of each topic, byte for byte, at the recorded stamps scaled by ``1 / R``, ``/clock``
  included; ``/tf`` is said to be left out.
"""

from __future__ import annotations

import importlib.util
import io
import signal
import subprocess
import sys
import threading
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import scipy.stats
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from a1_jump_bringup.bag_data import read_bag
from a1_jump_bringup.run_cli import GraphRun
from a1_robot import interfaces
from a1_robot.course import load_course
from a1_robot.lowlevel import decode_lowcmd, encode_lowcmd
from a1_robot.recording import low_cmd_from_values
from a1_robot.testing import poll_until, wait_until

pytestmark = pytest.mark.integration


def _load_pd_node_tests():
    """test_pd_node's fake robot and helpers (test modules are not a package here)."""
    spec = importlib.util.spec_from_file_location("pd_node_tests",
                                                  Path(__file__).with_name("test_pd_node.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_pd = _load_pd_node_tests()
fake_robot, ros_client = _pd.fake_robot, _pd.ros_client
start_pd_node, PD_DEADLINE_S = _pd.start_pd_node, _pd.DEADLINE_S

REPO = Path(__file__).resolve().parents[1]
SHUTDOWN_DAMPING_TICKS = 20
"""pd_node's damping commands after its loop ends (not loop ticks, so not recorded)."""


def read_counts(bag: Path) -> tuple[Counter, dict]:
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    with open(bag / meta["relative_file_paths"][0], "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        counts = Counter(channel.topic for _, channel, _, _ in reader.iter_decoded_messages())
    return counts, meta


def start_recording_pd_node(node_runner, tmp_path, fake_robot, ros_client, bag: Path,
                            commands: int):
    """Start pd_node armed and recording into ``bag``; return once it has sent ``commands``."""
    pd = start_pd_node(node_runner, tmp_path, fake_robot.port, "-p", "arm_on_start:=true",
                       "-p", f"record_path:={bag}")
    wait_until(lambda: ros_client.pd().get("mode") == "active", "pd_node active",
               PD_DEADLINE_S, watch=[pd])
    wait_until(lambda: len(fake_robot.commands) > commands, f"{commands} commands",
               PD_DEADLINE_S, watch=[pd])
    return pd


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_pd_node_records_every_tick_and_a_signal_leaves_a_complete_bag(
    node_runner, tmp_path, fake_robot, ros_client, signum
):
    bag = tmp_path / "bag"
    # 3 s of loop: /diagnostics is published once a second and reaches the bag through its writer
    # process's own subscription, which matches pd_node's publisher only after DDS discovery (with
    # 1.5 s the bag held no /diagnostics in 5 of 8 runs on a loaded machine)
    pd = start_recording_pd_node(node_runner, tmp_path, fake_robot, ros_client, bag, 3000)
    pd.process.send_signal(signum)
    assert pd.process.wait(timeout=30) == 0, pd.output()
    assert "Traceback" not in pd.output(), pd.output()

    counts, meta = read_counts(bag)
    assert meta["message_count"] == sum(counts.values())
    listed = {t["topic_metadata"]["name"]: t["message_count"]
              for t in meta["topics_with_message_count"]}
    assert {name: listed[name] for name in counts} == dict(counts)
    ticks = int(meta["custom_data"]["loop_ticks"])
    assert ticks > 1500
    assert counts[interfaces.LOOP_LOW_CMD.name] == ticks
    assert counts[interfaces.LOOP_TIMING.name] == ticks
    for topic in (interfaces.ROBOT_DESCRIPTION, interfaces.TF_STATIC, interfaces.DIAGNOSTICS,
                  interfaces.TF, interfaces.A1_ODOM, interfaces.JOINT_STATES,
                  interfaces.JUMP_TRACKER_STATE):
        assert counts[topic.name] > 0, topic.name

    data = read_bag(bag)
    _, cmds = data.array(interfaces.LOOP_LOW_CMD)
    # every command the robot received came from a recorded tick, in order: the first LowCmd
    # (and every other) is what the controller computed and sent
    assert len(fake_robot.commands) == ticks + SHUTDOWN_DAMPING_TICKS, (
        len(fake_robot.commands), ticks, dict(counts))
    # (the bag holds the values the loop computed; the wire quantizes torques and gains, so
    # each recorded command, encoded, is exactly the frame the robot decoded)
    for recorded, sent in zip(cmds, fake_robot.commands, strict=False):
        cmd = decode_lowcmd(encode_lowcmd(low_cmd_from_values(recorded)))
        for name in ("q", "dq", "kp", "kd", "tau"):
            np.testing.assert_array_equal(getattr(cmd, name)[:12], getattr(sent, name)[:12],
                                          err_msg=name)
    assert not np.array_equal(cmds[0], cmds[-1])  # damping first, then the stance PD
    # one LowState per state the loop read, none lost: the fake robot's ticks advance 1000 us
    # each. A tick whose answer came late has none (new_state 0; the next tick reads it): that
    # is the fake robot's thread starved on a loaded machine, 6-11 of ~3000 ticks seen, not a loss
    tick_us = data.column(interfaces.LOOP_LOW_STATE, "tick_us")
    new_state = data.column(interfaces.LOOP_TIMING, "new_state")
    assert len(tick_us) == int(new_state.sum()), (len(tick_us), int(new_state.sum()))
    assert len(tick_us) >= 0.99 * ticks, (len(tick_us), ticks)
    assert_low_states_in_order(tick_us, ticks)


CRASH_LOSS_TICKS = 50
"""Ticks a killed pd_node may not have handed to its bag's writer process: its sender hands
the queue over every 5 ms (5 ticks); the rest is margin for a loaded machine."""
SUPERSEDED_FRACTION = 0.01
"""Answers the loop may never read, as a fraction of its ticks: when the fake robot's thread is
starved, several answers arrive within one tick and the client keeps the newest (the others
counted as ``superseded``, never handed to the loop, so never recorded). Seen once: a gap of 6
in ~1500 ticks, pd_node's ``udp_superseded`` 6, in the fresh-clone CI run at 1643108."""


def assert_low_states_in_order(tick_us: np.ndarray, ticks: int) -> None:
    """Each recorded LowState once, in order, and the answers the loop never read within bound.

    The fake robot's tick counts its answers (1000 us each): a step of 1000 is the next answer,
    a larger one answers the client superseded.
    """
    steps = np.diff(tick_us)
    assert np.all(steps >= 1000.0) and np.all(steps % 1000.0 == 0.0), np.unique(steps)
    never_read = int((steps / 1000.0 - 1.0).sum())
    assert never_read <= SUPERSEDED_FRACTION * ticks, (never_read, ticks, np.unique(steps))


def test_a_killed_pd_node_leaves_a_complete_bag_of_every_tick_it_handed_over(
    node_runner, tmp_path, fake_robot, ros_client
):
    bag = tmp_path / "bag"
    pd = start_recording_pd_node(node_runner, tmp_path, fake_robot, ros_client, bag, 1500)
    pd.process.kill()  # no handler runs: the bag's writer process sees its input end
    pd.process.wait(timeout=10)
    sent = len(fake_robot.commands)
    wait_until(lambda: (bag / "metadata.yaml").is_file(), "metadata.yaml after the kill",
               PD_DEADLINE_S)
    counts, meta = read_counts(bag)
    assert "without a close" in meta["custom_data"]["closed_by"], meta["custom_data"]
    assert meta["message_count"] == sum(counts.values())
    data = read_bag(bag)
    _, cmds = data.array(interfaces.LOOP_LOW_CMD)
    assert sent - CRASH_LOSS_TICKS <= len(cmds) <= sent, (len(cmds), sent)
    for recorded, received in zip(cmds, fake_robot.commands, strict=False):
        cmd = decode_lowcmd(encode_lowcmd(low_cmd_from_values(recorded)))
        np.testing.assert_array_equal(cmd.tau[:12], received.tau[:12])
        np.testing.assert_array_equal(cmd.kp[:12], received.kp[:12])
    assert_low_states_in_order(data.column(interfaces.LOOP_LOW_STATE, "tick_us"), len(cmds))


def test_a_short_graph_run_records_every_topic_and_the_loop(tmp_path, ros_env):
    course_path = tmp_path / "one_jump.yaml"
    case1 = yaml.safe_load((REPO / "config" / "courses" / "case1.yaml").read_text())
    course_path.write_text(yaml.safe_dump({"distances_m": case1["distances_m"][:1]}))
    bag = tmp_path / "bag"
    out = io.StringIO()
    run = GraphRun(load_course(course_path), use_mpc=True, state="estimator",
                   log_dir=tmp_path / "graph", out=out, bag=bag)
    summary = run.run()
    log = (tmp_path / "graph" / "graph.log").read_text()
    assert summary["bag"] == str(bag), (out.getvalue(), log[-3000:])
    counts, meta = read_counts(bag)
    recorded = {t.name for t in interfaces.ALL_TOPICS + interfaces.BAG_ONLY_TOPICS}
    # every graph topic but the estop (nobody pressed it) and the ground-truth comparison mode's
    missing = recorded - set(counts) - {interfaces.A1_ESTOP.name}
    assert not missing, (missing, counts)
    ticks = int(meta["custom_data"]["loop_ticks"])
    assert counts[interfaces.LOOP_LOW_CMD.name] == ticks
    data = read_bag(bag)
    tick_us = data.column(interfaces.LOOP_LOW_STATE, "tick_us")
    # lockstep: one physics step per command, one answer per step, each recorded
    assert np.all(np.diff(tick_us) >= 1000.0)
    assert counts[interfaces.LOOP_LOW_STATE.name] >= ticks - 50
    tracker_t, _ = data.array(interfaces.LOOP_TRACKER_STATE)
    assert len(tracker_t) == counts[interfaces.LOOP_LOW_STATE.name]


@pytest.fixture(scope="module")
def headless_bag(tmp_path_factory) -> Path:
    """A fresh bag of a one-jump headless run of the current code."""
    from a1_jump_bringup.cli import main

    directory = tmp_path_factory.mktemp("headless")
    course_path = directory / "one_jump.yaml"
    case1 = yaml.safe_load((REPO / "config" / "courses" / "case1.yaml").read_text())
    course_path.write_text(yaml.safe_dump({"distances_m": case1["distances_m"][:1]}))
    bag = directory / "bag"
    status = main(["run", "--headless", "--course", str(course_path), "--record", str(bag),
                   "--no-plot"])
    assert status == 0
    return bag


def changed_mpc_config(tmp_path: Path, change: Callable[[dict], None]) -> Path:
    """``config/mpc_node.yaml`` after ``change(its ros__parameters)``, written to ``tmp_path``."""
    settings = yaml.safe_load((REPO / "config" / "mpc_node.yaml").read_text())
    change(settings["mpc_node"]["ros__parameters"])
    path = tmp_path / "mpc_node.yaml"
    path.write_text(yaml.safe_dump(settings))
    return path


def test_replay_mpc_passes_on_a_fresh_bag_and_fails_after_an_mpc_weight_change(
    headless_bag, tmp_path
):
    from a1_jump_bringup.cli import main

    assert main(["replay", str(headless_bag), "--mpc"]) == 0
    changed = changed_mpc_config(
        tmp_path, lambda params: params.update(force_weight=2.0 * params["force_weight"]))
    assert main(["replay", str(headless_bag), "--mpc", "--mpc-config", str(changed)]) == 1


def test_replay_mpc_reproduces_a_longer_run_with_failed_solves_exactly_and_no_more(
    headless_bag, tmp_path
):
    """More references than the MPC runner keeps, and solves that publish nothing.

    ``REFERENCES_KEPT`` jumps are one reference more than :class:`MpcRunner` keeps prepared: the
    replay must add them as the run did, in the recorded order between the tracker states, not
    all first. 40 OSQP iterations make some solves fail (no correction; the warm start is
    forgotten), which the replay must repeat: it steps the MPC on every tracker state the
    harness stepped it on, not only on those of the recorded corrections. A headless replay
    is then bit-identical (same inputs, same order, the same lifted wall-time cap).
    """
    from a1_jump_bringup.cli import main
    from a1_jump_bringup.harness import HarnessSettings, LockstepHarness, summary_of
    from a1_jump_bringup.headless_recorder import HeadlessRecorder
    from a1_jump_bringup.replay_cli import replay_mpc
    from a1_robot.config_paths import data_dir
    from a1_robot.course import course_from_mapping
    from a1_robot.recording import BagWriter
    from jump_mpc.mpc_runner import REFERENCES_KEPT
    from jump_mpc.mpc_settings import load_mpc_settings
    from jump_planner.gait_library import GaitLibrary

    capped = changed_mpc_config(tmp_path, lambda params: params["osqp"].update(max_iter=40))
    case1 = yaml.safe_load((REPO / "config" / "courses" / "case1.yaml").read_text())
    course = course_from_mapping({"distances_m": case1["distances_m"][:REFERENCES_KEPT]},
                                 "test", "short_case1")
    harness = LockstepHarness(course, HarnessSettings.from_config(use_mpc=True),
                              GaitLibrary.load(data_dir("gaits", "jump_planner", "*.npz")),
                              mpc_settings=load_mpc_settings(capped))
    bag = tmp_path / "bag"
    recorder = HeadlessRecorder(BagWriter(bag))
    result = harness.run(recorder=recorder)
    recorder.finish(summary_of(result))
    counters = harness.runner.counters
    assert 0 < counters.failures < counters.solves  # the case this test is about
    assert counters.references == REFERENCES_KEPT + 1

    report = replay_mpc(bag, capped)
    published = counters.solves - counters.failures
    assert (report.recorded, report.matched) == (published, published), report.format()
    assert np.all(report.max_abs_nm == 0.0), report.format()
    assert (report.unrecorded, report.failed) == (0, counters.failures)
    assert main(["replay", str(bag), "--mpc", "--mpc-config", str(capped)]) == 0
    # with the file's 2000 iterations the run's failed solves succeed: corrections the bag
    # does not have, so the replay fails
    assert replay_mpc(bag).unrecorded == counters.failures
    assert main(["replay", str(bag), "--mpc"]) == 1
    # and the other way: recorded corrections whose solve now fails have no counterpart
    capped_on_default = replay_mpc(headless_bag, capped)
    assert capped_on_default.matched < capped_on_default.recorded, capped_on_default.format()
    assert main(["replay", str(headless_bag), "--mpc", "--mpc-config", str(capped)]) == 1


def test_plot_writes_every_figure_of_a_headless_bag(headless_bag, tmp_path):
    from a1_jump_bringup.bag_plot import plot_bag

    written = plot_bag(headless_bag, tmp_path / "plots")
    assert sorted(p.name for p in written) == sorted([
        "com_path.png", "pitch.png", "torques.png", "grf.png", "estimator.png",
        "loop_period.png"])
    assert all(p.stat().st_size > 10_000 for p in written)


def test_plot_video_renders_an_mp4_of_the_run_from_the_bag(headless_bag, tmp_path,
                                                          monkeypatch):
    import imageio_ffmpeg

    from a1_jump_bringup.bag_video import offscreen_gl, video_track

    monkeypatch.delenv("MUJOCO_GL", raising=False)
    if offscreen_gl()[0] is None:
        pytest.skip(f"missing dependency: no offscreen OpenGL (EGL or OSMesa): {offscreen_gl()}")
    out = tmp_path / "plots"
    plot = subprocess.run([str(Path(sys.prefix) / "bin" / "a1-jump"), "plot", str(headless_bag),
                           "--video", "--out", str(out)], capture_output=True, text=True,
                          timeout=600, cwd=tmp_path)
    assert plot.returncode == 0, plot.stderr
    expected = len(video_track(read_bag(headless_bag)).times_s)
    assert f"run.mp4 ({expected} frames)" in plot.stdout, plot.stdout
    reader = imageio_ffmpeg.read_frames(str(out / "run.mp4"))
    width, height = next(reader)["size"]
    frames = [np.frombuffer(f, dtype=np.uint8).reshape(height, width, 3) for f in reader]
    assert len(frames) == expected
    # the robot moves: the first frame (standing) and one in the flight differ
    assert np.abs(frames[0].astype(int) - frames[len(frames) // 2]).mean() > 1.0


def test_plot_video_without_an_offscreen_gl_says_so_and_exits_3(headless_bag, tmp_path,
                                                                monkeypatch, capsys):
    from a1_jump_bringup.cli import main

    monkeypatch.setenv("MUJOCO_GL", "not-a-gl")
    status = main(["plot", str(headless_bag), "--video", "--out", str(tmp_path / "plots")])
    err = capsys.readouterr().err
    assert status == 3, err
    assert "no offscreen OpenGL here (MUJOCO_GL=not-a-gl:" in err, err
    assert (tmp_path / "plots" / "com_path.png").is_file()  # the PNGs all the same
    assert not (tmp_path / "plots" / "run.mp4").exists()


def test_a_headless_bag_has_the_graph_topics_names_and_types(headless_bag):
    counts, meta = read_counts(headless_bag)
    types = {t["topic_metadata"]["name"]: t["topic_metadata"]["type"]
             for t in meta["topics_with_message_count"]}
    for topic in interfaces.ALL_TOPICS + interfaces.BAG_ONLY_TOPICS:
        assert types[topic.name] == topic.msg_type
    ticks = int(meta["custom_data"]["loop_ticks"])
    assert counts[interfaces.LOOP_LOW_CMD.name] == ticks
    for topic in (interfaces.JUMP_REFERENCE, interfaces.JUMP_MPC_TORQUE, interfaces.CLOCK,
                  interfaces.GROUND_TRUTH_ODOM, interfaces.TERRAIN_STONES, interfaces.TF,
                  interfaces.A1_ODOM, interfaces.A1_CONTACTS, interfaces.JOINT_STATES):
        assert counts[topic.name] > 0, topic.name


REPLAY_RATE = 2.0
REPLAY_TOPICS = (interfaces.JUMP_TRACKER_STATE, interfaces.GROUND_TRUTH_ODOM, interfaces.CLOCK,
                 interfaces.JUMP_REFERENCE)
"""A best-effort 200 Hz stream, a reliable 200 Hz stream, the clock and a latched topic."""


def recorded_messages(bag: Path, topics: set[str]) -> dict[str, list[tuple[float, bytes]]]:
    """Each topic's ``(log time [s], CDR bytes)`` in log-time order, as replay reads them."""
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    out: dict[str, list[tuple[float, bytes]]] = {name: [] for name in topics}
    with open(bag / meta["relative_file_paths"][0], "rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages(topics=sorted(topics)):
            out[channel.topic].append((message.log_time * 1e-9, bytes(message.data)))
    return out


def test_replay_republishes_a_bag_over_dds_with_its_timing_and_clock(
    headless_bag, node_runner, ros_domain_id, tmp_path
):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile

    from a1_robot.ros.qos import qos_profile
    from a1_robot.ros.topics import message_class

    recorded = recorded_messages(headless_bag, {t.name for t in REPLAY_TOPICS})
    for topic in REPLAY_TOPICS:  # the bag has every one (the clock too), or the test says little
        assert recorded[topic.name], topic.name
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    node = rclpy.create_node("a1_jump_test_replay_listener", context=context)
    received: dict[str, list[tuple[float, bytes]]] = {t.name: [] for t in REPLAY_TOPICS}

    def listener(name: str) -> Callable[[bytes], None]:
        return lambda data: received[name].append((time.monotonic(), bytes(data)))

    for topic in REPLAY_TOPICS:
        # the publisher's reliability and durability, a history deep enough to keep everything
        profile = qos_profile(topic)
        profile = QoSProfile(history=profile.history, depth=2000, reliability=profile.reliability,
                             durability=profile.durability)
        node.create_subscription(message_class(topic), topic.name, listener(topic.name), profile,
                                 raw=True)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinning = True

    def spin() -> None:
        while spinning:
            executor.spin_once(timeout_sec=0.05)

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    try:
        replay = node_runner.start(
            [str(Path(sys.prefix) / "bin" / "a1-jump"), "replay", str(headless_bag), "--rate",
             str(REPLAY_RATE), "--wait-for-subscribers", "30", "--topics", interfaces.TF.name,
             *(t.name for t in REPLAY_TOPICS)], REPO, "replay")
        assert node_runner.wait_exit(replay, timeout_s=60.0) == 0, replay.output()
        # the last samples' callbacks
        poll_until(lambda: all(len(received[t.name]) >= len(recorded[t.name])
                               for t in REPLAY_TOPICS), timeout_s=10.0)
    finally:
        spinning = False
        thread.join(timeout=5.0)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    output = replay.output()
    assert "Traceback" not in output, output
    assert f"{interfaces.TF.name} left out" in output, output
    assert "every topic has a subscriber after" in output, output
    total = sum(len(v) for v in recorded.values())
    assert f"replayed {total} messages on {len(REPLAY_TOPICS)} topics" in output, output

    for topic in REPLAY_TOPICS:
        got, want = received[topic.name], recorded[topic.name]
        # every message (loopback, a subscriber matched before the first one), byte for byte
        assert len(got) == len(want), (topic.name, len(got), len(want))
        assert [data for _, data in got] == [data for _, data in want], topic.name
    # the timing: arrivals follow the recorded log times divided by the rate (a loaded machine
    # delays single callbacks and delivers a backlog in a burst, hence a robust fit, Theil-Sen's
    # median of pairwise slopes, and generous bounds; rate 1 would be off by 1.35 s)
    arrivals = np.array([t for t, _ in received[interfaces.GROUND_TRUTH_ODOM.name]])
    stamps = np.array([t for t, _ in recorded[interfaces.GROUND_TRUTH_ODOM.name]])
    slope = scipy.stats.theilslopes(arrivals - arrivals[0], stamps - stamps[0]).slope
    assert slope == pytest.approx(1.0 / REPLAY_RATE, rel=0.1), slope
    lag = (arrivals - arrivals[0]) - (stamps - stamps[0]) / REPLAY_RATE
    assert np.ptp(lag) < 0.3, (lag.min(), lag.max())
    # the two streams and the clock interleave as recorded: one schedule for all topics
    first = {name: received[name][0][0] - recorded[name][0][0] / REPLAY_RATE
             for name in (interfaces.JUMP_TRACKER_STATE.name, interfaces.CLOCK.name,
                          interfaces.GROUND_TRUTH_ODOM.name)}
    assert np.ptp(list(first.values())) < 0.2, first



def test_replay_mpc_repeats_a_loaded_runs_payload_weights_from_its_recorded_weighing(tmp_path):
    """A run with a payload: the bag holds pd_node's weighings of the standing robot, and the
    replay gives them to the MPC as the run did, so its payload weights are repeated bit for
    bit; with the payload weights switched off the same bag does not replay."""
    from a1_jump_bringup.harness import HarnessSettings, LockstepHarness, summary_of
    from a1_jump_bringup.headless_recorder import HeadlessRecorder
    from a1_jump_bringup.replay_cli import replay_mpc
    from a1_robot.config_paths import data_dir
    from a1_robot.course import course_from_mapping
    from a1_robot.recording import BagWriter
    from jump_planner.gait_library import GaitLibrary

    case1 = yaml.safe_load((REPO / "config" / "courses" / "case1.yaml").read_text())
    course = course_from_mapping({"distances_m": case1["distances_m"][:1], "payload_kg": 1.5},
                                 "test", "loaded_one_jump")
    harness = LockstepHarness(course, HarnessSettings.from_config(use_mpc=True),
                              GaitLibrary.load(data_dir("gaits", "jump_planner", "*.npz")))
    bag = tmp_path / "bag"
    recorder = HeadlessRecorder(BagWriter(bag))
    result = harness.run(recorder=recorder)
    recorder.finish(summary_of(result))
    assert result.mpc_payload_weights
    assert read_bag(bag).array(interfaces.JUMP_PAYLOAD_ESTIMATE)[1][:, 1] == pytest.approx(
        1.5, abs=0.05)

    report = replay_mpc(bag)
    assert report.recorded > 0 and report.matched == report.recorded, report.format()
    assert np.all(report.max_abs_nm == 0.0) and report.unrecorded == 0, report.format()
    nominal = changed_mpc_config(
        tmp_path, lambda params: params["payload_weights"].update(com_velocity_multiplier=1.0))
    assert not replay_mpc(bag, nominal).within(1e-6)


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))
