"""``a1-jump replay BAG``: feed a run's bag to the graph again, or re-run its MPC.

- ``a1-jump replay BAG [--rate R] [--topics T ...]`` republishes the recorded messages over DDS
  (the serialized bytes as recorded, each topic with its :mod:`a1_robot.interfaces` QoS) at
  their recorded log times scaled by ``1 / R``, ``/clock`` included when the bag has it, so any
  node can be fed from a bag. Topics whose message type has no Python type support here
  (``/tf``, ``/tf_static``: tf2_msgs is not on PyPI) are left out, and said so. The first
  message waits (up to ``--wait-for-subscribers`` seconds) until every republished topic has a
  matched subscriber: DDS discovery takes a while after a publisher is created, and what is
  published before a subscriber matches never reaches it. Before the node is destroyed, the
  reliable topics' last messages are given time to be acknowledged, or exiting drops them.
- ``a1-jump replay BAG --mpc`` runs the MPC core (:class:`jump_mpc.mpc_runner.MpcRunner`, the
  current ``config/mpc_node.yaml`` or ``--mpc-config``) on the recorded inputs: every recorded
  reference, and the loop's tracker state at each recorded correction's stamp, in order (the
  solves the node made, so the warm starts follow the same sequence). It reports the deviation
  of its corrections from the recorded ones (max and RMS per motor) and its solve times; exit 1
  when a deviation passes ``--tolerance-nm`` or a recorded correction has no counterpart: a
  regression check for controller changes.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from a1_jump_bringup.bag_data import BagReadError, mcap_file, read_bag
from a1_robot import interfaces

DEFAULT_WAIT_FOR_SUBSCRIBERS_S = 5.0
"""Measured: a subscriber in another process matched 2.8 s after the publishers were created
(this 2-core machine under load); a replay nobody listens to starts after this long."""
ACK_TIMEOUT_S = 5.0
"""How long the reliable topics' last messages may take to be acknowledged at the end."""
DEFAULT_TOLERANCE_NM = 0.05
"""``--mpc``'s default bound on any motor's deviation. Measured: a headless bag reproduces
exactly (0 N m); a graph bag within 8e-3 N m (the node's solves are not bit-identical to the
replay's; the cause, OSQP's warm start or a tracker state taken twice, is not yet pinned down);
doubling the force weight moves a correction by 1 N m, ten times the x weight by 10 N m."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add this subcommand's options."""
    parser.add_argument("bag", type=Path, help="a run's bag directory")
    parser.add_argument("--rate", type=float, default=1.0,
                        help="playback rate (default %(default)s: recorded timing)")
    parser.add_argument("--topics", nargs="+", default=None, metavar="TOPIC",
                        help="republish only these topics")
    parser.add_argument("--wait-for-subscribers", type=float,
                        default=DEFAULT_WAIT_FOR_SUBSCRIBERS_S, metavar="SECONDS",
                        help="wait up to this long for every topic to have a subscriber "
                             "before the first message (default %(default)s s; 0: no wait)")
    parser.add_argument("--mpc", action="store_true",
                        help="re-run the MPC on the recorded inputs and compare")
    parser.add_argument("--mpc-config", type=Path, default=None,
                        help="with --mpc: the MPC's settings, an mpc_node parameter file "
                             "(default config/mpc_node.yaml)")
    parser.add_argument("--tolerance-nm", type=float, default=DEFAULT_TOLERANCE_NM,
                        help="with --mpc: largest allowed deviation (default %(default)s N m)")


def run(args: argparse.Namespace) -> int:
    """Replay; returns the exit status (2: bad input)."""
    if not args.rate > 0.0:
        print("a1-jump replay: --rate must be > 0", file=sys.stderr)
        return 2
    if not args.wait_for_subscribers >= 0.0:
        print("a1-jump replay: --wait-for-subscribers must be >= 0", file=sys.stderr)
        return 2
    try:
        if args.mpc:
            report = replay_mpc(args.bag, args.mpc_config)
            print(report.format())
            return 0 if report.within(args.tolerance_nm) else 1
        return replay_dds(args.bag, args.rate, args.topics, args.wait_for_subscribers)
    except BagReadError as error:
        print(f"a1-jump replay: {error}", file=sys.stderr)
        return 2


@dataclass
class MpcReplayReport:
    """How far the re-run MPC's corrections are from the recorded ones.

    Attributes:
        recorded: corrections in the bag.
        matched: those the re-run produced at the same stamp and serial.
        max_abs_nm, rms_nm: (4,) per pair motor (MPC_TORQUE_LAYOUT's dtau channels).
        solve_ms: the re-run's solve times (ms).
    """

    recorded: int
    matched: int
    max_abs_nm: np.ndarray
    rms_nm: np.ndarray
    solve_ms: np.ndarray

    def within(self, tolerance_nm: float) -> bool:
        """Every recorded correction reproduced within ``tolerance_nm``."""
        return (self.recorded > 0 and self.matched == self.recorded
                and bool(np.all(self.max_abs_nm <= tolerance_nm)))

    def format(self) -> str:
        """Return the report as text."""
        names = interfaces.MPC_TORQUE_LAYOUT.channels[2:]
        lines = [f"MPC replay: {self.matched} of {self.recorded} recorded corrections reproduced"]
        for name, peak, rms in zip(names, self.max_abs_nm, self.rms_nm, strict=True):
            lines.append(f"  {name:22s} max {peak:.3e} N m, RMS {rms:.3e} N m")
        if len(self.solve_ms):
            lines.append(f"  solve ms p50 {np.percentile(self.solve_ms, 50):.2f}, p99 "
                         f"{np.percentile(self.solve_ms, 99):.2f}, max {self.solve_ms.max():.2f}")
        return "\n".join(lines)


def replay_mpc(bag: Path, mpc_config: Path | None = None) -> MpcReplayReport:
    """Re-run the MPC core on ``bag``'s inputs (module docstring).

    Raises:
        BagReadError: the bag has no corrections or no loop tracker state.
    """
    from a1_robot.planar_model import PlanarModel
    from jump_mpc.jumping_mpc import JumpingMpc
    from jump_mpc.mpc_runner import MpcRunner
    from jump_mpc.mpc_settings import load_mpc_node_settings

    data = read_bag(bag, {interfaces.LOOP_TRACKER_STATE.name, interfaces.JUMP_REFERENCE.name,
                          interfaces.JUMP_MPC_TORQUE.name})
    _, recorded = data.array(interfaces.JUMP_MPC_TORQUE)
    times, trackers = data.array(interfaces.LOOP_TRACKER_STATE)
    if len(recorded) == 0 or len(times) == 0:
        raise BagReadError(f"{bag}: no {interfaces.JUMP_MPC_TORQUE.name} or no "
                           f"{interfaces.LOOP_TRACKER_STATE.name}: nothing to replay")
    settings = load_mpc_node_settings(mpc_config)
    model = PlanarModel()
    runner = MpcRunner(JumpingMpc(model, settings.mpc, rate_hz=settings.rate_hz,
                                  horizon_steps=settings.horizon_steps), model)
    for _, reference in data.references:
        runner.add_reference(reference)
    stamps = trackers[:, 0]
    deviations, matched = [], 0
    for row in recorded:
        wanted = interfaces.MpcTorque.from_array(row)
        index = int(np.argmin(np.abs(stamps - wanted.stamp_s)))
        if abs(stamps[index] - wanted.stamp_s) > 1e-7:
            continue
        torque = runner.step(interfaces.TrackerState.from_array(trackers[index]))
        if torque is None or torque.serial != wanted.serial:
            continue
        matched += 1
        deviations.append(torque.delta_tau_nm - wanted.delta_tau_nm)
    errors = np.array(deviations).reshape(-1, 4)
    return MpcReplayReport(
        recorded=len(recorded), matched=matched,
        max_abs_nm=np.abs(errors).max(axis=0) if matched else np.full(4, np.inf),
        rms_nm=np.sqrt(np.mean(errors**2, axis=0)) if matched else np.full(4, np.inf),
        solve_ms=1e3 * np.array(runner.counters.solve_times_s))


def replay_dds(bag: Path, rate: float, topics: list[str] | None,
               wait_for_subscribers_s: float = DEFAULT_WAIT_FOR_SUBSCRIBERS_S) -> int:
    """Republish ``bag`` over DDS (module docstring); returns the exit status."""
    import rclpy
    from mcap.reader import make_reader
    from rclpy.duration import Duration
    from rclpy.qos import ReliabilityPolicy

    from a1_robot.recording import all_recorded_topics
    from a1_robot.ros.qos import qos_profile
    from a1_robot.ros.topics import MessageTypeError, message_class

    known = {t.name: t for t in all_recorded_topics()}
    wanted = set(known) if topics is None else set(topics)
    unknown = wanted - set(known)
    if unknown:
        print(f"a1-jump replay: --topics: not a topic of this project: {sorted(unknown)}",
              file=sys.stderr)
        return 2
    file = mcap_file(bag)
    rclpy.init()
    node = rclpy.create_node("a1_jump_replay")
    publishers = {}
    for name in sorted(wanted):
        try:
            publishers[name] = node.create_publisher(message_class(known[name]), name,
                                                     qos_profile(known[name]))
        except MessageTypeError as error:
            print(f"replay: {name} left out ({error})", file=sys.stderr)
    sent = 0
    try:
        began = time.monotonic()
        unmatched = _wait_for_subscribers(publishers, wait_for_subscribers_s)
        if unmatched:
            print(f"replay: no subscriber after {wait_for_subscribers_s} s on {unmatched}; "
                  "starting anyway", file=sys.stderr)
        elif publishers and wait_for_subscribers_s > 0:
            print(f"replay: every topic has a subscriber after "
                  f"{time.monotonic() - began:.2f} s", file=sys.stderr)
        with open(file, "rb") as stream:
            reader = make_reader(stream)
            start_wall, start_log = time.monotonic(), None
            for _, channel, message in reader.iter_messages(topics=sorted(publishers)):
                if start_log is None:
                    start_log = message.log_time
                due = start_wall + (message.log_time - start_log) * 1e-9 / rate
                delay = due - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                publishers[channel.topic].publish(message.data)
                sent += 1
        for publisher in publishers.values():
            if publisher.qos_profile.reliability == ReliabilityPolicy.RELIABLE:
                publisher.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    print(f"replayed {sent} messages on {len(publishers)} topics from {bag}")
    return 0


def _wait_for_subscribers(publishers: dict, timeout_s: float) -> list[str]:
    """Wait until every publisher has a matched subscriber; returns the topics still without."""
    deadline = time.monotonic() + timeout_s
    while True:
        unmatched = sorted(n for n, p in publishers.items() if p.get_subscription_count() == 0)
        if not unmatched or time.monotonic() >= deadline:
            return unmatched
        time.sleep(0.02)
