"""``a1-jump harness``: run a course closed loop in the headless lockstep harness, print a verdict.

The whole stack in one process on simulated time (:mod:`a1_jump_bringup.harness`): planner,
1 kHz jumping controller, 30 Hz MPC (unless ``--no-mpc``), MuJoCo. Prints the per-jump table
(target footholds vs where each foot first touched down, landing errors, take-off pitch error,
largest motor law, saturated ticks, body and calf-tip contacts) and the verdict (the rule of
docs/architecture.md).

``--seed N`` replaces the course's distances by ones drawn uniformly from
[``RANDOM_DISTANCE_MIN_M``, ``RANDOM_DISTANCE_MAX_M``] (the paper's 60-90 cm) with that seed,
keeping everything else of the course (heights, payload, box). ``--jumps N`` keeps the first N.
``--state`` picks the controller's state: ``estimator`` (the PD node's state estimator on each
LowState, what the robot runs, the default: ``harness.DEFAULT_STATE_SOURCE``) or
``ground-truth`` (MuJoCo's truth, for comparison); the landings are judged from the truth
either way. ``--takeoffs`` adds each jump's take-off against its reference's
(:mod:`a1_jump_bringup.takeoff_report`).

Exit code 0 on success, 1 on failure, 2 for a bad course, config or arguments.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np

from a1_jump_bringup.harness import (
    DEFAULT_STATE_SOURCE,
    STATE_SOURCES,
    HarnessSettings,
    LockstepHarness,
    format_result,
)
from a1_jump_bringup.takeoff_report import TakeoffRecorder, format_takeoffs
from a1_robot.config_paths import data_dir
from a1_robot.course import Course, CourseError, load_course, resolve_course_path
from a1_robot.param_schema import ParameterConfigError
from a1_robot.robot_config import RobotConfigError, load_robot_config
from joint_pd_bridge.controller_config import ControllerConfigError, load_controller_config
from joint_pd_bridge.estimator_settings import EstimatorSettingsError, load_estimator_settings
from jump_mpc.mpc_settings import MpcSettingsError, load_mpc_settings
from jump_planner.gait_library import GaitLibrary, GaitLibraryError

DEFAULT_COURSE = "case1"
CONFIG_ERRORS = (CourseError, RobotConfigError, ControllerConfigError, MpcSettingsError,
                 EstimatorSettingsError, GaitLibraryError, ParameterConfigError, FileNotFoundError)
"""What a bad course, settings file, gait library or missing directory raises: exit 2."""
RANDOM_DISTANCE_MIN_M = 0.60
RANDOM_DISTANCE_MAX_M = 0.90


def _int_at_least(text: str, low: int) -> int:
    try:
        value = int(text)
    except ValueError:
        value = low - 1
    if value < low:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer >= {low}")
    return value


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1."""
    return _int_at_least(text, 1)


def seed(text: str) -> int:
    """A seed numpy's generator accepts (it refuses negative ones with a traceback)."""
    return _int_at_least(text, 0)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add this subcommand's options."""
    parser.add_argument("--course", default=DEFAULT_COURSE,
                        help="course file, or the name of one in config/courses/ "
                             "(default: %(default)s)")
    parser.add_argument("--no-mpc", action="store_true",
                        help="PD + feed-forward alone (no MPC correction)")
    parser.add_argument("--state", choices=STATE_SOURCES, default=DEFAULT_STATE_SOURCE,
                        help="the controller's state: the PD node's estimator or MuJoCo's "
                             "ground truth (default: %(default)s)")
    parser.add_argument("--no-mocap", action="store_true",
                        help="the estimator on proprioception alone (no motion capture)")
    parser.add_argument("--seed", type=seed, default=None,
                        help="draw the distances at random with this seed (60-90 cm)")
    parser.add_argument("--jumps", type=positive_int, default=None,
                        help="keep only the course's first N jumps")
    parser.add_argument("--events", action="store_true",
                        help="also print the run's events (references, touchdowns, fallbacks)")
    parser.add_argument("--takeoffs", action="store_true",
                        help="also print each jump's take-off against its reference's (CoM "
                             "velocity, launch angle, angular momentum, flight time)")


def harness_inputs(use_mpc: bool, state_source: str, mocap: bool) -> dict:
    """Return what :class:`LockstepHarness` is built from, beside its course, as its keywords.

    Every settings file and the gait library, loaded once (``a1-jump eval`` builds each course's
    harness from one such set).

    Raises:
        the errors of :data:`CONFIG_ERRORS`.
    """
    settings = HarnessSettings.from_config(use_mpc=use_mpc, state_source=state_source,
                                           mocap=mocap)
    return {
        "settings": settings,
        "library": GaitLibrary.load(data_dir("gaits", "jump_planner", "*.npz")),
        "robot": load_robot_config(),
        "controller_config": load_controller_config(),
        "mpc_settings": load_mpc_settings(),
        "estimator_settings": (load_estimator_settings(settings.estimator_config)
                               if state_source == "estimator" else None),
    }


def course_variant(course: Course, seed: int | None, jumps: int | None) -> Course:
    """Return ``course`` with random distances (``seed``) and/or its first ``jumps`` jumps.

    Raises:
        CourseError: ``jumps`` is not in 1 .. the course's number of jumps (asking for more
            than the course has would silently run fewer), or ``seed`` is negative.
    """
    if jumps is not None and not 1 <= jumps <= course.num_jumps:
        raise CourseError(f"{course.name}: --jumps {jumps} not in 1..{course.num_jumps}, the "
                          "course's number of jumps")
    if seed is not None and seed < 0:
        raise CourseError(f"seed {seed} is negative")
    distances = list(course.distances_m)
    heights = list(course.heights_m)
    name = course.name
    if seed is not None:
        rng = np.random.default_rng(seed)
        distances = rng.uniform(RANDOM_DISTANCE_MIN_M, RANDOM_DISTANCE_MAX_M,
                                len(distances)).round(3).tolist()
        name = f"{name}-seed{seed}"
    if jumps is not None and jumps < len(distances):
        distances, heights = distances[:jumps], heights[:jumps]
        name = f"{name}-first{jumps}"
    return dataclasses.replace(course, name=name, distances_m=tuple(distances),
                               heights_m=tuple(heights))


def run(args: argparse.Namespace) -> int:
    """Run the harness on ``args.course``; returns the exit code."""
    try:
        course = course_variant(load_course(resolve_course_path(args.course)), args.seed,
                                args.jumps)
        harness = LockstepHarness(course, **harness_inputs(not args.no_mpc, args.state,
                                                            not args.no_mocap))
    except CONFIG_ERRORS as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    takeoffs = TakeoffRecorder(harness.model) if args.takeoffs else None
    result = harness.run(takeoffs)
    print(format_result(result))
    if takeoffs is not None:
        print(format_takeoffs(takeoffs.takeoffs))
    if args.events:
        print("events:")
        for line in result.events:
            print(f"  {line}")
    return 0 if result.success else 1
