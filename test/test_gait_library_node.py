"""The gait library node as a process: references over DDS, height-blind, and its stop policy.

The test plays the simulator's and pd_node's parts: it publishes ``/terrain/stones`` (latched CUBE
markers, with heights) and ``/jump/tracker_state`` (a loop that is active and standing on the
first stone, then one that takes each reference at once and is past its take-off, so the node
releases the next one straight away), and records ``/jump/reference`` and
``/jump/planner_events``.
"""

import itertools
import shutil
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from a1_robot import interfaces
from a1_robot.course import course_from_mapping, load_course, resolve_course_path
from a1_robot.jump_reference import JumpReference
from a1_robot.robot_config import load_robot_config

pytestmark = pytest.mark.integration

REPO = Path(__file__).resolve().parents[1]
SPAN = load_robot_config().foot_span_m
DEADLINE_S = 40.0


class CourseClient:
    """Publishes stones and tracker states, collects references and events (own rclpy context)."""

    def __init__(self, domain_id, course):
        import rclpy
        from std_msgs.msg import Float64MultiArray, String
        from visualization_msgs.msg import Marker, MarkerArray

        from a1_robot.ros.qos import qos_profile

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("gait_library_node_test", context=self.context)
        self.references, self.events = [], []
        markers = MarkerArray()
        for stone in course.stones(SPAN):
            m = Marker(type=Marker.CUBE, action=Marker.ADD, id=stone.index)
            m.header.frame_id = "world"
            m.pose.position.x = stone.center_x_m
            m.pose.position.z = stone.top_z_m - 0.5  # the column's centre: heights do vary
            m.scale.x, m.scale.y, m.scale.z = 0.5, 0.5, 1.0
            markers.markers.append(m)
        self.node.create_publisher(
            MarkerArray, interfaces.TERRAIN_STONES.name, qos_profile(interfaces.TERRAIN_STONES)
        ).publish(markers)
        self.tracker_pub = self.node.create_publisher(
            Float64MultiArray, interfaces.JUMP_TRACKER_STATE.name,
            qos_profile(interfaces.JUMP_TRACKER_STATE))
        self.trunk_x_m = course.stones(SPAN)[0].center_x_m
        self.standing_q: np.ndarray | None = None
        """The standing pose to report (``None``: the trunk at ``trunk_x_m``, joints at 0)."""
        self.node.create_subscription(
            Float64MultiArray, interfaces.JUMP_REFERENCE.name, self.references.append,
            qos_profile(interfaces.JUMP_REFERENCE))
        self.node.create_subscription(
            String, interfaces.JUMP_PLANNER_EVENTS.name, lambda m: self.events.append(m.data),
            qos_profile(interfaces.JUMP_PLANNER_EVENTS))

    def spin_until(self, done, process):
        executor = self.rclpy.executors.SingleThreadedExecutor(context=self.context)
        executor.add_node(self.node)
        deadline = time.monotonic() + DEADLINE_S
        stamp = 0.0
        while not done() and time.monotonic() < deadline:
            stamp += 0.02
            self.tracker_pub.publish(self.tracker_state(stamp))
            executor.spin_once(timeout_sec=0.02)
            if process.process.poll() is not None:
                pytest.fail(f"node exited:\n{process.output()}")
        executor.shutdown()

    def tracker_state(self, stamp_s):
        """A loop standing on the first stone until the first reference, then one that has
        taken every reference and is past the take-off of the last."""
        from a1_robot.ros.arrays import channels_message

        taken = len(self.references)
        if self.standing_q is None:
            q = np.zeros(7)
            q[0] = self.trunk_x_m
        else:
            q = self.standing_q
        state = interfaces.TrackerState(
            stamp_s=stamp_s, loop_mode="active", state_valid=True,
            phase="jumping" if taken else "waiting", segments_received=taken,
            pending_segments=0, serial=taken - 1, jump_index=max(taken - 1, 0), kind="periodic",
            nominal_start_s=0.0, time_in_segment_s=1.0, takeoff_time_s=0.5, support_z_m=0.0,
            mpc_active=False, contact_front=False, contact_rear=False, q=q, v=np.zeros(7))
        return channels_message(interfaces.TRACKER_STATE_LAYOUT, state.to_array())

    def decoded(self):
        out = []
        for msg in self.references:
            dims = [interfaces.MultiArrayDim(d.label, d.size, d.stride) for d in msg.layout.dim]
            out.append(JumpReference.decode(dims, msg.layout.data_offset, np.asarray(msg.data)))
        return out

    def close(self):
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


def run_node(node_runner, tmp_path, ros_domain_id, course, until, params=(),
             client_type=CourseClient):
    """Run the node (``params``: more ``name:=value`` overrides) against a ``client_type``
    until ``until(client)``; returns references, events and the process."""
    overrides = [arg for param in ("start_delay_s:=0.2", *params) for arg in ("-p", param)]
    started = node_runner.start(
        [str(Path(sys.prefix) / "bin" / "gait_library_node"), "--ros-args", *overrides],
        tmp_path, "gait_library_node")
    client = client_type(ros_domain_id, course)
    try:
        client.spin_until(lambda: until(client), started)
        return client.decoded(), list(client.events), started
    finally:
        client.close()
        node_runner.interrupt(started)


def kinds(refs):
    return [reference.kind for reference in refs]


STOP_KIND = interfaces.JUMP_REFERENCE_KINDS.index("stop")
KIND_OFFSET = interfaces.JUMP_REFERENCE_HEADER.index("kind")


def is_stop(client):
    return any(int(m.data[KIND_OFFSET]) == STOP_KIND for m in client.references)


def test_references_ignore_stone_heights(node_runner, tmp_path, ros_domain_id):
    distances = [0.67, 0.78, 0.71]
    flat = course_from_mapping({"distances_m": distances}, "flat")
    rough = course_from_mapping({"distances_m": distances, "heights_m": [-0.04, 0.05, 0.03]},
                                "rough")
    a, _, _ = run_node(node_runner, tmp_path, ros_domain_id, flat, is_stop)
    b, _, _ = run_node(node_runner, tmp_path, ros_domain_id, rough, is_stop)
    assert kinds(a) == kinds(b) == ["start", "periodic", "periodic", "stop"]
    for ra, rb in zip(a, b, strict=True):
        assert (ra.jump_index, ra.distance_m, ra.kind) == (rb.jump_index, rb.distance_m, rb.kind)
        np.testing.assert_array_equal(ra.samples(), rb.samples())
    assert [r.distance_m for r in a] == pytest.approx([0.67, 0.78, 0.71, 0.71])
    # Consecutive references are chained in time (start times: the test's tracker clock).
    for r0, r1 in itertools.pairwise(a):
        assert r1.start_time_s == pytest.approx(r0.start_time_s + r0.duration_s, abs=1e-6)


def test_an_unservable_stone_gives_no_reference_and_a_report(node_runner, tmp_path,
                                                             ros_domain_id):
    course = course_from_mapping({"distances_m": [0.7, 1.25, 0.7]}, "far")
    refs, events, process = run_node(
        node_runner, tmp_path, ros_domain_id, course,
        lambda c: is_stop(c) and any("cannot serve" in e for e in c.events))
    assert kinds(refs) == ["start", "stop"]
    assert refs[1].jump_index == 1
    assert any("cannot serve stone 2" in e and "1.250" in e for e in events)
    assert "cannot serve stone 2" in process.output()


def test_hardware_mode_reads_the_stones_from_a_course_file(node_runner, tmp_path, ros_domain_id):
    from a1_robot.course import load_course

    course = load_course(REPO / "config" / "courses" / "case1.yaml")
    # A bare name is looked up in config/courses/, as for the simulator.
    started = node_runner.start(
        [str(Path(sys.prefix) / "bin" / "gait_library_node"), "--ros-args",
         "-p", "start_delay_s:=0.2", "-p", "course_file:=case1"],
        tmp_path, "gait_library_node")
    # No stones on /terrain/stones this time: an empty course for the client's marker topic.
    client = CourseClient(ros_domain_id, course_from_mapping({"distances_m": [0.7]}, "none"))
    client.trunk_x_m = 0.0
    try:
        client.spin_until(lambda: len(client.references) >= 3, started)
        refs = client.decoded()
    finally:
        client.close()
        node_runner.interrupt(started)
    assert kinds(refs)[:3] == ["start", "periodic", "periodic"]
    assert [r.distance_m for r in refs[:3]] == pytest.approx(course.distances_m[:3])


def test_the_hardware_graph_gives_the_node_its_course(node_runner, tmp_path, ros_domain_id):
    # No simulator on hardware, so nothing publishes /terrain/stones: config/hardware.yaml names
    # the course, the paper's hardware experiment (one 0.6 m jump), and the graph applies it.
    # The robot is put down by hand: it plans the start from where the front feet stand (here
    # 2 cm behind the foothold, so the jump is 0.62 m).
    from a1_jump_bringup.graphs import get_graph, params_file_paths, ros_arguments
    from jump_planner.gait_library import GaitLibrary

    (node,) = [n for n in get_graph("hardware").nodes if n.executable == "gait_library_node"]
    files = params_file_paths(node, REPO / "config")
    started = node_runner.start(
        [str(Path(sys.prefix) / "bin" / "gait_library_node"), *ros_arguments(files),
         "-p", "start_delay_s:=0.2"],
        tmp_path, "gait_library_node")
    client = CourseClient(ros_domain_id, course_from_mapping({"distances_m": [0.7]}, "none"))
    (front_foothold_x_m, *_), _ = load_course(resolve_course_path("experiment_box")) \
        .controller_view().footholds_x_m(SPAN)
    start_gait = GaitLibrary.load(REPO / "gaits").interpolate(0.6, "start")
    client.standing_q = start_gait.placed(0, 0.0, front_foothold_x_m - 0.02,
                                          distance_m=0.6).q[0]
    try:
        client.spin_until(lambda: is_stop(client), started)
        refs = client.decoded()
    finally:
        client.close()
        node_runner.interrupt(started)
    assert kinds(refs) == ["start", "stop"]
    assert [r.distance_m for r in refs] == pytest.approx([0.62, 0.62], abs=1e-4)


class LandingClient(CourseClient):
    """A loop that follows each reference it takes and lands the last one 2 cm short."""

    SHORT_M = 0.02

    def tracker_state(self, stamp_s):
        from a1_robot.ros.arrays import channels_message

        taken = self.decoded()
        if len(taken) < 2:  # standing, then past the start's take-off
            return super().tracker_state(stamp_s)
        landed = taken[1]  # the stop: its measured touchdown, first seen at once
        q = landed.q[0].copy()
        q[0] -= self.SHORT_M
        state = interfaces.TrackerState(
            stamp_s=stamp_s, loop_mode="active", state_valid=True, phase="jumping",
            segments_received=len(taken), pending_segments=0, serial=1,
            jump_index=landed.jump_index, kind=landed.kind,
            nominal_start_s=landed.start_time_s, time_in_segment_s=0.0, takeoff_time_s=None,
            support_z_m=0.0, mpc_active=True, contact_front=True, contact_rear=False, q=q,
            v=np.zeros(7))
        return channels_message(interfaces.TRACKER_STATE_LAYOUT, state.to_array())


def test_anchored_at_touchdowns_the_node_re_plans_the_landed_stop(node_runner, tmp_path,
                                                                  ros_domain_id):
    # The stop is the run's last release: the node must still re-plan it at its touchdown.
    refs, _, _ = run_node(node_runner, tmp_path, ros_domain_id,
                          course_from_mapping({"distances_m": [0.7]}, "one"),
                          lambda client: len(client.references) >= 3,
                          params=("stance_anchor:=touchdowns",), client_type=LandingClient)
    _, stop, copy = refs[:3]
    assert kinds(refs[:3]) == ["start", "stop", "stop"]
    assert (copy.key, copy.start_time_s, copy.distance_m) == (
        stop.key, stop.start_time_s, stop.distance_m)
    np.testing.assert_allclose(copy.q[:, 0], stop.q[:, 0] - LandingClient.SHORT_M, atol=1e-9)


@pytest.mark.parametrize(
    ("keep", "damage", "message"),
    [
        (("periodic", "start"), None, "no stop gait"),
        (("periodic", "stop"), None, "no start gait"),
        (("periodic", "start", "stop"), "start_D0.70.npz", "cannot read gait file"),
    ],
)
def test_refuses_to_start_on_an_incomplete_or_broken_library(node_runner, tmp_path, keep, damage,
                                                              message):
    library = tmp_path / "gaits"
    library.mkdir()
    for path in sorted((REPO / "gaits").glob("*.npz")):
        if path.name.split("_")[0] in keep:
            shutil.copy(path, library / path.name)
    if damage is not None:
        (library / damage).write_bytes((library / damage).read_bytes()[:1000])  # truncated
    started = node_runner.start(
        [str(Path(sys.prefix) / "bin" / "gait_library_node"), "--ros-args",
         "-p", f"gait_directory:={library}"], tmp_path, "gait_library_node")
    assert node_runner.wait_exit(started) == 2
    output = started.output()
    assert message in output
    assert "Traceback" not in output
    if damage is not None:
        assert str(library / damage) in output


@pytest.mark.parametrize(
    ("course_text", "message"),
    [
        (None, "course_file: no_such_course: no such course file"),
        ("distances_m: [0.7, true]\n", "key 'distances_m[1]'"),
    ],
)
def test_refuses_to_start_on_a_bad_course_file(node_runner, tmp_path, course_text, message):
    course_file = "no_such_course"
    if course_text is not None:
        course_file = str(tmp_path / "bad_course.yaml")
        Path(course_file).write_text(course_text)
    started = node_runner.start(
        [str(Path(sys.prefix) / "bin" / "gait_library_node"), "--ros-args",
         "-p", f"course_file:={course_file}"], tmp_path, "gait_library_node")
    assert node_runner.wait_exit(started) == 2
    output = started.output()
    assert message in output
    assert "Traceback" not in output
