"""The controller's state from a ground-truth odometry stream: the graph's comparison mode.

In the node graph the simulator's truth reaches pd_node only over DDS (``/a1/ground_truth/odom``,
nav_msgs: pose in the world, twist in the trunk frame); :class:`OdometryStateSource` turns the
newest sample plus the LowState's joints into the :class:`~joint_pd_bridge.planar_state.
PlanarState` the controller reads, as the harness's ground-truth source does from MuJoCo
directly. Contacts come from the LowState's foot forces (the simulator's 1 count = 1 N), since
the truth's contact list does not travel. Never the default: the estimator's state is what the
robot has.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from a1_robot.lowlevel import LowState
from a1_robot.orientation import rotation_from_quaternion, rpy_from_quaternion
from joint_pd_bridge.planar_state import (
    LateralState,
    PlanarState,
    StateError,
    planar_joints_from_sdk,
)

CONTACT_FORCE_N = 5.0
"""A foot pushing at least this is in contact (foot force, N)."""
MAX_AGE_S = 0.015
"""A sample older than this (robot time) is no state: sim_node publishes the truth in bursts
every 10 ms of wall time, so in lockstep a sample is a few ms old at most."""


class OdometryStateSource:
    """Planar state from the newest odometry sample (module docstring).

    :meth:`set_odometry` (a subscription) and :meth:`read` (the loop thread) may run in two
    threads: the sample is one tuple, replaced and taken whole.
    """

    def __init__(
        self,
        contact_force_n: float = CONTACT_FORCE_N,
        robot_time: Callable[[], float] | None = None,
        max_age_s: float = MAX_AGE_S,
    ) -> None:
        self.contact_force_n = contact_force_n
        self.robot_time = robot_time
        """Returns the robot time of the LowState being read (with it, a stale sample is none)."""
        self.max_age_s = max_age_s
        self._sample: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        self._stamp_s: float | None = None

    def set_odometry(self, position_m: np.ndarray, quaternion_wxyz: np.ndarray,
                     linear_body_m_s: np.ndarray, angular_body_rad_s: np.ndarray,
                     stamp_s: float | None = None) -> None:
        """Take a sample: world position, orientation, the twist in the trunk frame.

        ``stamp_s``: the robot time it was taken at (``None``: no staleness check).
        """
        self._sample = (np.array(position_m, dtype=np.float64),
                        np.array(quaternion_wxyz, dtype=np.float64),
                        np.array(linear_body_m_s, dtype=np.float64),
                        np.array(angular_body_rad_s, dtype=np.float64))
        self._stamp_s = stamp_s

    def read(self, low_state: LowState) -> PlanarState:
        """Return the state from the newest sample and ``low_state``'s joints.

        Raises:
            StateError: no sample yet, a stale one, or a non-finite one.
        """
        sample, stamp_s = self._sample, self._stamp_s
        if sample is None:
            raise StateError("no ground-truth odometry received yet")
        if stamp_s is not None and self.robot_time is not None:
            age_s = self.robot_time() - stamp_s
            if age_s > self.max_age_s:
                raise StateError(f"ground-truth odometry {1e3 * age_s:.1f} ms old (at most "
                                 f"{1e3 * self.max_age_s:.0f} ms)")
        position, quaternion, linear_body, angular_body = sample
        rotation = rotation_from_quaternion(quaternion)
        linear, angular = rotation @ linear_body, rotation @ angular_body
        roll, pitch, yaw = rpy_from_quaternion(quaternion)
        q = np.concatenate(([position[0], position[2], pitch],
                            planar_joints_from_sdk(low_state.q)))
        v = np.concatenate(([linear[0], linear[2], angular[1]],
                            planar_joints_from_sdk(low_state.dq)))
        contact = np.asarray(low_state.foot_force, dtype=np.float64) >= self.contact_force_n
        return PlanarState(q=q, v=v, foot_contact=contact,
                           lateral=LateralState(float(position[1]), float(yaw), float(angular[2]),
                                                float(linear[1]), float(roll),
                                                float(angular[0])))
