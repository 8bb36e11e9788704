"""The PD node's state estimator: LowState + contact knowledge -> the sagittal state, at 1 kHz.

Pure (no rclpy): numpy in, numpy out. One :meth:`StateEstimator.update` per LowState.

What it estimates (see :mod:`a1_robot.planar_model` for the conventions):

- ``q`` (7,) ``[x, z, pitch, front thigh, front calf, rear thigh, rear calf]`` and ``v`` (7,)
  its rate; a pair's joint angle (rate) is the mean of its left and right motors;
- ``contact`` (2,) ``[front, rear]``, the 3D trunk orientation and the latched footholds.

Design: the linear Kalman filter of legged-robot odometry (the MIT Cheetah 3 estimator, Bledt
et al. 2018, restricted to the sagittal plane), with the orientation taken from the IMU. This
module composes it; its parts live along their seams:

- :mod:`joint_pd_bridge.low_state_check`: which LowStates are used (the rejections below);
- :mod:`joint_pd_bridge.leg_odometry`: joint pairs, foot contacts with hysteresis, the
  trunk-to-foot kinematics and foot rolling;
- :mod:`joint_pd_bridge.sagittal_filter`: the Kalman filter's prediction, gate, foothold latch
  and update;
- :mod:`a1_robot.orientation`: the quaternion arithmetic (heading removal, integration).

- **Orientation** is not filtered: the IMU already fuses its gyroscope and accelerometer into
  its quaternion, and a second filter on top would only add lag. ``pitch`` is the Z-Y-X Euler
  pitch of the quaternion, ``asin(2 (w y - z x))``: a rotation about world +y, so **positive
  lowers the nose**, as in the planar model. The pitch rate is its exact time derivative from
  the body-frame gyroscope, ``cos(roll) w_y - sin(roll) w_z``.
- **Position and velocity** are the filter's state ``s = [x, z, vx, vz, front foothold (x, z),
  rear foothold (x, z)]`` (8,): predicted from the accelerometer, corrected by each stance
  pair's leg kinematics, ~70 us per update in Python (``benchmarks/bench_state_estimator.py``).
  A foothold is latched when its pair starts a stance, at the predicted trunk position plus
  the measured leg: the height of a landing stone is inherited from the trunk height at
  touchdown (the ballistic prediction through the flight), and from then on the trunk height
  is kinematic relative to that stone: the course heights are never read. In flight only the
  prediction runs. A stance pair whose foot moves (slip, lift-off under load) is gated out.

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

Contacts (with hysteresis on each foot's ``footForce``) are sensed per pair; the controller's
optional expected contact (its phase) weighs the kinematic update: a contact it does not expect
is used with ``unexpected_contact_noise_scale`` times the noise; an expected contact the
sensors do not report is not used (a foot above a gap carries no information).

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

import math
from dataclasses import dataclass

import numpy as np

from a1_robot.finite import all_finite
from a1_robot.lowlevel import NUM_LEGS, LowState
from a1_robot.orientation import (
    IDENTITY,
    Quaternion,
    heading_removal,
    integrate_body_rate,
    multiply_quaternions,
    pitch_from_quaternion,
    pitch_rate_from_gyroscope,
    rotate_to_world,
)
from a1_robot.planar_model import PlanarModel
from a1_robot.urdf import foot_collision_radius_m
from joint_pd_bridge.estimator_settings import EstimatorSettings
from joint_pd_bridge.leg_odometry import (
    FootKinematics,
    feet_at_rest,
    foot_contacts,
    pair_contacts,
    pair_means,
    rolling_compensated,
)
from joint_pd_bridge.low_state_check import (
    REJECTIONS,
    TICKS_PER_SECOND,
    VALUES_ACCELEROMETER,
    VALUES_DQ,
    VALUES_FOOT_FORCE,
    VALUES_GYROSCOPE,
    VALUES_Q,
    LowStateReference,
    UpdateStatus,
    check_low_state,
)
from joint_pd_bridge.planar_state import PAIR_MOTORS_SDK
from joint_pd_bridge.pose_history import PoseHistory
from joint_pd_bridge.sagittal_filter import (
    NX,
    SagittalFilter,
    foothold_relative_variance,
    std_from_variance,
)

__all__ = [
    "NX",
    "REJECTIONS",
    "TICKS_PER_SECOND",
    "StateEstimate",
    "StateEstimator",
    "UpdateStatus",
    "pitch_rate_from_gyroscope",
]

# Layout of the one float array a StateEstimate's float fields are views of.
_E_Q = slice(0, 7)
_E_V = slice(7, 14)
_E_QUAT = slice(14, 18)
_E_GYRO = slice(18, 21)
_E_FOOTHOLDS = slice(21, 25)
_E_POS_STD = slice(25, 27)
_E_VEL_STD = slice(27, 29)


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
        angular_velocity_body_rad_s: (3,) trunk angular velocity, body frame (the gyroscope).
        footholds_m: (2, 2) ground contact point under each pair's feet as last latched, rows
            ``[front, rear]``, columns ``(x, z)``: ``z`` is the top of the stone the pair stands
            on (the foot sphere centre is one radius above; rolling moves ``x`` with the
            calf's angle).
        position_std_m: (2,) std of ``x, z`` (absolute: grows without bound, not a validity
            criterion).
        foothold_relative_std_m: std of the trunk position relative to a latched foothold,
            the larger of ``x, z``, of the pair where it is smallest (the validity criterion).
        velocity_std_m_s: (2,) std of ``vx, vz``.
        lateral_acceleration_m_s2: the world ``y`` of the last accepted LowState's specific
            force, rotated with the reported orientation (gravity has no ``y``): the lateral
            filter's input.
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
    angular_velocity_body_rad_s: np.ndarray
    footholds_m: np.ndarray
    position_std_m: np.ndarray
    foothold_relative_std_m: float
    velocity_std_m_s: np.ndarray
    lateral_acceleration_m_s2: float
    time_s: float
    age_s: float
    valid: bool
    status: UpdateStatus
    rejected_total: int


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
        self._kinematics = FootKinematics(self.model)
        self._filter = SagittalFilter(settings)
        self._gravity = self.model.params.gravity_m_s2
        self._foot_radius_m = foot_collision_radius_m()
        # each planar joint's two SDK motors, as positions in the checked values
        self._joint_values = tuple((VALUES_Q.start + a, VALUES_Q.start + b)
                                   for a, b in PAIR_MOTORS_SDK)
        self._rate_values = tuple((VALUES_DQ.start + a, VALUES_DQ.start + b)
                                  for a, b in PAIR_MOTORS_SDK)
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
        self._heading_inv: Quaternion = IDENTITY
        self._quat: Quaternion = IDENTITY  # heading removed once initialized
        self._gyro: tuple[float, ...] = (0.0, 0.0, 0.0)
        self._pitch = 0.0
        self._pitch_rate = 0.0
        self._acc_world = (0.0, 0.0)
        self._lateral_acceleration = 0.0
        self._foot_contact = [False] * NUM_LEGS
        self._sensed = (False, False)
        self._used = (False, False)
        self._gated_s = 0.0
        self._reference = LowStateReference()
        self._time_s = 0.0
        self._age_s = 0.0
        self._history = PoseHistory()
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
        s = self.settings
        reference = self._reference
        status, quat_raw, elapsed_s, values = check_low_state(state, s, reference)
        if status is not None:
            return self._reject(status, int(state.tick) if status is UpdateStatus.TICK_JUMP
                                else None)
        joints = pair_means(values, self._joint_values)
        joint_rates = pair_means(values, self._rate_values)
        contact_list = foot_contacts(values[VALUES_FOOT_FORCE], self._foot_contact,
                                     s.touchdown_counts, s.liftoff_counts)
        sensed = pair_contacts(contact_list)
        gyro = tuple(values[VALUES_GYROSCOPE])
        heading_inv = self._heading_inv if self._initialized else heading_removal(quat_raw)
        quat = multiply_quaternions(heading_inv, quat_raw)
        pitch = pitch_from_quaternion(quat)
        pitch_rate = pitch_rate_from_gyroscope(quat, gyro)
        kinematics = self._kinematics(pitch, joints, pitch_rate, joint_rates)
        if kinematics is None:
            return self._reject(UpdateStatus.DIVERGED, None)
        r_centres = kinematics[:4]
        r, r_dot = r_centres, kinematics[4:]
        if s.foot_rolling:
            r, r_dot = rolling_compensated(r, r_dot, pitch, pitch_rate, joints, joint_rates,
                                           self._foot_radius_m)

        specific_force = values[VALUES_ACCELEROMETER]
        if self._initialized:
            kf = self._filter
            dt_s = max(0.0, elapsed_s - reference.predicted_s)
            acc_x, acc_y, acc_z = rotate_to_world(quat, specific_force)
            acc_world = (acc_x, acc_z - self._gravity)
            x, p = kf.predict(self._x, self._p, acc_world, dt_s, self._used)
            used, self._gated_s = kf.gate(x, p, sensed, expected_contact, r_dot, dt_s,
                                          self._gated_s)
            x, p = kf.latch(x, p, used, self._used, r)
            x, p = kf.correct(x, p, used, expected_contact, r, r_dot)
            if not all_finite(x.tolist() + p.ravel().tolist()):
                return self._reject(UpdateStatus.DIVERGED, None)
            self._x, self._p, self._used = x, p, used
            self._acc_world = acc_world
            self._time_s += dt_s
            status = UpdateStatus.ACCEPTED
        elif all(sensed) and feet_at_rest(r_dot, s.max_foot_speed_m_s):
            self._heading_inv = heading_inv
            self._initialize(r_centres, r, r_dot)
            self._used = sensed
            acc_y = rotate_to_world(quat, specific_force)[1]
            status = UpdateStatus.ACCEPTED
        else:
            acc_y = rotate_to_world(IDENTITY, specific_force)[1]  # the reported orientation
            status = UpdateStatus.NOT_INITIALIZED
        self._lateral_acceleration = acc_y
        self._quat, self._gyro, self._pitch, self._pitch_rate = quat, gyro, pitch, pitch_rate
        self._joints, self._joint_rates = joints, joint_rates
        self._foot_contact, self._sensed = contact_list, sensed
        reference.accept(int(state.tick), values[VALUES_Q], quat_raw)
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
        past_x, past_z = self._history.nearest(captured_s)
        self._x, self._p, correction = self._filter.fuse_position(
            self._x, self._p, (x_m - past_x, z_m - past_z))
        self._history.shift(float(correction[0]), float(correction[1]))
        self._last = self._estimate(self._last.status)
        return True

    def _remember(self) -> None:
        """Keep the trunk position of now; forget what is older than any pose may be."""
        if not self._initialized:
            return
        history = self._history
        history.append(self._time_s, self._x.item(0), self._x.item(1))
        history.drop_before(self._time_s - self.settings.external_pose_max_age_s)

    def predict(self) -> StateEstimate:
        """Advance the estimate by one period without a LowState (a missed cycle).

        The same prediction a rejected LowState gets; nothing is counted as rejected.
        """
        self._predict_period()
        self._reference.predicted_s += self.period_s
        self._last = self._estimate(self._last.status)
        return self._last

    def _reject(self, status: UpdateStatus, new_tick: int | None) -> StateEstimate:
        """Count a rejection, predict one period; adopt ``new_tick`` (a jumping clock)."""
        self._counts[status] += 1
        self._rejected_total += 1
        self._predict_period()
        if new_tick is not None:
            self._reference.adopt_tick(new_tick, self._age_s)
        else:
            self._reference.predicted_s += self.period_s
        self._last = self._estimate(status)
        return self._last

    def _initialize(self, r_centres: list[float], r: list[float], r_dot: list[float]) -> None:
        """Set the world frame from the standing robot (module docstring).

        ``r_centres`` are the foot sphere centres (they define the frame: ``x = 0`` midway
        between the pairs, ``z = 0`` at the stone under the rear feet), ``r`` and ``r_dot``
        the rolling-compensated points the footholds hold.
        """
        trunk = (-0.5 * (r_centres[0] + r_centres[2]), self._foot_radius_m - r_centres[3])
        self._x, self._p = self._filter.initial_state(trunk, r, r_dot)
        self._gated_s = 0.0
        self._initialized = True
        self._time_s = 0.0

    def _predict_period(self) -> None:
        """Predict one period from the last accepted state's rates (a rejected or missed one)."""
        if not self._initialized:
            return
        dt_s = self.period_s
        self._x, self._p = self._filter.predict(self._x, self._p, self._acc_world, dt_s,
                                                self._used)
        self._quat = integrate_body_rate(self._quat, self._gyro, dt_s)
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
            var = self._p.diagonal().tolist()
            relative_std = math.sqrt(max(foothold_relative_variance(self._p), 0.0))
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
                std_from_variance(var[0]), std_from_variance(var[1]),
                std_from_variance(var[2]), std_from_variance(var[3]),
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
            angular_velocity_body_rad_s=floats[_E_GYRO],
            footholds_m=floats[_E_FOOTHOLDS].reshape(2, 2),
            position_std_m=floats[_E_POS_STD],
            foothold_relative_std_m=relative_std,
            velocity_std_m_s=floats[_E_VEL_STD],
            lateral_acceleration_m_s2=self._lateral_acceleration,
            time_s=self._time_s,
            age_s=self._age_s,
            valid=valid,
            status=status,
            rejected_total=self._rejected_total,
        )
