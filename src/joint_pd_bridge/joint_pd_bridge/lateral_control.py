"""The jumping controller's out-of-plane half: lateral position, yaw and roll, through the hips.

The paper's controller is planar; the 3D A1 is not (its trunk CoM sits 4 mm left of the centre
line, so it yaws, then jumps along its heading and drifts off 0.5 m wide stones within a few
jumps). The hip ab/ad joints, held at 0 by the planar controller, are the actuators that reach
what the sagittal legs cannot:

- **Stance** (a pair on the contact law): a lateral ground force on each stance foot pulls the
  trunk back to the course's centre line and damps its lateral velocity, and front and rear
  forces in opposite directions turn it back to heading 0:
  ``F_y = -k_y y - d_y v_y`` (whole robot), ``M_z = -k_yaw yaw - d_yaw yaw_rate``; with both
  pairs down the moment is split as ``+-M_z / (x_front - x_rear)``, with one pair there is
  none from the hips. The thigh differential
  (:func:`joint_pd_bridge.control_laws.yaw_differential_nm`, toward ``-k y``) acts on every
  stance pair on top: both kept, as measured (README, robust loop).
  A foot ``h`` below its hip axis gets the ground force ``f_y`` from the hip torque
  ``tau = -h f_y`` (the statics of a rotation about the trunk's x axis: the leg pushes the
  ground with ``-f_y``). The hip's motor PD keeps holding the leg at 0 underneath.
  Roll: the sagittal legs of a pair push alike, so only their stiffness holds the trunk
  level; the left and right feet of each stance pair get vertical ground forces ``+delta``
  (left) and ``-delta`` (right) for the roll moment ``M_x = -k_roll roll - d_roll roll_rate``
  (gains 0 in the committed config: measured worse), less the moment ``h F_y`` the lateral
  force itself makes about the CoM (``M_x = sum y_i f_zi + h f_yi``), with ``delta = M_x / (2 w n)``
  over ``n`` stance pairs whose feet are ``+-w`` from the centre line. The caller turns each
  foot's vertical force into its thigh and calf torques (``-J^T f``).
- **Swing** (a pair in the air): each foot is placed back on its nominal line on the stone (the
  course's centre line, plus the hip's own lateral offset), whatever the trunk's lateral
  offset, heading and roll: the hip's target is ``-(gain (y + x_hip sin yaw) / h) - roll``,
  clipped. A trunk beside the line then lands on tilted legs, and the stance law pulls it back
  over its feet.

World frame, SI units; plain floats (four legs, a handful of values per tick).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from a1_robot.finite import all_finite
from a1_robot.joint_order import LEG_PAIR, LEG_SIDE
from a1_robot.settings import setting
from joint_pd_bridge.planar_state import LateralState

MAX_HIP_PLACEMENT_RAD = 0.4
"""Bound on ``max_hip_angle_rad``: well inside the URDF's hip range (+-0.8 rad)."""


class LateralControlError(ValueError):
    """A lateral law got a value it cannot command from (shape, NaN); names it."""


@dataclass(frozen=True)
class LateralGains:
    """The out-of-plane laws' gains (``config/jump_controller.yaml``, ``hip_lateral``).

    Attributes:
        y_kp_n_per_m: whole-robot lateral ground force per metre off the centre line.
        y_kd_n_s_per_m: per m/s of lateral velocity.
        yaw_kp_nm_per_rad: yaw moment per radian of heading (both pairs down).
        yaw_kd_nm_s_per_rad: per rad/s of yaw rate.
        roll_kp_nm_per_rad: roll moment per radian of roll.
        roll_kd_nm_s_per_rad: per rad/s of roll rate.
        max_force_n: bound on the whole-robot lateral force, and twice the bound on the yaw
            law's per-pair force and on the roll law's per-foot vertical force. A phase change
            steps the hip target (0 in stance, the placement in swing) under the hip's motor
            PD, whose force is bounded by ``max_hip_angle_rad`` and the PD's gains instead.
        placement_gain: fraction of the trunk's offset a swing foot corrects (0 = under its hip,
            1 = back on its line).
        max_hip_angle_rad: bound on a hip's placement target.
    """

    y_kp_n_per_m: float = setting(ge=0.0)
    y_kd_n_s_per_m: float = setting(ge=0.0)
    yaw_kp_nm_per_rad: float = setting(ge=0.0)
    yaw_kd_nm_s_per_rad: float = setting(ge=0.0)
    roll_kp_nm_per_rad: float = setting(ge=0.0)
    roll_kd_nm_s_per_rad: float = setting(ge=0.0)
    max_force_n: float = setting(ge=0.0)
    placement_gain: float = setting(ge=0.0, le=1.0, note="a fraction")
    max_hip_angle_rad: float = setting(ge=0.0, le=MAX_HIP_PLACEMENT_RAD)


@dataclass(frozen=True)
class OutOfPlaneCommand:
    """Per SDK leg (FR, FL, RR, RL): what the out-of-plane laws add to the planar command.

    Attributes:
        hip_q_rad: the hip's target angle (rad).
        hip_tau_nm: the hip's feed-forward (N m).
        vertical_force_n: the extra vertical ground force on the foot (N, 0 off stance).
    """

    hip_q_rad: tuple[float, float, float, float]
    hip_tau_nm: tuple[float, float, float, float]
    vertical_force_n: tuple[float, float, float, float]


def _clip(value: float, bound: float) -> float:
    return min(max(value, -bound), bound)


def out_of_plane_command(
    lateral: LateralState,
    contact_legs: tuple[bool, bool],
    foot_depth_m: tuple[float, float],
    hip_x_m: tuple[float, float],
    foot_half_width_m: float,
    gains: LateralGains,
) -> OutOfPlaneCommand:
    """Return the out-of-plane laws' command for one tick (module docstring).

    Args:
        lateral: the trunk's lateral state (world).
        contact_legs: ``(front, rear)``, pairs on the contact law this tick.
        foot_depth_m: ``(front, rear)`` feet's depth below their hip axis, trunk frame (> 0).
        hip_x_m: ``(front, rear)`` hips' x in the trunk frame (the yaw levers; front > rear).
        foot_half_width_m: the feet's lateral distance from the centre line (the roll lever).
        gains: the laws' gains.

    Raises:
        LateralControlError: a non-finite value or a foot not below its hip.
    """
    values = [*foot_depth_m, *hip_x_m, foot_half_width_m]
    if not all_finite(values):
        raise LateralControlError(f"leg geometry is not finite: {values}")
    if min(foot_depth_m) <= 0.0:
        raise LateralControlError(f"feet must be below their hips, depths {foot_depth_m} m")
    if foot_half_width_m <= 0.0:
        raise LateralControlError(f"foot_half_width_m must be > 0, got {foot_half_width_m}")
    if hip_x_m[0] <= hip_x_m[1]:
        raise LateralControlError(f"front hip x {hip_x_m[0]} must exceed rear {hip_x_m[1]}")
    stance_pairs = sum(contact_legs)
    force = [0.0, 0.0]
    delta = 0.0
    if stance_pairs:
        total = _clip(-gains.y_kp_n_per_m * lateral.y_m - gains.y_kd_n_s_per_m * lateral.vy_m_s,
                      gains.max_force_n)
        force = [total / stance_pairs if down else 0.0 for down in contact_legs]
        if stance_pairs == 2:
            moment = (-gains.yaw_kp_nm_per_rad * lateral.yaw_rad
                      - gains.yaw_kd_nm_s_per_rad * lateral.yaw_rate_rad_s)
            share = _clip(moment / (hip_x_m[0] - hip_x_m[1]), gains.max_force_n / 2)
            force = [force[0] + share, force[1] - share]
        lateral_roll = sum(foot_depth_m[pair] * force[pair] for pair in (0, 1))
        roll_moment = (-gains.roll_kp_nm_per_rad * lateral.roll_rad
                       - gains.roll_kd_nm_s_per_rad * lateral.roll_rate_rad_s - lateral_roll)
        delta = _clip(roll_moment / (2 * foot_half_width_m * stance_pairs), gains.max_force_n / 2)
    sin_yaw = math.sin(lateral.yaw_rad)
    q = []
    tau = []
    vertical = []
    for pair, side in zip(LEG_PAIR, LEG_SIDE, strict=True):
        depth = foot_depth_m[pair]
        if contact_legs[pair]:
            q.append(0.0)
            tau.append(-depth * force[pair] / 2)  # two legs per pair
            vertical.append(side * delta)
        else:
            offset = lateral.y_m + hip_x_m[pair] * sin_yaw
            q.append(_clip(-gains.placement_gain * offset / depth - lateral.roll_rad,
                           gains.max_hip_angle_rad))
            tau.append(0.0)
            vertical.append(0.0)
    return OutOfPlaneCommand(tuple(q), tuple(tau), tuple(vertical))  # type: ignore[arg-type]
