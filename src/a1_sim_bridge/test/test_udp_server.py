"""The lockstep server: one valid LowCmd = one step = one answer; everything else dropped."""

import socket

import numpy as np
import pytest

from a1_robot.course import load_course, resolve_course_path
from a1_robot.lowlevel import LowCmd, a1_crc32, decode_lowcmd, decode_lowstate, encode_lowcmd
from a1_sim_bridge.mujoco_model import build_sim_model
from a1_sim_bridge.sim_core import SimCore
from a1_sim_bridge.udp_server import LockstepUdpServer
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


def test_bad_settings_are_refused():
    core = SimCore(build_sim_model(load_course(resolve_course_path("case1"))))
    with pytest.raises(ValueError, match="client_timeout_s"):
        LockstepUdpServer(core, "127.0.0.1", 0, client_timeout_s=0.0)
    with pytest.raises(ValueError, match="busy_poll_s"):
        LockstepUdpServer(core, "127.0.0.1", 0, busy_poll_s=-1.0)
