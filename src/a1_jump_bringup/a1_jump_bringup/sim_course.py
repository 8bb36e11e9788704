"""``a1-jump sim-course``: build the MuJoCo A1 on a course and hold the standing stance.

The simulator alone (the first main job, before the closed loop): it proves it builds the
course (stone table printed), the robot stands on the first stone, and the standing command
(joint PD plus the nominal robot's gravity feed-forward) through the motors holds it. Exit
code 0 only if the stance held (feet on the first stone, nothing else touching, trunk height
within 1 cm of the designed stance height); 1 if it did not; 2 for a bad course or robot
config, or bad arguments (``--seconds`` must be > 0).
"""

from __future__ import annotations

import argparse
import math
import sys

from a1_robot.course import Course, CourseError, load_course, resolve_course_path
from a1_robot.joint_order import LEGS_SDK
from a1_robot.robot_config import RobotConfig, RobotConfigError, load_robot_config
from a1_sim_bridge.mujoco_model import SimModel, build_sim_model
from a1_sim_bridge.sim_core import SimCore
from a1_sim_bridge.stance_hold import MAX_TRUNK_HEIGHT_DRIFT_M, hold_stance

DEFAULT_COURSE = "case1"
DEFAULT_SECONDS = 2.0


def positive_seconds(text: str) -> float:
    """Return ``--seconds`` as a float if it is a finite duration > 0 s, else a usage error.

    Holding for no time would report HELD without simulating anything.
    """
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"{text!r} is not a duration (a finite number of s > 0)")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add this subcommand's options."""
    parser.add_argument(
        "--course",
        default=DEFAULT_COURSE,
        help="course file, or the name of one in config/courses/ (default: %(default)s)",
    )
    parser.add_argument(
        "--seconds",
        type=positive_seconds,
        default=DEFAULT_SECONDS,
        help="simulated time to hold the stance, s (default: %(default)s)",
    )
    parser.add_argument(
        "--robot-config", default=None, help="robot config file (default: config/robot.yaml)"
    )


def _print_course(course: Course, sim: SimModel) -> None:
    jumps = "jump" if course.num_jumps == 1 else "jumps"
    print(f"course {course.name} ({course.source}): {course.num_jumps} {jumps}")
    print(
        f"  payload {course.payload_kg:g} kg, front box {course.front_box_height_m:g} m, "
        f"flat ground {course.flat_ground}; robot {sim.variant.name}, "
        f"{sim.model.body_mass.sum():.3f} kg total, friction {sim.friction:g}"
    )
    print("  stone  center_x_m  top_z_m  length_m  width_m  rear_foot_x_m  front_foot_x_m")
    for s in sim.stones:
        print(
            f"  {s.index:5d}  {s.center_x_m:10.3f}  {s.top_z_m:7.3f}  {s.length_m:8.3f}  "
            f"{s.width_m:7.3f}  {s.rear_foothold_x_m:13.4f}  {s.front_foothold_x_m:14.4f}"
        )


def run(args: argparse.Namespace) -> int:
    """Build the simulator for ``args.course``, hold the stance, report; returns the exit code."""
    try:
        robot: RobotConfig = load_robot_config(args.robot_config)
        course = load_course(resolve_course_path(args.course))
        sim = build_sim_model(course, robot)
    except (CourseError, RobotConfigError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    _print_course(course, sim)
    result = hold_stance(SimCore(sim), args.seconds)  # the core stands the robot up
    drift_mm = 1e3 * result.max_trunk_height_drift_m
    print(
        f"stance hold {result.duration_s:.3f} s: trunk height {result.trunk_height_start_m:.4f}"
        f" -> {result.trunk_height_end_m:.4f} m, designed {result.trunk_height_designed_m:.4f} m,"
        f" max drift from designed {drift_mm:.2f} mm (limit {1e3 * MAX_TRUNK_HEIGHT_DRIFT_M:.0f}"
        f" mm), max |tau| {result.max_abs_torque_nm:.2f} N m"
    )
    feet = ", ".join(
        f"{leg} {'yes' if ok else 'NO'}"
        for leg, ok in zip(LEGS_SDK, result.feet_always_on_stone, strict=True)
    )
    print(f"feet stayed on stone 0: {feet}")
    touched = ", ".join(result.body_geoms_touched) or "none"
    print(f"robot parts other than feet touching terrain: {touched}")
    print("HELD" if result.held else "FAILED")
    return 0 if result.held else 1
