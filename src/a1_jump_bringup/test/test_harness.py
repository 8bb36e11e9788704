"""The headless lockstep harness, closed loop in MuJoCo: outcomes, not "it ran".

- The first three jumps of Case I (0.67, 0.78, 0.71 m) with PD + MPC land every foot within
  LANDING_BOUND_M of its foothold. Why that bound: a stone's top reaches 5 cm (the course
  margin) plus a foot radius (2 cm) beyond each foothold, so 4 cm keeps 3 cm of stone under the
  foot; the runs measured here land within about 1 cm, so the bound catches a regression long
  before a foot goes over an edge.
- The same three jumps with the controller closed on the PD node's state estimator (what the
  robot runs) instead of MuJoCo's truth land within the same LANDING_BOUND_M (measured: 2.4 cm
  at most, against 2.1 cm on the truth), judged from the truth, with no tick short of a trusted
  state. Later jumps of case1 are not asserted: the estimate's drift from MuJoCo's creeping feet
  grows per jump (the README's harness figures).
- The paper's box experiment (5 cm box under the front feet, unknown): with PD + feed-forward
  alone the rear feet land more than LANDING_BOUND_M short of their foothold, and PD + MPC
  lands them closer (the paper: PD alone falls short, PD + MPC reaches the target; here MPC
  narrows the shortfall but does not remove it, see the README's harness figures).
- The lateral stabilizer's sign on the simulated robot: more thigh torque on the right turns
  the robot left.
"""

from pathlib import Path

import numpy as np
import pytest

from a1_jump_bringup.cli import main
from a1_jump_bringup.harness import HarnessSettings, LockstepHarness
from a1_jump_bringup.harness_cli import course_variant
from a1_robot.course import load_course, resolve_course_path
from a1_sim_bridge.mujoco_model import build_sim_model
from a1_sim_bridge.sim_core import SimCore, rpy_from_quaternion
from joint_pd_bridge.control_laws import yaw_differential_torques
from joint_pd_bridge.estimated_state import EstimatedStateSource
from joint_pd_bridge.stance_command import stance_lowcmd
from jump_planner.gait_library import GaitLibrary

GAITS = Path(__file__).resolve().parents[3] / "gaits"
LANDING_BOUND_M = 0.04


@pytest.fixture(scope="module")
def library():
    return GaitLibrary.load(GAITS)


def test_three_case1_jumps_with_mpc_land_on_their_footholds(library):
    course = course_variant(load_course(resolve_course_path("case1")), seed=None, jumps=3)
    result = LockstepHarness(course, HarnessSettings.from_config(use_mpc=True), library).run()
    assert result.fault is None
    assert [j.from_stone for j in result.jumps] == [0, 1, 2]
    for jump in result.jumps:
        assert jump.landed, f"jump {jump.from_stone}: {jump.landed_on_stone}"
        front, rear = jump.landing_error_m()
        assert abs(front) < LANDING_BOUND_M and abs(rear) < LANDING_BOUND_M, (front, rear)
        assert not jump.body_contacts
    assert result.landings_ok and result.ended_standing
    assert result.mpc_solves > 20 and result.mpc_failures == 0


def test_three_case1_jumps_on_the_state_estimator_land_on_their_footholds(library):
    course = course_variant(load_course(resolve_course_path("case1")), seed=None, jumps=3)
    settings = HarnessSettings.from_config(use_mpc=True, state_source="estimator")
    harness = LockstepHarness(course, settings, library)
    assert isinstance(harness.state_source, EstimatedStateSource)
    result = harness.run()
    assert result.fault is None and result.state_fallback_ticks == 0
    assert [j.from_stone for j in result.jumps] == [0, 1, 2]
    for jump in result.jumps:
        assert jump.landed, f"jump {jump.from_stone}: {jump.landed_on_stone}"
        front, rear = jump.landing_error_m()
        assert abs(front) < LANDING_BOUND_M and abs(rear) < LANDING_BOUND_M, (front, rear)
        assert not jump.body_contacts
    assert result.landings_ok and result.ended_standing
    # the estimate was really used: it differs from the truth, by centimetres at most
    assert result.state_error is not None
    x_error_max = result.state_error.max_abs[result.state_error.channels.index("x")]
    assert 1e-4 < x_error_max < LANDING_BOUND_M


def test_an_unknown_state_source_is_refused():
    with pytest.raises(ValueError, match="state_source"):
        HarnessSettings.from_config(use_mpc=True, state_source="guess")


def test_the_box_experiment_falls_short_with_pd_alone_and_less_with_mpc(library):
    course = load_course(resolve_course_path("experiment_box"))
    rear_errors = {}
    for use_mpc in (False, True):
        result = LockstepHarness(course, HarnessSettings.from_config(use_mpc), library).run()
        (jump,) = result.jumps
        rear_errors[use_mpc] = jump.landing_error_m()[1]
    assert rear_errors[False] < -LANDING_BOUND_M  # short, as in the paper's Fig. 8(b)
    assert abs(rear_errors[True]) < abs(rear_errors[False])


def test_more_right_thigh_torque_turns_the_standing_robot_left():
    sim = build_sim_model(load_course(resolve_course_path("case1")))
    core = SimCore(sim)
    cmd = stance_lowcmd(sim.robot)
    cmd.tau[:12] += yaw_differential_torques(np.array([True, True]), 3.0)
    for _ in range(200):
        core.step(cmd)
    assert rpy_from_quaternion(core.ground_truth().quaternion_wxyz)[2] > np.radians(1.0)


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
