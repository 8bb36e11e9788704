"""The gait library node: one interpolated reference per jump, released before each touchdown.

Thin adapter around :class:`jump_planner.release_policy.ReleasePolicy` and
:class:`jump_planner.jump_sequencer.JumpSequencer` (the timing and the policy are documented
there). Inputs: the stones' x positions, from ``/terrain/stones`` (simulation) or a course file
(``course_file``, hardware: a path, or a name in ``config/courses/`` such as ``case1``), and
pd_node's ``/jump/tracker_state`` (the loop's mode, the reference it follows and its phase clock,
the state estimate: which stone the robot stands on when the run begins), on which every release
is timed: the robot clock. Heights are never read. Outputs: ``/jump/reference`` (latched, the
encoding of :meth:`a1_robot.jump_reference.JumpReference.encode`) and ``/jump/planner_events`` (a
stone it cannot serve, the run's end; also logged). Until the run begins it logs what it waits
for, once and then every few seconds.

At start it refuses (:class:`ParameterConfigError`, exit status 2 with the reason) a library
that does not load or lacks any of the three kinds (start, periodic, stop), a course file that
does not load, and a malformed ``config/robot.yaml``.

One single-threaded executor: the stone and tracker-state callbacks never run concurrently, so
the sequencer needs no lock.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, String
from visualization_msgs.msg import Marker, MarkerArray

from a1_robot import interfaces
from a1_robot.config_paths import DataDirNotFoundError, data_dir
from a1_robot.course import ControllerCourse, CourseError, load_course, resolve_course_path
from a1_robot.jump_reference import JumpReference
from a1_robot.param_schema import ParamValue
from a1_robot.planar_model import PlanarModel
from a1_robot.robot_config import RobotConfigError, load_robot_config
from a1_robot.ros.arrays import channels_of, float64_multi_array
from a1_robot.ros.node_main import run_node
from a1_robot.ros.params import ParameterConfigError, ParamSpec, declare_node_parameters
from a1_robot.ros.topics import create_publisher, create_subscription
from a1_robot.ros.waiting import WaitingLog
from jump_planner.gait_file import GaitFileError
from jump_planner.gait_library import GaitLibrary, GaitLibraryError
from jump_planner.jump_sequencer import JumpSequencer, PlannerEvent
from jump_planner.release_policy import STANCE_ANCHORS, ReleasePolicy
from jump_planner.trajopt_settings import TrajoptSettingsError

NODE_NAME = "gait_library_node"
PACKAGE = "jump_planner"
GAITS_SUBDIR = "gaits"
GAIT_FILE_GLOB = "*.npz"
LIBRARY_LOAD_ERRORS = (GaitLibraryError, GaitFileError, TrajoptSettingsError)
"""What :meth:`GaitLibrary.load` raises for a bad library or bad ``config/trajopt.yaml``."""


def _stance_anchor(value: ParamValue) -> str | None:
    return None if value in STANCE_ANCHORS else f"must be one of {STANCE_ANCHORS}"


PARAM_SPECS: dict[str, ParamSpec] = {
    "gait_directory": ParamSpec(
        description="directory of the gait library; empty = the default", read_only=True),
    "course_file": ParamSpec(
        description="course YAML (path, or name in config/courses/) for the stones' x "
                    "(hardware); empty = /terrain/stones",
        read_only=True),
    "start_delay_s": ParamSpec(
        description="delay from readiness to the start reference [s]", read_only=True,
        min_value=0.0, max_value=60.0),
    "lead_time_s": ParamSpec(
        description="release a reference this long before its touchdown [s]", read_only=True,
        min_value=0.001, max_value=1.0),
    "stance_anchor": ParamSpec(
        description=f"plan references from the measured front feet: one of {STANCE_ANCHORS} "
                    "(the start; also each touchdown)", read_only=True, check=_stance_anchor),
    "max_reanchor_delay_s": ParamSpec(
        description="re-plan a landed jump only from a tracker state at most this long after "
                    "its touchdown [s]", read_only=True, min_value=0.0, max_value=0.1),
    "max_anchor_shift_m": ParamSpec(
        description="front feet measured further than this from their foothold are not "
                    "planned from [m]", read_only=True, min_value=0.0, max_value=0.2),
}


def default_gait_directory() -> Path:
    """Return the library: ``gaits/`` beside ``config/``, of the source tree, or installed.

    The lookup is :func:`a1_robot.config_paths.data_dir`'s.

    Raises:
        ParameterConfigError: none of them holds gait files.
    """
    try:
        return data_dir(GAITS_SUBDIR, PACKAGE, GAIT_FILE_GLOB)
    except DataDirNotFoundError as error:
        raise ParameterConfigError(f"gait_directory: empty and {error}") from None


def footholds_from_markers(
    markers: MarkerArray, foot_span_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(front_x, rear_x)`` of the stones on ``/terrain/stones``, sorted along x.

    Only ``pose.position.x`` (a stone's centre) is read: heights (z) and sizes are unknown to
    the controllers. The footholds follow the course's rule
    (:meth:`a1_robot.course.ControllerCourse.footholds_x_m`).
    """
    centres = np.sort([
        m.pose.position.x for m in markers.markers
        if m.type == Marker.CUBE and m.action == Marker.ADD
    ])
    if len(centres) == 0:
        return np.zeros(0), np.zeros(0)
    view = ControllerCourse(name=interfaces.TERRAIN_STONES.name,
                            distances_m=tuple(float(d) for d in np.diff(centres)))
    front, rear = view.footholds_x_m(foot_span_m)
    return front + centres[0], rear + centres[0]


def jump_reference_message(reference: JumpReference) -> Float64MultiArray:
    """Return the ``/jump/reference`` message of a jump reference."""
    return float64_multi_array(*reference.encode())


class GaitLibraryNode(Node):
    """Publishes the next jump's reference from the library and the stones ahead."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        self.params = declare_node_parameters(self, NODE_NAME, PARAM_SPECS)
        try:
            self._foot_span_m = load_robot_config().foot_span_m
        except RobotConfigError as error:
            raise ParameterConfigError(f"robot config: {error}") from None
        directory = (Path(self.params["gait_directory"]) if self.params["gait_directory"]
                     else default_gait_directory())
        try:
            # A run needs all three kinds: refuse to start without them.
            model = PlanarModel()
            library = GaitLibrary.load(directory, model,
                                       required_kinds=interfaces.JUMP_REFERENCE_KINDS)
        except LIBRARY_LOAD_ERRORS as error:
            raise ParameterConfigError(f"gait_directory: {error}") from None
        self._sequencer = JumpSequencer(library, float(self.params["lead_time_s"]),
                                        float(self.params["max_anchor_shift_m"]))
        self._policy = ReleasePolicy(
            self._sequencer, float(self.params["start_delay_s"]),
            model, str(self.params["stance_anchor"]), float(self.params["max_reanchor_delay_s"]))
        self._tracker: interfaces.TrackerState | None = None
        self._ref_pub = create_publisher(self, interfaces.JUMP_REFERENCE)
        self._event_pub = create_publisher(self, interfaces.JUMP_PLANNER_EVENTS)
        create_subscription(self, interfaces.JUMP_TRACKER_STATE, self._on_tracker_state)
        self._waiting = WaitingLog(self, self._waiting_for)
        if self.params["course_file"]:
            try:
                course = load_course(resolve_course_path(str(self.params["course_file"])))
            except CourseError as error:
                raise ParameterConfigError(f"course_file: {error}") from None
            self._set_stones(*course.controller_view().footholds_x_m(self._foot_span_m))
        else:
            create_subscription(self, interfaces.TERRAIN_STONES, self._on_stones)
        low, high = library.range_m()
        self.get_logger().info(
            f"library {directory}: D in [{low:.2f}, {high:.2f}] m, kinds {library.kinds()}"
        )

    def _set_stones(self, fronts: np.ndarray, rears: np.ndarray) -> None:
        current = self._sequencer.front_footholds_x_m
        if self._sequencer.started and len(fronts) != len(current):
            # Stone indices of released references must keep their meaning during a run.
            self.get_logger().error(
                f"ignoring stones: {len(fronts)} stones, the run started with {len(current)}")
            return
        try:
            self._sequencer.set_footholds(fronts, rears)
        except ValueError as error:
            self.get_logger().error(f"ignoring stones: {error}")

    def _on_stones(self, msg: MarkerArray) -> None:
        self._set_stones(*footholds_from_markers(msg, self._foot_span_m))

    def _waiting_for(self) -> str | None:
        if self._sequencer.started:
            return None
        if not self._sequencer.has_stones:
            return f"waiting for the stones on {interfaces.TERRAIN_STONES.name}"
        if self._tracker is None:
            return (f"waiting for pd_node's {interfaces.JUMP_TRACKER_STATE.name} (is pd_node "
                    "running and configured?)")
        if not ReleasePolicy.ready(self._tracker):
            return (f"waiting for pd_node to be active and standing with a trusted state "
                    f"(loop {self._tracker.loop_mode}, phase {self._tracker.phase}, state "
                    f"{'trusted' if self._tracker.state_valid else 'not trusted'})")
        return None

    def _on_tracker_state(self, msg: Float64MultiArray) -> None:
        try:
            tracker = interfaces.TrackerState.from_array(
                channels_of(interfaces.TRACKER_STATE_LAYOUT, msg))
        except interfaces.ArrayLayoutError as error:
            self.get_logger().error(f"ignoring a malformed tracker state: {error}",
                                    throttle_duration_sec=5.0)
            return
        self._tracker = tracker
        try:  # after the run's last release too: the policy may still re-plan its stop
            self._emit(self._policy.step(tracker))
        except ValueError as error:
            # The sequencer reports library problems as events, but a reference it cannot
            # build (JumpReferenceError) or a sequencer bug would kill the executor: this is
            # the last line of defence. Stop releasing, report (events only: cannot raise).
            self.get_logger().error(f"planner error: {error}")
            self._emit(self._sequencer.abort(f"planner error: {error}"))
        self._waiting.update()

    def _emit(self, items: list[JumpReference | PlannerEvent]) -> None:
        for item in items:
            if isinstance(item, JumpReference):
                self._ref_pub.publish(jump_reference_message(item))
                self.get_logger().info(
                    f"reference {item.kind} from stone {item.jump_index}: D = "
                    f"{item.distance_m:.3f} m, start {item.start_time_s:.3f} s"
                )
            else:
                (self.get_logger().warning if item.cannot_serve else self.get_logger().info)(
                    item.message)
                self._event_pub.publish(String(data=item.message))


def main(args: list[str] | None = None) -> None:
    """Console-script entry point (``ros2 run jump_planner gait_library_node``)."""
    run_node(GaitLibraryNode, args)


if __name__ == "__main__":
    main()
