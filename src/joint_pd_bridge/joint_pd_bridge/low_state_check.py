"""Which LowStates the state estimator may use: the checks before anything is fused.

Pure (no rclpy). :func:`check_low_state` reads one LowState into plain floats and refuses it,
with the reason as an :class:`UpdateStatus`, when it has a malformed or non-finite field, a
quaternion far from unit norm, a tick that does not advance (stale) or jumps, an implausible
gyroscope, accelerometer or joint speed, or a joint or orientation step larger than the time
since the last accepted state allows (:class:`LowStateReference`). The thresholds are those of
``config/estimator.yaml`` (:class:`~joint_pd_bridge.estimator_settings.EstimatorSettings`).
What the estimator does with a refusal (predict only, count it; a jumping tick becomes the new
time reference) is in :mod:`joint_pd_bridge.state_estimator`.
"""

from __future__ import annotations

import enum
import math
import operator

import numpy as np

from a1_robot.finite import all_finite
from a1_robot.joint_order import NUM_MOTORS
from a1_robot.lowlevel import NUM_LEGS, LowState
from a1_robot.orientation import IDENTITY, Quaternion, rotation_angle_rad
from joint_pd_bridge.estimator_settings import EstimatorSettings

TICKS_PER_SECOND = 1_000_000
"""The LowState tick counts microseconds."""
TICK_MODULUS = 2**32
"""The tick is a u32: it wraps."""

# Layout of the float values a LowState is read into (:func:`check_low_state`).
VALUES_QUATERNION = slice(0, 4)
VALUES_GYROSCOPE = slice(4, 7)
VALUES_ACCELEROMETER = slice(7, 10)
VALUES_Q = slice(10, 10 + NUM_MOTORS)
"""Joint angles of SDK motors 0..11 [rad]."""
VALUES_DQ = slice(VALUES_Q.stop, VALUES_Q.stop + NUM_MOTORS)
"""Joint rates of SDK motors 0..11 [rad/s]."""
VALUES_FOOT_FORCE = slice(VALUES_DQ.stop, VALUES_DQ.stop + NUM_LEGS)
"""Foot force counts, SDK leg order."""


class UpdateStatus(enum.Enum):
    """What an update did with its LowState."""

    ACCEPTED = "accepted"
    NOT_INITIALIZED = "not_initialized"
    """Accepted, but no estimate yet (waiting for both pairs in contact)."""
    MALFORMED = "malformed"
    """A field of the wrong size or type."""
    NON_FINITE = "non_finite"
    BAD_QUATERNION = "bad_quaternion"
    STALE = "stale"
    """The tick did not advance: the same state again."""
    TICK_JUMP = "tick_jump"
    IMPLAUSIBLE_IMU = "implausible_imu"
    IMPLAUSIBLE_JOINT_SPEED = "implausible_joint_speed"
    JOINT_JUMP = "joint_jump"
    ORIENTATION_JUMP = "orientation_jump"
    DIVERGED = "diverged"
    """The filter produced a non-finite value; the previous estimate was kept."""

    @property
    def accepted(self) -> bool:
        """Whether the LowState entered the estimate (or would have, before initialization)."""
        return self in (UpdateStatus.ACCEPTED, UpdateStatus.NOT_INITIALIZED)


REJECTIONS: tuple[UpdateStatus, ...] = tuple(s for s in UpdateStatus if not s.accepted)
"""Every reason a LowState can be rejected for."""


class LowStateReference:
    """What the next LowState is checked against: the last accepted one and the time since.

    Attributes:
        tick: the time reference (the last accepted state's tick, or an adopted jumping one);
            ``None`` before any.
        predicted_s: how far the estimate was predicted since ``tick`` (rejections, missed
            cycles) [s].
        age_s: the estimate's age when ``tick`` was adopted (0 for an accepted state's) [s].
        q_sdk: (12,) the last accepted joint angles, SDK order [rad].
        quaternion_wxyz: the last accepted IMU quaternion (the IMU's own frame, normalized).
    """

    __slots__ = ("age_s", "predicted_s", "q_sdk", "quaternion_wxyz", "tick")

    def __init__(self) -> None:
        self.tick: int | None = None
        self.predicted_s = 0.0
        self.age_s = 0.0
        self.q_sdk: list[float] = [0.0] * NUM_MOTORS
        self.quaternion_wxyz: Quaternion = IDENTITY

    def accept(self, tick: int, q_sdk: list[float], quaternion_wxyz: Quaternion) -> None:
        """Make an accepted state the reference."""
        self.tick = tick
        self.predicted_s = 0.0
        self.age_s = 0.0
        self.q_sdk = q_sdk
        self.quaternion_wxyz = quaternion_wxyz

    def adopt_tick(self, tick: int, age_s: float) -> None:
        """Take a jumping tick as the new time reference (the estimate ``age_s`` old then)."""
        self.tick = tick
        self.predicted_s = 0.0
        self.age_s = age_s


def check_low_state(
    state: LowState, settings: EstimatorSettings, reference: LowStateReference
) -> tuple[UpdateStatus | None, Quaternion, float, list[float]]:
    """Check ``state``; return ``(rejection or None, quaternion, elapsed_s, values)``.

    ``quaternion`` is the IMU's, normalized (identity if it could not be read); ``elapsed_s``
    the time since ``reference.tick`` (0 without one or on a rejection). ``values`` are the
    fields as floats in the ``VALUES_*`` layout (empty on a rejection before they are read):
    one numpy conversion gives every field numpy's conversion rules, and everything after works
    on the list: on a few dozen values, plain float arithmetic is several times cheaper than
    numpy calls and gives the same numbers.
    """
    s = settings
    none: list[float] = []
    try:
        # exact sizes first: the copies below would broadcast a single value to every slot
        quaternion, gyroscope, accelerometer, foot_force, q, dq = fields = (
            state.imu_quaternion, state.imu_gyroscope, state.imu_accelerometer, state.foot_force,
            state.q, state.dq)
        array = np.ndarray
        quat_shape, gyro_shape, acc_shape, force_shape, q_shape, dq_shape = (
            (quaternion.shape, gyroscope.shape, accelerometer.shape, foot_force.shape, q.shape,
             dq.shape)
            if (type(quaternion) is array and type(gyroscope) is array
                and type(accelerometer) is array and type(foot_force) is array
                and type(q) is array and type(dq) is array)
            else [np.shape(field) for field in fields])
        if (quat_shape != (4,) or gyro_shape != (3,) or acc_shape != (3,)
                or force_shape != (NUM_LEGS,)
                or len(q_shape) != 1 or q_shape[0] < NUM_MOTORS
                or len(dq_shape) != 1 or dq_shape[0] < NUM_MOTORS):
            return UpdateStatus.MALFORMED, IDENTITY, 0.0, none
        values = np.concatenate(
            (quaternion, gyroscope, accelerometer, q[:NUM_MOTORS], dq[:NUM_MOTORS], foot_force),
            dtype=np.float64, casting="unsafe",
        ).tolist()
        tick = int(state.tick)
    except (TypeError, ValueError, OverflowError, AttributeError):
        return UpdateStatus.MALFORMED, IDENTITY, 0.0, none
    if not all_finite(values):
        return UpdateStatus.NON_FINITE, IDENTITY, 0.0, none
    w, x, y, z = values[VALUES_QUATERNION]
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    if abs(norm - 1.0) > s.quaternion_norm_tolerance:
        return UpdateStatus.BAD_QUATERNION, IDENTITY, 0.0, values
    quat = (w / norm, x / norm, y / norm, z / norm)
    elapsed_s = 0.0
    if reference.tick is not None:
        ticks = (tick - reference.tick) % TICK_MODULUS
        if ticks == 0:
            return UpdateStatus.STALE, quat, 0.0, values
        elapsed_s = ticks / TICKS_PER_SECOND
        if elapsed_s > s.max_tick_gap_s:
            return UpdateStatus.TICK_JUMP, quat, 0.0, values
    gx, gy, gz = values[VALUES_GYROSCOPE]
    ax, ay, az = values[VALUES_ACCELEROMETER]
    if (gx * gx + gy * gy + gz * gz > s.max_angular_speed_rad_s**2
            or ax * ax + ay * ay + az * az > s.max_specific_force_m_s2**2):
        return UpdateStatus.IMPLAUSIBLE_IMU, quat, 0.0, values
    if max(map(abs, values[VALUES_DQ])) > s.max_joint_speed_rad_s:
        return UpdateStatus.IMPLAUSIBLE_JOINT_SPEED, quat, 0.0, values
    if reference.tick is not None:
        # the joints and orientation may have moved since the last accepted state: the
        # elapsed ticks, plus, if the tick was re-adopted after a jump, the time the estimate
        # had been predicting by then (rejections in between are already in ``elapsed_s``:
        # adding the age too would count them twice)
        window_s = elapsed_s + reference.age_s
        step = max(map(abs, map(operator.sub, values[VALUES_Q], reference.q_sdk)))
        if step > s.max_joint_speed_rad_s * window_s + s.joint_step_margin_rad:
            return UpdateStatus.JOINT_JUMP, quat, 0.0, values
        turn = rotation_angle_rad(quat, reference.quaternion_wxyz)
        if turn > s.max_angular_speed_rad_s * window_s + s.orientation_step_margin_rad:
            return UpdateStatus.ORIENTATION_JUMP, quat, 0.0, values
    return None, quat, elapsed_s, values
