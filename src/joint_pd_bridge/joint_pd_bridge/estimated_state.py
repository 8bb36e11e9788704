"""The controller's state from the PD node's state estimator: the robot's own view of itself.

:class:`EstimatedStateSource` is the :class:`joint_pd_bridge.planar_state.PlanarStateSource`
that runs :class:`joint_pd_bridge.state_estimator.StateEstimator` on each LowState, exactly as
the PD node does, so the lockstep harness can close its loop on what the robot will measure
(the other implementation, :mod:`a1_jump_bringup.ground_truth_state`, reads MuJoCo's truth).

- **Planar state**: the estimate's ``q``, ``v`` and per-foot contacts, unchanged: the
  estimator's world frame (``x = 0`` midway between the start stone's footholds, ``z = 0`` its
  top, ``x`` along the initial heading) is the course's, which the controller and the harness
  use.
- **Expected contact**: an optional callable gives the estimator the controller's stance
  expectation each tick (:func:`expected_pair_contact`: the active jump reference's contact
  flags), so a contact the reference does not expect moves the estimate less.
- **Lateral state**: the planar estimator measures no lateral position: without an external
  pose ``y`` and ``v_y`` are 0 and the lateral laws become a drift-free **heading hold** on the
  initial heading; with one (motion capture) they are the
  :class:`~joint_pd_bridge.lateral_filter.LateralFilter`'s (IMU-predicted, pose-corrected).
  ``yaw_rad`` and ``roll_rad`` are the Z-Y-X angles of the estimate's quaternion (initial
  heading removed by the estimator), their rates the world-z and world-x components of the
  gyroscope's rate rotated to the world (as the ground truth's).
- **Not valid** (not initialized, too old, too uncertain; :attr:`StateEstimate.valid`):
  :meth:`EstimatedStateSource.read` raises :class:`~joint_pd_bridge.planar_state.StateError`
  naming why, and the caller commands :meth:`joint_pd_bridge.jump_controller.JumpController.
  fallback` (the stance PD) for that tick.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

import numpy as np

from a1_robot.lowlevel import LowState
from a1_robot.orientation import roll_from_quaternion, rotate_to_world, yaw_from_quaternion
from joint_pd_bridge.lateral_filter import LateralFilter
from joint_pd_bridge.planar_state import LateralState, PlanarState, StateError
from joint_pd_bridge.reference_tracker import ReferenceTracker, TrackerPhase
from joint_pd_bridge.state_estimator import StateEstimate, StateEstimator

POSES_KEPT = 16
"""External poses queued between two reads at most (the newest kept)."""
ExpectedContact = Callable[[], tuple[bool, bool] | None]
"""Returns the controller's ``(front, rear)`` stance expectation now, or ``None``."""


def lateral_from_estimate(estimate: StateEstimate, y_m: float = 0.0,
                          vy_m_s: float = 0.0) -> LateralState:
    """Return the lateral state of an estimate with ``y``, ``v_y`` from elsewhere (default 0)."""
    quaternion = estimate.quaternion_wxyz.tolist()  # plain floats for the per-element maths
    roll_rate, _, yaw_rate = rotate_to_world(
        quaternion, estimate.angular_velocity_body_rad_s.tolist())
    return LateralState(
        y_m=y_m,
        yaw_rad=yaw_from_quaternion(quaternion),
        yaw_rate_rad_s=yaw_rate,
        vy_m_s=vy_m_s,
        roll_rad=roll_from_quaternion(quaternion),
        roll_rate_rad_s=roll_rate,
    )


def expected_pair_contact(tracker: ReferenceTracker, now_s: float) -> tuple[bool, bool]:
    """Return the reference's ``(front, rear)`` contact at ``now_s`` (both when standing).

    Before the first reference and after the run the robot stands; while jumping, the active
    reference's contact flags at its sample for ``now_s`` (a flight expects none).
    """
    active = tracker.active
    if tracker.phase is not TrackerPhase.JUMPING or active is None:
        return (True, True)
    reference = active.reference
    front, rear = reference.contact[reference.sample_index(now_s - active.start_s)].tolist()
    return (front, rear)


class EstimatedStateSource:
    """Planar state from a :class:`StateEstimator` fed every LowState (module docstring).

    External poses (motion capture; :meth:`add_pose`, from any thread) are fused at the next
    read, with their latency (:meth:`StateEstimator.fuse_position` for ``x, z``,
    :class:`LateralFilter` for ``y``): with them the lateral laws steer back to the centre
    line instead of only holding the heading.

    Args:
        estimator: the estimator (one per robot; this source calls its ``update`` once per
            :meth:`read`).
        expected_contact: the controller's stance expectation, called once per read; ``None``
            trusts the foot sensors alone.
        robot_time: returns the robot time of the LowState being read (the clock of the poses'
            stamps); required for poses.
    """

    def __init__(
        self,
        estimator: StateEstimator,
        expected_contact: ExpectedContact | None = None,
        robot_time: Callable[[], float] | None = None,
    ) -> None:
        self.estimator = estimator
        self.expected_contact = expected_contact
        self.robot_time = robot_time
        self.last: StateEstimate | None = None
        """The estimate of the last read (valid or not)."""
        self._poses: deque[tuple[float, float, float, float]] = deque(maxlen=POSES_KEPT)
        settings = estimator.settings
        self.lateral_filter = LateralFilter(
            estimator.period_s, settings.acceleration_noise_m_s2_per_sqrt_hz,
            settings.external_position_noise_m, settings.external_pose_max_age_s)
        self.poses_fused = 0
        self.poses_dropped = 0

    def add_pose(self, stamp_s: float, position_m: np.ndarray) -> None:
        """Queue an external trunk position (world, m) captured at ``stamp_s`` (robot time)."""
        x, y, z = (float(c) for c in position_m)
        self._poses.append((float(stamp_s), x, y, z))

    def read(self, low_state: LowState) -> PlanarState:
        """Fuse ``low_state`` (and the queued poses) and return the planar state.

        Raises:
            joint_pd_bridge.planar_state.StateError: the estimate is not valid (the message
                says its status, age and stds).
        """
        expected = None if self.expected_contact is None else self.expected_contact()
        estimate = self.estimator.update(low_state, expected)
        lateral_filter = self.lateral_filter
        if estimate.status.accepted:
            lateral_filter.predict(estimate.time_s, estimate.lateral_acceleration_m_s2)
        if self._poses and self.robot_time is not None:
            estimate = self._fuse_poses(self.robot_time())
        self.last = estimate
        if not estimate.valid:
            raise StateError(
                f"state estimate not valid (last update {estimate.status.value}, "
                f"initialized {self.estimator.initialized}, age {1e3 * estimate.age_s:.0f} ms, "
                f"position std {np.round(estimate.position_std_m, 4).tolist()} m, velocity std "
                f"{np.round(estimate.velocity_std_m_s, 3).tolist()} m/s)"
            )
        lateral = lateral_from_estimate(estimate, lateral_filter.y_m, lateral_filter.vy_m_s)
        return PlanarState(q=estimate.q, v=estimate.v, foot_contact=estimate.foot_contact_sdk,
                           lateral=lateral)

    def _fuse_poses(self, now_s: float) -> StateEstimate:
        while self._poses:
            stamp_s, x, y, z = self._poses.popleft()
            if self.estimator.fuse_position(now_s - stamp_s, x, z):
                self.poses_fused += 1
                self.lateral_filter.fuse(now_s - stamp_s, y)
            else:
                self.poses_dropped += 1
        return self.estimator.last
