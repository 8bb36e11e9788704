"""The headless lockstep harness, closed loop in MuJoCo: outcomes, not "it ran".

- The first three jumps of Case I (0.67, 0.78, 0.71 m) with PD + MPC land every foot within
  LANDING_BOUND_M of its foothold. Why that bound: a stone's top reaches 5 cm (the course
  margin) plus a foot radius (2 cm) beyond each foothold, so 5 cm keeps 2 cm of stone under the
  foot. It was 4 cm while these runs landed within about 1 cm; with the stances' Kd 4.5 the
  rear feet land 2-5 cm ahead (the README's robust-loop figures: the price of that damping).
- The same three jumps with the controller closed on the PD node's state estimator (what the
  robot runs) instead of MuJoCo's truth land within the same LANDING_BOUND_M (measured: 2.4 cm
  at most, against 2.1 cm on the truth), judged from the truth, with no tick short of a trusted
  state. Later jumps of case1 are not asserted here (``test_robust_loop.py`` asserts the whole
  course).
- The paper's box experiment (5 cm box under the front feet, unknown), judged by its course's
  3 cm ``landing_tolerance_m`` (BOX_LANDING_BOUND_M): with PD + feed-forward alone the rear
  feet land more than that short of their foothold and the run fails on it; PD + MPC lands
  every foot within it with no body contact and ends standing (the paper: PD alone falls
  short, PD + MPC reaches the target).
- The lateral stabilizer's sign on the simulated robot: more thigh torque on the right turns
  the robot left.
"""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from a1_jump_bringup.cli import main
from a1_jump_bringup.harness import HarnessSettings, LockstepHarness
from a1_jump_bringup.harness_cli import course_variant
from a1_robot.course import CourseError, load_course, resolve_course_path
from a1_robot.orientation import rpy_from_quaternion
from a1_robot.stance_command import stance_lowcmd
from a1_sim_bridge.mujoco_model import build_sim_model
from a1_sim_bridge.sim_core import SimCore
from joint_pd_bridge.control_laws import yaw_differential_sdk
from joint_pd_bridge.estimated_state import EstimatedStateSource
from joint_pd_bridge.planar_state import PlanarState, StateError
from jump_planner.gait_library import GaitLibrary

GAITS = Path(__file__).resolve().parents[3] / "gaits"
LANDING_BOUND_M = 0.05
BOX_LANDING_BOUND_M = 0.03
"""The robust-loop issue's bound for the box experiment: both pairs within 3 cm of target."""


@pytest.fixture(scope="module")
def library():
    return GaitLibrary.load(GAITS)


def assert_three_jumps_landed_on_their_footholds(result) -> None:
    """Jumps 0-2 each landed all four feet within the bound, touching nothing; ended standing."""
    assert [j.from_stone for j in result.jumps] == [0, 1, 2]
    for jump in result.jumps:
        assert jump.landed, f"jump {jump.from_stone}: {jump.landed_on_stone}"
        front, rear = jump.landing_error_m()
        assert abs(front) < LANDING_BOUND_M and abs(rear) < LANDING_BOUND_M, (front, rear)
        assert not jump.body_contacts
    assert result.success and result.ended_standing


def test_three_case1_jumps_with_mpc_land_on_their_footholds(library):
    course = course_variant(load_course(resolve_course_path("case1")), seed=None, jumps=3)
    settings = HarnessSettings.from_config(use_mpc=True, state_source="ground-truth")
    result = LockstepHarness(course, settings, library).run()
    assert result.fault is None
    assert_three_jumps_landed_on_their_footholds(result)
    assert result.mpc_solves > 20 and result.mpc_failures == 0


def test_three_case1_jumps_on_the_state_estimator_land_on_their_footholds(library):
    course = course_variant(load_course(resolve_course_path("case1")), seed=None, jumps=3)
    settings = HarnessSettings.from_config(use_mpc=True, state_source="estimator")
    harness = LockstepHarness(course, settings, library)
    assert isinstance(harness.state_source, EstimatedStateSource)
    result = harness.run()
    assert result.fault is None and result.state_fallback_ticks == 0
    assert_three_jumps_landed_on_their_footholds(result)
    # the estimate was really used: it differs from the truth, by centimetres at most
    assert result.state_error is not None
    x_error_max = result.state_error.max_abs[result.state_error.channels.index("x")]
    assert 1e-4 < x_error_max < LANDING_BOUND_M


def test_an_unknown_state_source_is_refused():
    with pytest.raises(ValueError, match="state_source"):
        HarnessSettings.from_config(use_mpc=True, state_source="guess")


def test_the_box_experiment_fails_with_pd_alone_and_lands_with_mpc(library):
    course = load_course(resolve_course_path("experiment_box"))
    results = {use_mpc: LockstepHarness(course, HarnessSettings.from_config(use_mpc),
                                        library).run() for use_mpc in (False, True)}
    (alone,) = results[False].jumps
    assert course.landing_tolerance_m == BOX_LANDING_BOUND_M  # the course's own verdict
    assert not results[False].success
    assert any("from its foothold" in reason for reason in results[False].failure_reasons)
    assert alone.landing_error_m()[1] < -BOX_LANDING_BOUND_M  # short, as in the paper's Fig. 8(b)
    with_mpc = results[True]
    assert with_mpc.success, with_mpc.failure_reasons
    (jump,) = with_mpc.jumps
    assert jump.landed and not jump.body_contacts
    assert jump.max_landing_error_m() < BOX_LANDING_BOUND_M


def test_more_right_thigh_torque_turns_the_standing_robot_left():
    sim = build_sim_model(load_course(resolve_course_path("case1")))
    core = SimCore(sim)
    cmd = stance_lowcmd(sim.robot)
    cmd.tau[:12] += yaw_differential_sdk((True, True), 3.0)
    for _ in range(200):
        core.step(cmd)
    # the sign of yaw_differential_sdk's physics (the feet creep: 0.96 degrees in 0.2 s)
    assert rpy_from_quaternion(core.ground_truth().quaternion_wxyz)[2] > np.radians(0.5)


def test_cli_reports_a_bad_course_with_exit_2(capsys):
    assert main(["harness", "--course", "no_such_course"]) == 2
    assert "error:" in capsys.readouterr().err


def test_seeded_courses_are_reproducible_and_in_range():
    course = load_course(resolve_course_path("case2"))
    one, two = course_variant(course, 7, None), course_variant(course, 7, None)
    assert one.distances_m == two.distances_m != course.distances_m
    assert all(0.6 <= d <= 0.9 for d in one.distances_m)
    assert one.heights_m == course.heights_m
    short = course_variant(course, None, 2)
    assert (short.distances_m, short.heights_m) == (course.distances_m[:2], course.heights_m[:2])


def test_cli_refuses_a_negative_seed_with_exit_2(capsys):
    # numpy's generator refuses negative seeds with a traceback (exit 1, read as "failed")
    with pytest.raises(SystemExit) as exit_info:
        main(["harness", "--seed", "-1", "--jumps", "1"])
    assert exit_info.value.code == 2
    assert "--seed" in capsys.readouterr().err


def test_cli_refuses_more_jumps_than_the_course_has_with_exit_2(capsys):
    # case1 has 10 jumps: --jumps 11 would silently run 10
    assert main(["harness", "--course", "case1", "--jumps", "11"]) == 2
    assert "--jumps 11 not in 1..10" in capsys.readouterr().err


def test_course_variant_refuses_jumps_out_of_range():
    course = load_course(resolve_course_path("case1"))
    for jumps in (0, course.num_jumps + 1):
        with pytest.raises(CourseError, match="jumps"):
            course_variant(course, None, jumps)
    with pytest.raises(CourseError, match="seed"):
        course_variant(course, -3, None)
    assert course_variant(course, None, course.num_jumps).distances_m == course.distances_m


class _StateSourceSpy:
    """Wraps the harness's state source: records each read's time and true pitch, optionally
    offsets the pitch the controller sees and refuses the state in a time window."""

    def __init__(self, harness, pitch_offset_rad=0.0, no_state_window_s=(np.inf, np.inf)):
        self.inner, self.core = harness.state_source, harness.core
        self.pitch_offset_rad, self.window = pitch_offset_rad, no_state_window_s
        self.reads: list[tuple[float, float]] = []

    def read(self, low_state):
        now = self.core.sim_time_s
        if self.window[0] <= now < self.window[1]:
            raise StateError("test: no state in the window")
        state = self.inner.read(low_state)
        self.reads.append((now, rpy_from_quaternion(self.core.ground_truth().quaternion_wxyz)[1]))
        q = state.q.copy()
        q[2] += self.pitch_offset_rad
        return PlanarState(q=q, v=state.v, foot_contact=state.foot_contact,
                           lateral=state.lateral)


def _one_jump_harness(library, use_mpc, max_time_s):
    course = course_variant(load_course(resolve_course_path("case1")), seed=None, jumps=1)
    settings = dataclasses.replace(HarnessSettings.from_config(use_mpc), max_time_s=max_time_s,
                                   start_delay_s=0.1)
    return LockstepHarness(course, settings, library)


def test_the_take_off_pitch_error_is_judged_from_the_truth(library):
    # the controller sees its pitch 0.05 rad off: the reported error must not contain it
    harness = _one_jump_harness(library, use_mpc=False, max_time_s=0.6)
    spy = _StateSourceSpy(harness, pitch_offset_rad=0.05)
    harness.loop.state_source = spy
    result = harness.run()
    active = harness.controller.tracker.active  # still the start reference (touchdown ~0.8 s)
    reference = active.reference
    now, truth_pitch = next((t, p) for t, p in spy.reads
                            if t - active.start_s >= reference.takeoff_time_s)
    reference_pitch = reference.q[reference.sample_index(now - active.start_s), 2]
    assert result.jumps[0].takeoff_pitch_error_rad == pytest.approx(
        truth_pitch - reference_pitch, abs=1e-9)


def test_mpc_solves_do_not_burst_after_ticks_without_a_state(library):
    # no state over 70 ms of the start reference's stance: two solves are missed, and the next
    # ones keep to the reference's 1 / rate_hz grid, one per grid interval
    harness = _one_jump_harness(library, use_mpc=True, max_time_s=0.45)
    harness.loop.state_source = _StateSourceSpy(harness, no_state_window_s=(0.15, 0.22))
    solve_times = []
    solve = harness.runner.mpc.solve

    def timed_solve(*args):
        solve_times.append(harness.core.sim_time_s)
        return solve(*args)

    harness.runner.mpc.solve = timed_solve
    result = harness.run()
    assert result.state_fallback_ticks == 70
    start = solve_times[0]  # a solve at the reference's start
    intervals = [math.floor((t - start) * harness.settings.mpc_rate_hz + 1e-6)
                 for t in solve_times]
    assert intervals == sorted(set(intervals)), solve_times
    # grid 0.1 + k / 30 s: k = 2, 3 fall in the window; the state is back at 0.22 s (k = 3)
    assert intervals[:4] == [0, 1, 3, 4]
    assert solve_times[2] == pytest.approx(0.22, abs=1e-6)


def test_motion_capture_keeps_the_estimate_on_the_truth_over_three_jumps(library):
    # Proprioception alone drifts about 1 cm per jump in x and z; fused with the simulated
    # motion capture (100 Hz, 15 ms late, 1 mm noise, 2 % dropouts) the estimate stays within
    # millimetres of the truth at every touchdown, and the three jumps land. Proprioception
    # alone is measured, not judged: its landings follow its drift (README, *The robust loop*).
    course = course_variant(load_course(resolve_course_path("case1")), seed=None, jumps=3)
    errors = {}
    for mocap in (False, True):
        settings = HarnessSettings.from_config(use_mpc=True, state_source="estimator",
                                               mocap=mocap)
        harness = LockstepHarness(course, settings, library)
        assert (harness.mocap is not None) == mocap
        result = harness.run()
        if mocap:
            assert_three_jumps_landed_on_their_footholds(result)
        else:  # the drift measured, not the outcome: proprioception alone is not the default
            assert [j.from_stone for j in result.jumps] == [0, 1, 2] and result.fault is None
        errors[mocap] = result.state_error
    with_mocap, alone = errors[True], errors[False]
    x = with_mocap.channels.index("x")
    assert with_mocap.max_abs[x] < 0.006
    assert np.max(np.abs(with_mocap.touchdown_z)) < 0.003
    assert with_mocap.rms[x] < 0.5 * alone.rms[x]
    assert harness.state_source.poses_fused > 250 and harness.state_source.poses_dropped == 0


def test_case1_on_ground_truth_lands_all_ten_jumps_on_the_shared_cores(library):
    # The harness's outcome before it moved onto the loop, MPC-runner and release-policy cores
    # (10 of 10 on ground truth) holds on them.
    course = load_course(resolve_course_path("case1"))
    settings = HarnessSettings.from_config(use_mpc=True, state_source="ground-truth")
    result = LockstepHarness(course, settings, library).run()
    assert result.success, result.failure_reasons
    assert len(result.jumps) == 10 and all(j.landed and not j.body_contacts for j in result.jumps)
    for jump in result.jumps:
        front, rear = jump.landing_error_m()
        assert abs(front) < LANDING_BOUND_M and abs(rear) < LANDING_BOUND_M, (front, rear)
    assert result.ended_standing and result.mpc_failures == 0
