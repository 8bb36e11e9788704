"""The planner's stance anchor in the closed loop (headless, estimator + motion capture).

With ``stance_anchor: touchdowns`` every jump after the start is planned again at its measured
touchdown, from where its front feet landed, and the loop follows that copy: its D is the
distance from the front feet's true landing (MuJoCo's, judged) to the next stone's foothold,
within what the estimate and the planar kinematics (one front foot for two) are off. (Off by
default: measured worse at every touchdown, README.)
"""

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest

from a1_jump_bringup.harness import HarnessSettings, LockstepHarness
from a1_jump_bringup.harness_cli import course_variant
from a1_robot.course import load_course, resolve_course_path
from a1_robot.robot_config import load_robot_config
from a1_sim_bridge.run_judge import FRONT_LEGS
from jump_planner.gait_library import GaitLibrary

GAITS = Path(__file__).resolve().parents[3] / "gaits"
JUMPS = 4
STANCE_BOUND_M = 0.005
"""The copy's D against the true landing's: the estimate with motion capture (a few mm)."""
REANCHORED = re.compile(r"followed periodic reference from stone (\d+) re-anchored (\d+) ms "
                        r"after its start: D ([0-9.]+) -> ([0-9.]+) m")


def test_anchored_at_touchdowns_each_jump_is_planned_from_where_its_front_feet_landed():
    course = course_variant(load_course(resolve_course_path("case1")), seed=None, jumps=JUMPS)
    settings = dataclasses.replace(HarnessSettings.from_config(use_mpc=True),
                                   stance_anchor="touchdowns")
    result = LockstepHarness(course, settings, GaitLibrary.load(GAITS)).run()
    assert result.success, result.failure_reasons
    fronts, _ = course.controller_view().footholds_x_m(load_robot_config().foot_span_m)
    copies = {int(m[1]): (int(m[2]), float(m[4]))
              for m in (REANCHORED.search(event) for event in result.events) if m}
    assert sorted(copies) == list(range(1, JUMPS))  # every periodic, none of the start
    for jump in result.jumps[: JUMPS - 1]:
        stone = jump.from_stone + 1
        age_ms, distance_m = copies[stone]
        landed_front_x = float(np.mean(jump.landed_x_m[FRONT_LEGS]))
        assert age_ms <= 1  # the planner's copy, one tick after the touchdown
        assert distance_m == pytest.approx(fronts[stone + 1] - landed_front_x,
                                           abs=STANCE_BOUND_M)
