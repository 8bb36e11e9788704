"""The UDP plumbing both ends of the wire share: bound non-blocking sockets, error counters."""

from __future__ import annotations

import os
import socket
from dataclasses import dataclass

import pytest

from a1_robot.lowlevel import FrameErrorKind, LowState, decode_lowstate, encode_lowstate
from a1_robot.lowlevel.codec import FrameError
from a1_robot.lowlevel.udp import RECEIVE_BUFFER_BYTES, FrameErrorCounters, bind_udp_socket


@dataclass
class Counters:
    length: int = 0
    flag: int = 0
    crc: int = 0
    note: str = ""


NAMES = {FrameErrorKind.LENGTH: "length", FrameErrorKind.LEVEL_FLAG: "flag",
         FrameErrorKind.CRC: "crc"}


def rejection(frame: bytes) -> FrameError:
    with pytest.raises(FrameError) as caught:
        decode_lowstate(frame)
    return caught.value


def test_a_bound_socket_is_non_blocking_and_receives_an_oversized_datagram_whole():
    with bind_udp_socket("127.0.0.1", 0) as sock:
        host, port = sock.getsockname()
        assert host == "127.0.0.1" and port > 0
        with pytest.raises(BlockingIOError):
            sock.recvfrom(RECEIVE_BUFFER_BYTES)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender:
            oversized = encode_lowstate(LowState()) + b"\x00"
            sender.sendto(oversized, (host, port))
            sock.settimeout(2.0)
            frame, _ = sock.recvfrom(RECEIVE_BUFFER_BYTES)
        assert frame == oversized  # not truncated to a valid length


def open_descriptors() -> int:
    return len(os.listdir("/proc/self/fd"))


def test_a_failed_bind_raises_and_leaks_no_socket():
    with bind_udp_socket("127.0.0.1", 0) as taken:
        port = taken.getsockname()[1]
        before = open_descriptors()
        with pytest.raises(OSError):
            bind_udp_socket("127.0.0.1", port)
        assert open_descriptors() == before


def test_each_frame_error_kind_goes_to_its_counter():
    counters = Counters()
    tally = FrameErrorCounters(Counters, NAMES)
    valid = encode_lowstate(LowState())
    flipped = bytearray(valid)
    flipped[300] ^= 0xFF
    for frame in (valid[:-1], b"", b"\x00" + valid[1:], bytes(flipped)):
        tally.count(counters, rejection(frame))
    assert (counters.length, counters.flag, counters.crc) == (2, 1, 1)


def test_a_mapping_must_cover_every_kind_with_an_int_counter():
    with pytest.raises(ValueError, match="CRC"):
        FrameErrorCounters(Counters, {k: v for k, v in NAMES.items() if k != FrameErrorKind.CRC})
    with pytest.raises(ValueError, match="note"):
        FrameErrorCounters(Counters, {**NAMES, FrameErrorKind.CRC: "note"})
    with pytest.raises(ValueError, match="missing"):
        FrameErrorCounters(Counters, {**NAMES, FrameErrorKind.CRC: "missing"})
