"""The PD node's end of the wire: newest valid state kept, bad frames counted, never blocks."""

import socket
import threading
import time

import numpy as np
import pytest

from a1_robot.config_paths import config_dir
from a1_robot.lowlevel import (
    CommandValueError,
    LowCmd,
    LowState,
    decode_lowcmd,
    encode_lowstate,
)
from a1_robot.param_schema import load_param_file
from joint_pd_bridge import udp_client
from joint_pd_bridge.udp_client import (
    MAX_DATAGRAMS_PER_RECEIVE,
    MAX_FRAMES_DECODED_PER_RECEIVE,
    A1UdpClient,
)


@pytest.fixture
def robot():
    """A fake robot endpoint on loopback."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(2.0)
    yield sock
    sock.close()


@pytest.fixture
def client(robot):
    with A1UdpClient(*robot.getsockname(), local_host="127.0.0.1") as client:
        yield client


def state_frame(tick: int) -> bytes:
    return encode_lowstate(LowState(tick=tick))


def crc_broken_frame(tick: int) -> bytes:
    frame = bytearray(state_frame(tick))
    frame[300] ^= 0xFF
    return bytes(frame)


@pytest.fixture
def decoded(monkeypatch):
    """Every frame the client decodes, in order (the real decoder still runs)."""
    frames: list[bytes] = []
    real = udp_client.decode_lowstate

    def counting(frame):
        frames.append(frame)
        return real(frame)

    monkeypatch.setattr(udp_client, "decode_lowstate", counting)
    return frames


def settle() -> None:
    time.sleep(0.05)  # let loopback deliver what was just sent


def test_send_puts_the_encoded_command_on_the_wire(robot, client):
    cmd = LowCmd()
    cmd.q[:12] = np.linspace(-1, 1, 12)
    cmd.kp[:12] = 50.0
    assert client.send(cmd)
    frame, sender = robot.recvfrom(2048)
    assert sender == client.local_address
    np.testing.assert_array_equal(decode_lowcmd(frame).q, cmd.q.astype(np.float32))
    assert client.counters.sent == 1


def test_a_garbage_command_is_refused_and_nothing_is_sent(robot, client):
    cmd = LowCmd()
    cmd.tau[0] = np.nan
    with pytest.raises(CommandValueError):
        client.send(cmd)
    robot.settimeout(0.1)
    with pytest.raises(TimeoutError):
        robot.recvfrom(2048)
    assert client.counters.sent == 0


def test_receive_never_blocks_and_counts_a_loss(client):
    start = time.perf_counter()
    assert client.receive() is None
    assert time.perf_counter() - start < 0.5  # a blocking receive would wait forever: no data comes
    assert client.counters.lost == 1 and client.latest is None


def test_receive_drains_and_keeps_the_newest_valid_state(robot, client):
    for tick in (1000, 2000, 3000):
        robot.sendto(state_frame(tick), client.local_address)
    settle()
    state = client.receive()
    assert state.tick == 3000 and client.latest is state
    assert client.counters.received == 1 and client.counters.superseded == 2
    assert client.receive() is None and client.latest.tick == 3000


def test_invalid_frames_are_counted_and_never_returned(robot, client):
    valid = state_frame(5000)
    flipped = bytearray(valid)
    flipped[300] ^= 0xFF
    for frame in (valid[:-1], b"\x00" + valid[1:], bytes(flipped), b""):
        robot.sendto(frame, client.local_address)
    settle()
    assert client.receive() is None
    counters = client.counters
    assert (counters.recv_length_errors, counters.recv_level_flag_errors,
            counters.recv_crc_errors) == (2, 1, 1)
    assert counters.received == 0 and client.latest is None


def test_an_invalid_frame_after_a_valid_one_does_not_replace_it(robot, client):
    robot.sendto(state_frame(1000), client.local_address)
    robot.sendto(state_frame(2000)[:-4], client.local_address)
    settle()
    assert client.receive().tick == 1000


def test_datagrams_from_another_address_are_ignored(client):
    stranger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    stranger.bind(("127.0.0.1", 0))
    stranger.sendto(state_frame(1000), client.local_address)
    stranger.close()
    settle()
    assert client.receive() is None
    assert client.counters.recv_foreign == 1


def test_a_full_socket_buffer_drains_in_one_receive_to_the_newest_state(robot, client, decoded):
    # Far more sent than the buffer holds; it drops the latest arrivals, so "newest" is the
    # last one it kept. One receive drains all of it, decoding only that newest frame.
    for tick in range(1, 301):
        robot.sendto(state_frame(tick), client.local_address)
    settle()
    state = client.receive()
    arrived = client.counters.received + client.counters.superseded
    assert 64 < arrived < 300, f"{arrived} datagrams in the socket buffer"
    assert arrived < MAX_DATAGRAMS_PER_RECEIVE
    assert state.tick == arrived and client.counters.received == 1
    assert len(decoded) == 1
    assert client.receive() is None


def test_invalid_newest_frames_fall_back_to_the_newest_valid_one(robot, client):
    robot.sendto(state_frame(1000), client.local_address)
    robot.sendto(state_frame(2000), client.local_address)
    flipped = bytearray(state_frame(3000))
    flipped[50] ^= 0x01
    robot.sendto(bytes(flipped), client.local_address)
    robot.sendto(state_frame(4000)[:-1], client.local_address)
    settle()
    assert client.receive().tick == 2000
    counters = client.counters
    assert (counters.recv_crc_errors, counters.recv_length_errors) == (1, 1)
    assert counters.superseded == 1 and counters.received == 1


def test_one_receive_drains_a_bounded_number_of_datagrams(robot):
    with A1UdpClient(*robot.getsockname(), local_host="127.0.0.1",
                     max_datagrams_per_receive=8) as client:
        for tick in range(1, 13):
            robot.sendto(state_frame(tick), client.local_address)
        settle()
        assert client.receive().tick == 8
        assert client.receive().tick == 12
    for bound in ("max_datagrams_per_receive", "max_frames_decoded_per_receive"):
        with pytest.raises(ValueError, match=bound):
            A1UdpClient(*robot.getsockname(), local_host="127.0.0.1", **{bound: 0})


def test_a_flood_of_invalid_frames_costs_a_bounded_number_of_decodes(robot, client, decoded):
    # A valid state, then a flood of invalid frames: the old decoder tried every one of them.
    robot.sendto(state_frame(1000), client.local_address)
    for tick in range(80):
        robot.sendto(crc_broken_frame(tick), client.local_address)
    settle()
    assert client.receive() is None
    assert len(decoded) == MAX_FRAMES_DECODED_PER_RECEIVE
    counters = client.counters
    assert counters.recv_crc_errors == MAX_FRAMES_DECODED_PER_RECEIVE
    assert counters.recv_skipped == 81 - MAX_FRAMES_DECODED_PER_RECEIVE  # the valid one too
    assert (counters.received, counters.superseded, counters.lost) == (0, 0, 1)
    assert client.latest is None


def test_a_flood_larger_than_one_drain_is_spread_over_receives(robot, decoded):
    with A1UdpClient(*robot.getsockname(), local_host="127.0.0.1", max_datagrams_per_receive=32,
                     max_frames_decoded_per_receive=3) as client:
        robot.sendto(state_frame(1000), client.local_address)
        for tick in range(60):
            robot.sendto(crc_broken_frame(tick), client.local_address)
        settle()
        per_receive = []
        for _ in range(3):
            before = len(decoded)
            assert client.receive() is None
            per_receive.append(len(decoded) - before)
        assert per_receive == [3, 3, 0]  # 32 drained, then the other 29, then nothing left
        counters = client.counters
        assert (counters.recv_crc_errors, counters.recv_skipped, counters.lost) == (6, 55, 3)


def test_the_newest_valid_state_is_found_at_the_end_of_a_flood(robot, client, decoded):
    for tick in range(50):
        robot.sendto(crc_broken_frame(tick), client.local_address)
    robot.sendto(state_frame(9000), client.local_address)
    settle()
    assert client.receive().tick == 9000
    assert len(decoded) == 1
    assert (client.counters.superseded, client.counters.recv_crc_errors) == (50, 0)


def test_every_receive_stays_bounded_while_a_flood_goes_on(robot, decoded):
    max_drain, max_decode = 16, 2
    flood_frames = 3000
    with A1UdpClient(*robot.getsockname(), local_host="127.0.0.1",
                     max_datagrams_per_receive=max_drain,
                     max_frames_decoded_per_receive=max_decode) as client:
        address = client.local_address
        frame = crc_broken_frame(0)

        def flood():
            for _ in range(flood_frames):
                robot.sendto(frame, address)

        flooder = threading.Thread(target=flood)
        flooder.start()
        drained_per_receive, decoded_per_receive = [], []
        counters = client.counters
        flood_over = False
        while True:  # receive through the flood, then until the socket is drained
            flood_over = flood_over or not flooder.is_alive()
            before_drained = counters.recv_crc_errors + counters.recv_skipped
            before_decoded = len(decoded)
            assert client.receive() is None
            drained_per_receive.append(
                counters.recv_crc_errors + counters.recv_skipped - before_drained
            )
            decoded_per_receive.append(len(decoded) - before_decoded)
            if flood_over and drained_per_receive[-1] == 0:
                break
        flooder.join()
    assert max(drained_per_receive) <= max_drain and max(decoded_per_receive) <= max_decode
    # Whether the kernel dropped part of the flood or not, more than one receive's worth arrived.
    assert sum(drained_per_receive) > max_drain


def test_wait_for_state_returns_on_arrival_or_times_out(robot, client):
    start = time.perf_counter()
    assert client.wait_for_state(0.05) is None
    assert 0.04 < time.perf_counter() - start < 1.0
    robot.sendto(state_frame(7000), client.local_address)
    assert client.wait_for_state(2.0).tick == 7000


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"robot_host": "robot.local"}, "robot_host"),
        ({"robot_host": "192.168.123.300"}, "robot_host"),
        ({"local_host": "localhost"}, "local_host"),
        ({"robot_port": 0}, "robot_port"),
        ({"robot_port": 70000}, "robot_port"),
        ({"local_port": -1}, "local_port"),
    ],
)
def test_malformed_addresses_are_refused(kwargs, match):
    arguments = {"robot_host": "127.0.0.1", "robot_port": 9, "local_host": "127.0.0.1"}
    arguments.update(kwargs)
    with pytest.raises(ValueError, match=match):
        A1UdpClient(**arguments)


def test_hardware_defaults_are_the_sdk_addresses():
    # Read only: no test ever sends to these (the netns test emulates them in isolation).
    params = load_param_file(config_dir() / "hardware.yaml", "pd_node", other_nodes=True)
    assert params == {"robot_host": "192.168.123.10", "robot_port": 8007, "local_port": 8080,
                      "lockstep": False,  # the robot does not wait for the loop
                      "position_protect_margin_rad": -0.05, "power_limit_w": 2500.0}
    sim = load_param_file(config_dir() / "pd_node.yaml", "pd_node")
    assert sim["robot_host"] == "127.0.0.1"
    assert set(params) <= set(sim)  # hardware.yaml only overrides what the PD node declares
