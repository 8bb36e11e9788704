"""``a1-jump run``: run a course end to end and judge it, in the node graph or headless.

Graph mode (the default) is the product: ``sim_node``, ``pd_node``, ``mpc_node`` (unless
``--no-mpc``) and ``gait_library_node`` run as separate processes, started from
:mod:`a1_jump_bringup.graphs` as the launch files are, talking Fast DDS and the A1 UDP protocol
(on a free loopback port). This command configures and activates ``pd_node`` through its
lifecycle services, follows the run on ``/evaluation/summary`` (sim_node's judge) and
``/jump/tracker_state``, prints each jump's row as it lands, and ends the run when the robot has
stood ``SETTLE_S`` of robot time after the last jump reference, has fallen, or the wall-clock
timeout passed. It then deactivates ``pd_node``, stops every process (SIGINT, then harder) and
checks each exit status. The nodes' output goes to ``<log dir>/graph.log``.

``--headless`` runs the same cores in one process (:mod:`a1_jump_bringup.harness`).

Both print the same table and write the same summary (:mod:`a1_jump_bringup.run_report`);
exit 0 when the run succeeded, 1 when it did not (or a node failed), 2 for bad input.

Recording (default on): the run's rosbag2 MCAP bag goes into ``--record DIR`` or a new
``runs/<course>-<time>/`` (pd_node writes it in graph mode, :mod:`a1_jump_bringup.
headless_recorder` headless); the plots of :mod:`a1_jump_bringup.bag_plot` follow into
``DIR/plots/``. SIGINT and SIGTERM end the run cleanly, the bag closed.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import signal
import socket
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import TextIO

from a1_jump_bringup.graphs import get_graph
from a1_jump_bringup.run_report import (
    TABLE_HEADER,
    format_summary,
    jump_row,
    run_summary,
)
from a1_robot.config_paths import config_dir
from a1_robot.course import Course, CourseError, load_course, resolve_course_path

STATE_CHOICES = ("estimator", "ground-truth")
SETTLE_S = 0.5
"""Robot time the robot must stand after the run's last jump reference before the run ends."""
STARTUP_TIMEOUT_S = 90.0
"""Wall time the graph gets to come up (Python start-up, DDS discovery, a loaded machine)."""
MIN_REAL_TIME_FACTOR = 0.25
"""The wall-clock timeout assumes the graph runs at least this fast."""
PLANNER_ENDS = ("no jump", "planner stopped")
"""Planner events after which no run follows (``jump_planner.jump_sequencer``'s wording)."""
GROUND_TRUTH_RATE_HZ = 1000.0
"""sim_node's odometry rate when pd_node closes its loop on the truth (the loop's rate)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add this subcommand's options."""
    parser.add_argument("--course", default="case1",
                        help="course file, or the name of one in config/courses/ "
                             "(default: %(default)s)")
    parser.add_argument("--headless", action="store_true",
                        help="the same cores in one process, on simulated time")
    parser.add_argument("--no-mpc", action="store_true", help="PD + feed-forward alone")
    parser.add_argument("--no-mocap", action="store_true",
                        help="no motion capture: the estimator on proprioception alone")
    parser.add_argument("--state", choices=STATE_CHOICES, default=None,
                        help="the controller's state (graph default: estimator; headless: "
                             "the harness's default)")
    parser.add_argument("--summary", type=Path, default=None, help="write the summary JSON here")
    parser.add_argument("--log-dir", type=Path, default=None,
                        help="graph mode: where the nodes' output goes (default: a new "
                             "temporary directory)")
    record = parser.add_mutually_exclusive_group()
    record.add_argument("--record", type=Path, default=None, metavar="DIR",
                        help="write the run's rosbag2 MCAP bag into this new directory "
                             "(default: runs/<course>-<time>/)")
    record.add_argument("--no-record", action="store_true", help="do not record")
    parser.add_argument("--no-plot", action="store_true",
                        help="do not plot the recorded bag at the end")


def default_bag_path(course_name: str, now: datetime.datetime | None = None) -> Path:
    """Return ``runs/<course>-<YYYYmmdd-HHMMSS>`` (relative to the working directory)."""
    now = datetime.datetime.now() if now is None else now
    return Path("runs") / f"{course_name}-{now:%Y%m%d-%H%M%S}"


class _Terminated(KeyboardInterrupt):
    """SIGTERM, handled as Ctrl-C: the run ends cleanly and its bag is closed."""


def _on_sigterm(signum: int, frame: object) -> None:
    raise _Terminated


def run(args: argparse.Namespace) -> int:
    """Run the course; returns the exit status."""
    try:
        course = load_course(resolve_course_path(args.course))
    except CourseError as error:
        print(f"a1-jump run: {error}", file=sys.stderr)
        return 2
    bag = None if args.no_record else (args.record or default_bag_path(course.name))
    if bag is not None:
        bag = bag.resolve()
        if bag.exists():
            print(f"a1-jump run: --record: {bag} exists; a bag is never overwritten",
                  file=sys.stderr)
            return 2
        bag.parent.mkdir(parents=True, exist_ok=True)
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        if args.headless:
            summary = _run_headless(course, args, bag)
        else:
            graph = GraphRun(course, use_mpc=not args.no_mpc, state=args.state or "estimator",
                             log_dir=args.log_dir, mocap=not args.no_mocap, bag=bag)
            summary = graph.run()
    except KeyboardInterrupt as interrupt:
        what = "SIGTERM" if isinstance(interrupt, _Terminated) else "interrupted"
        print(f"a1-jump run: {what}: the run stopped"
              + (f"; bag {bag}" if bag is not None else ""), file=sys.stderr)
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)
    print(format_summary(summary))
    if args.summary is not None:
        args.summary.write_text(json.dumps(summary, indent=2) + "\n")
    if bag is not None and (bag / "metadata.yaml").is_file() and not args.no_plot:
        from a1_jump_bringup.bag_plot import plot_bag

        try:
            written = plot_bag(bag, bag / "plots")
            print(f"plots: {len(written)} PNGs in {bag / 'plots'}")
        except Exception as error:  # noqa: BLE001 - a plot never turns a run's verdict
            print(f"a1-jump run: plotting {bag} failed: {error}", file=sys.stderr)
    return 0 if summary["success"] else 1


def _run_headless(course: Course, args: argparse.Namespace, bag: Path | None = None) -> dict:
    from a1_jump_bringup.harness import (
        DEFAULT_STATE_SOURCE,
        HarnessSettings,
        LockstepHarness,
        summary_of,
    )
    from a1_robot.config_paths import data_dir
    from jump_planner.gait_library import GaitLibrary

    settings = HarnessSettings.from_config(use_mpc=not args.no_mpc,
                                           state_source=args.state or DEFAULT_STATE_SOURCE,
                                           mocap=not args.no_mocap)
    library = GaitLibrary.load(data_dir("gaits", "jump_planner", "*.npz"))
    harness = LockstepHarness(course, settings, library)
    if bag is None:
        result = harness.run()
    else:
        from a1_jump_bringup.headless_recorder import HeadlessRecorder
        from a1_robot.recording import BagWriter

        recorder = HeadlessRecorder(BagWriter(bag, custom_data={
            "recorded_by": "a1-jump run --headless", "course": course.name,
            "state_source": settings.state_source}))
        try:
            result = harness.run(recorder=recorder)
        except KeyboardInterrupt:
            recorder.finish({"interrupted": True})
            print(f"interrupted; bag closed: {bag}", file=sys.stderr)
            raise
    print(TABLE_HEADER)
    for jump in result.jumps:
        print(jump_row(jump.to_dict()))
    summary = summary_of(result)
    if bag is not None:
        summary["bag"] = str(bag)
        counts = recorder.finish(summary)
        print(f"bag {bag}: {sum(counts.values())} messages, {recorder.loop.ticks} loop ticks")
    return summary


def free_udp_port() -> int:
    """Return a loopback UDP port that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


class GraphRun:
    """One run of the node graph over a course (module docstring).

    Args:
        course: the course (sim_node builds it; the planner reads its stones from sim_node).
        use_mpc: start mpc_node.
        state: ``estimator`` or ``ground-truth`` (pd_node's ``state_source``).
        log_dir: where ``graph.log`` goes (``None``: a new temporary directory).
        out: where the rows and progress go.
        mocap: sim_node's simulated motion capture on (its ``mocap_rate_hz``) or off.
    """

    def __init__(self, course: Course, use_mpc: bool, state: str,
                 log_dir: Path | None = None, out: TextIO | None = None,
                 mocap: bool = True, bag: Path | None = None) -> None:
        self.course = course
        self.bag = bag
        """The bag pd_node records into (``None``: no recording)."""
        self.mocap = mocap
        self.use_mpc = use_mpc
        self.state = state
        self.log_dir = log_dir or Path(tempfile.mkdtemp(prefix="a1-jump-run-"))
        self.out = out or sys.stdout
        self.udp_port = free_udp_port()
        self.jumps: list[dict] = []
        """The judge's per-jump records at the end of :meth:`run`."""
        self.diagnostics: dict[str, dict[str, str]] = {}
        """Each node's last ``/diagnostics`` values at the end of :meth:`run`."""

    def node_arguments(self) -> dict[str, list[str]]:
        """Return each node's extra ``-p`` overrides for this run."""
        port = str(self.udp_port)
        course_path = str((self.course.path or resolve_course_path(self.course.name)).resolve())
        sim = ["-p", f"course_file:={course_path}", "-p", f"udp_port:={port}"]
        pd = ["-p", f"robot_port:={port}"]
        if self.bag is not None:
            pd += ["-p", f"record_path:={Path(self.bag).resolve()}"]
        if not self.mocap:
            sim += ["-p", "mocap_rate_hz:=0.0"]
        if self.state == "ground-truth":
            pd += ["-p", "state_source:=ground_truth"]
            sim += ["-p", f"odom_rate_hz:={GROUND_TRUTH_RATE_HZ}"]
        return {"sim_node": sim, "pd_node": pd}

    def children(self) -> list:
        """Return the graph's processes (:class:`a1_jump_bringup.runner.ChildSpec`)."""
        from a1_jump_bringup.runner import ChildSpec, graph_children

        graph = get_graph("sim")
        extra = self.node_arguments()
        specs = []
        for spec in graph_children(graph, config_dir()):
            if spec.name == "mpc_node" and not self.use_mpc:
                continue
            argv = list(spec.argv)
            if spec.name in extra:
                argv += ([] if "--ros-args" in argv else ["--ros-args"]) + extra[spec.name]
            specs.append(ChildSpec(spec.name, tuple(argv)))
        return specs

    def run(self) -> dict:
        """Run the graph; returns the summary (a graph that did not start fails it)."""
        from a1_jump_bringup.runner import Child, exit_status, stop_children

        self.log_dir.mkdir(parents=True, exist_ok=True)
        log_path = self.log_dir / "graph.log"
        print(f"graph: {', '.join(s.name for s in self.children())}; UDP port "
              f"{self.udp_port}; node output in {log_path}", file=self.out, flush=True)
        with open(log_path, "w") as log:
            lock = threading.Lock()
            children = [Child(spec, log, lock) for spec in self.children()]
            monitor = None
            try:
                monitor = RunMonitor(self.course, self.out)
                outcome = monitor.follow(children)
            finally:
                if monitor is not None:
                    monitor.close()
                stop_children(children, 5.0)
                for child in children:
                    child.finish_output()
        statuses = {c.spec.name: exit_status(c.process.returncode) for c in children}
        failures = list(outcome.failures)
        failures += [f"{name} exited with status {status}"
                     for name, status in statuses.items() if status != 0]
        print(f"exit statuses: {statuses}", file=self.out)
        self.jumps = (outcome.evaluation or {}).get("jumps", [])
        self.diagnostics = outcome.diagnostics
        summary = outcome.summary(self, failures)
        if self.bag is not None:
            if (self.bag / "metadata.yaml").is_file():
                summary["bag"] = str(self.bag)
                print(f"bag: {self.bag}", file=self.out)
            else:
                summary["failure"] = (summary["failure"] or []) + [
                    f"bag {self.bag} incomplete: no metadata.yaml (see {log_path})"]
                summary["success"] = False
        return summary


class RunOutcome:
    """What the monitor saw of a graph run."""

    def __init__(self) -> None:
        self.evaluation: dict | None = None
        self.failures: list[str] = []
        self.diagnostics: dict[str, dict[str, str]] = {}
        self.robot_time_s = (math.nan, math.nan)
        self.wall_time_s = (math.nan, math.nan)

    def summary(self, run: GraphRun, failures: list[str]) -> dict:
        """Return the run summary (the contract of :mod:`a1_jump_bringup.run_report`)."""
        evaluation = self.evaluation or {}
        jumps = evaluation.get("jumps", [])
        # the judge's reasons (sim_node's RunJudge.failures, the headless harness's rule)
        failures = list(evaluation.get("failures", ["no evaluation from sim_node"])) + failures
        pd = self.diagnostics.get("pd_node", {})
        mpc = self.diagnostics.get("mpc_node", {})

        def figures(values: dict[str, str], prefix: str, names: tuple[str, ...],
                    unit: str) -> dict | None:
            keys = {name: f"{prefix}{name}_{unit}" for name in names}
            if not all(key in values for key in keys.values()):
                return None
            return {name: float(values[key]) for name, key in keys.items()}

        robot = self.robot_time_s[1] - self.robot_time_s[0]
        wall = self.wall_time_s[1] - self.wall_time_s[0]
        return run_summary(
            course=run.course.name, mode="graph", state=run.state, jumps=jumps,
            jumps_planned=run.course.num_jumps, failures=failures,
            max_asked_nm=float(evaluation.get("max_abs_law_nm", 0.0)),
            saturated_fraction=float(evaluation.get("saturated_fraction", 0.0)),
            max_friction_ratio=float(mpc.get("max_friction_ratio", "nan")),
            pitch_rmse_rad=float(evaluation.get("pitch_rmse_rad") or math.nan),
            lateral_drift_m=float(evaluation.get("lateral_drift_m", math.nan)),
            mpc_solve_ms=figures(mpc, "run_solve_", ("p50", "p99"), "ms"),
            pd_period_us=figures(pd, "run_period_", ("p50", "p99", "max"), "us"),
            pd_compute_us=figures(pd, "run_compute_", ("p50", "p99"), "us"),
            real_time_factor=robot / wall if wall > 0 else math.nan,
        )


class RunMonitor:
    """An rclpy node (own context) that follows a graph run and drives pd_node's lifecycle."""

    def __init__(self, course: Course, out: TextIO) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from std_msgs.msg import Float64MultiArray, String

        from a1_jump_bringup.lifecycle_client import LifecycleClient
        from a1_robot import interfaces
        from a1_robot.ros.diagnostics import diagnostic_values
        from a1_robot.ros.topics import create_subscription

        self._rclpy = rclpy
        self._interfaces = interfaces
        self.course = course
        self.out = out
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("a1_jump_run", context=self.context)
        self.lifecycle = LifecycleClient(self.context, "pd_node")
        self.outcome = RunOutcome()
        self.tracker = None
        self.events: list[str] = []
        self._diagnostic_values = diagnostic_values

        def on_evaluation(msg: String) -> None:
            self.outcome.evaluation = json.loads(msg.data)

        def on_tracker(msg: Float64MultiArray) -> None:
            from a1_robot.ros.arrays import channels_of

            try:
                self.tracker = interfaces.TrackerState.from_array(
                    channels_of(interfaces.TRACKER_STATE_LAYOUT, msg))
            except interfaces.ArrayLayoutError:
                pass

        def on_diagnostics(msg: DiagnosticArray) -> None:
            self.outcome.diagnostics.update(diagnostic_values(msg))

        create_subscription(self.node, interfaces.EVALUATION_SUMMARY, on_evaluation)
        create_subscription(self.node, interfaces.JUMP_TRACKER_STATE, on_tracker)
        create_subscription(self.node, interfaces.DIAGNOSTICS, on_diagnostics)
        create_subscription(self.node, interfaces.JUMP_PLANNER_EVENTS,
                            lambda msg: self.events.append(msg.data))
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _spin(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=max(0.0, min(0.05, deadline - time.monotonic())))

    def follow(self, children: list) -> RunOutcome:
        """Configure and activate pd_node, follow the run to its end, deactivate it."""
        from a1_jump_bringup.lifecycle_client import LifecycleError

        outcome = self.outcome
        try:
            for transition in ("configure", "activate"):
                if not self.lifecycle.change(transition, STARTUP_TIMEOUT_S):
                    outcome.failures.append(f"pd_node refused {transition}")
                    return outcome
        except LifecycleError as error:
            outcome.failures.append(f"pd_node: {error}")
            return outcome
        start_wall = time.monotonic()
        timeout_s = STARTUP_TIMEOUT_S + (2.0 + 0.6 * (self.course.num_jumps + 2)) / (
            MIN_REAL_TIME_FACTOR)
        printed = 0
        start_robot = None
        print(TABLE_HEADER, file=self.out, flush=True)
        while True:
            self._spin(0.05)
            if start_robot is None and self.tracker is not None:
                start_robot = self.tracker.stamp_s
            exited = [c.spec.name for c in children if c.process.poll() is not None]
            if exited:
                outcome.failures.append(f"{', '.join(exited)} exited during the run")
                break
            evaluation = outcome.evaluation or {}
            jumps = evaluation.get("jumps", [])
            ended = evaluation.get("run_ended_s")
            while printed < len(jumps) and (jumps[printed]["final"] or ended is not None):
                print(jump_row(jumps[printed]), file=self.out, flush=True)
                printed += 1
            if evaluation.get("fallen") or evaluation.get("fault"):
                outcome.failures.append(evaluation.get("fallen") or evaluation["fault"])
                break
            if (ended is not None and self.tracker is not None
                    and self.tracker.stamp_s >= ended + SETTLE_S):
                break
            mode = None if self.tracker is None else self.tracker.loop_mode
            if mode in ("tripped", "estopped") or (
                    mode == "inactive" and self.tracker.stamp_s > start_robot + 1.0):
                outcome.failures.append(f"pd_node's loop {self.tracker.loop_mode}")
                break
            ending = [e for e in self.events if e.startswith(PLANNER_ENDS)]
            if ending and ended is None:
                outcome.failures.append(f"planner: {ending[0]}")
                break
            if time.monotonic() - start_wall > timeout_s:
                outcome.failures.append(f"timeout after {timeout_s:.0f} s of wall time")
                break
        end_wall = time.monotonic()
        end_robot = self.tracker.stamp_s if self.tracker is not None else math.nan
        self._spin(1.2)  # a fresh evaluation and a diagnostics report after the end
        evaluation = outcome.evaluation or {}
        for jump in evaluation.get("jumps", [])[printed:]:
            print(jump_row(jump), file=self.out, flush=True)
        outcome.robot_time_s = (start_robot if start_robot is not None else math.nan,
                                end_robot)
        outcome.wall_time_s = (start_wall, end_wall)
        try:
            self.lifecycle.change("deactivate", 5.0)
        except LifecycleError as error:
            outcome.failures.append(f"pd_node: {error}")
        return outcome

    def close(self) -> None:
        """Destroy the monitor's node and context."""
        self.lifecycle.close()
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)
