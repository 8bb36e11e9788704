"""Static joint torques that hold the A1 standing still: the stance's gravity feed-forward.

With the trunk level, all four feet on the ground and nothing moving, the equations of motion
reduce to ``g(q) = S^T tau + sum_i J_i(q)^T f_i`` (Pinocchio's generalized gravity ``g``, each
foot's world-frame force ``f_i`` acting on the robot). Taking the foot forces vertical, the six
floating-base rows fix the weight's share of each foot: three independent equations (vertical
force, roll and pitch moments) for four unknowns, solved in the least-norm sense (the feet share
the weight as evenly as the moments allow; left and right get the same share when the robot's
CoM is on its centre plane). The joint rows then give the motor torques, leg masses included.

The caller chooses the robot model. A controller uses the nominal robot only: a payload it is
not told about is the PD's to absorb.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from a1_robot.joint_order import LEGS_SDK, NUM_MOTORS, JointOrderMap
from a1_robot.robot_description import (
    NOMINAL_VARIANT,
    RobotVariant,
    pinocchio_joint_names,
    pinocchio_model,
)

BASE_DOFS = 6
_EQUILIBRIUM_TOLERANCE = 1e-9
"""Largest base-row residual [N, N m] of the force split accepted as an equilibrium."""


@dataclass(frozen=True)
class StaticStance:
    """Torques and foot forces of a static stance (SDK order, SI units; arrays read-only).

    Attributes:
        joint_torques_nm_sdk: (12,) motor torques holding the pose.
        foot_forces_n_sdk_legs: (4,) vertical force of the ground on each foot, FR, FL, RR, RL.
    """

    joint_torques_nm_sdk: np.ndarray
    foot_forces_n_sdk_legs: np.ndarray


def static_stance(
    joint_angles_sdk: np.ndarray, variant: RobotVariant = NOMINAL_VARIANT
) -> StaticStance:
    """Return the torques and vertical foot forces holding ``variant`` still in a level stance.

    Args:
        joint_angles_sdk: (12,) joint angles, SDK motor order, rad; the trunk is level.
        variant: the robot model to compensate (a controller passes the nominal robot).

    Raises:
        ValueError: if ``joint_angles_sdk`` is not 12 finite numbers, or vertical foot forces
            cannot balance the robot in that pose (its CoM is not above the feet's support).
    """
    angles = np.asarray(joint_angles_sdk, dtype=np.float64)
    if angles.shape != (NUM_MOTORS,) or not np.all(np.isfinite(angles)):
        raise ValueError(f"joint angles must be 12 finite numbers, got shape {angles.shape}")
    model = pinocchio_model(variant)
    data = model.createData()
    order = JointOrderMap(pinocchio_joint_names(model))
    q = pin.neutral(model)
    q[model.nq - NUM_MOTORS :] = order.from_sdk(angles)
    gravity = pin.computeGeneralizedGravity(model, data, q)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    vertical_rows = np.array(
        [
            pin.getFrameJacobian(
                model, data, model.getFrameId(f"{leg}_foot"), pin.LOCAL_WORLD_ALIGNED
            )[2]
            for leg in LEGS_SDK
        ]
    )  # (4, nv): d(foot z)/dv, i.e. the generalized force of a unit vertical foot force
    base = vertical_rows[:, :BASE_DOFS].T
    forces, *_ = np.linalg.lstsq(base, gravity[:BASE_DOFS], rcond=None)
    residual = float(np.abs(base @ forces - gravity[:BASE_DOFS]).max())
    if residual > _EQUILIBRIUM_TOLERANCE or np.any(forces <= 0.0):
        raise ValueError(
            f"no vertical-force equilibrium for this stance (residual {residual:.3g}, "
            f"foot forces {forces} N): the CoM is not above the feet"
        )
    torques_pin = gravity[BASE_DOFS:] - vertical_rows[:, BASE_DOFS:].T @ forces
    torques = order.to_sdk(torques_pin)
    torques.setflags(write=False)
    forces.setflags(write=False)
    return StaticStance(joint_torques_nm_sdk=torques, foot_forces_n_sdk_legs=forces)
