"""LowCmd and LowState in physical units, as the two ends of the wire use them.

Arrays cover all 20 motor slots of the frame (the A1 uses 0..11 in SDK order, see
:mod:`a1_robot.joint_order`). Values are float64 here; the wire carries float32 and scaled i16
(:mod:`a1_robot.lowlevel.codec` converts, clamps and checks).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from a1_robot.lowlevel.layout import LEVEL_FLAG_LOWLEVEL, NUM_LEGS, NUM_MOTOR_SLOTS

POS_STOP_F = 2.146e9
"""Commanded ``q`` that disables a motor's position term (SDK ``PosStopF``) [rad]."""
VEL_STOP_F = 16000.0
"""Commanded ``dq`` that disables a motor's velocity term (SDK ``VelStopF``) [rad/s]."""

MODE_OFF = 0x00
"""Motor mode: off, no torque."""
MODE_SERVO = 0x0A
"""Motor mode: servo (closed loop), applies ``tau + Kp (q - q_meas) + Kd (dq - dq_meas)``."""


def _motor_floats(value: float = 0.0) -> np.ndarray:
    return np.full(NUM_MOTOR_SLOTS, value, dtype=np.float64)


@dataclass(slots=True)
class LowCmd:
    """One low-level command (PC -> robot); per-slot arrays of shape (20,).

    The defaults are the SDK's ``InitCmdData``: every motor in servo mode with both PD terms
    disabled and zero torque, i.e. a command that applies no torque.
    """

    mode: np.ndarray = field(
        default_factory=lambda: np.full(NUM_MOTOR_SLOTS, MODE_SERVO, dtype=np.uint8)
    )
    """Motor mode per slot (``MODE_SERVO``, ``MODE_OFF``)."""
    q: np.ndarray = field(default_factory=lambda: _motor_floats(POS_STOP_F))
    """Position target [rad]; ``POS_STOP_F`` disables the position term."""
    dq: np.ndarray = field(default_factory=lambda: _motor_floats(VEL_STOP_F))
    """Velocity target [rad/s]; ``VEL_STOP_F`` disables the velocity term."""
    tau: np.ndarray = field(default_factory=_motor_floats)
    """Feed-forward torque [N m]."""
    kp: np.ndarray = field(default_factory=_motor_floats)
    """Position gain [N m / rad]."""
    kd: np.ndarray = field(default_factory=_motor_floats)
    """Velocity gain [N m s / rad]."""
    level_flag: int = LEVEL_FLAG_LOWLEVEL
    comm_version: int = 0
    robot_id: int = 0
    sn: int = 0
    bandwidth: int = 0
    led: np.ndarray = field(default_factory=lambda: np.zeros((NUM_LEGS, 3), dtype=np.uint8))
    """Foot LEDs, (4, 3) r, g, b."""
    wireless_remote: np.ndarray = field(default_factory=lambda: np.zeros(40, dtype=np.uint8))


@dataclass(slots=True)
class LowState:
    """One low-level state (robot -> PC); per-slot arrays of shape (20,), per-leg of shape (4,).

    Legs are in SDK order FR, FL, RR, RL. The IMU reads in the trunk (body) frame. The wire's
    ``footForceEst`` is not decoded: the SDK never copies it out (it is always 0 to SDK users),
    and the encoder sends zeros.
    """

    imu_quaternion: np.ndarray = field(
        default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0])
    )
    """Trunk orientation in the world, (w, x, y, z)."""
    imu_gyroscope: np.ndarray = field(default_factory=lambda: np.zeros(3))
    """Angular velocity in the body frame [rad/s]."""
    imu_accelerometer: np.ndarray = field(default_factory=lambda: np.zeros(3))
    """Specific force in the body frame [m/s^2] (+9.81 along body z when level at rest)."""
    imu_rpy: np.ndarray = field(default_factory=lambda: np.zeros(3))
    """Roll, pitch, yaw [rad]."""
    imu_temperature: int = 0
    mode: np.ndarray = field(default_factory=lambda: np.zeros(NUM_MOTOR_SLOTS, dtype=np.uint8))
    q: np.ndarray = field(default_factory=_motor_floats)
    """Joint position [rad]."""
    dq: np.ndarray = field(default_factory=_motor_floats)
    """Joint velocity [rad/s]."""
    ddq: np.ndarray = field(default_factory=lambda: np.zeros(NUM_MOTOR_SLOTS, dtype=np.int16))
    """Joint acceleration, raw i16 (the SDK applies no scale)."""
    tau_est: np.ndarray = field(default_factory=_motor_floats)
    """Estimated joint torque [N m]."""
    q_raw: np.ndarray = field(default_factory=_motor_floats)
    dq_raw: np.ndarray = field(default_factory=_motor_floats)
    ddq_raw: np.ndarray = field(
        default_factory=lambda: np.zeros(NUM_MOTOR_SLOTS, dtype=np.int16)
    )
    motor_temperature: np.ndarray = field(
        default_factory=lambda: np.zeros(NUM_MOTOR_SLOTS, dtype=np.int8)
    )
    """Motor temperature [deg C]."""
    foot_force: np.ndarray = field(default_factory=lambda: np.zeros(NUM_LEGS, dtype=np.int16))
    """Foot contact sensor, raw counts (the robot's scale is uncalibrated; see the simulator)."""
    tick: int = 0
    """Motion-controller time [us], u32 (wraps after about 71.6 min)."""
    level_flag: int = LEVEL_FLAG_LOWLEVEL
    comm_version: int = 0
    robot_id: int = 0
    sn: int = 0
    bandwidth: int = 0
    wireless_remote: np.ndarray = field(default_factory=lambda: np.zeros(40, dtype=np.uint8))
