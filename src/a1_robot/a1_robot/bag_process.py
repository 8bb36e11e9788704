"""pd_node's bag written by a process of its own: the loop hands over bytes, nothing else.

Why a process: a writer *thread* in pd_node's interpreter serializes CDR, builds ``/tf`` and
writes the MCAP chunks under the GIL, and the loop thread waits for the GIL meanwhile (it made
the loop's period 1.4-2x longer in ``benchmarks/bench_recording.py``); recording subscriptions
in pd_node cost its executor too (rclpy's executor walks every entity at each wake-up). Here:

- the loop thread packs each tick into one fixed-size float64 row
  (:func:`a1_robot.recording.pack_loop_tick`: its arrays' bytes concatenated, a few
  microseconds) and hands over the node's own publications as the CDR bytes it published; each
  becomes a frame in a list, and every :data:`SEND_PERIOD_S` the loop thread writes the list
  into a pipe with one non-blocking ``write`` (what the pipe cannot take waits for the next
  one: the loop never blocks, no thread is added to its interpreter);
- the child (:func:`run_child`) reads the pipe and does the rest with a
  :class:`a1_robot.recording.BagWriter` and :class:`a1_robot.recording.LoopRecorder`: the same
  topics, conversions and counts as a headless run's bag. Every other graph topic it takes
  itself, through raw subscriptions of its own (:mod:`a1_robot.ros.bag_writer`), and logs each
  message at the robot time of the newest loop tick pd_node had packed when it arrived
  (:class:`Arrivals`; both processes read the same ``CLOCK_MONOTONIC``).

The pipe carries frames of a header (:data:`HEADER`: kind, topic index, time in ns, payload
length) and a payload: ``MESSAGE`` (CDR bytes of the topic, logged at the header's robot time),
``LOOP_TICK`` (one :data:`a1_robot.recording.LOOP_TICK` row; the header's time is when it was
packed, monotonic) or ``CLOSE`` (JSON: the bag's last ``custom_data`` and what pd_node sent per
topic).

What it guarantees:

- **No sample dropped, and checked**: what the pipe cannot take stays queued in pd_node; at
  ``CLOSE`` the child compares what it received per topic (and the loop ticks) with what the
  parent says it sent, writes both into ``custom_data`` (``sent``, ``loop_ticks_sent``;
  ``queued`` is what it put into the bag) and reports; :meth:`BagProcess.close` raises
  :class:`a1_robot.recording.BagError` on any difference, or when the child died.
- **Signals**: the child runs in its own session and ignores SIGINT and SIGTERM, so a Ctrl-C
  to pd_node's process group reaches pd_node only, whose clean shutdown closes the bag.
- **A crash of pd_node** (even SIGKILL) closes the pipe: the child writes everything it
  received and ``metadata.yaml``, with ``custom_data.closed_by`` saying the input ended without
  a close. Lost then: the frames not yet handed over (:meth:`BagProcess.backlog`, on pd_node's
  ``/diagnostics`` as ``bag_backlog``): :data:`SEND_PERIOD_S` of them while the child keeps up.
"""

from __future__ import annotations

import collections
import json
import os
import select
import signal
import struct
import subprocess
import sys
import threading
import time
from collections import Counter
from pathlib import Path
from typing import Any

from a1_robot.interfaces import Topic

HEADER = struct.Struct("<BHqI")
"""A frame's header: kind (u8), topic index (u16), time [ns] (i64), payload bytes (u32)."""
MESSAGE, LOOP_TICK, CLOSE = 1, 2, 3
"""Frame kinds."""
SEND_PERIOD_S = 0.005
"""The loop hands its frames to the pipe this often: one ``write`` per five ticks."""
PIPE_BYTES = 1 << 20
"""The pipe's capacity asked for (Linux ``F_SETPIPE_SZ``; 64 kB otherwise): 0.8 s of ticks."""
WRITER_NICENESS = 10
"""The writer process's niceness: on cores the loop shares, the scheduler serves the loop
first and the writer takes what is left (its backlog waits in the pipe and in pd_node)."""
READY_TIMEOUT_S = 60.0
"""How long the parent waits for the child to open the bag (imports, the type store, DDS)."""
CLOSE_TIMEOUT_S = 120.0
"""How long the parent waits for the child to write its backlog and ``metadata.yaml``."""
PURE_WRITER = "a1_robot.bag_process"
SUBSCRIBING_WRITER = "a1_robot.ros.bag_writer"
"""The child's module: with subscriptions it is a ROS node (rclpy), without it is not."""
_F_SETPIPE_SZ = 1031


class BagProcess:
    """The parent's side: a bag written by a child process (module docstring).

    The producer calls (:meth:`put_bytes`, :meth:`put_loop_tick`) come from one thread, the
    loop's, and never block; :meth:`close` comes after that thread stopped.

    Args:
        path: the bag's directory (must not exist).
        custom_data: rosbag2 ``custom_data`` strings; more at :meth:`close`.
        topics: the topics it may hold (default: every recorded topic).
        subscribe: the topics the child records through its own raw subscriptions.

    Raises:
        BagError: the child could not create the bag (its reason), or did not start.
    """

    def __init__(self, path: Path, custom_data: dict[str, str] | None = None,
                 topics: tuple[Topic, ...] | None = None,
                 subscribe: tuple[Topic, ...] = ()) -> None:
        from a1_robot.recording import BagError, all_recorded_topics

        self.path = Path(path)
        self._names = tuple(t.name for t in (all_recorded_topics() if topics is None
                                             else topics))
        self._index = {name: i for i, name in enumerate(self._names)}
        spec = json.dumps({"path": str(self.path), "topics": list(self._names),
                           "subscribe": [t.name for t in subscribe],
                           "custom_data": {k: str(v) for k, v in (custom_data or {}).items()}})
        module = SUBSCRIBING_WRITER if subscribe else PURE_WRITER
        self._process = subprocess.Popen(
            [sys.executable, "-m", module, spec], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, bufsize=0, start_new_session=True)
        assert self._process.stdin is not None
        self._fd = self._process.stdin.fileno()
        try:
            import fcntl

            fcntl.fcntl(self._fd, _F_SETPIPE_SZ, PIPE_BYTES)
        except OSError:  # a smaller limit (pipe-max-size): frames wait in pd_node sooner
            pass
        report = self._report(READY_TIMEOUT_S)
        if report is None or not report.get("ready"):
            self._process.kill()
            self._process.wait()
            reason = ("no answer" if report is None else report.get("error", report))
            raise BagError(f"cannot create the bag {self.path}: {reason}")
        os.set_blocking(self._fd, False)
        self.queued: Counter[str] = Counter()
        """Messages put per topic."""
        self.ticks_sent = 0
        """Loop ticks put."""
        self.failure: str | None = None
        """Why frames stopped reaching the child (``None``: they did not)."""
        self._frames: list[bytes] = []
        """Put since the last hand-over."""
        self._unsent: collections.deque[memoryview] = collections.deque()
        """Handed over, not yet taken by the pipe (in order)."""
        self._last_send_s = time.monotonic()
        self._closed = False
        self._lock = threading.Lock()
        self._result: dict[str, int] | None = None

    @property
    def topics(self) -> tuple[str, ...]:
        """The topics this bag holds."""
        return self._names

    @property
    def writer_pid(self) -> int:
        """The writer process's id."""
        return self._process.pid

    # ---- the producer (the loop thread)
    def put_bytes(self, topic: str, time_ns: int, data: bytes) -> None:
        """Queue an already serialized (CDR) message of ``topic`` logged at ``time_ns``."""
        if self._closed:
            return
        self.queued[topic] += 1
        self._frames.append(HEADER.pack(MESSAGE, self._index[topic], time_ns, len(data)) + data)

    def put_loop_tick(self, packed: bytes) -> None:
        """Queue one loop tick (:func:`a1_robot.recording.pack_loop_tick`'s bytes).

        When :data:`SEND_PERIOD_S` has passed since the last hand-over, the queue goes to the
        pipe (what it takes now).
        """
        if self._closed:
            return
        self.ticks_sent += 1
        now_ns = time.monotonic_ns()
        self._frames.append(HEADER.pack(LOOP_TICK, 0, now_ns, len(packed)) + packed)
        if now_ns * 1e-9 - self._last_send_s >= SEND_PERIOD_S:
            self._last_send_s = now_ns * 1e-9
            self.hand_over()

    def hand_over(self) -> None:
        """Write what the pipe takes now; the rest waits for the next call (never blocks).

        :meth:`put_loop_tick` calls it every :data:`SEND_PERIOD_S`; a producer that stops
        putting without closing calls it until :meth:`backlog` is 0.
        """
        if self.failure is not None:  # nobody reads any more: close reports the loss
            self._frames, self._unsent = [], collections.deque()
            return
        if self._frames:
            self._unsent.append(memoryview(b"".join(self._frames)))
            self._frames = []
        while self._unsent and self.failure is None:
            chunk = self._unsent[0]
            try:
                written = os.write(self._fd, chunk)
            except BlockingIOError:  # the pipe is full: the child is behind
                return
            except OSError as error:  # the child died: close reports what was lost
                self.failure = f"the bag's writer process stopped reading: {error}"
                return
            if written < len(chunk):
                self._unsent[0] = chunk[written:]
                if os.get_blocking(self._fd):
                    continue
                return
            self._unsent.popleft()

    def backlog(self) -> int:
        """Bytes put and not yet taken by the pipe (approximate: read from any thread)."""
        return sum(len(f) for f in list(self._frames)) + sum(len(c) for c in list(self._unsent))

    def close(self, custom_data: dict[str, str] | None = None) -> dict[str, int]:
        """Hand over the rest, let the child write ``metadata.yaml``; return written per topic.

        Call it once the producer stopped. Idempotent (a second call returns the same
        counts). Raises:
            BagError: the child died, lost a message, or a topic wrote fewer than were put.
        """
        from a1_robot.recording import BagError

        with self._lock:
            if self._closed:
                if self._result is None:
                    raise BagError(f"bag {self.path}: closed incompletely before")
                return dict(self._result)
            self._closed = True
            payload = json.dumps({
                "custom_data": {k: str(v) for k, v in (custom_data or {}).items()},
                "sent": dict(self.queued), "loop_ticks": self.ticks_sent}).encode()
            self._frames.append(HEADER.pack(CLOSE, 0, 0, len(payload)) + payload)
            deadline = threading.Timer(CLOSE_TIMEOUT_S, self._process.kill)  # a stuck child
            deadline.start()
            try:
                os.set_blocking(self._fd, True)
                self.hand_over()
                assert self._process.stdin is not None
                try:
                    self._process.stdin.close()
                except OSError:
                    pass
                report = self._report(CLOSE_TIMEOUT_S)
                status = self._process.wait()
            finally:
                deadline.cancel()
            if self.failure is not None:
                raise BagError(f"bag {self.path}: {self.failure} (exit status {status})")
            if report is None or "written" not in report:
                raise BagError(f"bag {self.path}: its writer process ended without a report "
                               f"(exit status {status})")
            if report.get("problem"):
                raise BagError(f"bag {self.path}: {report['problem']}")
            self._result = {str(k): int(v) for k, v in report["written"].items()}
            return dict(self._result)

    def _report(self, timeout_s: float) -> dict[str, Any] | None:
        """The child's next JSON line on its stdout, or ``None`` (timeout, or it ended).

        The pipe is unbuffered on this side (``bufsize=0``), so ``select`` sees every byte.
        """
        stdout = self._process.stdout
        assert stdout is not None
        ready, _, _ = select.select([stdout], [], [], timeout_s)
        if not ready:
            return None
        line = stdout.readline()
        try:
            return json.loads(line) if line else None
        except json.JSONDecodeError:
            return {"error": f"unreadable answer {line[:200]!r}"}


class Arrivals:
    """Messages the child's subscriptions took, with their arrival (monotonic ns), in order.

    Any thread puts (:meth:`put_bytes`, the shape of a bag's put); the child's main thread
    takes them once it knows which loop tick was the newest at their arrival.
    """

    def __init__(self) -> None:
        self._items: collections.deque[tuple[int, str, bytes]] = collections.deque()
        self.closed = False
        """Set once the child stopped taking messages: later ones are not recorded."""

    def put_bytes(self, topic: str, arrival_ns: int, data: bytes) -> None:
        """Keep one message of ``topic`` that arrived at ``arrival_ns`` (``CLOCK_MONOTONIC``)."""
        if not self.closed:
            self._items.append((arrival_ns, topic, data))

    def take_before(self, ns: int | None) -> list[tuple[int, str, bytes]]:
        """Remove and return the messages that arrived before ``ns`` (``None``: all)."""
        out = []
        items = self._items
        while items and (ns is None or items[0][0] < ns):
            out.append(items.popleft())
        return out


# ---- the child


def _say(obj: dict[str, Any]) -> None:
    """One JSON line to the parent (gone after a crash: then nobody listens)."""
    try:
        sys.stdout.write(json.dumps(obj) + "\n")
        sys.stdout.flush()
    except OSError:
        pass


def _log(text: str) -> None:
    try:
        print(f"[bag_process] {text}", file=sys.stderr, flush=True)
    except OSError:
        pass


def run_child(spec: dict[str, Any], stream: Any, arrivals: Arrivals | None = None,
              ready: dict[str, Any] | None = None) -> int:
    """Write the bag of ``spec`` from the frames on ``stream`` until ``CLOSE`` or its end.

    ``arrivals``: the messages of the child's own subscriptions, logged at the robot time of
    the newest loop tick packed before each arrived (the first tick's for earlier ones, the
    last tick's after the end). ``ready``: said to the parent with ``ready`` once the bag is
    open. Returns the exit status: 0 when the bag is complete (every frame the parent sent,
    every message taken, written), 1 otherwise (said on stdout and stderr).
    """
    from a1_robot.recording import (
        BagError,
        BagWriter,
        LoopRecorder,
        all_recorded_topics,
        stamp_ns,
    )

    by_name = {t.name: t for t in all_recorded_topics()}
    try:
        names = list(spec["topics"])
        bag = BagWriter(Path(spec["path"]), [by_name[name] for name in names],
                        dict(spec.get("custom_data", {})))
        loop = LoopRecorder(bag)
    except (BagError, KeyError, TypeError) as error:
        _say({"error": f"{type(error).__name__}: {error}"})
        return 1
    _say({"ready": True, **(ready or {})})
    received: Counter[str] = Counter()
    taken = 0
    ticks = 0
    close: dict[str, Any] | None = None
    problem: str | None = None

    def log_arrivals(before_ns: int | None) -> None:
        nonlocal taken
        if arrivals is None:
            return
        time_ns = stamp_ns(loop.last_time_s)
        for _, topic, data in arrivals.take_before(before_ns):
            bag.put_bytes(topic, time_ns, data)
            taken += 1

    while True:
        header = stream.read(HEADER.size)
        if not header:
            break
        if len(header) != HEADER.size:
            problem = "the input ended inside a frame"
            break
        kind, index, time_ns, length = HEADER.unpack(header)
        payload = stream.read(length)
        if len(payload) != length:
            problem = "the input ended inside a frame"
            break
        try:
            if kind == MESSAGE:
                bag.put_bytes(names[index], time_ns, payload)
                received[names[index]] += 1
            elif kind == LOOP_TICK:
                if ticks:
                    log_arrivals(time_ns)  # arrived while the previous tick was the newest
                loop.record(payload)
                ticks += 1
                if ticks == 1:
                    log_arrivals(time_ns)  # arrived before the first tick
            elif kind == CLOSE:
                close = json.loads(payload)
                break
            else:
                problem = f"unknown frame kind {kind}"
                break
        except (BagError, IndexError, ValueError) as error:
            problem = f"a bad frame (kind {kind}): {error}"
            break
    if arrivals is not None:
        arrivals.closed = True
        log_arrivals(None)
    custom = {"loop_ticks_received": str(ticks)}
    if arrivals is not None:
        custom["subscribed"] = ",".join(spec.get("subscribe", []))
        custom["subscribed_messages"] = str(taken)
    if close is None:
        custom["closed_by"] = ("the input ended without a close: the recording node died; "
                               "everything it handed over is here")
    else:
        custom.update(close.get("custom_data", {}))
        sent = Counter({str(k): int(v) for k, v in close.get("sent", {}).items()})
        custom["sent"] = ",".join(f"{t}={n}" for t, n in sorted(sent.items()))
        custom["loop_ticks_sent"] = str(close.get("loop_ticks", 0))
        lost = {t: n - received[t] for t, n in sent.items() if received[t] != n}
        if int(close.get("loop_ticks", 0)) != ticks:
            lost["loop ticks"] = int(close.get("loop_ticks", 0)) - ticks
        if lost and problem is None:
            problem = f"messages lost on the way per topic: {lost}"
    if problem is not None:
        custom["problem"] = problem
    try:
        written = bag.close(custom)
    except BagError as error:
        written, problem = dict(bag.written), str(error)
    if close is None:
        _log(f"{spec['path']}: {custom['closed_by']} ({sum(written.values())} messages, "
             f"{ticks} loop ticks)")
    if problem is not None:
        _log(f"{spec['path']}: {problem}")
    _say({"written": written, "loop_ticks": ticks, "problem": problem})
    return 0 if problem is None else 1


def child_main(argv: list[str] | None, run: Any) -> int:
    """A writer child's start: ignore the terminal's signals, yield the cores, read SPEC.

    ``run(spec, stream)`` writes the bag (:func:`run_child`, or the ROS writer's wrapper).
    """
    # its parent decides when it ends (CLOSE, or the pipe's end): not a terminal's Ctrl-C
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    os.nice(WRITER_NICENESS)
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m MODULE SPEC_JSON (started by BagProcess)", file=sys.stderr)
        return 2
    with open(sys.stdin.fileno(), "rb", buffering=1 << 16, closefd=False) as stream:
        return int(run(json.loads(args[0]), stream))


def main(argv: list[str] | None = None) -> int:
    """The child without subscriptions: ``python -m a1_robot.bag_process SPEC``."""
    return child_main(argv, run_child)


if __name__ == "__main__":
    sys.exit(main())
