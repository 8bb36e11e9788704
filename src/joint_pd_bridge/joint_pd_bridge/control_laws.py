"""The jumping controller's per-tick laws (paper eqs. 8-10), numpy in, numpy out.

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
- Hips: held at 0 by the motor PD.
- Lateral stabilizer (not in the paper, whose controller is planar): the 3D robot yaws (its
  trunk CoM is off its centre line) and then drifts sideways off the stones. A contact pair's
  right thigh gets ``+delta`` and its left thigh ``-delta`` on top of the pair's torque, with
  ``delta = k_yaw (yaw_d - yaw) - d_yaw yaw_rate`` and ``yaw_d = -k_y y`` (heading back toward
  the course's centre line), both clipped (:func:`yaw_differential_torques`). A positive thigh
  torque swings a stance foot back, so the ground pushes that side forward: more on the right
  than on the left turns the robot left (+yaw).

:func:`lowcmd_from_pairs` refuses a non-finite value (:class:`ControlLawError`): the robot is
never commanded from garbage.
"""

from __future__ import annotations

import numpy as np

from a1_robot.joint_order import LEGS_SDK, NUM_MOTORS
from a1_robot.lowlevel import LowCmd
from a1_robot.planar_model import PlanarModel

PAIR_JOINTS = 2
"""Actuated planar joints per leg pair (thigh, calf)."""
JOINT_COLUMNS: tuple[slice, slice] = (slice(3, 5), slice(5, 7))
"""Columns of each pair's joints in the planar ``q`` (front, rear)."""


class ControlLawError(ValueError):
    """A law got or produced a value it cannot command (shape, NaN); names it."""


def _finite(name: str, value: object, shape: tuple[int, ...]) -> np.ndarray:
    array = np.asarray(value, dtype=np.float64)
    if array.shape != shape:
        raise ControlLawError(f"{name} must have shape {shape}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ControlLawError(f"{name} is not finite: {array.tolist()}")
    return array


def pairs_to_sdk(per_pair: np.ndarray, hip_value: float = 0.0) -> np.ndarray:
    """Map (4,) ``[front thigh, front calf, rear thigh, rear calf]`` to (12,) SDK motors.

    Both legs of a pair get the pair's values; every hip gets ``hip_value``.
    """
    values = np.asarray(per_pair, dtype=np.float64)
    if values.shape != (2 * PAIR_JOINTS,):
        raise ControlLawError(f"per-pair values must have shape (4,), got {values.shape}")
    out = np.full(NUM_MOTORS, float(hip_value))
    for leg_index, leg in enumerate(LEGS_SDK):
        pair = 0 if leg[0] == "F" else 1
        out[3 * leg_index + 1 : 3 * leg_index + 3] = values[2 * pair : 2 * pair + 2]
    return out


def cartesian_pd_torques(
    model: PlanarModel,
    q: np.ndarray,
    v: np.ndarray,
    foot_target_m: np.ndarray,
    foot_target_velocity_mps: np.ndarray,
    kp_n_per_m: np.ndarray,
    kd_n_s_per_m: np.ndarray,
) -> np.ndarray:
    """Return per-motor torques (4,) of eq. (10) for both pairs (use the swing pair's entries).

    Args:
        model: the planar model (kinematics).
        q: (7,) measured planar coordinates (the targets' frame).
        v: (7,) their rates.
        foot_target_m: (2, 2) target foot positions, rows [front, rear], columns (x, z).
        foot_target_velocity_mps: (2, 2) target foot velocities.
        kp_n_per_m: (2,) stiffness per axis (x, z), per foot.
        kd_n_s_per_m: (2,) damping per axis, per foot.

    Raises:
        ControlLawError: a wrong shape or a non-finite input.
    """
    q = _finite("q", q, (7,))
    v = _finite("v", v, (7,))
    target = _finite("foot_target_m", foot_target_m, (2, 2))
    target_velocity = _finite("foot_target_velocity_mps", foot_target_velocity_mps, (2, 2))
    kp = _finite("kp_n_per_m", kp_n_per_m, (2,))
    kd = _finite("kd_n_s_per_m", kd_n_s_per_m, (2,))
    force = kp * (target - model.foot_positions(q)) + kd * (
        target_velocity - model.foot_velocities(q, v)
    )
    jacobians = model.foot_jacobians(q)
    torques = np.empty(2 * PAIR_JOINTS)
    for pair, columns in enumerate(JOINT_COLUMNS):
        torques[2 * pair : 2 * pair + 2] = jacobians[pair][:, columns].T @ force[pair]
    return torques


def contact_feedforward(
    tau_d_nm: np.ndarray, delta_tau_nm: np.ndarray | None, max_delta_tau_nm: float
) -> np.ndarray:
    """Return eq. (8)'s feed-forward ``tau_d + clip(delta_tau)`` (4,) (its PD part is the motor's).

    ``delta_tau_nm`` ``None`` means no MPC correction (PD + feed-forward alone).

    Raises:
        ControlLawError: a wrong shape or a non-finite input.
    """
    tau_d = _finite("tau_d_nm", tau_d_nm, (4,))
    if delta_tau_nm is None:
        return tau_d.copy()
    delta = _finite("delta_tau_nm", delta_tau_nm, (4,))
    return tau_d + np.clip(delta, -max_delta_tau_nm, max_delta_tau_nm)


def yaw_differential_nm(
    y_m: float,
    yaw_rad: float,
    yaw_rate_radps: float,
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
    _finite("lateral state", [y_m, yaw_rad, yaw_rate_radps], (3,))
    yaw_target = float(np.clip(-lateral_to_yaw_rad_per_m * y_m, -max_yaw_target_rad,
                               max_yaw_target_rad))
    delta = yaw_kp_nm_per_rad * (yaw_target - yaw_rad) - yaw_kd_nm_s_per_rad * yaw_rate_radps
    return float(np.clip(delta, -max_differential_nm, max_differential_nm))


def yaw_differential_torques(contact_legs: np.ndarray, delta_nm: float) -> np.ndarray:
    """Return (12,) SDK torques: ``+delta`` on right thighs, ``-delta`` on left ones.

    Only the pairs in ``contact_legs`` ((2,) bool [front, rear]) get them; 0 elsewhere.
    """
    contact = np.asarray(contact_legs, dtype=bool)
    if contact.shape != (2,):
        raise ControlLawError(f"contact_legs must be (2,) bool, got {contact.shape}")
    out = np.zeros(NUM_MOTORS)
    for leg_index, leg in enumerate(LEGS_SDK):
        if contact[0 if leg[0] == "F" else 1]:
            out[3 * leg_index + 1] = delta_nm if leg[1] == "R" else -delta_nm
    return out


def lowcmd_from_pairs(
    q_des: np.ndarray,
    dq_des: np.ndarray,
    kp: np.ndarray,
    kd: np.ndarray,
    tau_nm: np.ndarray,
    hip_kp_nm_per_rad: float,
    hip_kd_nm_s_per_rad: float,
    torque_limit_nm: float,
    extra_tau_sdk_nm: np.ndarray | None = None,
) -> LowCmd:
    """Return the LowCmd of per-pair (4,) targets, gains and feed-forward; hips held at 0.

    ``extra_tau_sdk_nm`` (12,) is added per motor (the lateral stabilizer's differential). Each
    motor's feed-forward is then clipped to ``+-torque_limit_nm``: neither the A1's motors nor
    the SDK's safety functions limit ``tau`` (``A1_LOWLEVEL.md``), so the client must.

    Raises:
        ControlLawError: a wrong shape or a non-finite value (nothing is commanded).
    """
    fields = {
        "q_des": _finite("q_des", q_des, (4,)),
        "dq_des": _finite("dq_des", dq_des, (4,)),
        "kp": _finite("kp", kp, (4,)),
        "kd": _finite("kd", kd, (4,)),
        "tau_nm": _finite("tau_nm", tau_nm, (4,)),
    }
    _finite("hip gains", [hip_kp_nm_per_rad, hip_kd_nm_s_per_rad], (2,))
    limit = float(_finite("torque_limit_nm", [torque_limit_nm], (1,))[0])
    if limit <= 0.0:
        raise ControlLawError(f"torque_limit_nm must be > 0, got {limit}")
    cmd = LowCmd()
    cmd.q[:NUM_MOTORS] = pairs_to_sdk(fields["q_des"], 0.0)
    cmd.dq[:NUM_MOTORS] = pairs_to_sdk(fields["dq_des"], 0.0)
    cmd.kp[:NUM_MOTORS] = pairs_to_sdk(fields["kp"], hip_kp_nm_per_rad)
    cmd.kd[:NUM_MOTORS] = pairs_to_sdk(fields["kd"], hip_kd_nm_s_per_rad)
    cmd.tau[:NUM_MOTORS] = pairs_to_sdk(fields["tau_nm"], 0.0)
    if extra_tau_sdk_nm is not None:
        cmd.tau[:NUM_MOTORS] += _finite("extra_tau_sdk_nm", extra_tau_sdk_nm, (NUM_MOTORS,))
    np.clip(cmd.tau[:NUM_MOTORS], -limit, limit, out=cmd.tau[:NUM_MOTORS])
    return cmd
