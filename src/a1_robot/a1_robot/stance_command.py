"""The standing command: the robot's joint PD stance as one LowCmd.

The PD node holds the robot standing with it (the jump controller's stance, before a jump and
after the last landing; its stand-up ramps toward it); the simulator settles its contacts and
holds a stance with it (:mod:`a1_sim_bridge.standing`, on a stone's footholds); tests and
benchmarks send the same command, so every "robot standing" in the project is the one
``config/robot.yaml`` describes.
"""

from __future__ import annotations

import numpy as np

from a1_robot.joint_order import NUM_MOTORS
from a1_robot.lowlevel import LowCmd
from a1_robot.robot_config import RobotConfig
from a1_robot.static_stance import static_stance


def stance_lowcmd(
    robot: RobotConfig,
    gravity_feedforward: bool = True,
    joint_angles_sdk: np.ndarray | None = None,
) -> LowCmd:
    """Return the LowCmd holding ``robot``'s standing stance with its standing joint PD.

    Motors 0..11 (SDK order) servo to the stance angles at zero velocity with the standing
    gains; slots 12..19 keep the SDK defaults (no torque).

    Args:
        robot: the robot config: stance angles, standing gains and the mass variant the
            feed-forward compensates.
        gravity_feedforward: add the static stance torques of ``robot.variant`` as ``tau``, so
            the PD holds the stance without sagging; ``False`` leaves ``tau`` at 0 (PD only).
        joint_angles_sdk: (12,) the stance to hold [rad], SDK order; ``None``: the configured
            one (``robot.stance_joint_angles_sdk()``, level ground).

    Raises:
        ValueError: if the stance cannot be held statically (from :func:`static_stance`).
    """
    kp_nm_per_rad, kd_nm_s_per_rad = robot.standing_gains_sdk()
    cmd = LowCmd()
    cmd.q[:NUM_MOTORS] = (robot.stance_joint_angles_sdk() if joint_angles_sdk is None
                          else joint_angles_sdk)
    cmd.dq[:NUM_MOTORS] = 0.0
    cmd.kp[:NUM_MOTORS] = kp_nm_per_rad
    cmd.kd[:NUM_MOTORS] = kd_nm_s_per_rad
    if gravity_feedforward:
        stance = static_stance(cmd.q[:NUM_MOTORS], robot.variant)
        cmd.tau[:NUM_MOTORS] = stance.joint_torques_nm_sdk
    return cmd
