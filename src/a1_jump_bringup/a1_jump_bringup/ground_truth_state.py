"""The controller's state from MuJoCo ground truth: the stand-in for the state estimator.

:class:`GroundTruthStateSource` is a :class:`joint_pd_bridge.planar_state.PlanarStateSource`:
the lockstep harness reads the planar state through it, and the PD node's state estimator is
the other implementation of the same seam (from the LowState, :mod:`joint_pd_bridge.
estimated_state`).

From the simulator: ``x, z`` the trunk body origin (the planar model's trunk frame origin),
``pitch`` the quaternion's Z-Y-X pitch (positive nose-down, as ``a1_robot.planar_model``), the
rates from the free joint (world linear velocity, world angular velocity about y); joint angles
and rates from the LowState (left/right means); contacts from MuJoCo's contact list (a foot
touching any terrain geom); the lateral state (``y``, yaw, yaw rate about world z) from the
same truth.
"""

from __future__ import annotations

import numpy as np

from a1_robot.lowlevel import LowState
from a1_robot.orientation import rpy_from_quaternion
from a1_sim_bridge.contact_queries import feet_in_contact
from a1_sim_bridge.sim_core import SimCore
from joint_pd_bridge.planar_state import LateralState, PlanarState, planar_joints_from_sdk


class GroundTruthStateSource:
    """Planar state of a :class:`SimCore`'s robot from the simulator's truth."""

    def __init__(self, core: SimCore) -> None:
        self.core = core

    def read(self, low_state: LowState) -> PlanarState:
        """Return the planar state after the last step (``low_state`` gives the joints).

        Raises:
            joint_pd_bridge.planar_state.StateError: a non-finite state.
        """
        truth = self.core.ground_truth()
        roll, pitch, yaw = rpy_from_quaternion(truth.quaternion_wxyz)
        q = np.empty(7)
        q[0:2] = truth.position_m[[0, 2]]
        q[2] = pitch
        q[3:] = planar_joints_from_sdk(low_state.q)
        v = np.empty(7)
        v[0:2] = truth.linear_velocity_m_s[[0, 2]]
        v[2] = truth.angular_velocity_rad_s[1]
        v[3:] = planar_joints_from_sdk(low_state.dq)
        contact = feet_in_contact(self.core.sim, self.core.data)
        lateral = LateralState(y_m=float(truth.position_m[1]), yaw_rad=float(yaw),
                               yaw_rate_rad_s=float(truth.angular_velocity_rad_s[2]),
                               vy_m_s=float(truth.linear_velocity_m_s[1]), roll_rad=float(roll),
                               roll_rate_rad_s=float(truth.angular_velocity_rad_s[0]))
        return PlanarState(q=q, v=v, foot_contact=contact, lateral=lateral)
