"""The simulated robot standing on a stone: its designed pose, its command, its placement.

What the simulator needs to start the robot standing and to hold it there, apart from the model
builder (:mod:`a1_sim_bridge.mujoco_model`) and from the motors (:mod:`a1_sim_bridge.sim_core`,
the one motor law every simulated command goes through):

- :func:`standing_joint_angles_sdk`: the designed stance on a stone: the trunk level at the
  stance height above the mean support height, each foot's centre on its foothold (front feet
  on the box of the start stone, if any);
- :func:`standing_lowcmd`: the standing command for that pose
  (:func:`a1_robot.stance_command.stance_lowcmd`: ``config/robot.yaml``'s standing PD plus the
  gravity feed-forward of the nominal robot, the one the controllers know: neither a payload
  nor a simulated mass variant);
- :func:`place_standing`: the robot put in that pose, at rest, feet just touching. The contact
  settle after it (the feet sinking into MuJoCo's soft contacts, at most
  :data:`CONTACT_SETTLE_S`, under :data:`SETTLE_DAMPING`) runs through the motors:
  :meth:`a1_sim_bridge.sim_core.SimCore.reset`.
"""

from __future__ import annotations

import mujoco
import numpy as np

from a1_robot.joint_order import LEGS_SDK, SDK_JOINT_NAMES
from a1_robot.lowlevel import LowCmd
from a1_robot.sagittal_leg import leg_ik_rad, thigh_joint_positions_in_trunk_m
from a1_robot.stance_command import stance_lowcmd
from a1_robot.urdf import foot_collision_radius_m
from a1_sim_bridge.mujoco_model import SimModel

CONTACT_SETTLE_S = 0.2
"""Longest (and default) contact settle of a reset [s]: the feet, placed just touching, sink
into MuJoCo's soft contacts until these carry the weight (about 1 mm), no more."""
SETTLE_DAMPING = 20.0
"""Viscous damping on every degree of freedom during the contact settle only [N s/m, N m s/rad]:
it brings the robot to rest within :data:`CONTACT_SETTLE_S` (the PD's own damping leaves a
slow fore-aft rocking); the model's damping (none) is restored afterwards."""
_PLACEMENT_TOLERANCE_M = 1e-6


def _support(sim: SimModel, stone_index: int) -> tuple[np.ndarray, np.ndarray]:
    """Return each foot's ``(foothold x, support top z)`` on a stone [m], SDK leg order."""
    stone = sim.stones[stone_index]
    box = sim.course.front_box_height_m if stone_index == 0 else 0.0
    support_z = np.array([stone.top_z_m + (box if leg[0] == "F" else 0.0) for leg in LEGS_SDK])
    foothold_x = np.array(
        [stone.front_foothold_x_m if leg[0] == "F" else stone.rear_foothold_x_m for leg in LEGS_SDK]
    )
    return foothold_x, support_z


def standing_joint_angles_sdk(sim: SimModel, stone_index: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Return the standing pose on a stone: ``(trunk_position_m (3,), joint_angles_sdk (12,))``.

    The trunk is level at the stance height above the mean support height, centred over the
    stone; each foot's centre is on its foothold (front feet on the box, if any), found by
    the sagittal leg IK with hips at 0. With no box and ``foot_span_m`` equal to the hip
    spacing this is exactly the configured stance.
    """
    stone = sim.stones[stone_index]
    radius = foot_collision_radius_m()
    thigh_joints = thigh_joint_positions_in_trunk_m()
    foothold_x, support_z = _support(sim, stone_index)
    trunk = np.array(
        [
            stone.center_x_m - float(thigh_joints[:, 0].mean()),
            0.0,
            float(support_z.mean()) + sim.robot.stance_trunk_height_m(),
        ]
    )
    angles = np.zeros(len(SDK_JOINT_NAMES))
    for leg_index in range(len(LEGS_SDK)):
        x = foothold_x[leg_index] - trunk[0] - thigh_joints[leg_index, 0]
        z = support_z[leg_index] + radius - trunk[2] - thigh_joints[leg_index, 2]
        angles[3 * leg_index + 1 : 3 * leg_index + 3] = leg_ik_rad(x, z)
    return trunk, angles


def standing_lowcmd(
    sim: SimModel, stone_index: int = 0, gravity_feedforward: bool = True
) -> LowCmd:
    """Return the command holding :func:`standing_joint_angles_sdk` on a stone.

    The standing PD of ``sim.robot`` with, unless ``gravity_feedforward`` is false, the static
    stance torques of the robot the controllers are built for (``sim.robot.variant``, the
    nominal robot): neither the course's payload nor a simulated mass variant
    (``sim.variant``) is known to them.
    """
    _, angles = standing_joint_angles_sdk(sim, stone_index)
    return stance_lowcmd(sim.robot, gravity_feedforward, joint_angles_sdk=angles)


def place_standing(sim: SimModel, data: mujoco.MjData, stone_index: int = 0) -> None:
    """Reset ``data`` to the robot in :func:`standing_joint_angles_sdk`, at rest, time 0.

    The feet just touch their footholds (not settled into the contacts yet); ``data`` is
    forwarded.

    Raises:
        RuntimeError: if MuJoCo's kinematics put a foot off its foothold (a model mismatch).
    """
    model = sim.model
    mujoco.mj_resetData(model, data)
    trunk, angles = standing_joint_angles_sdk(sim, stone_index)
    data.qpos[sim.root_qpos_adr : sim.root_qpos_adr + 3] = trunk
    data.qpos[sim.root_qpos_adr + 3 : sim.root_qpos_adr + 7] = [1.0, 0.0, 0.0, 0.0]
    data.qpos[sim.qpos_adr_sdk] = angles
    mujoco.mj_forward(model, data)
    foothold_x, support_z = _support(sim, stone_index)
    for leg_index, leg in enumerate(LEGS_SDK):
        want_x = foothold_x[leg_index]
        want_z = support_z[leg_index] + foot_collision_radius_m()
        got = data.geom_xpos[sim.foot_geom_ids_sdk_legs[leg_index]]
        if max(abs(got[0] - want_x), abs(got[2] - want_z)) > _PLACEMENT_TOLERANCE_M:
            raise RuntimeError(
                f"{leg} foot placed at {got}, wanted x={want_x:.6f} z={want_z:.6f}: "
                "the sagittal IK and the MuJoCo model disagree"
            )
