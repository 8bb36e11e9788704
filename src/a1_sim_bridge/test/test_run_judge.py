"""The run judge's rule on a course's landing tolerance, on hand-made jump records."""

import dataclasses

import numpy as np
import pytest

from a1_robot.course import load_course, resolve_course_path
from a1_sim_bridge.mujoco_model import build_sim_model
from a1_sim_bridge.run_judge import FRONT_LEGS, JumpRecord, RunJudge
from a1_sim_bridge.sim_core import SimCore


@pytest.fixture(scope="module")
def box_course():
    course = load_course(resolve_course_path("experiment_box"))
    assert course.landing_tolerance_m == pytest.approx(0.03)
    return course


def judge_of(course) -> RunJudge:
    sim = build_sim_model(course)
    return RunJudge(sim, SimCore(sim))


def landed_jump(judge: RunJudge, rear_short_m: float, on_stone: bool = True) -> JumpRecord:
    target = judge.stones[1]
    record = JumpRecord(0, "start", 0.6, target.front_foothold_x_m, target.rear_foothold_x_m)
    record.landed_x_m = np.where(np.isin(np.arange(4), FRONT_LEGS), target.front_foothold_x_m,
                                 target.rear_foothold_x_m - rear_short_m)
    record.landed_on_stone[:] = on_stone
    return record


@pytest.mark.parametrize(("rear_short_m", "fails"), [(0.029, False), (0.031, True)])
def test_a_landing_beyond_the_course_tolerance_fails_the_jump(box_course, rear_short_m, fails):
    judge = judge_of(box_course)
    judge.jumps.append(landed_jump(judge, rear_short_m))
    reasons = judge.failures(1, True, "run ended")
    assert bool(reasons) == fails
    if fails:
        assert reasons == ["jump 0: a foot landed 31.0 mm from its foothold (the course's "
                           "tolerance: 30.0 mm)"]


def test_without_a_tolerance_the_stone_decides(box_course):
    judge = judge_of(dataclasses.replace(box_course, landing_tolerance_m=0.0))
    judge.jumps.append(landed_jump(judge, 0.058))
    assert judge.failures(1, True, "run ended") == []


def test_a_foot_off_its_stone_is_reported_once(box_course):
    judge = judge_of(box_course)
    judge.jumps.append(landed_jump(judge, 0.2, on_stone=False))
    (reason,) = judge.failures(1, True, "run ended")
    assert reason.startswith("jump 0: feet ['FR', 'FL', 'RR', 'RL'] not on stone 1")
