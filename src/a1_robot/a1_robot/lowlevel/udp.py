"""UDP plumbing both ends of the A1 low-level wire share (PD node client, simulator server).

Sockets only, no protocol logic: the receive buffer size, the address type, binding a
non-blocking datagram socket, and counting a rejected frame in the right counter of an end's
own statistics (each end names its counters its own way; :class:`FrameErrorCounters` checks at
import time that every :class:`~a1_robot.lowlevel.codec.FrameErrorKind` has one).
"""

from __future__ import annotations

import dataclasses
import socket
from collections.abc import Mapping

from a1_robot.lowlevel.codec import FrameError, FrameErrorKind

RECEIVE_BUFFER_BYTES = 2048
"""Larger than any A1 frame: an oversized datagram is still seen as the wrong length."""

Address = tuple[str, int]
"""An IPv4 ``(host, port)`` as the socket module gives and takes it."""


def bind_udp_socket(host: str, port: int) -> socket.socket:
    """Return a non-blocking IPv4 UDP socket bound to ``(host, port)`` (port 0: any free one).

    Raises:
        OSError: the address cannot be bound (the socket is closed, nothing leaks).
    """
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind((host, port))
        sock.setblocking(False)
    except OSError:
        sock.close()
        raise
    return sock


class FrameErrorCounters:
    """Maps each kind of rejected frame to an integer counter field of a statistics dataclass."""

    def __init__(self, counters_type: type, names: Mapping[FrameErrorKind, str]) -> None:
        """Check the mapping once, where it is defined.

        Args:
            counters_type: the dataclass holding the counters.
            names: the counter field of each :class:`FrameErrorKind`.

        Raises:
            ValueError: a kind without a counter, or a name that is not an ``int`` field of
                ``counters_type``.
        """
        missing = [kind.name for kind in FrameErrorKind if kind not in names]
        if missing:
            raise ValueError(f"no counter for frame error kinds {missing}")
        fields = {f.name: f.type for f in dataclasses.fields(counters_type)}
        wrong = [name for name in names.values() if fields.get(name) not in (int, "int")]
        if wrong:
            raise ValueError(f"{counters_type.__name__} has no int counter field(s) {wrong}")
        self._names = dict(names)

    def count(self, counters: object, error: FrameError) -> None:
        """Add one to the counter of ``error``'s kind in ``counters``."""
        name = self._names[error.kind]
        setattr(counters, name, getattr(counters, name) + 1)
