"""A second state estimator on proprioception alone, beside a harness run, against the truth.

A closed loop on proprioception alone falls within a few jumps (README), so its drift cannot be
read over a whole course. :class:`ShadowEstimate`, a harness recorder hook, feeds a second
estimator the run's LowStates and stance expectation without the motion capture: the same
motion, measured without the poses. At each touchdown (each jump reference's measured start) it
keeps that estimate's ``x``, ``z`` and ``vx`` error against MuJoCo's trunk (positions zeroed at
the first valid estimate). ``benchmarks/bench_proprio_drift.py`` prints them; a test bounds them.
"""

from __future__ import annotations

import numpy as np

from a1_jump_bringup.harness import LockstepHarness
from a1_robot.jump_reference import JumpReference
from a1_robot.lowlevel import LowState
from joint_pd_bridge.control_loop import LoopOutput
from joint_pd_bridge.estimator_settings import load_estimator_settings
from joint_pd_bridge.jump_controller import TorqueCorrection
from joint_pd_bridge.state_estimator import StateEstimator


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

    def __call__(self, harness: LockstepHarness, now_s: float, low_state: LowState,
                 output: LoopOutput, reference: JumpReference | None,
                 correction: TorqueCorrection | None) -> None:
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

    def drift_per_jump_m(self) -> np.ndarray:
        """Each jump's change of the ``(x, z)`` error between touchdowns, absolute (J, 2) [m]."""
        touchdowns = np.array(self.touchdowns).reshape(-1, 3)
        return np.abs(np.diff(touchdowns[:, :2], axis=0))
