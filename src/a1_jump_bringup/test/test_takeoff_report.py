"""The take-off report: a jump that follows its reference exactly reports no bias, bounces and
lingering contacts are not take-offs, and in the harness every jump's take-off is seen."""

from pathlib import Path

import numpy as np
import pytest

from a1_jump_bringup.cli import main
from a1_jump_bringup.harness import HarnessSettings, LockstepHarness
from a1_jump_bringup.harness_cli import course_variant
from a1_jump_bringup.takeoff_report import TakeoffRecorder, format_takeoffs
from a1_robot.course import load_course, resolve_course_path
from a1_robot.jump_reference import JumpReference
from a1_robot.planar_model import PlanarModel
from joint_pd_bridge.planar_state import PlanarState
from joint_pd_bridge.reference_tracker import ActiveReference
from jump_planner.gait_library import GaitLibrary

GAITS = Path(__file__).resolve().parents[3] / "gaits"
MODEL = PlanarModel()
START_S = 2.0
"""The reference's measured start on the run's clock."""


@pytest.fixture(scope="module")
def periodic():
    gait = np.load(GAITS / "periodic_D0.70.npz")
    reference = JumpReference(3, "periodic", 0.7, 0.0, gait["t"], gait["q"], gait["dq"],
                              gait["tau"], gait["f"], gait["contact"])
    return ActiveReference(reference, serial=4, start_s=START_S, support_z_m=0.0)


def state_at(active, i, contact=None):
    reference = active.reference
    pairs = reference.contact[i] if contact is None else np.asarray(contact)
    return PlanarState(q=reference.q[i].copy(), v=reference.dq[i].copy(),
                       foot_contact=np.repeat(pairs, 2))


def follow(recorder, active, samples, contact=None):
    for i in samples:
        recorder.observe(START_S + float(active.reference.t[i]), state_at(active, i, contact),
                         active)


def test_a_jump_on_its_reference_reports_no_bias(periodic):
    recorder = TakeoffRecorder(MODEL)
    reference = periodic.reference
    follow(recorder, periodic, range(len(reference.t)))
    recorder.observe(START_S + reference.duration_s + 1e-3,
                     state_at(periodic, -1, [True, False]), None)  # the next touchdown
    (takeoff,) = recorder.takeoffs
    assert (takeoff.serial, takeoff.kind, takeoff.jump_index) == (4, "periodic", 3)
    assert takeoff.liftoff_delay_s == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(takeoff.com_velocity_m_s, takeoff.planned_com_velocity_m_s)
    assert takeoff.angular_momentum_n_m_s == pytest.approx(
        takeoff.planned_angular_momentum_n_m_s)
    assert takeoff.launch_angle_error_rad == pytest.approx(0.0, abs=1e-12)
    assert takeoff.planned_flight_s == pytest.approx(0.3, abs=1e-9)  # trajopt.yaml's flight
    assert takeoff.flight_s == pytest.approx(takeoff.planned_flight_s + 1e-3, abs=1e-9)
    assert "periodic" in format_takeoffs(recorder.takeoffs)


def test_a_bounce_after_the_touchdown_is_not_a_take_off(periodic):
    recorder = TakeoffRecorder(MODEL)
    follow(recorder, periodic, range(0, 30), contact=[False, False])  # the front pair bounces
    assert recorder.takeoffs == []


def test_a_rear_foot_down_again_undoes_the_take_off(periodic):
    recorder = TakeoffRecorder(MODEL)
    reference = periodic.reference
    takeoff = reference.takeoff_index
    follow(recorder, periodic, range(takeoff + 1))
    assert len(recorder.takeoffs) == 1
    follow(recorder, periodic, [takeoff + 1, takeoff + 2], contact=[False, True])  # lingers
    assert recorder.takeoffs == []
    follow(recorder, periodic, range(takeoff + 3, takeoff + 5))
    (again,) = recorder.takeoffs
    assert again.liftoff_delay_s == pytest.approx(3 * reference.sample_step_s)


def test_a_rear_first_landing_ends_the_flight(periodic):
    recorder = TakeoffRecorder(MODEL)
    reference = periodic.reference
    follow(recorder, periodic, range(len(reference.t)))
    follow(recorder, periodic, [len(reference.t) - 1], contact=[False, True])  # nose-up landing
    (takeoff,) = recorder.takeoffs
    assert takeoff.flight_s == pytest.approx(
        reference.duration_s - reference.takeoff_time_s, abs=1e-9)


def test_no_take_off_without_a_lift_off(periodic):
    # in the air since before the rear push (a long bounce, a reference started airborne)
    recorder = TakeoffRecorder(MODEL)
    follow(recorder, periodic, range(len(periodic.reference.t)), contact=[False, False])
    assert recorder.takeoffs == []


def test_a_recorder_records_one_run():
    library = GaitLibrary.load(GAITS)
    course = course_variant(load_course(resolve_course_path("case1")), None, 1)
    settings = HarnessSettings.from_config(use_mpc=False, state_source="ground-truth")
    recorder = TakeoffRecorder(MODEL)
    LockstepHarness(course, settings, library).run(recorder)
    with pytest.raises(ValueError, match="one run"):
        LockstepHarness(course, settings, library).run(recorder)


def test_the_harness_sees_every_jump_take_off():
    library = GaitLibrary.load(GAITS)
    course = course_variant(load_course(resolve_course_path("case1")), None, 3)
    settings = HarnessSettings.from_config(use_mpc=True, state_source="ground-truth")
    harness = LockstepHarness(course, settings, library)
    recorder = TakeoffRecorder(harness.model)
    result = harness.run(recorder)
    assert result.success, result.failure_reasons
    assert [(t.serial, t.kind) for t in recorder.takeoffs] == [
        (0, "start"), (1, "periodic"), (2, "periodic")]
    for takeoff in recorder.takeoffs:
        assert abs(takeoff.liftoff_delay_s) < 0.01  # the rear feet leave near the planned time
        assert abs(takeoff.flight_s - takeoff.planned_flight_s) < 0.08
        assert abs(takeoff.launch_angle_error_rad) < np.radians(15.0)


def test_the_harness_cli_prints_the_take_offs(capsys):
    assert main(["harness", "--course", "case1", "--jumps", "1", "--takeoffs"]) == 0
    out = capsys.readouterr().out
    table = out[out.index("take-offs"):].splitlines()
    assert len(table) == 3 and table[2].split()[:2] == ["0", "start"]
