"""The jumping controller's per-tick laws (paper eqs. 8-10), plain floats in and out.

Python floats and lists, not numpy arrays (:func:`pairs_to_sdk` aside): the controller calls
them every 1 ms, where a numpy call on a few values costs more than the arithmetic. The one
check of what reaches a motor is the command's: :func:`pair_lowcmd` refuses a non-finite value
(:class:`ControlLawError`), so whatever a law was given or produced, the robot is never
commanded from garbage (:func:`yaw_differential_nm` also refuses a non-finite lateral state).

Per leg pair (front, rear), in :mod:`a1_robot.planar_model` coordinates; each motor of a pair
(left and right) gets the same command.

- Contact legs (eqs. 8-9): the feed-forward ``tau_d + delta_tau_MPC`` goes in the motor's
  ``tau`` and the joint PD ``Kp (q_d - q) + Kd (dq_d - dq)`` is closed **by the motor** (its
  ``q``, ``dq``, ``Kp``, ``Kd`` fields): the A1's motor drivers run that loop at tens of kHz on
  their own encoders, which is what the real robot does best, and the simulator applies the
  same law (:mod:`a1_sim_bridge.sim_core`). The sum the motor applies is exactly eq. (8).
- Swing legs (eq. 10): ``tau = J(q)^T [Kp (p_d - p) + Kd (v_d - v)]`` per foot, computed here
  at 1 kHz from the measured planar state. ``J`` is the world-frame foot Jacobian's joint
  columns (= the paper's ``R J_body``, so ``J^T F = J_body^T R^T F``); ``F`` is the force the
  leg applies to move its foot, so a foot short of its target gets a torque that moves it
  there (tested). Optional motor damping (and stiffness) toward ``q_d, dq_d`` rides on top.
- Hips: the motor PD toward the out-of-plane laws' targets (:mod:`joint_pd_bridge.
  lateral_control`; 0 without a lateral state), their torques on top.
- Lateral stabilizer (not in the paper, whose controller is planar): the 3D robot yaws (its
  trunk CoM is off its centre line) and then drifts sideways off the stones. A contact pair's
  right thigh gets ``+delta`` and its left thigh ``-delta`` on top of the pair's torque, with
  ``delta = k_yaw (yaw_d - yaw) - d_yaw yaw_rate`` and ``yaw_d = -k_y y`` (heading back toward
  the course's centre line), both clipped (:func:`yaw_differential_nm`; on the thighs:
  :func:`yaw_differential_sdk`). A positive thigh torque swings a stance foot back, so the
  ground pushes that side forward: more on the right than on the left turns the robot left
  (+yaw).
"""

from __future__ import annotations

import math

import numpy as np

from a1_robot.finite import all_finite
from a1_robot.joint_order import LEG_PAIR, LEG_SIDE, NUM_MOTORS
from a1_robot.lowlevel import LowCmd

PAIR_JOINTS = 2
"""Actuated planar joints per leg pair (thigh, calf)."""
JOINT_COLUMNS: tuple[slice, slice] = (slice(3, 5), slice(5, 7))
"""Columns of each pair's joints in the planar ``q`` (front, rear)."""
_HIP_COLUMN = 2 * PAIR_JOINTS
"""Column of the hips' value after the four per-pair values (:data:`_SDK_FROM_PAIRS`)."""
_SDK_FROM_PAIRS = np.array(
    [_HIP_COLUMN if joint == 0 else 2 * pair + joint - 1
     for pair in LEG_PAIR for joint in range(3)],
    dtype=np.intp,
)
"""(12,) for each SDK motor, its column in ``[front thigh, front calf, rear thigh, rear calf,
hip]``: one fancy index maps per-pair values to the motors (both legs of a pair alike)."""


def pair_sums_sdk(values_sdk: np.ndarray) -> np.ndarray:
    """Return ``[front thigh, front calf, rear thigh, rear calf]`` (4,), each summed over its pair.

    The adjoint of the per-pair-to-motor map (:data:`_SDK_FROM_PAIRS`): ``values_sdk`` holds at
    least the 12 motors' values in SDK order (e.g. the LowState's ``tau_est``); hips are left out.
    """
    sums = np.bincount(_SDK_FROM_PAIRS, weights=np.asarray(values_sdk, dtype=np.float64)[
        :NUM_MOTORS], minlength=_HIP_COLUMN + 1)
    return sums[:_HIP_COLUMN]
_LOWCMD_ROWS = ("q", "dq", "kp", "kd", "tau")
"""The LowCmd fields :func:`pair_lowcmd` fills, in the row order of its table."""
_PAIR_LOWCMD_ARGUMENTS = ("q_des", "dq_des", "kp", "kd", "tau_nm", "hip gains", "torque_limit_nm",
                          "extra_tau_sdk_nm", "hip_q_rad")
""":func:`pair_lowcmd`'s fields in the order it checks them (their names in errors)."""
_LOWCMD_DEFAULT_ROWS = np.array([getattr(LowCmd(), name) for name in _LOWCMD_ROWS])
"""(5, 20) those fields of a default LowCmd (the unused slots 12..19 keep them)."""
_LOWCMD_ROWS_SHAPE = _LOWCMD_DEFAULT_ROWS.shape
_UNUSED_SLOTS = [row[NUM_MOTORS:].tolist() for row in _LOWCMD_DEFAULT_ROWS]
"""Per field, the default values of slots 12..19."""
_LOWCMD_DEFAULT_MODE = LowCmd().mode
"""A default LowCmd's modes (every slot servo), copied per command (cheaper than np.full)."""
_SDK_COLUMNS = _SDK_FROM_PAIRS.tolist()
_HIP_MOTORS = tuple(range(0, NUM_MOTORS, 3))
"""The SDK motor of each leg's hip (FR, FL, RR, RL)."""


class ControlLawError(ValueError):
    """A law got or produced a value it cannot command (shape, NaN); names it."""


def _clip(value: float, low: float, high: float) -> float:
    """``float(np.clip(value, low, high))`` of one float, without the numpy call.

    Plain ``min(max())`` is numpy's result for any numbers; a NaN goes through numpy.
    """
    if math.isnan(value) or math.isnan(low) or math.isnan(high):
        return float(np.clip(value, low, high))
    return float(min(max(value, low), high))


def pairs_to_sdk(per_pair: np.ndarray, hip_value: float = 0.0) -> np.ndarray:
    """Map (4,) ``[front thigh, front calf, rear thigh, rear calf]`` to (12,) SDK motors.

    Both legs of a pair get the pair's values; every hip gets ``hip_value``.
    """
    values = np.asarray(per_pair, dtype=np.float64)
    if values.shape != (2 * PAIR_JOINTS,):
        raise ControlLawError(f"per-pair values must have shape (4,), got {values.shape}")
    with_hip = np.empty(_HIP_COLUMN + 1)
    with_hip[:_HIP_COLUMN] = values
    with_hip[_HIP_COLUMN] = float(hip_value)
    return with_hip[_SDK_FROM_PAIRS]


def pair_jacobian_index(offset: int = 0) -> tuple[int, ...]:
    """Return where each pair's joint columns sit in a flat column-major (4, 7) foot Jacobian.

    The planar model's foot Jacobian (rows ``[front x, front z, rear x, rear z]``) as CasADi
    writes it, starting at ``offset`` of a flat output (:meth:`a1_robot.planar_model.
    BoundFunction.values`): per pair, per axis ``(x, z)``, per joint ``(thigh, calf)``, the
    (8,) layout :func:`swing_pd_torques` takes.
    """
    return tuple(offset + (2 * pair + axis) + 4 * column
                 for pair, columns in enumerate(JOINT_COLUMNS) for axis in (0, 1)
                 for column in range(columns.start, columns.stop))


def swing_pd_torques(
    feet: list[float],
    feet_velocity: list[float],
    pair_jacobians: list[float],
    target: list[float],
    target_velocity: list[float],
    kp: list[float],
    kd: list[float],
) -> list[float]:
    """Return eq. (10)'s per-motor torques (4,) from the feet's kinematics, in plain floats.

    ``feet``, ``feet_velocity``, ``target``, ``target_velocity`` (4,) ``[front x, front z, rear
    x, rear z]`` (m, m/s), the planar model's feet in the targets' frame; ``pair_jacobians``
    (8,) in :func:`pair_jacobian_index`'s layout; ``kp`` (N/m), ``kd`` (N s/m) (2,) per axis
    ``(x, z)``. Per foot ``tau = J^T [kp (p_d - p) + kd (v_d - v)]`` (module docstring),
    without a dozen numpy calls. Not checked here: a non-finite value reaches the torques,
    which :func:`pair_lowcmd` refuses.
    """
    torques = []
    for pair in (0, 1):
        x, z = 2 * pair, 2 * pair + 1
        force_x = kp[0] * (target[x] - feet[x]) + kd[0] * (target_velocity[x] - feet_velocity[x])
        force_z = kp[1] * (target[z] - feet[z]) + kd[1] * (target_velocity[z] - feet_velocity[z])
        jx_thigh, jx_calf, jz_thigh, jz_calf = pair_jacobians[4 * pair : 4 * pair + 4]
        torques += [jx_thigh * force_x + jz_thigh * force_z, jx_calf * force_x + jz_calf * force_z]
    return torques


def feedforward_nm(
    tau_d_nm: list[float], delta_tau_nm: list[float] | None, max_delta_tau_nm: float
) -> list[float]:
    """Return eq. (8)'s feed-forward ``tau_d + clip(delta_tau)`` (4,) per motor [N m] (a new list).

    ``delta_tau_nm`` ``None``: no MPC correction (PD + feed-forward alone); each term clipped to
    ``+-max_delta_tau_nm``. The PD part of eq. (8) is the motor's.
    """
    if delta_tau_nm is None:
        return list(tau_d_nm)
    bound = max_delta_tau_nm
    return [tau + min(max(d, -bound), bound) for tau, d in zip(tau_d_nm, delta_tau_nm, strict=True)]


def yaw_differential_nm(
    y_m: float,
    yaw_rad: float,
    yaw_rate_rad_s: float,
    yaw_kp_nm_per_rad: float,
    yaw_kd_nm_s_per_rad: float,
    lateral_to_yaw_rad_per_m: float,
    max_yaw_target_rad: float,
    max_differential_nm: float,
) -> float:
    """Return the stabilizer's ``delta`` [N m] (module docstring): right thighs +, left -.

    Raises:
        ControlLawError: a non-finite input.
    """
    lateral = [y_m, yaw_rad, yaw_rate_rad_s]
    if not all_finite(lateral):  # plain floats: the 1 kHz controller calls it every stance tick
        raise ControlLawError(f"lateral state is not finite: {lateral}")
    yaw_target = _clip(-lateral_to_yaw_rad_per_m * y_m, -max_yaw_target_rad, max_yaw_target_rad)
    delta = yaw_kp_nm_per_rad * (yaw_target - yaw_rad) - yaw_kd_nm_s_per_rad * yaw_rate_rad_s
    return _clip(delta, -max_differential_nm, max_differential_nm)


def yaw_differential_sdk(contact_legs: tuple[bool, bool], delta_nm: float) -> list[float]:
    """Return (12,) SDK torques: ``+delta`` on right thighs, ``-delta`` on left ones [N m].

    Only the pairs flagged in ``contact_legs`` ``(front, rear)`` get them; 0 elsewhere.
    """
    out = [0.0] * NUM_MOTORS
    for leg_index, (pair, side) in enumerate(zip(LEG_PAIR, LEG_SIDE, strict=True)):
        if contact_legs[pair]:
            out[3 * leg_index + 1] = delta_nm if side < 0.0 else -delta_nm  # right +, left -
    return out


def pair_lowcmd(
    q_des: list[float],
    dq_des: list[float],
    kp: list[float],
    kd: list[float],
    tau_nm: list[float],
    hip_kp_nm_per_rad: float,
    hip_kd_nm_s_per_rad: float,
    torque_limit_nm: float,
    extra_tau_sdk_nm: list[float] | None = None,
    hip_q_rad: list[float] | None = None,
) -> LowCmd:
    """Return the LowCmd of per-pair (4,) targets, gains and feed-forward; hips at ``hip_q_rad``.

    Plain floats of these sizes (the 1 kHz path): ``q_des`` (rad), ``dq_des`` (rad/s), ``kp``,
    ``kd``, ``tau_nm`` per pair motor ``[front thigh, front calf, rear thigh, rear calf]``;
    both legs of a pair get them. ``hip_q_rad`` (4,) per SDK leg: the hips' targets (``None``:
    0). ``extra_tau_sdk_nm`` (12,) is added per motor (the lateral laws' torques). Each motor's
    feed-forward is then clipped to ``+-torque_limit_nm``: neither the A1's motors nor the SDK's
    safety functions limit ``tau`` (``A1_LOWLEVEL.md``), so the client must. One finiteness
    test for every value (a sum); if it fails, the first non-finite field is refused by name.

    Raises:
        ControlLawError: a non-finite value or a torque limit <= 0 (nothing is commanded).
    """
    fields = (q_des, dq_des, kp, kd, tau_nm, [hip_kp_nm_per_rad, hip_kd_nm_s_per_rad],
              [torque_limit_nm], extra_tau_sdk_nm or [], hip_q_rad or [])
    if not math.isfinite(sum([sum(values) for values in fields])):
        for name, values in zip(_PAIR_LOWCMD_ARGUMENTS, fields, strict=True):
            if not all_finite(values):
                raise ControlLawError(f"{name} is not finite: {list(values)}")
    limit = torque_limit_nm
    if limit <= 0.0:
        raise ControlLawError(f"torque_limit_nm must be > 0, got {limit}")
    columns = _SDK_COLUMNS
    q = [*q_des, 0.0]
    q_sdk = [q[column] for column in columns]
    if hip_q_rad is not None:
        for motor, value in zip(_HIP_MOTORS, hip_q_rad, strict=True):
            q_sdk[motor] = value
    tau = [*tau_nm, 0.0]
    tau_sdk = [tau[column] for column in columns]
    if extra_tau_sdk_nm is not None:
        tau_sdk = [value + extra for value, extra in zip(tau_sdk, extra_tau_sdk_nm, strict=True)]
    # np.clip's values for these finite ones (numpy's maximum, then minimum)
    tau_sdk = [value if -limit <= value <= limit else (limit if value > limit else -limit)
               for value in tau_sdk]
    dq = [*dq_des, 0.0]
    kp_all = [*kp, hip_kp_nm_per_rad]
    kd_all = [*kd, hip_kd_nm_s_per_rad]
    unused = _UNUSED_SLOTS
    rows = np.array([*q_sdk, *unused[0], *[dq[column] for column in columns], *unused[1],
                     *[kp_all[column] for column in columns], *unused[2],
                     *[kd_all[column] for column in columns], *unused[3],
                     *tau_sdk, *unused[4]]).reshape(_LOWCMD_ROWS_SHAPE)
    q_row, dq_row, kp_row, kd_row, tau_row = rows
    return LowCmd(mode=_LOWCMD_DEFAULT_MODE.copy(), q=q_row, dq=dq_row, kp=kp_row, kd=kd_row,
                  tau=tau_row)
