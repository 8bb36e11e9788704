"""The PD side's safety checks and the safe command, numpy in, numpy out (no rclpy).

The A1's motors do not protect themselves (``A1_LOWLEVEL.md``): the SDK's safety functions run
on the PC, and so do ours, every tick, in the control loop (:mod:`joint_pd_bridge.control_loop`):

- :func:`damping_lowcmd`: the safe command. Every motor in servo mode with only a velocity gain
  toward zero velocity (no position term, no torque): the robot sinks slowly instead of falling
  limp (mode 0) or kicking;
- :class:`PositionProtect`: the SDK's ``PositionProtect``: a measured joint outside
  ``[lower + margin, upper - margin]`` trips. Unlike the SDK it arms only once every joint has
  been measured inside that range, so a robot lying on its calf stops (``-2.7 rad``, inside the
  SDK's 0.087 rad margin) can still be stood up;
- :class:`PowerProtect`: the SDK's ``PowerProtect``: ``sum |tauEst * dq|`` over the 12 motors
  above the limit counts up per tick, below it counts down (not below 0); past ``max_ticks`` it
  trips. The SDK's limit is ``1000 W * factor / 10``, at most 1 kW; the jumps' planned
  mechanical power peaks at 1.3-1.8 kW (``tau_d * dq_d`` of the gait files), so the limit is a
  parameter (``config/pd_node.yaml``);
- :func:`lowcmd_is_finite`: the last check before the wire; :func:`low_state_is_finite`: the
  first after it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from a1_robot.joint_order import NUM_MOTORS, SDK_JOINT_NAMES
from a1_robot.lowlevel import POS_STOP_F, LowCmd, LowState
from a1_robot.urdf import urdf_joint_limits

FLOAT32_MAX = float(np.finfo(np.float32).max)
"""The wire's float fields are float32 (``A1_LOWLEVEL.md``)."""


def damping_lowcmd(kd_nm_s_per_rad: float) -> LowCmd:
    """Return the damping command: ``Kd`` toward zero velocity on motors 0..11, nothing else."""
    cmd = LowCmd()
    cmd.q[:NUM_MOTORS] = POS_STOP_F
    cmd.dq[:NUM_MOTORS] = 0.0
    cmd.kp[:NUM_MOTORS] = 0.0
    cmd.kd[:NUM_MOTORS] = kd_nm_s_per_rad
    cmd.tau[:NUM_MOTORS] = 0.0
    return cmd


def lowcmd_is_finite(cmd: LowCmd) -> bool:
    """Whether every commanded number of motors 0..11 is finite and fits its float32 field.

    One comparison on the sum of the 60 magnitudes: a NaN or an inf anywhere makes it fail, and
    so does a value past float32's range (the encoder would refuse it); a few microseconds on
    the 1 kHz path, where element-wise numpy checks of five fields cost tens.
    """
    total = 0.0
    for values in (cmd.q, cmd.dq, cmd.tau, cmd.kp, cmd.kd):
        total += sum(map(abs, values.tolist()[:NUM_MOTORS]))
    return total < FLOAT32_MAX


def low_state_is_finite(state: LowState) -> bool:
    """Whether the joints (q, dq, tauEst of motors 0..11) and the IMU readings are finite."""
    total = 0.0
    for values in (state.q.tolist()[:NUM_MOTORS], state.dq.tolist()[:NUM_MOTORS],
                   state.tau_est.tolist()[:NUM_MOTORS], state.imu_quaternion.tolist(),
                   state.imu_gyroscope.tolist(), state.imu_accelerometer.tolist()):
        total += sum(values)
    return math.isfinite(total)


def _numpy_sum(values: list[float]) -> float:
    """``np.sum`` of a list of up to 15 floats, in plain floats and in numpy's order.

    numpy sums 8 or more values pairwise over eight partial sums (the first eight values here),
    then adds the rest in turn: the same order gives the same rounding, without the calls.
    """
    if not 8 <= len(values) < 16:
        return float(np.sum(values))
    v = values
    total = ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7]))
    for value in v[8:]:
        total += value
    return total


def joint_limits_sdk() -> tuple[np.ndarray, np.ndarray]:
    """Return ``(lower, upper)`` (12,) rad of the URDF's joints in SDK motor order."""
    limits = urdf_joint_limits()
    lower = np.array([limits[name].lower_rad for name in SDK_JOINT_NAMES])
    upper = np.array([limits[name].upper_rad for name in SDK_JOINT_NAMES])
    return lower, upper


@dataclass
class PositionProtect:
    """The SDK's position protection, armed once inside (module docstring).

    Args:
        margin_rad: distance inside the joint range that must be kept (SDK: 0.087).
    """

    margin_rad: float
    armed: bool = False

    def __post_init__(self) -> None:
        lower, upper = joint_limits_sdk()
        self._lower = lower + self.margin_rad
        self._upper = upper - self.margin_rad
        self._bounds = list(zip(self._lower.tolist(), self._upper.tolist(), strict=True))

    def reset(self) -> None:
        """Disarm (a new stand-up starts from wherever the robot lies)."""
        self.armed = False

    def check(self, state: LowState) -> str | None:
        """Return why the measured pose trips the protection, or ``None``."""
        q = state.q[:NUM_MOTORS].tolist()  # plain floats: a dozen comparisons, no numpy call
        outside = [not lower <= value <= upper  # NaN is outside
                   for value, (lower, upper) in zip(q, self._bounds, strict=True)]
        if not self.armed:
            self.armed = not any(outside)
            return None
        if not any(outside):
            return None
        motor = outside.index(True)
        return (f"position protection: {SDK_JOINT_NAMES[motor]} at {q[motor]:+.3f} rad, outside "
                f"[{self._lower[motor]:+.3f}, {self._upper[motor]:+.3f}] rad")


@dataclass
class PowerProtect:
    """The SDK's power protection with the limit as a parameter (module docstring).

    Args:
        limit_w: the mechanical power ``sum |tauEst dq|`` above which the counter counts up.
        max_ticks: the counter value past which it trips (SDK: 5).
    """

    limit_w: float
    max_ticks: int
    count: int = 0

    def reset(self) -> None:
        """Zero the counter."""
        self.count = 0

    def check(self, state: LowState) -> str | None:
        """Return why the measured power trips the protection, or ``None``."""
        power_w = _numpy_sum([abs(tau * dq) for tau, dq in zip(
            state.tau_est[:NUM_MOTORS].tolist(), state.dq[:NUM_MOTORS].tolist(), strict=True)])
        if not power_w <= self.limit_w:  # NaN counts as over
            self.count += 1
        elif self.count > 0:
            self.count -= 1
        if self.count > self.max_ticks:
            return (f"power protection: {power_w:.0f} W over the {self.limit_w:.0f} W limit for "
                    f"more than {self.max_ticks} ticks")
        return None
