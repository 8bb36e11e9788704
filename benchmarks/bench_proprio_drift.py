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
from a1_robot.config_paths import data_dir
from a1_robot.course import load_course, resolve_course_path
from joint_pd_bridge.estimator_settings import load_estimator_settings
from joint_pd_bridge.state_estimator import StateEstimator
from jump_planner.gait_library import GaitLibrary

TARGET_MM_PER_JUMP = 5.0


class ShadowEstimate:
    """The proprioceptive estimator beside the run, and its errors against the truth."""

    def __init__(self, harness: LockstepHarness) -> None:
        settings = harness.settings
        self.estimator = StateEstimator(load_estimator_settings(settings.estimator_config),
                                        settings.loop_period_s, harness.model)
        self.offset: np.ndarray | None = None
        self.touchdowns: list[np.ndarray] = []
        """(x, z, vx) error at each reference's start [m, m/s]."""
        self.ticks: list[tuple[float, float, bool, bool]] = []
        """(x, z) error, any pair sensed, any pair used, per tick."""
        self._serial = -1

    def __call__(self, harness: LockstepHarness, now_s: float, low_state: object,
                 output: object, reference: object, correction: object) -> None:
        """The harness's per-tick recorder hook."""
        estimate = self.estimator.update(low_state, harness.loop.expected_contact())
        if not estimate.valid:
            return
        truth = harness.core.ground_truth()
        error = np.array([estimate.q[0] - truth.position_m[0],
                          estimate.q[1] - truth.position_m[2],
                          estimate.v[0] - truth.linear_velocity_m_s[0]])
        if self.offset is None:
            self.offset = error[:2].copy()
        error[:2] -= self.offset
        self.ticks.append((error[0], error[1], bool(estimate.contact.any()),
                           bool(estimate.stance_used.any())))
        tracker = output.tracker
        if tracker is not None and tracker.serial > self._serial:
            self._serial = tracker.serial
            self.touchdowns.append(error)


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
    steps = np.abs(np.diff(touchdowns[:, :2], axis=0)) * 1e3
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
