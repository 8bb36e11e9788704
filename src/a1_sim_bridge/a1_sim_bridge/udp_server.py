"""Serve a :class:`SimCore` over the A1 low-level UDP protocol, in lockstep.

One valid LowCmd from the client = one 1 ms physics step = one LowState sent back to it. The
robot never steps without a command, so the simulation runs exactly as fast as its client.

What is dropped (counted, never applied, never answered):

- datagrams that are not a valid LowCmd: wrong length, wrong levelFlag, bad CRC (one counter
  each, :class:`a1_robot.lowlevel.FrameErrorKind`);
- valid LowCmds holding a NaN target (``invalid_values``);
- anything from a second sender while a client is being served (``foreign``). The first sender
  of a valid LowCmd becomes the client; it is released after ``client_timeout_s`` without a
  valid command from it (a restarted PD node binds a new port and takes over after that);
- every command once the simulation has faulted (``sim_fault``; :mod:`a1_sim_bridge.sim_core`:
  MuJoCo went unstable or reset its state). The fault is logged once and stays in
  :attr:`LockstepUdpServer.fault`: the robot stops answering rather than send a state whose
  tick went backwards.

Pure Python sockets, no rclpy: the ROS adapter (``sim_node``) runs :meth:`serve_forever` in its
own thread and reads :meth:`counters` and the core's state through :attr:`lock`. The
``on_step`` callback runs in the serving thread after every step, under the lock; it must be
short (``sim_node`` stores a ground-truth snapshot every few steps).

The serving thread is the boundary of everything it calls: an unexpected exception in one
iteration (a bug: the expected failures above are handled where they occur) is counted in
``internal_errors``, logged with its traceback through ``log_error`` (at most once per
:data:`ERROR_LOG_INTERVAL_S`), and serving goes on after :data:`POLL_TIMEOUT_S`.
:attr:`LockstepUdpServer.serving` tells whether the thread is alive.

Socket errors while receiving (e.g. an ICMP error from an earlier answer surfacing on the
socket) are counted in ``recv_errors``; after two in a row the thread backs off for
:data:`POLL_TIMEOUT_S` per receive until one succeeds, so a persistent error costs no CPU.

Busy polling: on a machine whose idle cores sleep (virtual machines especially) a process that
blocks between commands runs its next step 2-3 times slower than one that stays busy (measured
here: a 0.1 ms step becomes 0.3 ms after a 0.2 ms sleep). So while commands keep arriving within
``busy_poll_s`` of the previous answer, the server spins on the non-blocking socket for up to
``busy_poll_s`` instead of sleeping (yielding the core to any other runnable process on each
empty poll); once the client is slower than that (a 1 kHz wall-clock loop leaves ~0.8 ms between
answer and command), it blocks again and burns no CPU.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import select
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass

from a1_robot.lowlevel import (
    CommandValueError,
    FrameError,
    FrameErrorKind,
    decode_lowcmd,
    encode_lowstate,
)
from a1_robot.lowlevel.udp import (
    RECEIVE_BUFFER_BYTES,
    Address,
    FrameErrorCounters,
    bind_udp_socket,
)
from a1_sim_bridge.sim_core import SimCore, SimulationFaultError

POLL_TIMEOUT_S = 0.05
"""How long one blocking receive waits before checking for a stop request; also the back-off
after repeated receive errors."""
ERROR_LOG_INTERVAL_S = 1.0
"""Unexpected errors of the serving thread are logged at most this often (all are counted)."""

_LOGGER = logging.getLogger(__name__)


@dataclass
class ServerCounters:
    """What the server did with the datagrams it received since it started.

    Attributes:
        received: datagrams received.
        steps: valid commands applied (each one 1 ms step, answered).
        dropped_length: wrong size for a LowCmd.
        dropped_level_flag: levelFlag not 0xFF.
        dropped_crc: bad CRC.
        dropped_invalid_values: a valid frame with a NaN target.
        dropped_foreign: from another sender while a client was being served.
        dropped_sim_fault: valid commands not applied because the simulation has faulted.
        send_errors: answers the socket refused to send.
        recv_errors: socket errors while receiving (module docstring).
        clients: how many senders became the client.
        internal_errors: unexpected exceptions caught at the serving thread's boundary.
    """

    received: int = 0
    steps: int = 0
    dropped_length: int = 0
    dropped_level_flag: int = 0
    dropped_crc: int = 0
    dropped_invalid_values: int = 0
    dropped_foreign: int = 0
    dropped_sim_fault: int = 0
    send_errors: int = 0
    recv_errors: int = 0
    clients: int = 0
    internal_errors: int = 0

    @property
    def dropped(self) -> int:
        """All dropped datagrams."""
        return (
            self.dropped_length + self.dropped_level_flag + self.dropped_crc
            + self.dropped_invalid_values + self.dropped_foreign + self.dropped_sim_fault
        )


_FRAME_ERROR_COUNTERS = FrameErrorCounters(ServerCounters, {
    FrameErrorKind.LENGTH: "dropped_length",
    FrameErrorKind.LEVEL_FLAG: "dropped_level_flag",
    FrameErrorKind.CRC: "dropped_crc",
})


class LockstepUdpServer:
    """A UDP socket bound to ``(host, port)`` that steps ``core`` once per valid LowCmd."""

    def __init__(
        self,
        core: SimCore,
        host: str,
        port: int,
        client_timeout_s: float = 1.0,
        busy_poll_s: float = 0.0,
        on_step: Callable[[SimCore], None] | None = None,
        log_error: Callable[[str], None] = _LOGGER.error,
    ) -> None:
        """Bind the socket (``port`` 0 picks a free one, see :attr:`address`).

        ``log_error`` receives the fault and unexpected-error reports (called from the serving
        thread); by default this module's :mod:`logging` logger.

        Raises:
            OSError: if the address cannot be bound.
            ValueError: if ``client_timeout_s`` is not positive or ``busy_poll_s`` negative.
        """
        if not client_timeout_s > 0.0:
            raise ValueError(f"client_timeout_s must be positive, got {client_timeout_s}")
        if not busy_poll_s >= 0.0:
            raise ValueError(f"busy_poll_s must be non-negative, got {busy_poll_s}")
        self.core = core
        self.client_timeout_s = client_timeout_s
        self.busy_poll_s = busy_poll_s
        self._hot = False
        self._answered_s = 0.0
        self.on_step = on_step
        self.log_error = log_error
        self.fault: str | None = None
        """The first simulation fault this server met (logged once), or ``None``; whether the
        core is faulted now is :meth:`SimCore.health`."""
        self._error_logged_s = -float("inf")
        self._errors_since_log = 0
        self.lock = threading.Lock()
        """Held while the core steps; hold it to read the core from another thread."""
        self._counters = ServerCounters()
        self._client: Address | None = None
        self._client_seen_s = 0.0
        self._consecutive_recv_errors = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._socket = bind_udp_socket(host, port)

    @property
    def address(self) -> Address:
        """The bound ``(host, port)``."""
        return self._socket.getsockname()

    @property
    def client(self) -> Address | None:
        """The sender being served, or ``None``."""
        return self._client

    @property
    def serving(self) -> bool:
        """Whether the serving thread (:meth:`start`) is alive."""
        return self._thread is not None and self._thread.is_alive()

    def counters(self) -> ServerCounters:
        """Return a copy of the counters (taken under the lock, between two steps)."""
        with self.lock:
            return dataclasses.replace(self._counters)

    def handle(self, frame: bytes, sender: Address, now_s: float) -> bytes | None:
        """Process one datagram; return the LowState frame to send back, or ``None`` (dropped).

        Args:
            frame: the datagram.
            sender: its source address.
            now_s: a monotonic clock reading [s] (for the client timeout).
        """
        counters = self._counters
        counters.received += 1
        client = self._client
        if client is not None and sender != client:
            if now_s - self._client_seen_s <= self.client_timeout_s:
                counters.dropped_foreign += 1
                return None
        try:
            cmd = decode_lowcmd(frame)
        except FrameError as error:
            _FRAME_ERROR_COUNTERS.count(counters, error)
            return None
        with self.lock:
            try:
                state = self.core.step(cmd)
            except CommandValueError:
                counters.dropped_invalid_values += 1
                return None
            except SimulationFaultError as fault:
                counters.dropped_sim_fault += 1
                if self.fault is None:
                    self.fault = str(fault)
                    self.log_error(
                        f"simulation fault, no command is answered from now on: {fault}"
                    )
                return None
            counters.steps += 1
            if sender != client:
                self._client = sender
                counters.clients += 1
            self._client_seen_s = now_s
            if self.on_step is not None:
                self.on_step(self.core)
        return encode_lowstate(state)

    def _receive(self) -> tuple[bytes, Address] | None:
        """Return the next datagram, or ``None`` if none came within ``POLL_TIMEOUT_S``.

        Spins on the non-blocking socket first while the client keeps up (module docstring).
        """
        if self._hot:
            deadline = time.perf_counter() + self.busy_poll_s
            while time.perf_counter() < deadline:
                try:
                    return self._socket.recvfrom(RECEIVE_BUFFER_BYTES)
                except BlockingIOError:
                    os.sched_yield()  # a client sharing this core gets to run
            self._hot = False
        readable, _, _ = select.select([self._socket], [], [], POLL_TIMEOUT_S)
        if not readable:
            return None
        datagram = self._socket.recvfrom(RECEIVE_BUFFER_BYTES)
        self._hot = time.perf_counter() - self._answered_s <= self.busy_poll_s
        return datagram

    def serve_once(self) -> bool:
        """Receive (waiting up to ``POLL_TIMEOUT_S``) and answer one datagram.

        A receive error is counted; from the second in a row on, the call then waits
        ``POLL_TIMEOUT_S`` (or until :meth:`stop`) before it returns (module docstring).

        Returns:
            whether a datagram was received.
        """
        try:
            datagram = self._receive()
        except OSError:
            # e.g. an ICMP error from an earlier answer surfacing on this socket
            self._counters.recv_errors += 1
            self._consecutive_recv_errors += 1
            if self._consecutive_recv_errors > 1:
                self._stop.wait(POLL_TIMEOUT_S)
            return False
        self._consecutive_recv_errors = 0
        if datagram is None:
            return False
        frame, sender = datagram
        reply = self.handle(frame, sender, time.monotonic())
        if reply is not None:
            try:
                self._socket.sendto(reply, sender)
            except OSError:
                self._counters.send_errors += 1
            self._answered_s = time.perf_counter()
        return True

    def serve_forever(self) -> None:
        """Serve until :meth:`stop` is called (from another thread).

        Unexpected exceptions are counted and logged, and serving goes on (module docstring).
        """
        while not self._stop.is_set():
            try:
                self.serve_once()
            except Exception:  # noqa: BLE001 - the thread boundary: count, log, keep serving
                self._report_internal_error(traceback.format_exc())
                self._stop.wait(POLL_TIMEOUT_S)

    def _report_internal_error(self, details: str) -> None:
        with self.lock:
            self._counters.internal_errors += 1
        self._errors_since_log += 1
        now_s = time.monotonic()
        if now_s - self._error_logged_s >= ERROR_LOG_INTERVAL_S:
            self.log_error(
                f"serving thread: {self._errors_since_log} unexpected error(s) since the last "
                f"report; the latest:\n{details}"
            )
            self._error_logged_s = now_s
            self._errors_since_log = 0

    def start(self) -> None:
        """Serve in a daemon thread."""
        if self._thread is not None:
            raise RuntimeError("server already started")
        self._thread = threading.Thread(
            target=self.serve_forever, name="a1_lockstep_udp", daemon=True
        )
        self._thread.start()

    def stop(self) -> None:
        """Stop serving, join the thread and close the socket (idempotent)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        self._socket.close()

    def __enter__(self) -> LockstepUdpServer:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.stop()

