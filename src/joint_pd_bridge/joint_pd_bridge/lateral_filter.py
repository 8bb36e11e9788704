"""Lateral position and velocity of the trunk: IMU prediction, motion-capture correction.

The planar estimator (:mod:`joint_pd_bridge.state_estimator`) estimates ``x``, ``z`` and pitch;
the out-of-plane laws (:mod:`joint_pd_bridge.lateral_control`) also need ``y`` and ``v_y``.
Proprioception cannot hold ``y`` (nothing measures it), but an external pose can: a constant
acceleration-input Kalman filter on ``[y, v_y]`` predicts each tick with the world lateral
acceleration (the accelerometer's specific force rotated to the world; gravity has no ``y``
component: the estimator's :attr:`~joint_pd_bridge.state_estimator.StateEstimate.
lateral_acceleration_m_s2`) and corrects with each late motion-capture ``y`` the way the
planar estimator fuses its ``x, z`` (:meth:`joint_pd_bridge.state_estimator.StateEstimator.
fuse_position`): the innovation against the estimate of the capture time, applied now and to
the kept history.

Before the first pose it is not initialized and reports ``y = v_y = 0`` (the lateral law then
holds the heading only); it is initialized at the first pose with that ``y`` and ``v_y = 0``.
When no pose has been fused for ``max_age_s`` (the motion capture lost) it forgets itself and
reports 0 again: integrated alone, an accelerometer's bias or a tilt error of 1 degree walks
``y`` off by decimetres within two seconds, and the laws would steer toward a line that is not
there. Prediction steps the time since the last one (a rejected LowState skips a tick, not the
time). Plain floats: two states per tick.
"""

from __future__ import annotations

import math

from joint_pd_bridge.pose_history import PoseHistory

MAX_PREDICTION_TICKS = 10
"""A prediction spans at most this many periods (a clock jump is not integrated)."""
INITIAL_VELOCITY_STD_M_S = 0.5
"""Std of ``v_y`` when the first pose initializes the filter (the robot may be moving)."""


class LateralFilter:
    """``[y, v_y]`` (world, m and m/s) of the trunk (module docstring). Not thread-safe.

    Args:
        period_s: the prediction period (the loop's).
        acceleration_noise_m_s2_per_sqrt_hz: the accelerometer's white noise density (the
            estimator's setting: the same sensor).
        position_noise_m: std of one external ``y``.
        max_age_s: a pose older than this is not fused (the history kept), and the filter
            forgets itself when no pose was fused for this long.
    """

    def __init__(self, period_s: float, acceleration_noise_m_s2_per_sqrt_hz: float,
                 position_noise_m: float, max_age_s: float) -> None:
        for name, value in (("period_s", period_s), ("position_noise_m", position_noise_m),
                            ("max_age_s", max_age_s)):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite > 0, got {value}")
        self.period_s = float(period_s)
        self._q_accel = acceleration_noise_m_s2_per_sqrt_hz ** 2 / period_s  # per-tick variance
        self._r = position_noise_m ** 2
        self._history = PoseHistory(maxlen=max(1, math.ceil(max_age_s / period_s)) + 1)
        self.max_age_s = float(max_age_s)
        self._max_step_s = MAX_PREDICTION_TICKS * self.period_s
        self.initialized = False
        self.y_m = 0.0
        self.vy_m_s = 0.0
        self._p = [0.0, 0.0, 0.0]  # covariance [p_yy, p_yv, p_vv]
        self._time_s = 0.0
        self._fused_s = 0.0

    def _forget(self) -> None:
        self.initialized = False
        self.y_m = self.vy_m_s = 0.0

    def predict(self, now_s: float, accel_world_y_m_s2: float) -> None:
        """Advance to ``now_s`` with the world lateral acceleration (forget a lost stream)."""
        if self.initialized and now_s - self._fused_s > self.max_age_s:
            self._forget()
        if not self.initialized:
            self._time_s = now_s
            return
        dt = min(max(now_s - self._time_s, 0.0), self._max_step_s)
        a = accel_world_y_m_s2 if math.isfinite(accel_world_y_m_s2) else 0.0
        self.y_m += self.vy_m_s * dt + 0.5 * a * dt * dt
        self.vy_m_s += a * dt
        pyy, pyv, pvv = self._p
        q = self._q_accel * dt / self.period_s  # white acceleration noise over dt
        self._p = [pyy + 2 * dt * pyv + dt * dt * pvv + 0.25 * dt**4 * q,
                   pyv + dt * pvv + 0.5 * dt**3 * q,
                   pvv + dt * dt * q]
        self._time_s = now_s
        self._history.append(now_s, self.y_m)

    def fuse(self, age_s: float, y_m: float) -> bool:
        """Correct with a lateral position captured ``age_s`` ago; returns whether it was fused.

        Not fused: not finite, from the future, or older than ``max_age_s``.
        """
        if not (math.isfinite(age_s) and math.isfinite(y_m)) or not 0.0 <= age_s <= self.max_age_s:
            return False
        if not self.initialized:
            self.initialized = True
            self.y_m, self.vy_m_s = y_m, 0.0
            self._p = [self._r, 0.0, INITIAL_VELOCITY_STD_M_S**2]
            self._history.clear()
            self._history.append(self._time_s, y_m)
            self._fused_s = self._time_s
            return True
        captured_s = self._time_s - age_s
        (past_y,) = self._history.nearest(captured_s)
        innovation = y_m - past_y
        pyy, pyv, pvv = self._p
        s = pyy + self._r
        k_y, k_v = pyy / s, pyv / s
        self.y_m += k_y * innovation
        self.vy_m_s += k_v * innovation
        self._p = [(1 - k_y) * pyy, (1 - k_y) * pyv, pvv - k_v * pyv]
        self._history.shift(k_y * innovation)
        self._fused_s = self._time_s
        return True

