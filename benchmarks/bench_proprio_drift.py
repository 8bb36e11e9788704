"""How far the state estimator drifts on proprioception alone, jump by jump, on a course it lands.

A closed loop on proprioception alone falls within a few jumps (README), so its drift cannot be
read over a whole course. This runs the default loop headless (estimator + motion capture, PD +
MPC; default course case1) and feeds a second estimator, on proprioception alone, the same
LowStates and the same stance expectation: the same motion, measured without the poses. At each
touchdown (each jump reference's measured start) it prints that estimate's ``x`` and ``z``
error against MuJoCo's trunk (both zeroed at the first valid estimate), the drift per jump
(the change between touchdowns), and where it builds up: in flight (no pair sensed in
contact), in stances whose every sensed pair the slip gate refused (the accelerometer alone),
and in stances with a pair used. Also the ``vx`` error at each touchdown: a velocity error
carries through each flight. Target (issue 8): <= 5 mm per jump in ``x`` and in ``z``.

    .venv/bin/python benchmarks/bench_proprio_drift.py [--course case1] [--seed S]
"""

from __future__ import annotations

import argparse

import numpy as np

from a1_jump_bringup.harness import HarnessSettings, LockstepHarness
from a1_jump_bringup.harness_cli import course_variant
from a1_jump_bringup.shadow_estimate import ShadowEstimate
from a1_robot.config_paths import data_dir
from a1_robot.course import load_course, resolve_course_path
from jump_planner.gait_library import GaitLibrary

TARGET_MM_PER_JUMP = 5.0


def main() -> int:
    """Run the course once and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--course", default="case1")
    parser.add_argument("--seed", type=int, default=None, help="random distances (60-90 cm)")
    args = parser.parse_args()
    course = course_variant(load_course(resolve_course_path(args.course)), args.seed, None)
    harness = LockstepHarness(course, HarnessSettings.from_config(use_mpc=True),
                              GaitLibrary.load(data_dir("gaits", "jump_planner", "*.npz")))
    shadow = ShadowEstimate(harness)
    result = harness.run(recorder=shadow)
    print(f"{course.name}: the loop (estimator + motion capture) "
          f"{'succeeded' if result.success else 'failed'}; {len(shadow.touchdowns) - 1} "
          "touchdowns after the start, measured on proprioception alone")
    touchdowns = np.array(shadow.touchdowns)
    if len(touchdowns) < 2:
        print("fewer than two touchdowns: no drift to measure")
        return 1
    for name, column in (("x", 0), ("z", 1)):
        print(f"error at each touchdown, {name} [mm]: "
              f"{np.round(1e3 * touchdowns[:, column]).astype(int).tolist()}")
    print(f"vx error at each touchdown [m/s]: {np.round(touchdowns[:, 2], 3).tolist()}")
    steps = shadow.drift_per_jump_m() * 1e3
    verdicts = []
    for name, column in (("x", 0), ("z", 1)):
        mean, worst = steps[:, column].mean(), steps[:, column].max()
        verdicts.append(mean <= TARGET_MM_PER_JUMP)
        print(f"drift per jump in {name}: mean {mean:.1f} mm, max {worst:.1f} mm "
              f"(target <= {TARGET_MM_PER_JUMP:g} mm)")
    ticks = np.array(shadow.ticks)
    change = np.diff(ticks[:, :2], axis=0) * 1e3
    sensed, used = ticks[1:, 2].astype(bool), ticks[1:, 3].astype(bool)
    for name, where in (("flight", ~sensed), ("stance, every pair gated", sensed & ~used),
                        ("stance, a pair used", used)):
        x_mm, z_mm = change[where].sum(axis=0)
        print(f"built up in {name:26s} ({where.sum():5d} ticks): x {x_mm:+7.1f} mm, "
              f"z {z_mm:+7.1f} mm")
    print("target met" if all(verdicts) else "target not met")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
