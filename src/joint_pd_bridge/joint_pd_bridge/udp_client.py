"""The PC side of the A1 low-level UDP link: send LowCmd, keep the newest valid LowState.

Behaves like the SDK's ``UDP`` class in low-level mode: a non-blocking socket bound to a local
port (the SDK binds 0.0.0.0:8080) that sends each command to the robot (192.168.123.10:8007) and,
on every receive, drains what has arrived and keeps the newest valid state. Invalid frames are
counted and dropped like the SDK's ``RecvCRCError`` / ``FlagError``; a receive that finds no new
valid state counts as a loss (``RecvLoseError``). Whether the other end is the simulator or the
robot is only the address: ``config/pd_node.yaml`` (loopback) vs ``config/hardware.yaml``.

Beyond the SDK: only datagrams from the robot's address are accepted (others are counted as
``recv_foreign``). The work of one receive is bounded, so a flood of datagrams (valid or not)
cannot stall the caller's loop:

- it drains at most :data:`MAX_DATAGRAMS_PER_RECEIVE` datagrams without decoding any (more
  than a default Linux socket buffer holds, so the backlog of a stalled loop drains in one
  call; whatever is left stays queued for the next receive);
- it then decodes, newest first, at most :data:`MAX_FRAMES_DECODED_PER_RECEIVE` of them and
  stops at the first valid state: the state returned is the newest valid one among those. The
  older datagrams are dropped undecoded: ``superseded`` when a newer valid state was found,
  ``recv_skipped`` when the decode budget ran out on newer invalid frames (a flood: the
  skipped ones are older than it, stale anyway).

Measured on the development machine (loopback, 2 shared cores): ~2 us per drained datagram,
~5 us per rejected and ~11 us per valid decode, so one receive costs at most about 0.3 ms
however hard it is flooded. No call blocks except :meth:`A1UdpClient.wait_for_state`, and none
raises on network errors: they are counted.
"""

from __future__ import annotations

import select
import time
from collections import deque
from dataclasses import dataclass

from a1_robot.lowlevel import (
    FrameError,
    FrameErrorKind,
    LowCmd,
    LowState,
    decode_lowstate,
    encode_lowcmd,
)
from a1_robot.lowlevel.udp import (
    RECEIVE_BUFFER_BYTES,
    Address,
    FrameErrorCounters,
    bind_udp_socket,
)
from a1_robot.param_schema import ipv4_address_problem

MAX_DATAGRAMS_PER_RECEIVE = 128
"""Datagrams one receive drains at most (a default Linux socket buffer holds ~90 LowStates)."""
MAX_FRAMES_DECODED_PER_RECEIVE = 4
"""Frames one receive decodes at most, newest first (module docstring)."""
ANY_HOST = "0.0.0.0"


@dataclass
class LinkCounters:
    """Link statistics since the client was created (the SDK's ``UDPState`` and more).

    Attributes:
        sent: commands handed to the socket (``SendCount``).
        send_errors: commands the socket refused (``SendError``).
        received: valid LowStates received and returned (``RecvCount``; one per receive at
            most).
        superseded: datagrams from the robot dropped undecoded because a newer valid state
            arrived with them (in the same receive).
        recv_skipped: datagrams from the robot dropped undecoded because the receive's decode
            budget was spent on newer invalid frames.
        recv_crc_errors: bad CRC (``RecvCRCError``).
        recv_length_errors: wrong size for a LowState.
        recv_level_flag_errors: levelFlag not 0xFF (``FlagError``).
        recv_foreign: datagrams from another address than the robot's.
        recv_errors: socket errors while receiving.
        lost: receives that found no new valid state (``RecvLoseError``).
    """

    sent: int = 0
    send_errors: int = 0
    received: int = 0
    superseded: int = 0
    recv_skipped: int = 0
    recv_crc_errors: int = 0
    recv_length_errors: int = 0
    recv_level_flag_errors: int = 0
    recv_foreign: int = 0
    recv_errors: int = 0
    lost: int = 0


_FRAME_ERROR_COUNTERS = FrameErrorCounters(LinkCounters, {
    FrameErrorKind.LENGTH: "recv_length_errors",
    FrameErrorKind.LEVEL_FLAG: "recv_level_flag_errors",
    FrameErrorKind.CRC: "recv_crc_errors",
})


def _check_port(name: str, port: int, allow_zero: bool) -> None:
    if not (0 if allow_zero else 1) <= port <= 65535:
        raise ValueError(f"{name} {port} is not a UDP port")


def _check_bound(name: str, value: int) -> None:
    if value < 1:
        raise ValueError(f"{name} must be at least 1, got {value}")


class A1UdpClient:
    """Non-blocking UDP link to an A1 (or the simulator) speaking the low-level protocol."""

    def __init__(
        self,
        robot_host: str,
        robot_port: int,
        local_port: int = 0,
        local_host: str = ANY_HOST,
        max_datagrams_per_receive: int = MAX_DATAGRAMS_PER_RECEIVE,
        max_frames_decoded_per_receive: int = MAX_FRAMES_DECODED_PER_RECEIVE,
    ) -> None:
        """Bind the local socket.

        Args:
            robot_host: dotted IPv4 address of the robot (or simulator); no host names, so
                nothing ever waits on DNS.
            robot_port: its UDP port.
            local_port: local UDP port to bind; 0 picks a free one.
            local_host: local address to bind (the SDK binds all interfaces).
            max_datagrams_per_receive: bound of one receive's drain (module docstring).
            max_frames_decoded_per_receive: bound of one receive's decoding (module docstring).

        Raises:
            ValueError: a malformed address or port, or a bound below 1.
            OSError: the local address cannot be bound.
        """
        for name, host in (("robot_host", robot_host), ("local_host", local_host)):
            problem = ipv4_address_problem(host)
            if problem is not None:
                raise ValueError(f"{name} {host!r}: {problem}")
        _check_port("robot_port", robot_port, allow_zero=False)
        _check_port("local_port", local_port, allow_zero=True)
        _check_bound("max_datagrams_per_receive", max_datagrams_per_receive)
        _check_bound("max_frames_decoded_per_receive", max_frames_decoded_per_receive)
        self.max_datagrams_per_receive = max_datagrams_per_receive
        self.max_frames_decoded_per_receive = max_frames_decoded_per_receive
        self.robot_address: Address = (robot_host, robot_port)
        self.counters = LinkCounters()
        self.latest: LowState | None = None
        """The newest valid state ever received."""
        self.latest_monotonic_s: float | None = None
        """When :attr:`latest` arrived (``time.monotonic``)."""
        self._socket = bind_udp_socket(local_host, local_port)

    @property
    def local_address(self) -> Address:
        """The bound local ``(host, port)``."""
        return self._socket.getsockname()

    def send(self, cmd: LowCmd) -> bool:
        """Encode ``cmd`` and send it to the robot; returns whether the socket took it.

        Raises:
            CommandValueError: the command holds NaN/inf or float32-overflowing values; nothing
                is sent (the caller must send a safe command instead).
        """
        return self.send_frame(encode_lowcmd(cmd))

    def send_frame(self, frame: bytes) -> bool:
        """Send an already encoded frame to the robot; returns whether the socket took it."""
        try:
            self._socket.sendto(frame, self.robot_address)
        except OSError:
            self.counters.send_errors += 1
            return False
        self.counters.sent += 1
        return True

    def receive(self) -> LowState | None:
        """Drain pending datagrams; return the newest valid state among them, or ``None``.

        Never blocks, and its work is bounded (module docstring). ``None`` (counted in
        ``lost``) means no new valid state was found; :attr:`latest` still holds the last one.
        """
        counters = self.counters
        newest_frames: deque[bytes] = deque(maxlen=self.max_frames_decoded_per_receive)
        arrived = 0
        for _ in range(self.max_datagrams_per_receive):
            try:
                frame, sender = self._socket.recvfrom(RECEIVE_BUFFER_BYTES)
            except BlockingIOError:
                break
            except OSError:
                counters.recv_errors += 1
                break
            if sender != self.robot_address:
                counters.recv_foreign += 1
                continue
            arrived += 1
            newest_frames.append(frame)
        older_undecoded = arrived - len(newest_frames)
        newest: LowState | None = None
        for position in range(len(newest_frames) - 1, -1, -1):
            try:
                newest = decode_lowstate(newest_frames[position])
            except FrameError as error:
                _FRAME_ERROR_COUNTERS.count(counters, error)
                continue
            counters.received += 1
            counters.superseded += position + older_undecoded
            break
        if newest is None:
            counters.recv_skipped += older_undecoded
            counters.lost += 1
            return None
        self.latest = newest
        self.latest_monotonic_s = time.monotonic()
        return newest

    def wait_for_state(self, timeout_s: float) -> LowState | None:
        """Wait up to ``timeout_s`` for a valid state (for lockstep clients, not the 1 kHz loop).

        Returns:
            the newest valid state, or ``None`` if none arrived in time.
        """
        deadline = time.monotonic() + timeout_s
        while True:
            remaining = deadline - time.monotonic()
            readable, _, _ = select.select([self._socket], [], [], max(0.0, remaining))
            if readable:
                state = self.receive()
                if state is not None:
                    return state
            if remaining <= 0.0:
                return None

    def close(self) -> None:
        """Close the socket (idempotent)."""
        self._socket.close()

    def __enter__(self) -> A1UdpClient:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()
