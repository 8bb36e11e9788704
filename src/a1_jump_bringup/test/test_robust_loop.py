"""The robust loop's outcomes on fixed courses, headless, on the robot's own senses.

Every run here uses the defaults a user gets: the state estimator with the simulated motion
capture, PD + MPC, the committed gait library (planned at ``torque_limit_fraction`` of the
motors' limit). The courses are fixed, so each run is deterministic (the harness lifts OSQP's
wall-time cap: a loaded machine does not change a run).

- Case I lands all ten jumps and its trunk stays within LATERAL_BOUND_M of the centre line.
- A random flat course whose trunk drifted 40 cm sideways off its stones before the hips'
  out-of-plane laws (``random-s101-012``, ``a1-jump eval --random 16 --seed 101``) lands now.
- Case II (unknown heights) lands all ten jumps on their stones and ends standing.
- Case III (an unknown 2 kg payload) lands all ten jumps; the stop after the last one is not
  asserted (see the README's robust-loop figures: the robot lands but does not always end
  standing). pd_node's weighing of the standing robot finds the 2 kg within WEIGHING_BOUND_KG
  and the MPC runs it on the payload weights; Case I weighs 0 kg and keeps the nominal ones.
- On Case I, an estimator on proprioception alone beside the loop drifts in height by less than
  PROPRIO_Z_DRIFT_BOUND_M per jump on average over the ten jumps (the worst jump 9.3 mm; it lost
  16-23 mm a jump on MuJoCo's softer default contact, whose sunk feet rose under load).
"""

from pathlib import Path

import pytest

from a1_jump_bringup.eval_cli import random_courses
from a1_jump_bringup.harness import HarnessSettings, LockstepHarness
from a1_jump_bringup.shadow_estimate import ShadowEstimate
from a1_robot.course import load_course, resolve_course_path
from jump_planner.gait_library import GaitLibrary

GAITS = Path(__file__).resolve().parents[3] / "gaits"
LATERAL_BOUND_M = 0.03
"""The robust-loop issue's bound on the trunk's sideways drift over a ten-jump course."""
LANDING_BOUND_M = 0.06
"""A foot this far from its foothold still has 1 cm of stone (5 cm margin + 2 cm radius)."""
PROPRIO_Z_DRIFT_BOUND_M = 0.005
"""The robust-loop issue's bound on proprioception's drift per jump (z: 3.8 mm on Case I)."""
WEIGHING_BOUND_KG = 0.05
"""The standing weighing's error in the simulator (measured 1-6 g: its model is MuJoCo's)."""


@pytest.fixture(scope="module")
def library():
    return GaitLibrary.load(GAITS)


def default_harness(course, library):
    settings = HarnessSettings.from_config(use_mpc=True)
    assert settings.state_source == "estimator" and settings.mocap is not None
    return LockstepHarness(course, settings, library)


def run_default(course, library):
    return default_harness(course, library).run()


def assert_every_jump_landed(result, jumps: int) -> None:
    assert len(result.jumps) == jumps, result.failure_reasons
    for jump in result.jumps:
        assert jump.landed and not jump.body_contacts, (jump.from_stone, result.failure_reasons)
        front, rear = jump.landing_error_m()
        assert abs(front) < LANDING_BOUND_M and abs(rear) < LANDING_BOUND_M, (front, rear)


def test_case1_on_the_estimator_lands_every_jump_near_the_centre_line(library):
    result = run_default(load_course(resolve_course_path("case1")), library)
    assert result.success, result.failure_reasons
    assert_every_jump_landed(result, 10)
    assert result.lateral_drift_m < LATERAL_BOUND_M
    assert result.state_fallback_ticks == 0
    # standing before the start, the robot weighs as the model: the MPC keeps its weights
    assert result.mpc_run_payload_kg == pytest.approx(0.0, abs=WEIGHING_BOUND_KG)
    assert not result.mpc_payload_weights


def test_on_case1_proprioception_alone_loses_under_5_mm_of_height_a_jump_on_average(library):
    harness = default_harness(load_course(resolve_course_path("case1")), library)
    shadow = ShadowEstimate(harness)  # a second estimator, without the poses, beside the run
    assert harness.run(recorder=shadow).success
    drift = shadow.drift_per_jump_m()  # between the eleven touchdowns
    assert len(drift) == 10
    assert drift[:, 1].mean() < PROPRIO_Z_DRIFT_BOUND_M


def test_a_course_that_drifted_off_its_stones_sideways_now_lands(library):
    course = random_courses(13, 101, 10, (0.6, 0.9), (0.0, 0.0), (0.0, 0.0))[12]
    assert course.name == "random-s101-012"
    result = run_default(course, library)
    assert result.success, result.failure_reasons
    assert result.lateral_drift_m < LATERAL_BOUND_M


def test_case2_with_unknown_heights_lands_every_jump_on_its_stone(library):
    course = load_course(resolve_course_path("case2"))
    assert len(set(course.heights_m)) > 1
    result = run_default(course, library)
    # success: every foot on its stone, nothing else touching, standing at the end
    assert result.success, result.failure_reasons
    assert len(result.jumps) == 10 and result.fault is None
    assert result.lateral_drift_m < LATERAL_BOUND_M


def test_case3_with_an_unknown_payload_lands_every_jump(library):
    course = load_course(resolve_course_path("case3"))
    assert course.payload_kg == pytest.approx(2.0)
    result = run_default(course, library)
    assert result.fault is None
    assert_every_jump_landed(result, 10)
    assert result.lateral_drift_m < LATERAL_BOUND_M
    # pd_node's weighing of the standing robot finds the load: the run gets the payload weights
    assert result.mpc_run_payload_kg == pytest.approx(2.0, abs=WEIGHING_BOUND_KG)
    assert result.mpc_payload_weights
