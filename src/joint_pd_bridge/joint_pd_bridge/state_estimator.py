"""The PD node's state estimator: LowState + contact knowledge -> the sagittal state, at 1 kHz.

Pure (no rclpy): numpy in, numpy out. One :meth:`StateEstimator.update` per LowState.

What it estimates (see :mod:`a1_robot.planar_model` for the conventions):

- ``q`` (7,) ``[x, z, pitch, front thigh, front calf, rear thigh, rear calf]`` and ``v`` (7,)
  its rate; a pair's joint angle (rate) is the mean of its left and right motors;
- ``contact`` (2,) ``[front, rear]``, the 3D trunk orientation and the latched footholds.

Design: the linear Kalman filter of legged-robot odometry (the MIT Cheetah 3 estimator, Bledt
et al. 2018, restricted to the sagittal plane), with the orientation taken from the IMU.

- **Orientation** is not filtered: the IMU already fuses its gyroscope and accelerometer into
  its quaternion, and a second filter on top would only add lag. ``pitch`` is the Z-Y-X Euler
  pitch of the quaternion, ``asin(2 (w y - z x))``: a rotation about world +y, so **positive
  lowers the nose**, as in the planar model. The pitch rate is its exact time derivative from
  the body-frame gyroscope, ``cos(roll) w_y - sin(roll) w_z``.
- **Position and velocity** are the filter's state ``s = [x, z, vx, vz, front foothold (x, z),
  rear foothold (x, z)]`` (8,). The prediction integrates the accelerometer's specific force
  rotated to the world with gravity removed (``a = R f - g e_z``; the A1's IMU sits at the trunk
  origin, so there is no lever arm). A latched foothold is constant up to a small random walk
  (slip). The update of a stance pair uses its kinematics (the planar model at the measured
  pitch and joints): the trunk-to-foot vector ``r = p_foot - p_trunk``, so the trunk position
  follows from the foothold, and the trunk velocity ``v = -r_dot``, as the foot stays on its
  stone. Both are linear in the state because the orientation is known, so the plain KF is
  exact: no EKF linearization, a fixed 8 x 8 covariance, ~70 us per update in Python
  (``benchmarks/bench_state_estimator.py``). A complementary filter would fuse the same signals
  with fixed gains; the KF derives the gains from the noise levels of ``config/estimator.yaml``
  and yields the covariance that the validity flag and the slip gate need.
- **Footholds** are latched when a pair starts a stance: its foothold state becomes the
  predicted trunk position plus the measured ``r``, with covariance ``P_pp + R`` and
  cross-covariance ``P_p.`` (exact state augmentation). The height of a landing stone is thus
  inherited from the trunk height at touchdown (the ballistic prediction through the flight),
  and from then on the trunk height is kinematic relative to that stone: the course heights are
  never read. In flight only the prediction runs.
- **Slip and lift-off**: a sensed stance pair whose kinematic trunk velocity disagrees with the
  prediction (squared Mahalanobis distance above ``velocity_gate_chi2``, or a difference above
  ``max_foot_speed_m_s`` whatever the covariance) has a moving foot:
  sliding after a touchdown, rising at take-off while the force sensor still reads a load,
  sinking into the ground. It is left out of the update and its foothold is latched anew once
  it agrees again. Should every sensed pair stay gated for ``max_gated_s``, the prediction is
  the suspect and the pairs are used anyway. Optionally (``foot_rolling``) the foot sphere is
  taken to roll without slipping, so the fixed point is its centre shifted by ``-R theta``.

World frame (REP-103; the course's and the simulator's frame, :mod:`a1_robot.course`):
``x = 0`` midway between the front and rear footholds of the start stone (its centre, where
:class:`a1_robot.course.ControllerCourse` puts stone 0) and ``z = 0`` at the top of the start
stone where the rear feet stand (with a box under the front feet, the box is above it), both
from the leg kinematics of the first accepted LowState with both pairs sensed in contact and
every foot's speed relative to the trunk within ``max_foot_speed_m_s`` (the estimator
initializes only then: the robot starts standing still on the start stone; a robot still
bouncing after being set down would give the filter a velocity error its small initial std
trusts, and the slip gate would then refuse every leg). ``x`` points
along the robot's heading at initialization: the IMU's initial yaw is removed from the
reported orientation (the real IMU's yaw is arbitrary at power-on). ``y`` is not estimated.

Contacts: a foot is in contact, with hysteresis, from its ``footForce`` rising above
``touchdown_counts`` until it falls below ``liftoff_counts`` (the simulator's scale is 1 count =
1 N, ``a1_sim_bridge.sim_core.FOOT_FORCE_COUNTS_PER_NEWTON``; the real robot's is uncalibrated
and drifts). A pair is in contact when either of its feet is. The controller's optional
expected contact (its phase) weighs the kinematic update: a contact it does not expect is used
with ``unexpected_contact_noise_scale`` times the noise; an expected contact the sensors do not
report is not used (a foot above a gap carries no information).

Robustness (the 1 kHz loop never raises, never returns NaN): a LowState with a malformed or
non-finite field, a quaternion far from unit norm, a tick that does not advance (stale) or
jumps, an implausible gyroscope, accelerometer or joint speed, or a joint or orientation step
larger than the time since the last accepted state allows is **rejected**: counted per reason,
the estimate only predicted over the loop period (joints and orientation by their last rates,
the trunk by its last acceleration) with its covariance grown. A jumping tick becomes the new
time reference, so a restarted motion controller costs one rejected state.

External pose (:meth:`StateEstimator.fuse_position`): a trunk position measured elsewhere
(motion capture), arriving late, is compared with this estimate's position at its capture time
(the recent ones are kept) and its Kalman correction applied now; without it the position is
leg odometry alone and drifts about 1 cm per jump.

Validity: the estimate is flagged not ``valid`` when its age (time since the last accepted
state), its velocity std, or its **position std relative to the footholds** exceeds the bounds
of ``config/estimator.yaml``. Without an external pose nothing measures the absolute position
(leg odometry only), so its std (still reported, ``position_std_m``) grows without bound, the
footholds' drift with it: ~2 cm after 2 minutes standing, past any fixed bound after long
enough, which would leave a robot that stood before its run invalid for good. What the
controllers need is the trunk relative to the stone under it (the touchdown restart measures
the support height from the feet; the swing targets are a distance ahead): the std of
``trunk - foothold``, from the covariance, of the best-known pair (``foothold_relative_std_m``).
In stance it stays at the leg measurement noise; in a flight or with the legs gated it grows
with the velocity uncertainty.
"""

from __future__ import annotations

import enum
import math
import operator
from collections import deque
from dataclasses import dataclass

import casadi as ca
import numpy as np

from a1_robot.joint_order import LEGS_SDK, NUM_MOTORS, SDK_JOINT_NAMES
from a1_robot.lowlevel import NUM_LEGS, LowState
from a1_robot.orientation import (
    pitch_from_quaternion,
    roll_from_quaternion,
    yaw_from_quaternion,
)
from a1_robot.planar_model import PIN_SIDES, PLANAR_JOINTS, PlanarModel
from a1_robot.urdf import foot_collision_radius_m
from joint_pd_bridge.estimator_settings import EstimatorSettings
from joint_pd_bridge.planar_state import all_finite

try:  # np.linalg.solve's own LAPACK gufunc (numpy >= 1.8), for the fast path of _solve
    from numpy.linalg._umath_linalg import solve as _lapack_solve
except ImportError:  # pragma: no cover - a numpy without it: the public wrapper
    _lapack_solve = None

NX = 8
"""Filter state size: trunk position (2), velocity (2), two footholds (2 each)."""
TICKS_PER_SECOND = 1_000_000
_TICK_MODULUS = 2**32
_POS = slice(0, 2)
_VEL = slice(2, 4)
_FOOT = (slice(4, 6), slice(6, 8))
_MAX_CACHED_PERIODS = 64
# Layout of the input values a LowState is read into.
_B_QUAT = slice(0, 4)
_B_GYRO = slice(4, 7)
_B_ACC = slice(7, 10)
_B_Q = 10
_B_DQ = _B_Q + NUM_MOTORS
_B_FORCE = slice(_B_DQ + NUM_MOTORS, _B_DQ + NUM_MOTORS + NUM_LEGS)
_PATTERNS = ((False, False), (True, False), (False, True), (True, True))
# Layout of the one float array a StateEstimate's float fields are views of.
_E_Q = slice(0, 7)
_E_V = slice(7, 14)
_E_QUAT = slice(14, 18)
_E_GYRO = slice(18, 21)
_E_FOOTHOLDS = slice(21, 25)
_E_POS_STD = slice(25, 27)
_E_VEL_STD = slice(27, 29)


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


@dataclass(frozen=True, slots=True)
class StateEstimate:
    """The estimate after one update (world frame of the module docstring, SI units).

    Arrays are the estimate's own; nothing is ever NaN. Before initialization the arrays hold
    zeros (identity quaternion) and ``valid`` is false.

    Attributes:
        q: (7,) planar configuration ``[x, z, pitch, front thigh, front calf, rear thigh,
            rear calf]`` (m, rad; pitch positive nose-down).
        v: (7,) its rate (m/s, rad/s).
        contact: (2,) bool, ``[front, rear]`` pairs sensed in contact.
        stance_used: (2,) bool, pairs whose kinematics entered this update (in contact, not
            slipping).
        foot_contact_sdk: (4,) bool, each foot's contact, SDK leg order (FR, FL, RR, RL).
        quaternion_wxyz: (4,) trunk orientation in the world (heading at initialization = +x).
        angular_velocity_body_radps: (3,) trunk angular velocity, body frame (the gyroscope).
        footholds_m: (2, 2) ground contact point under each pair's feet as last latched, rows
            ``[front, rear]``, columns ``(x, z)``: ``z`` is the top of the stone the pair stands
            on (the foot sphere centre is one radius above; rolling moves ``x`` with the
            calf's angle).
        position_std_m: (2,) std of ``x, z`` (absolute: grows without bound, not a validity
            criterion).
        foothold_relative_std_m: std of the trunk position relative to a latched foothold,
            the larger of ``x, z``, of the pair where it is smallest (the validity criterion).
        velocity_std_m_s: (2,) std of ``vx, vz``.
        time_s: estimator time since initialization.
        age_s: time since the last accepted LowState.
        valid: initialized, with age, velocity std and foothold-relative std within the bounds
            of the settings.
        status: what this update did with its LowState.
        rejected_total: LowStates rejected since construction.
    """

    q: np.ndarray
    v: np.ndarray
    contact: np.ndarray
    stance_used: np.ndarray
    foot_contact_sdk: np.ndarray
    quaternion_wxyz: np.ndarray
    angular_velocity_body_radps: np.ndarray
    footholds_m: np.ndarray
    position_std_m: np.ndarray
    foothold_relative_std_m: float
    velocity_std_m_s: np.ndarray
    time_s: float
    age_s: float
    valid: bool
    status: UpdateStatus
    rejected_total: int


# --------------------------------------------------------------------------------------------
# Quaternions (plain floats: a few flops, far cheaper than numpy calls on 4-vectors)
# --------------------------------------------------------------------------------------------

Quaternion = tuple[float, float, float, float]
"""(w, x, y, z), unit norm."""


def pitch_rate_from_gyroscope(
    quaternion_wxyz: np.ndarray | Quaternion, gyroscope_body: np.ndarray | tuple[float, ...]
) -> float:
    """Return d(pitch)/dt [rad/s] from the body-frame gyroscope: ``cos(roll) w_y - sin(roll) w_z``.

    The Z-Y-X Euler kinematics; the world +y angular rate when roll and yaw are 0.
    """
    roll = roll_from_quaternion(quaternion_wxyz)
    return math.cos(roll) * float(gyroscope_body[1]) - math.sin(roll) * float(gyroscope_body[2])


def _multiply(a: Quaternion, b: Quaternion) -> Quaternion:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def _heading_inverse(q: Quaternion) -> Quaternion:
    """Return the rotation about world z that takes ``q``'s yaw to 0."""
    yaw = yaw_from_quaternion(q)
    return (math.cos(0.5 * yaw), 0.0, 0.0, -math.sin(0.5 * yaw))


def _rotate_xz(q: Quaternion, f: list[float]) -> tuple[float, float]:
    """Return the world x and z components of ``R(q) f``."""
    w, x, y, z = q
    fx, fy, fz = f
    rx = ((1.0 - 2.0 * (y * y + z * z)) * fx + 2.0 * (x * y - w * z) * fy
          + 2.0 * (x * z + w * y) * fz)
    rz = (2.0 * (x * z - w * y) * fx + 2.0 * (y * z + w * x) * fy
          + (1.0 - 2.0 * (x * x + y * y)) * fz)
    return rx, rz


def _rotation_angle(a: Quaternion, b: Quaternion) -> float:
    """Return the angle [rad] of the rotation between two unit quaternions."""
    dot = abs(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3])
    return 2.0 * math.acos(min(1.0, dot))


def _integrate(q: Quaternion, omega_body: tuple[float, ...], dt_s: float) -> Quaternion:
    """Return ``q`` turned by the body rate ``omega_body`` for ``dt_s``."""
    wx, wy, wz = (c * dt_s for c in omega_body)
    angle = math.sqrt(wx * wx + wy * wy + wz * wz)
    if angle < 1e-12:
        return q
    s = math.sin(0.5 * angle) / angle
    out = _multiply(q, (math.cos(0.5 * angle), wx * s, wy * s, wz * s))
    norm = math.sqrt(sum(c * c for c in out))
    return (out[0] / norm, out[1] / norm, out[2] / norm, out[3] / norm)


# --------------------------------------------------------------------------------------------
# Leg kinematics
# --------------------------------------------------------------------------------------------


class _FootKinematics:
    """Both pairs' ``r`` and ``r_dot`` (trunk origin to foot, world) in one CasADi evaluation.

    The planar model's own ``foot_positions`` and ``foot_velocities`` functions, composed into
    one and bound to fixed buffers once (the model's numeric methods validate and copy per call,
    which the 1 kHz loop need not pay twice): one numpy assignment in, one list out.
    """

    _SET = np.r_[2:7, 9:14]
    """Where ``(pitch, joints (4), pitch rate, joint rates (4))`` go in ``[q (7), v (7)]``; the
    trunk stays at the origin, at rest."""

    def __init__(self, model: PlanarModel) -> None:
        functions = model.casadi_functions()
        q = ca.SX.sym("q", 7)
        v = ca.SX.sym("v", 7)
        self._function = ca.Function(
            "foot_kinematics", [q, v],
            [functions["foot_positions"](q), functions["foot_velocities"](q, v)],
        )
        self._inputs = np.zeros(14)  # [q (7), v (7)]
        self._outputs = np.zeros(8)  # [r (4), r_dot (4)]
        self._buffer, self._evaluate = self._function.buffer()
        self._buffer.set_arg(0, memoryview(self._inputs[:7]))
        self._buffer.set_arg(1, memoryview(self._inputs[7:]))
        self._buffer.set_res(0, memoryview(self._outputs[:4]))
        self._buffer.set_res(1, memoryview(self._outputs[4:]))

    def __call__(
        self,
        pitch: float,
        joints: tuple[float, ...],
        pitch_rate: float,
        joint_rates: tuple[float, ...],
    ) -> list[float] | None:
        """Return ``[r (4), r_dot (4)]``, each ``[front x, front z, rear x, rear z]``.

        ``None`` if CasADi failed.
        """
        self._inputs[self._SET] = (pitch, *joints, pitch_rate, *joint_rates)
        self._evaluate()
        if self._buffer.ret() != 0:
            return None
        return self._outputs.tolist()


def _solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.linalg.solve(a, b)`` for a square float64 ``a``: its LAPACK gufunc, called directly.

    The public wrapper's argument checks and error-state context cost twice the solve itself on
    the filter's 4 x 4 and 8 x 8 systems. ``a`` is the innovation covariance ``H P H^T + R``,
    positive definite (``R > 0``), never singular; if it were, the result would be NaN and the
    update rejected as diverged (the public wrapper would raise).
    """
    if _lapack_solve is None:
        return np.linalg.solve(a, b)
    return _lapack_solve(a, b, signature="dd->d")


_dot = np.dot
"""``np.dot`` for the filter's products, not ``@``: the same BLAS call on these 2-D and 1-D
float64 arrays, the same numbers, at half the overhead of the matmul ufunc on 8 x 8."""


def _pitch_and_rate(quat: Quaternion, gyro: tuple[float, ...]) -> tuple[float, float]:
    """Return :func:`pitch_from_quaternion` and :func:`pitch_rate_from_gyroscope` of floats.

    The same formulas on the tuple the update already holds, without the per-call conversions
    of the general functions (the same numbers).
    """
    w, x, y, z = quat
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    return pitch, math.cos(roll) * gyro[1] - math.sin(roll) * gyro[2]


def _std(variance: float) -> float:
    """``np.sqrt(np.maximum(variance, 0.0))`` of one float (numpy's maximum makes -0.0 0.0)."""
    return math.sqrt(variance) if variance > 0.0 or math.isnan(variance) else 0.0


def _sdk_motor(planar_joint: str, side: int) -> int:
    """SDK motor index of ``planar_joint``'s left (``side`` 0) or right (1) motor."""
    pair, part = planar_joint.split("_")
    return SDK_JOINT_NAMES.index(f"{PIN_SIDES[pair][side]}_{part}_joint")


def _measurement_matrix(pattern: tuple[bool, bool]) -> tuple[np.ndarray, tuple[int, ...]]:
    """Return ``H`` and the rows of the measurement vector of a contact pattern.

    Per stance pair: ``r = foot - trunk`` (2 rows), then ``v`` (2 rows). The measurement
    vector of both pairs is ``[r (4), -r_dot (4)]``; ``rows`` picks a pattern's entries.
    """
    h_rows = []
    picked = []
    for leg, used in enumerate(pattern):
        if not used:
            continue
        for k in range(2):
            row = np.zeros(NX)
            row[_POS.start + k] = -1.0
            row[_FOOT[leg].start + k] = 1.0
            h_rows.append(row)
            picked.append(2 * leg + k)
        for k in range(2):
            row = np.zeros(NX)
            row[_VEL.start + k] = 1.0
            h_rows.append(row)
            picked.append(4 + 2 * leg + k)
    return np.array(h_rows).reshape(-1, NX), tuple(picked)


# --------------------------------------------------------------------------------------------
# The estimator
# --------------------------------------------------------------------------------------------


class StateEstimator:
    """Sagittal state estimator of the A1 (module docstring). Not thread-safe.

    Args:
        settings: noise levels, thresholds and bounds (``config/estimator.yaml``).
        period_s: the loop period: how far a rejected LowState's update predicts [s].
        model: the planar model (kinematics, gravity); built if ``None``.

    Raises:
        ValueError: if ``period_s`` is not positive and finite.
    """

    def __init__(
        self, settings: EstimatorSettings, period_s: float, model: PlanarModel | None = None
    ) -> None:
        if not (math.isfinite(period_s) and period_s > 0.0):
            raise ValueError(f"period_s must be positive and finite, got {period_s}")
        self.settings = settings
        self.period_s = float(period_s)
        self.model = PlanarModel() if model is None else model
        self._kinematics = _FootKinematics(self.model)
        self._gravity = self.model.params.gravity_m_s2
        self._foot_radius_m = foot_collision_radius_m()
        # Each planar joint's (left, right) SDK motors, as positions in the input values, for
        # the pair means: plain float arithmetic, ``(a + b) * 0.5``, the same value a (8, 38)
        # averaging matrix product gives, without the numpy call.
        motors = [(_sdk_motor(name, 0), _sdk_motor(name, 1)) for name in PLANAR_JOINTS]
        self._joint_values = tuple((_B_Q + left, _B_Q + right) for left, right in motors)
        self._rate_values = tuple((_B_DQ + left, _B_DQ + right) for left, right in motors)
        self._front_feet = tuple(i for i, leg in enumerate(LEGS_SDK) if leg in PIN_SIDES["front"])
        self._rear_feet = tuple(i for i, leg in enumerate(LEGS_SDK) if leg in PIN_SIDES["rear"])
        self._h = {pattern: _measurement_matrix(pattern) for pattern in _PATTERNS}
        self._noise: dict[tuple[tuple[bool, bool], tuple[bool, bool]], np.ndarray] = {}
        self._period_cache: dict[tuple[float, tuple[bool, bool]], tuple[np.ndarray, ...]] = {}
        self._counts = dict.fromkeys(REJECTIONS, 0)
        self._rejected_total = 0
        self.reset()

    # ---- bookkeeping
    def reset(self) -> None:
        """Forget the estimate: the next LowState with both pairs in contact, still, initializes."""
        self._initialized = False
        self._x = np.zeros(NX)
        self._p = np.zeros((NX, NX))
        self._joints: tuple[float, ...] = (0.0,) * 4
        self._joint_rates: tuple[float, ...] = (0.0,) * 4
        self._heading_inv: Quaternion = (1.0, 0.0, 0.0, 0.0)
        self._quat: Quaternion = (1.0, 0.0, 0.0, 0.0)  # heading removed once initialized
        self._gyro: tuple[float, ...] = (0.0, 0.0, 0.0)
        self._pitch = 0.0
        self._pitch_rate = 0.0
        self._acc_world = (0.0, 0.0)
        self._foot_contact = [False] * NUM_LEGS
        self._sensed = (False, False)
        self._used = (False, False)
        self._gated_s = 0.0
        self._ref_tick: int | None = None
        self._ref_predicted_s = 0.0
        self._ref_age_s = 0.0  # the age when _ref_tick was adopted (0: an accepted state's)
        self._ref_q_sdk: list[float] = [0.0] * NUM_MOTORS
        self._ref_quat: Quaternion = (1.0, 0.0, 0.0, 0.0)  # raw IMU frame
        self._time_s = 0.0
        self._age_s = 0.0
        self._history: deque[tuple[float, float, float]] = deque()
        """(estimator time, trunk x, trunk z) of the recent estimates, for delayed poses."""
        self._last = self._estimate(UpdateStatus.NOT_INITIALIZED)

    def rejection_counts(self) -> dict[str, int]:
        """Return how many LowStates were rejected for each reason since construction."""
        return {status.value: count for status, count in self._counts.items()}

    @property
    def initialized(self) -> bool:
        """Whether the estimator has an estimate (both pairs were once sensed in contact)."""
        return self._initialized

    @property
    def last(self) -> StateEstimate:
        """The estimate the last update or prediction returned."""
        return self._last

    # ---- the update
    def update(
        self, state: LowState, expected_contact: tuple[bool, bool] | None = None
    ) -> StateEstimate:
        """Fuse one LowState and return the estimate (never raises on bad state content).

        Args:
            state: the decoded LowState (SDK motor and leg order).
            expected_contact: the controller's ``(front, rear)`` stance expectation, or
                ``None`` to trust the foot sensors alone.
        """
        status, quat_raw, elapsed_s, values = self._check(state)
        if status is not None:
            return self._reject(status, int(state.tick) if status is UpdateStatus.TICK_JUMP
                                else None)
        s = self.settings
        joints = tuple([(values[left] + values[right]) * 0.5
                        for left, right in self._joint_values])
        joint_rates = tuple([(values[left] + values[right]) * 0.5
                             for left, right in self._rate_values])
        contact_list = [
            force >= s.liftoff_counts if was else force > s.touchdown_counts
            for force, was in zip(values[_B_FORCE], self._foot_contact, strict=True)
        ]
        sensed = (any([contact_list[i] for i in self._front_feet]),
                  any([contact_list[i] for i in self._rear_feet]))
        gyro = tuple(values[_B_GYRO])
        heading_inv = self._heading_inv if self._initialized else _heading_inverse(quat_raw)
        quat = _multiply(heading_inv, quat_raw)
        pitch, pitch_rate = _pitch_and_rate(quat, gyro)
        kinematics = self._kinematics(pitch, joints, pitch_rate, joint_rates)
        if kinematics is None:
            return self._reject(UpdateStatus.DIVERGED, None)
        r_centres = kinematics[:4]
        r, r_dot = self._rolling_compensated(
            r_centres, kinematics[4:], pitch, pitch_rate, joints, joint_rates
        )

        if self._initialized:
            dt_s = max(0.0, elapsed_s - self._ref_predicted_s)
            acc_world = _rotate_xz(quat, values[_B_ACC])
            acc_world = (acc_world[0], acc_world[1] - self._gravity)
            x, p = self._predict(self._x, self._p, acc_world, dt_s, self._used)
            used = self._gate(x, p, sensed, expected_contact, r_dot, dt_s)
            x, p = self._latch(x, p, used, r)
            x, p = self._correct(x, p, used, expected_contact, r, r_dot)
            if not (all_finite(x) and all_finite(p)):
                return self._reject(UpdateStatus.DIVERGED, None)
            self._x, self._p, self._used = x, p, used
            self._acc_world = acc_world
            self._time_s += dt_s
            status = UpdateStatus.ACCEPTED
        elif all(sensed) and self._at_rest(r_dot):
            self._heading_inv = heading_inv
            self._initialize(r_centres, r, r_dot)
            self._used = sensed
            status = UpdateStatus.ACCEPTED
        else:
            status = UpdateStatus.NOT_INITIALIZED
        self._quat, self._gyro, self._pitch, self._pitch_rate = quat, gyro, pitch, pitch_rate
        self._joints, self._joint_rates = joints, joint_rates
        self._foot_contact, self._sensed = contact_list, sensed
        self._ref_tick = int(state.tick)
        self._ref_predicted_s = 0.0
        self._ref_age_s = 0.0
        self._ref_q_sdk = values[_B_Q:_B_DQ]
        self._ref_quat = quat_raw
        self._age_s = 0.0
        self._remember()
        self._last = self._estimate(status)
        return self._last

    def fuse_position(self, age_s: float, x_m: float, z_m: float) -> bool:
        """Correct the estimate with an external trunk position measured ``age_s`` ago.

        Motion capture arrives late: its position is compared with the estimate of its capture
        time (the recent estimates are kept over ``external_pose_max_age_s``) and the Kalman
        correction of that innovation is applied to the estimate now, and to the kept ones (a
        later pose must not see the same error again). The common approximation for a short
        delay: the current covariance stands in for the one at the capture time.

        Returns:
            whether it was fused (not before initialization, nor for a pose too old, from the
            future or not finite).
        """
        values = (age_s, x_m, z_m)
        if not (self._initialized and all(math.isfinite(v) for v in values)):
            return False
        if not 0.0 <= age_s <= self.settings.external_pose_max_age_s or not self._history:
            return False
        captured_s = self._time_s - age_s
        _, past_x, past_z = min(self._history, key=lambda entry: abs(entry[0] - captured_s))
        innovation = np.array([x_m - past_x, z_m - past_z])
        p = self._p
        noise = self.settings.external_position_noise_m ** 2
        innovation_cov = p[_POS, _POS] + noise * np.eye(2)
        gain_t = _solve(innovation_cov, p[_POS, :])  # K^T = S^-1 H P
        correction = _dot(innovation, gain_t)
        self._x = self._x + correction
        self._p = p - _dot(p[_POS, :].T, gain_t)
        self._p = (self._p + self._p.T) * 0.5
        dx, dz = float(correction[0]), float(correction[1])
        self._history = deque([(t, x + dx, z + dz) for t, x, z in self._history])
        self._last = self._estimate(self._last.status)
        return True

    def _remember(self) -> None:
        """Keep the trunk position of now; forget what is older than any pose may be."""
        if not self._initialized:
            return
        history = self._history
        history.append((self._time_s, self._x.item(0), self._x.item(1)))
        oldest = self._time_s - self.settings.external_pose_max_age_s
        while history and history[0][0] < oldest:
            history.popleft()

    def predict(self) -> StateEstimate:
        """Advance the estimate by one period without a LowState (a missed cycle).

        The same prediction a rejected LowState gets; nothing is counted as rejected.
        """
        self._predict_period()
        self._ref_predicted_s += self.period_s
        self._last = self._estimate(self._last.status)
        return self._last

    def _rolling_compensated(
        self,
        r: list[float],
        r_dot: list[float],
        pitch: float,
        pitch_rate: float,
        joints: tuple[float, ...],
        joint_rates: tuple[float, ...],
    ) -> tuple[list[float], list[float]]:
        """Return ``r``, ``r_dot`` (4,) of the point that stays put while a foot rolls.

        A foot sphere of radius ``R`` rolling on the ground without slipping moves its centre
        by ``R dtheta`` along x, ``theta`` the calf's absolute angle (pitch + thigh + calf);
        the centre minus ``(R theta, 0)`` is fixed. The filter's footholds are that point.
        """
        if not self.settings.foot_rolling:
            return r, r_dot
        radius = self._foot_radius_m
        ft, fc, rt, rc = joints
        dft, dfc, drt, drc = joint_rates
        return (
            [r[0] - radius * (pitch + ft + fc), r[1], r[2] - radius * (pitch + rt + rc), r[3]],
            [r_dot[0] - radius * (pitch_rate + dft + dfc), r_dot[1],
             r_dot[2] - radius * (pitch_rate + drt + drc), r_dot[3]],
        )

    # ---- checks
    def _check(
        self, state: LowState
    ) -> tuple[UpdateStatus | None, Quaternion, float, list[float]]:
        """Check ``state``; return ``(rejection or None, quat, elapsed, values)``.

        ``values`` are the fields as floats in the input layout (``_B_*``; empty on a rejection
        before they are read): one numpy conversion gives every field numpy's conversion rules,
        and everything after works on the list: on a few dozen values, plain float arithmetic
        is several times cheaper than numpy calls and gives the same numbers.
        """
        s = self.settings
        unit: Quaternion = (1.0, 0.0, 0.0, 0.0)
        none: list[float] = []
        try:
            # exact sizes first: the copies below would broadcast a single value to every slot
            fields = (state.imu_quaternion, state.imu_gyroscope, state.imu_accelerometer,
                      state.foot_force, state.q, state.dq)
            quat_shape, gyro_shape, acc_shape, force_shape, q_shape, dq_shape = (
                [field.shape for field in fields]
                if all([type(field) is np.ndarray for field in fields])
                else [np.shape(field) for field in fields])
            if (quat_shape != (4,) or gyro_shape != (3,) or acc_shape != (3,)
                    or force_shape != (NUM_LEGS,)
                    or len(q_shape) != 1 or q_shape[0] < NUM_MOTORS
                    or len(dq_shape) != 1 or dq_shape[0] < NUM_MOTORS):
                return UpdateStatus.MALFORMED, unit, 0.0, none
            values = np.concatenate(
                (state.imu_quaternion, state.imu_gyroscope, state.imu_accelerometer,
                 state.q[:NUM_MOTORS], state.dq[:NUM_MOTORS], state.foot_force),
                dtype=np.float64, casting="unsafe",
            ).tolist()
            tick = int(state.tick)
        except (TypeError, ValueError, OverflowError, AttributeError):
            return UpdateStatus.MALFORMED, unit, 0.0, none
        if not all_finite(values):
            return UpdateStatus.NON_FINITE, unit, 0.0, none
        w, x, y, z = values[_B_QUAT]
        norm = math.sqrt(w * w + x * x + y * y + z * z)
        if abs(norm - 1.0) > s.quaternion_norm_tolerance:
            return UpdateStatus.BAD_QUATERNION, unit, 0.0, values
        quat = (w / norm, x / norm, y / norm, z / norm)
        elapsed_s = 0.0
        if self._ref_tick is not None:
            ticks = (tick - self._ref_tick) % _TICK_MODULUS
            if ticks == 0:
                return UpdateStatus.STALE, quat, 0.0, values
            elapsed_s = ticks / TICKS_PER_SECOND
            if elapsed_s > s.max_tick_gap_s:
                return UpdateStatus.TICK_JUMP, quat, 0.0, values
        gx, gy, gz = values[_B_GYRO]
        ax, ay, az = values[_B_ACC]
        if (gx * gx + gy * gy + gz * gz > s.max_angular_speed_rad_s**2
                or ax * ax + ay * ay + az * az > s.max_specific_force_m_s2**2):
            return UpdateStatus.IMPLAUSIBLE_IMU, quat, 0.0, values
        if max(map(abs, values[_B_DQ:_B_FORCE.start])) > s.max_joint_speed_rad_s:
            return UpdateStatus.IMPLAUSIBLE_JOINT_SPEED, quat, 0.0, values
        if self._ref_tick is not None:
            # the joints and orientation may have moved since the last accepted state: the
            # elapsed ticks, plus, if the tick was re-adopted after a jump, the time the
            # estimate had been predicting by then (rejections in between are already in
            # ``elapsed_s``: adding the age too would count them twice)
            window_s = elapsed_s + self._ref_age_s
            step = max(map(abs, map(operator.sub, values[_B_Q:_B_DQ], self._ref_q_sdk)))
            if step > s.max_joint_speed_rad_s * window_s + s.joint_step_margin_rad:
                return UpdateStatus.JOINT_JUMP, quat, 0.0, values
            turn = _rotation_angle(quat, self._ref_quat)
            if turn > s.max_angular_speed_rad_s * window_s + s.orientation_step_margin_rad:
                return UpdateStatus.ORIENTATION_JUMP, quat, 0.0, values
        return None, quat, elapsed_s, values

    def _reject(self, status: UpdateStatus, new_tick: int | None) -> StateEstimate:
        """Count a rejection, predict one period; adopt ``new_tick`` (a jumping clock)."""
        self._counts[status] += 1
        self._rejected_total += 1
        self._predict_period()
        if new_tick is not None:
            self._ref_tick = new_tick
            self._ref_predicted_s = 0.0
            self._ref_age_s = self._age_s
        else:
            self._ref_predicted_s += self.period_s
        self._last = self._estimate(status)
        return self._last

    # ---- filter steps
    def _initialize(self, r_centres: list[float], r: list[float], r_dot: list[float]) -> None:
        """Set the world frame from the standing robot (module docstring).

        ``r_centres`` are the foot sphere centres (they define the frame), ``r`` and ``r_dot``
        the rolling-compensated points the footholds hold.
        """
        s = self.settings
        x = np.zeros(NX)
        x[0] = -0.5 * (r_centres[0] + r_centres[2])
        x[1] = self._foot_radius_m - r_centres[3]
        x[2] = -0.5 * (r_dot[0] + r_dot[2])
        x[3] = -0.5 * (r_dot[1] + r_dot[3])
        x[4:8] = np.tile(x[_POS], 2) + r
        position_var = s.initial_position_std_m**2
        p = np.zeros((NX, NX))
        for k in (0, 1):  # footholds correlate with the trunk through it
            for i in (0, 4, 6):
                for j in (0, 4, 6):
                    p[i + k, j + k] = position_var
            p[2 + k, 2 + k] = s.initial_velocity_std_m_s**2
            for i in (4, 6):
                p[i + k, i + k] += s.leg_position_noise_m**2
        self._x, self._p = x, p
        self._gated_s = 0.0
        self._initialized = True
        self._time_s = 0.0

    def _at_rest(self, r_dot: list[float]) -> bool:
        """Whether both pairs' feet are still relative to the trunk (initialization)."""
        limit2 = self.settings.max_foot_speed_m_s**2
        fx, fz, rx, rz = r_dot
        return fx * fx + fz * fz <= limit2 and rx * rx + rz * rz <= limit2

    def _transition(self, dt_s: float, stance: tuple[bool, bool]) -> tuple[np.ndarray, ...]:
        """Return ``(F, F^T, Q)`` of a prediction over ``dt_s`` (cached: dt is nearly fixed)."""
        key = (dt_s, stance)
        cached = self._period_cache.get(key)
        if cached is not None:
            return cached
        s = self.settings
        f = np.eye(NX)
        f[0, 2] = f[1, 3] = dt_s
        q = np.zeros((NX, NX))
        q_acc = s.acceleration_noise_m_s2_per_sqrt_hz**2
        q_foot = s.foothold_drift_m_per_sqrt_s**2 * dt_s
        for k in (0, 1):
            q[k, k] = q_acc * dt_s**3 / 3.0
            q[k, k + 2] = q[k + 2, k] = q_acc * dt_s**2 / 2.0
            q[k + 2, k + 2] = q_acc * dt_s
            for leg, in_stance in enumerate(stance):
                if in_stance:
                    q[_FOOT[leg].start + k, _FOOT[leg].start + k] = q_foot
        if len(self._period_cache) >= _MAX_CACHED_PERIODS:
            self._period_cache.clear()
        cached = (f, f.T.copy(), q)
        self._period_cache[key] = cached
        return cached

    def _predict(
        self,
        x: np.ndarray,
        p: np.ndarray,
        acc_world: tuple[float, float],
        dt_s: float,
        stance: tuple[bool, bool],
    ) -> tuple[np.ndarray, np.ndarray]:
        """Constant-acceleration prediction over ``dt_s``; returns new arrays."""
        f, f_t, q = self._transition(dt_s, stance)
        ax, az = acc_world
        half_dt2 = 0.5 * dt_s * dt_s
        px, pz, vx, vz, *footholds = x.tolist()
        x = np.array([px + (vx * dt_s + ax * half_dt2), pz + (vz * dt_s + az * half_dt2),
                      vx + ax * dt_s, vz + az * dt_s, *footholds])
        return x, _dot(_dot(f, p), f_t) + q

    def _noise_scale(self, expected: tuple[bool, bool] | None, leg: int) -> float:
        if expected is not None and not expected[leg]:
            return self.settings.unexpected_contact_noise_scale
        return 1.0

    def _gate(
        self,
        x: np.ndarray,
        p: np.ndarray,
        sensed: tuple[bool, bool],
        expected: tuple[bool, bool] | None,
        r_dot: list[float],
        dt_s: float,
    ) -> tuple[bool, bool]:
        """Return the sensed pairs whose feet are still (the velocity innovation gate)."""
        if not any(sensed):
            self._gated_s = 0.0
            return sensed
        s = self.settings
        vx, vz = x.item(2), x.item(3)
        pxx, pxz, pzz = p.item(2, 2), p.item(2, 3), p.item(3, 3)
        used = [False, False]
        for leg in (0, 1):
            if not sensed[leg]:
                continue
            noise = (self._noise_scale(expected, leg) * s.leg_velocity_noise_m_s) ** 2
            a, b, c = pxx + noise, pxz, pzz + noise
            ex = -r_dot[2 * leg] - vx
            ez = -r_dot[2 * leg + 1] - vz
            distance2 = (c * ex * ex - 2.0 * b * ex * ez + a * ez * ez) / (a * c - b * b)
            used[leg] = (distance2 <= s.velocity_gate_chi2
                         and ex * ex + ez * ez <= s.max_foot_speed_m_s**2)
        if any(used):
            self._gated_s = 0.0
            return (used[0], used[1])
        self._gated_s += dt_s
        if self._gated_s > s.max_gated_s:
            self._gated_s = 0.0
            return sensed
        return (False, False)

    def _latch(
        self, x: np.ndarray, p: np.ndarray, used: tuple[bool, bool], r: list[float]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Latch the foothold of each pair that starts a stance now (state augmentation)."""
        new = [u and not w for u, w in zip(used, self._used, strict=True)]
        if not any(new):
            return x, p
        x = x.copy()
        p = p.copy()
        noise = self.settings.leg_position_noise_m**2
        for leg in (0, 1):
            if new[leg]:
                foot = _FOOT[leg]
                x[foot] = x[_POS] + r[2 * leg : 2 * leg + 2]
                p[foot, :] = p[_POS, :]
                p[:, foot] = p[:, _POS]
                p[foot, foot] = p[_POS, _POS] + np.eye(2) * noise
        return x, p

    def _correct(
        self,
        x: np.ndarray,
        p: np.ndarray,
        used: tuple[bool, bool],
        expected: tuple[bool, bool] | None,
        r: list[float],
        r_dot: list[float],
    ) -> tuple[np.ndarray, np.ndarray]:
        """Kalman update with the kinematics of every used stance pair."""
        h, rows = self._h[used]
        if not rows:
            return x, p
        unexpected = (False, False) if expected is None else (
            used[0] and not expected[0], used[1] and not expected[1])
        noise = self._noise.get((used, unexpected))
        if noise is None:
            noise = self._measurement_noise(used, unexpected)
        measured = r + [-c for c in r_dot]
        y = np.array([measured[i] for i in rows])
        hp = _dot(h, p)
        innovation_cov = _dot(hp, h.T)
        innovation_cov += noise
        gain_t = _solve(innovation_cov, hp)  # K^T = S^-1 H P (S, P symmetric)
        x = x + _dot(y - _dot(h, x), gain_t)
        p = p - _dot(hp.T, gain_t)
        return x, (p + p.T) * 0.5

    def _measurement_noise(
        self, used: tuple[bool, bool], unexpected: tuple[bool, bool]
    ) -> np.ndarray:
        """Return (and cache) the diagonal noise matrix of a contact pattern."""
        s = self.settings
        diagonal = []
        for leg in (0, 1):
            if used[leg]:
                scale = s.unexpected_contact_noise_scale if unexpected[leg] else 1.0
                diagonal += [(scale * s.leg_position_noise_m) ** 2] * 2
                diagonal += [(scale * s.leg_velocity_noise_m_s) ** 2] * 2
        noise = np.diag(diagonal)
        self._noise[(used, unexpected)] = noise
        return noise

    def _predict_period(self) -> None:
        """Predict one period from the last accepted state's rates (a rejected or missed one)."""
        if not self._initialized:
            return
        dt_s = self.period_s
        self._x, self._p = self._predict(self._x, self._p, self._acc_world, dt_s, self._used)
        self._quat = _integrate(self._quat, self._gyro, dt_s)
        self._pitch = pitch_from_quaternion(self._quat)
        self._pitch_rate = pitch_rate_from_gyroscope(self._quat, self._gyro)
        self._joints = tuple(
            joint + rate * dt_s for joint, rate in zip(self._joints, self._joint_rates, strict=True)
        )
        self._time_s += dt_s
        self._age_s += dt_s
        self._remember()

    # ---- output
    def _estimate(self, status: UpdateStatus) -> StateEstimate:
        """Return the estimate now.

        Its arrays are views into two arrays of its own (layout ``_E_*``): one numpy call
        each instead of one per field.
        """
        s = self.settings
        if self._initialized:
            radius = self._foot_radius_m
            roll = radius if s.foot_rolling else 0.0
            px, pz, vx, vz, ffx, ffz, frx, frz = self._x.tolist()
            joints = self._joints
            p = self._p
            var = p.diagonal().tolist()
            # per pair (footholds at 4 and 6), the larger of x, z; of the pairs, the smaller
            relative_var = min(
                max(var[0] + var[4] - 2.0 * p.item(0, 4), var[1] + var[5] - 2.0 * p.item(1, 5)),
                max(var[0] + var[6] - 2.0 * p.item(0, 6), var[1] + var[7] - 2.0 * p.item(1, 7)),
            )
            relative_std = math.sqrt(max(relative_var, 0.0))
            valid = bool(
                self._age_s <= s.max_age_s
                and relative_std <= s.max_foothold_relative_std_m
                and max(var[2], var[3]) <= s.max_velocity_std_m_s**2
            )
            floats = np.array([
                px, pz, self._pitch, *joints,
                vx, vz, self._pitch_rate, *self._joint_rates,
                *self._quat, *self._gyro,
                ffx + roll * (self._pitch + joints[0] + joints[1]), ffz - radius,
                frx + roll * (self._pitch + joints[2] + joints[3]), frz - radius,
                _std(var[0]), _std(var[1]), _std(var[2]), _std(var[3]),
            ])
        else:
            floats = np.zeros(_E_VEL_STD.stop)
            floats[_E_QUAT.start] = 1.0  # identity
            floats[_E_GYRO] = self._gyro
            valid = False
            relative_std = 0.0
        flags = np.array([*self._sensed, *self._used, *self._foot_contact])
        return StateEstimate(
            q=floats[_E_Q],
            v=floats[_E_V],
            contact=flags[0:2],
            stance_used=flags[2:4],
            foot_contact_sdk=flags[4:],
            quaternion_wxyz=floats[_E_QUAT],
            angular_velocity_body_radps=floats[_E_GYRO],
            footholds_m=floats[_E_FOOTHOLDS].reshape(2, 2),
            position_std_m=floats[_E_POS_STD],
            foothold_relative_std_m=relative_std,
            velocity_std_m_s=floats[_E_VEL_STD],
            time_s=self._time_s,
            age_s=self._age_s,
            valid=valid,
            status=status,
            rejected_total=self._rejected_total,
        )
