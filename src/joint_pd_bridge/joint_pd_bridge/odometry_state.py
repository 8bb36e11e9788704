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


class OdometryStateSource:
    """Planar state from the newest odometry sample (module docstring).

    :meth:`set_odometry` (a subscription) and :meth:`read` (the loop thread) may run in two
    threads: the sample is one tuple, replaced and taken whole.
    """

    def __init__(self, contact_force_n: float = CONTACT_FORCE_N) -> None:
        self.contact_force_n = contact_force_n
        self._sample: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    def set_odometry(self, position_m: np.ndarray, quaternion_wxyz: np.ndarray,
                     linear_body_m_s: np.ndarray, angular_body_rad_s: np.ndarray) -> None:
        """Take a sample: world position, orientation, and the twist in the trunk frame."""
        self._sample = (np.asarray(position_m, dtype=np.float64),
                        np.asarray(quaternion_wxyz, dtype=np.float64),
                        np.asarray(linear_body_m_s, dtype=np.float64),
                        np.asarray(angular_body_rad_s, dtype=np.float64))

    def read(self, low_state: LowState) -> PlanarState:
        """Return the state from the newest sample and ``low_state``'s joints.

        Raises:
            StateError: no sample yet, or a non-finite one.
        """
        sample = self._sample
        if sample is None:
            raise StateError("no ground-truth odometry received yet")
        position, quaternion, linear_body, angular_body = sample
        rotation = rotation_from_quaternion(quaternion)
        linear, angular = rotation @ linear_body, rotation @ angular_body
        _, pitch, yaw = rpy_from_quaternion(quaternion)
        q = np.concatenate(([position[0], position[2], pitch],
                            planar_joints_from_sdk(low_state.q)))
        v = np.concatenate(([linear[0], linear[2], angular[1]],
                            planar_joints_from_sdk(low_state.dq)))
        contact = np.asarray(low_state.foot_force, dtype=np.float64) >= self.contact_force_n
        return PlanarState(q=q, v=v, foot_contact=contact,
                           lateral=LateralState(float(position[1]), float(yaw), float(angular[2])))
