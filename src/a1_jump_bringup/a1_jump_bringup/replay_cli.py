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
  current ``config/mpc_node.yaml`` or ``--mpc-config``, OSQP's wall-time cap lifted as in the
  harness) on the recorded inputs as the run's MPC got them: every tracker state it was stepped
  on (the topic the bag's ``custom_data`` names, else mpc_node's ``/jump/tracker_state``) with
  each reference and each weighing of the standing robot (``/jump/payload_estimate``: the runs'
  weights) added before the first tracker state logged at or after it. Stepping on every
  one, not only on those of the recorded corrections, repeats the solves that published nothing
  (a failed solve forgets its warm start); adding the references in order keeps the one in use
  among the few the runner keeps. It pairs its corrections with the recorded ones by stamp and
  serial and reports the deviation (max and RMS per motor) and its solves; exit 1 when a
  recorded correction has no counterpart, the replay makes one the bag lacks, or a deviation
  passes ``--tolerance-nm``: a regression check for controller changes. A headless bag
  reproduces bit for bit; a graph bag cannot (README, *Replay*: mpc_node keeps the wall-time
  cap, under which OSQP returns an inaccurate iterate that is published).
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from a1_jump_bringup.bag_data import BagReadError, bag_metadata, mcap_file, read_bag
from a1_robot import interfaces
from a1_robot.recording import stamp_ns

DEFAULT_WAIT_FOR_SUBSCRIBERS_S = 5.0
"""Measured: a subscriber in another process matched 2.8 s after the publishers were created
(this 2-core machine under load); a replay nobody listens to starts after this long."""
ACK_TIMEOUT_S = 5.0
"""How long the reliable topics' last messages may take to be acknowledged at the end."""
DEFAULT_TOLERANCE_NM = 0.05
"""``--mpc``'s default bound on any motor's deviation. A headless bag replays bit for bit (Case I:
0 N m), so the bound only leaves room for another machine's last-digit floating point; it is far
below what a setting change moves on Case I (halving OSQP's eps 0.21 N m, doubling the force
weight 1.1 N m, ten times the x weight 12.5 N m)."""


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
        tracker_topic: the topic whose tracker states the MPC was stepped on.
        recorded: corrections in the bag.
        matched: those the re-run produced too, at the same stamp and serial.
        unrecorded: corrections the re-run produced that the bag does not have.
        max_abs_nm, rms_nm: (4,) per pair motor over the matched (MPC_TORQUE_LAYOUT's dtau
            channels; inf when none matched).
        solve_ms: the re-run's solve times (ms).
        failed: the re-run's solves that published nothing (a cap reached, infeasible).
        references_refused: recorded references the re-run's MPC could not use, those the
            bag's reading refused included (as mpc_node, it goes on without them).
    """

    tracker_topic: str
    recorded: int
    matched: int
    unrecorded: int
    max_abs_nm: np.ndarray
    rms_nm: np.ndarray
    solve_ms: np.ndarray
    failed: int
    references_refused: int

    def within(self, tolerance_nm: float) -> bool:
        """Every recorded correction reproduced within ``tolerance_nm``, and no other one."""
        return (self.recorded > 0 and self.matched == self.recorded and self.unrecorded == 0
                and bool(np.all(self.max_abs_nm <= tolerance_nm)))

    def format(self) -> str:
        """Return the report as text."""
        names = interfaces.MPC_TORQUE_LAYOUT.channels[2:]
        lines = [f"MPC replay on {self.tracker_topic}: {self.matched} of {self.recorded} "
                 f"recorded corrections reproduced (same stamp and serial), "
                 f"{self.recorded - self.matched} without a counterpart, {self.unrecorded} "
                 "produced that the bag does not have"]
        for name, peak, rms in zip(names, self.max_abs_nm, self.rms_nm, strict=True):
            lines.append(f"  {name:22s} max {peak:.3e} N m, RMS {rms:.3e} N m")
        lines.append(f"  {len(self.solve_ms)} solves, {self.failed} failed, "
                     f"{self.references_refused} references refused")
        if len(self.solve_ms):
            lines[-1] += (f"; solve ms p50 {np.percentile(self.solve_ms, 50):.2f}, p99 "
                          f"{np.percentile(self.solve_ms, 99):.2f}, max {self.solve_ms.max():.2f}")
        return "\n".join(lines)


def replay_mpc(bag: Path, mpc_config: Path | None = None) -> MpcReplayReport:
    """Re-run the MPC core on ``bag``'s inputs (module docstring).

    Raises:
        BagReadError: the bag has no corrections or no tracker states the MPC was stepped on.
    """
    from a1_jump_bringup.harness import without_wall_time_cap
    from a1_jump_bringup.headless_recorder import MPC_TRACKER_TOPIC_KEY
    from a1_robot.planar_model import PlanarModel
    from jump_mpc.horizon_reference import HorizonError
    from jump_mpc.jumping_mpc import JumpingMpc
    from jump_mpc.mpc_runner import MpcRunner
    from jump_mpc.mpc_settings import load_mpc_node_settings

    tracker_topic = _mpc_tracker_topic(bag, MPC_TRACKER_TOPIC_KEY)
    data = read_bag(bag, {tracker_topic.name, interfaces.JUMP_REFERENCE.name,
                          interfaces.JUMP_MPC_TORQUE.name, interfaces.JUMP_PAYLOAD_ESTIMATE.name})
    _, recorded = data.array(interfaces.JUMP_MPC_TORQUE)
    times, trackers = data.array(tracker_topic)
    if len(recorded) == 0 or len(times) == 0:
        raise BagReadError(f"{bag}: no {interfaces.JUMP_MPC_TORQUE.name} or no "
                           f"{tracker_topic.name}: nothing to replay")
    settings = load_mpc_node_settings(mpc_config)
    model = PlanarModel()
    runner = MpcRunner(JumpingMpc(model, without_wall_time_cap(settings.mpc),
                                  rate_hz=settings.rate_hz,
                                  horizon_steps=settings.horizon_steps), model)
    references = data.references
    # each weighing of the standing robot, (log time s, values); a bag recorded before the
    # weighing existed has none, and its runs replay on the nominal weights, as they ran
    weighings = list(zip(*data.array(interfaces.JUMP_PAYLOAD_ESTIMATE), strict=True))
    replayed: dict[tuple[int, int], interfaces.MpcTorque] = {}
    next_reference = next_weighing = 0
    for time_s, row in zip(times, trackers, strict=True):
        while next_reference < len(references) and references[next_reference][0] <= time_s:
            try:  # as mpc_node: a reference it cannot use is counted (reported) and skipped
                runner.add_reference(references[next_reference][1])
            except HorizonError:
                pass
            next_reference += 1
        while next_weighing < len(weighings) and weighings[next_weighing][0] <= time_s:
            try:  # as mpc_node: a malformed weighing is refused
                runner.add_payload_estimate(
                    interfaces.PayloadEstimate.from_array(weighings[next_weighing][1]))
            except interfaces.ArrayLayoutError:
                pass
            next_weighing += 1
        torque = runner.step(interfaces.TrackerState.from_array(row))
        if torque is not None:
            replayed[_correction_key(torque)] = torque
    deviations = []
    for row in recorded:
        wanted = interfaces.MpcTorque.from_array(row)
        torque = replayed.pop(_correction_key(wanted), None)
        if torque is not None:
            deviations.append(torque.delta_tau_nm - wanted.delta_tau_nm)
    errors = np.array(deviations).reshape(-1, 4)
    matched = len(deviations)
    return MpcReplayReport(
        tracker_topic=tracker_topic.name, recorded=len(recorded), matched=matched,
        unrecorded=len(replayed),
        max_abs_nm=np.abs(errors).max(axis=0) if matched else np.full(4, np.inf),
        rms_nm=np.sqrt(np.mean(errors**2, axis=0)) if matched else np.full(4, np.inf),
        solve_ms=1e3 * np.array(runner.counters.solve_times_s), failed=runner.counters.failures,
        references_refused=runner.counters.rejected_references + len(data.refused_references))


def _mpc_tracker_topic(bag: Path, key: str) -> interfaces.Topic:
    """The topic the run's MPC was stepped on: the bag's ``custom_data[key]``, else mpc_node's.

    Raises:
        BagReadError: no metadata; the key names no tracker-state topic.
    """
    name = (bag_metadata(bag).get("custom_data") or {}).get(
        key, interfaces.JUMP_TRACKER_STATE.name)
    topics = {t.name: t for t in (interfaces.JUMP_TRACKER_STATE, interfaces.LOOP_TRACKER_STATE)}
    if name not in topics:
        raise BagReadError(f"{bag}/metadata.yaml: custom_data.{key}: {name!r} is not one of "
                           f"{sorted(topics)}")
    return topics[name]


def _correction_key(torque: interfaces.MpcTorque) -> tuple[int, int]:
    """A correction's identity: the tracker state it was solved from (stamp in ns, serial)."""
    return stamp_ns(torque.stamp_s), torque.serial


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
            start_wall, start_log = 0.0, None
            for _, channel, message in reader.iter_messages(topics=sorted(publishers)):
                if start_log is None:
                    # the schedule starts with the first message in hand, not before the
                    # index and first chunk are read: a late start would be made up by
                    # publishing the backlog faster than the rate
                    start_wall, start_log = time.monotonic(), message.log_time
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
