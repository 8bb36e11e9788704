"""The lockstep server: one valid LowCmd = one step = one answer; everything else dropped."""

import socket
import threading

import numpy as np
import pytest

from a1_robot.course import load_course, resolve_course_path
from a1_robot.lowlevel import (
    LowCmd,
    a1_crc32,
    decode_lowcmd,
    decode_lowstate,
    encode_lowcmd,
)
from a1_robot.lowlevel.fuzzing import crc_valid_random_lowcmd_frame
from a1_robot.testing import poll_until
from a1_sim_bridge.mujoco_model import build_sim_model
from a1_sim_bridge.sim_core import SimCore
from a1_sim_bridge.udp_server import POLL_TIMEOUT_S, LockstepUdpServer
from joint_pd_bridge.udp_client import A1UdpClient

CLIENT = ("127.0.0.1", 40001)
OTHER = ("127.0.0.1", 40002)


@pytest.fixture
def server():
    core = SimCore(build_sim_model(load_course(resolve_course_path("case1"))))
    with LockstepUdpServer(core, "127.0.0.1", 0, client_timeout_s=0.5) as server:
        yield server


def valid_frame() -> bytes:
    return encode_lowcmd(LowCmd())


def test_a_valid_command_steps_once_and_is_answered(server):
    reply = server.handle(valid_frame(), CLIENT, now_s=0.0)
    assert decode_lowstate(reply).tick == 1000
    assert server.client == CLIENT
    counters = server.counters()
    assert (counters.received, counters.steps, counters.dropped, counters.clients) == (1, 1, 0, 1)


@pytest.mark.parametrize(
    ("corrupt", "counter"),
    [
        (lambda f: f[:-1], "dropped_length"),
        (lambda f: f + b"\x00", "dropped_length"),
        (lambda f: b"", "dropped_length"),
        (lambda f: b"\x00" + f[1:], "dropped_level_flag"),
        (lambda f: f[:100] + bytes([f[100] ^ 1]) + f[101:], "dropped_crc"),
    ],
)
def test_invalid_frames_are_dropped_counted_and_not_applied(server, corrupt, counter):
    assert server.handle(corrupt(valid_frame()), CLIENT, now_s=0.0) is None
    counters = server.counters()
    assert getattr(counters, counter) == 1 and counters.dropped == 1
    assert server.core.steps == 0 and server.client is None  # an invalid frame claims nothing


def frame_with_nan_q0() -> bytes:
    """A valid frame whose q[0] is NaN (our codec refuses to encode one; a buggy sender might)."""
    frame = bytearray(valid_frame())
    frame[11:15] = np.float32(np.nan).tobytes()  # motor 0's q: offset 10 + 1
    frame[606:610] = a1_crc32(bytes(frame[:604])).to_bytes(4, "little")
    return bytes(frame)


def test_a_nan_target_is_dropped_and_not_applied(server):
    frame = frame_with_nan_q0()
    assert np.isnan(decode_lowcmd(frame).q[0])
    assert server.handle(frame, CLIENT, now_s=0.0) is None
    assert server.counters().dropped_invalid_values == 1 and server.core.steps == 0


def test_a_second_sender_is_ignored_while_the_client_is_served(server):
    server.handle(valid_frame(), CLIENT, now_s=0.0)
    assert server.handle(valid_frame(), OTHER, now_s=0.4) is None
    assert server.counters().dropped_foreign == 1 and server.core.steps == 1
    # the client keeps being served; after it has been silent for the timeout, OTHER takes over
    assert server.handle(valid_frame(), CLIENT, now_s=0.45) is not None
    assert server.handle(valid_frame(), OTHER, now_s=0.9) is None
    reply = server.handle(valid_frame(), OTHER, now_s=0.96)
    assert decode_lowstate(reply).tick == 3000
    assert server.client == OTHER and server.counters().clients == 2


def test_ten_thousand_random_and_truncated_frames_change_nothing(server):
    rng = np.random.default_rng(7)
    valid = valid_frame()
    for i in range(10_000):
        if i % 2:
            frame = rng.integers(0, 256, int(rng.integers(0, 1500)), dtype=np.uint8).tobytes()
        else:
            frame = valid[: int(rng.integers(0, len(valid)))]
        sender = CLIENT if i % 3 else OTHER
        assert server.handle(frame, sender, now_s=0.0) is None
    counters = server.counters()
    assert counters.received == 10_000 and counters.dropped == 10_000
    assert server.core.steps == 0 and server.core.sim_time_s == 0.0
    assert decode_lowstate(server.handle(valid, CLIENT, now_s=0.0)).tick == 1000


def answerable(cmd: LowCmd) -> bool:
    """A command the robot applies: no NaN target on motors 0..11."""
    return not (np.isnan(cmd.q[:12]).any() or np.isnan(cmd.dq[:12]).any())


def test_fuzzed_frames_that_pass_the_crc_are_applied_safely_or_dropped(server, tmp_path,
                                                                      monkeypatch):
    monkeypatch.chdir(tmp_path)  # a MuJoCo warning would write MUJOCO_LOG.TXT into the cwd
    rng = np.random.default_rng(21)
    tick, answered, refused, negative_gains = 0, 0, 0, 0
    for _ in range(3000):
        frame = crc_valid_random_lowcmd_frame(rng)
        cmd = decode_lowcmd(frame)  # passes the checks: only its values are garbage
        negative_gains += bool((cmd.kd[:12] < 0).any() or (cmd.kp[:12] < 0).any())
        reply = server.handle(frame, CLIENT, now_s=0.0)
        if not answerable(cmd):
            assert reply is None
            refused += 1
            continue
        state = decode_lowstate(reply)
        assert state.tick == tick + 1000
        tick = state.tick
        for name in ("imu_quaternion", "imu_gyroscope", "imu_accelerometer", "imu_rpy", "q",
                     "dq", "tau_est"):
            assert np.isfinite(getattr(state, name)).all(), name
        assert np.all(np.abs(state.tau_est) <= 33.5)
        answered += 1
    assert answered > 2500 and refused > 50 and negative_gains > 2500
    counters = server.counters()
    assert counters.steps == answered and counters.dropped_invalid_values == refused
    health = server.core.health()
    assert health.fault is None and not any(health.mujoco_warnings.values()), health


def test_a_simulation_fault_is_counted_logged_once_and_nothing_is_answered(tmp_path,
                                                                           monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT into the cwd on a warning
    core = SimCore(build_sim_model(load_course(resolve_course_path("case1"))))
    errors = []
    with LockstepUdpServer(core, "127.0.0.1", 0, log_error=errors.append) as server:
        assert decode_lowstate(server.handle(valid_frame(), CLIENT, now_s=0.0)).tick == 1000
        core.data.qvel[core.sim.dof_adr_sdk[0]] = np.nan  # the state an instability leaves
        for _ in range(5):
            assert server.handle(valid_frame(), CLIENT, now_s=0.0) is None
        counters = server.counters()
        assert counters.dropped_sim_fault == 5 and counters.steps == 1
        assert server.fault is not None and server.fault == core.health().fault
        assert len(errors) == 1 and "simulation fault" in errors[0]


def test_unexpected_errors_in_the_serving_thread_are_counted_logged_and_survived():
    core = SimCore(build_sim_model(load_course(resolve_course_path("case1"))))
    errors = []
    failures = iter([RuntimeError("a bug in a callback")])

    def on_step(_core):
        failure = next(failures, None)
        if failure is not None:
            raise failure

    server = LockstepUdpServer(core, "127.0.0.1", 0, on_step=on_step, log_error=errors.append)
    server.start()
    try:
        with A1UdpClient(*server.address, local_host="127.0.0.1") as client:
            assert client.send(LowCmd())
            assert client.wait_for_state(0.3) is None  # that iteration died in on_step
            assert client.send(LowCmd())
            assert client.wait_for_state(2.0).tick == 2000  # the thread lives on
        assert server.serving
        assert server.counters().internal_errors == 1
        assert len(errors) == 1 and "a bug in a callback" in errors[0]
        assert "Traceback" in errors[0]
    finally:
        server.stop()
    assert not server.serving


@pytest.mark.filterwarnings("ignore::pytest.PytestUnhandledThreadExceptionWarning")
def test_a_dead_serving_thread_is_reported():
    core = SimCore(build_sim_model(load_course(resolve_course_path("case1"))))

    def on_step(_core):
        raise SystemExit  # not an Exception: ends the thread, as only a fatal error would

    server = LockstepUdpServer(core, "127.0.0.1", 0, on_step=on_step)
    server.start()
    try:
        assert server.serving
        with A1UdpClient(*server.address, local_host="127.0.0.1") as client:
            assert client.send(LowCmd())
            poll_until(lambda: not server.serving, timeout_s=5.0, poll_period_s=0.01)
        assert not server.serving
    finally:
        server.stop()


@pytest.mark.parametrize("busy_poll_s", [0.0, 0.001])
def test_serving_over_loopback_in_a_thread(busy_poll_s):
    core = SimCore(build_sim_model(load_course(resolve_course_path("case1"))))
    server = LockstepUdpServer(core, "127.0.0.1", 0, busy_poll_s=busy_poll_s)
    server.start()
    try:
        with A1UdpClient(*server.address, local_host="127.0.0.1") as client:
            ticks = []
            for _ in range(20):
                assert client.send(LowCmd())
                ticks.append(client.wait_for_state(2.0).tick)
            assert ticks == [1000 * (i + 1) for i in range(20)]
            # a stranger's valid frames are not answered
            stranger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            stranger.bind(("127.0.0.1", 0))
            stranger.settimeout(0.2)
            stranger.sendto(valid_frame(), server.address)
            with pytest.raises(TimeoutError):
                stranger.recvfrom(2048)
            stranger.close()
            assert client.send(LowCmd())
            assert client.wait_for_state(2.0).tick == 21_000
    finally:
        server.stop()
    assert server.counters().dropped_foreign == 1
    server.stop()  # idempotent


def refused_receive():
    raise ConnectionRefusedError("an ICMP error surfacing on the socket")


def test_receive_errors_are_counted_and_repeated_ones_back_off(server, monkeypatch):
    waits = []
    monkeypatch.setattr(server._stop, "wait", lambda timeout: waits.append(timeout) or False)
    monkeypatch.setattr(server, "_receive", refused_receive)
    for _ in range(3):
        assert server.serve_once() is False
    assert server.counters().recv_errors == 3
    assert waits == [POLL_TIMEOUT_S] * 2  # the first error returns at once, repeats back off
    monkeypatch.setattr(server, "_receive", lambda: None)  # a receive that works (times out)
    assert server.serve_once() is False
    monkeypatch.setattr(server, "_receive", refused_receive)
    assert server.serve_once() is False
    assert waits == [POLL_TIMEOUT_S] * 2  # the working receive reset the back-off
    assert server.counters().recv_errors == 4


def test_a_persistent_receive_error_does_not_spin_the_serving_thread(server, monkeypatch):
    calls = []

    def failing():
        calls.append(None)
        refused_receive()

    monkeypatch.setattr(server, "_receive", failing)
    server.start()
    threading.Event().wait(0.3)
    server.stop()
    # Without the back-off this loop runs tens of thousands of times in 0.3 s.
    assert 1 <= len(calls) <= 0.3 / POLL_TIMEOUT_S + 3
    assert server.counters().recv_errors == len(calls)


def test_bad_settings_are_refused():
    core = SimCore(build_sim_model(load_course(resolve_course_path("case1"))))
    with pytest.raises(ValueError, match="client_timeout_s"):
        LockstepUdpServer(core, "127.0.0.1", 0, client_timeout_s=0.0)
    with pytest.raises(ValueError, match="busy_poll_s"):
        LockstepUdpServer(core, "127.0.0.1", 0, busy_poll_s=-1.0)
