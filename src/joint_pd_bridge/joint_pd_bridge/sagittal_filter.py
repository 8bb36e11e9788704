"""The state estimator's Kalman filter steps: trunk position, velocity and footholds.

Pure (no rclpy), numpy in, numpy out. The linear Kalman filter of legged-robot odometry (the MIT
Cheetah 3 estimator, Bledt et al. 2018, restricted to the sagittal plane), its state
``s = [x, z, vx, vz, front foothold (x, z), rear foothold (x, z)]`` (:data:`NX` = 8) and its
covariance ``P`` (8 x 8). Each step returns new arrays; :class:`SagittalFilter` holds only the
settings and caches of matrices that depend on them.

- **Prediction** (:meth:`SagittalFilter.predict`): constant acceleration over ``dt``, the
  acceleration the accelerometer's specific force rotated to the world with gravity removed
  (``a = R f - g e_z``; the A1's IMU sits at the trunk origin, so there is no lever arm). A
  latched foothold is constant up to a small random walk (slip).
- **Update** (:meth:`SagittalFilter.correct`) of each stance pair with its kinematics
  (:mod:`joint_pd_bridge.leg_odometry`): ``r = p_foot - p_trunk``, so the trunk position
  follows from the foothold, and the trunk velocity ``v = -r_dot``, as the foot stays on its
  stone. Both are linear in the state because the orientation is known (the IMU's), so the
  plain KF is exact: no EKF linearization, a fixed 8 x 8 covariance. A complementary filter
  would fuse the same signals with fixed gains; the KF derives the gains from the noise levels
  of ``config/estimator.yaml`` and yields the covariance that the validity flag and the slip
  gate need.
- **Footholds** are latched when a pair starts a stance (:meth:`SagittalFilter.latch`): its
  foothold state becomes the predicted trunk position plus the measured ``r``, with covariance
  ``P_pp + R`` and cross-covariance ``P_p.`` (exact state augmentation). The height of a
  landing stone is thus inherited from the trunk height at touchdown.
- **Slip and lift-off** (:meth:`SagittalFilter.gate`): a sensed stance pair whose kinematic
  trunk velocity disagrees with the prediction (squared Mahalanobis distance above
  ``velocity_gate_chi2``, or a difference above ``max_foot_speed_m_s`` whatever the
  covariance) has a moving foot: sliding after a touchdown, rising at take-off while the force
  sensor still reads a load, sinking into the ground. It is left out of the update and its
  foothold is latched anew once it agrees again. Should every sensed pair stay gated for
  ``max_gated_s``, the prediction is the suspect and the pairs are used anyway.
- **External position** (:meth:`SagittalFilter.fuse_position`): the Kalman update of a
  measured trunk ``x, z`` (motion capture).
"""

from __future__ import annotations

import math

import numpy as np

from joint_pd_bridge.estimator_settings import EstimatorSettings
from joint_pd_bridge.planar_state import PAIR_CONTACT_PATTERNS

try:  # np.linalg.solve's own LAPACK gufunc (numpy >= 1.8), for the fast path of _solve
    from numpy.linalg._umath_linalg import solve as _lapack_solve
except ImportError:  # pragma: no cover - a numpy without it: the public wrapper
    _lapack_solve = None

NX = 8
"""Filter state size: trunk position (2), velocity (2), two footholds (2 each)."""
POSITION = slice(0, 2)
"""The trunk position ``x, z`` in the state [m]."""
VELOCITY = slice(2, 4)
"""The trunk velocity ``vx, vz`` in the state [m/s]."""
FOOTHOLDS = (slice(4, 6), slice(6, 8))
"""The front and rear footholds ``(x, z)`` in the state [m]."""
_MAX_CACHED_PERIODS = 64

Pattern = tuple[bool, bool]
"""``(front, rear)`` flags."""


def _solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.linalg.solve(a, b)`` for a square float64 ``a``: its LAPACK gufunc, called directly.

    The public wrapper's argument checks and error-state context cost twice the solve itself on
    the filter's 4 x 4 and 8 x 8 systems. ``a`` is the innovation covariance ``H P H^T + R``,
    positive definite (``R > 0``), never singular; if it were, the result would be NaN and the
    update rejected as diverged (the public wrapper would raise).
    """
    if _lapack_solve is None:
        return np.linalg.solve(a, b)
    return _lapack_solve(a, b)  # float64 operands select its dd->d loop (a signature= costs)


def std_from_variance(variance: float) -> float:
    """``np.sqrt(np.maximum(variance, 0.0))`` of one float (numpy's maximum makes -0.0 0.0)."""
    return math.sqrt(variance) if variance > 0.0 or math.isnan(variance) else 0.0


def measurement_matrix(pattern: Pattern) -> tuple[np.ndarray, tuple[int, ...]]:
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
            row[POSITION.start + k] = -1.0
            row[FOOTHOLDS[leg].start + k] = 1.0
            h_rows.append(row)
            picked.append(2 * leg + k)
        for k in range(2):
            row = np.zeros(NX)
            row[VELOCITY.start + k] = 1.0
            h_rows.append(row)
            picked.append(4 + 2 * leg + k)
    return np.array(h_rows).reshape(-1, NX), tuple(picked)


def foothold_relative_variance(p: np.ndarray) -> float:
    """Return the variance of the trunk position relative to the best-known foothold [m^2].

    Per pair, the larger of ``x, z`` of ``var(trunk - foothold)``; of the two pairs, the
    smaller (the estimator's validity criterion).
    """
    var = p.diagonal().tolist()
    return min(
        max(var[0] + var[4] - 2.0 * p.item(0, 4), var[1] + var[5] - 2.0 * p.item(1, 5)),
        max(var[0] + var[6] - 2.0 * p.item(0, 6), var[1] + var[7] - 2.0 * p.item(1, 7)),
    )


class SagittalFilter:
    """The filter's steps for ``settings`` (module docstring). Not thread-safe (caches).

    Its products are ``ndarray.dot``: ``np.dot``'s BLAS call and numbers, without the function's
    ``__array_function__`` dispatch (which costs as much again on 8 x 8), nor the matmul ufunc's.

    Args:
        settings: noise levels and gates (``config/estimator.yaml``).
    """

    def __init__(self, settings: EstimatorSettings) -> None:
        self.settings = settings
        self._h = {pattern: measurement_matrix(pattern) for pattern in PAIR_CONTACT_PATTERNS}
        self._noise: dict[tuple[Pattern, Pattern], np.ndarray] = {}
        self._period_cache: dict[tuple[float, Pattern], tuple[np.ndarray, ...]] = {}
        self._position_noise = settings.external_position_noise_m ** 2 * np.eye(2)
        """``R`` of an external position (2 x 2)."""

    def initial_state(
        self, trunk_m: tuple[float, float], r: list[float], r_dot: list[float]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(s, P)`` of a robot standing on both pairs with its trunk at ``trunk_m``.

        The footholds are the trunk plus the measured ``r`` (4,); the velocity is ``-r_dot``
        (4,) averaged over the pairs. The footholds correlate with the trunk through its
        initial position std; each also has the leg position noise.
        """
        s = self.settings
        x = np.zeros(NX)
        x[0], x[1] = trunk_m
        x[2] = -0.5 * (r_dot[0] + r_dot[2])
        x[3] = -0.5 * (r_dot[1] + r_dot[3])
        x[4:8] = np.tile(x[POSITION], 2) + r
        position_var = s.initial_position_std_m**2
        p = np.zeros((NX, NX))
        for k in (0, 1):  # footholds correlate with the trunk through it
            for i in (0, 4, 6):
                for j in (0, 4, 6):
                    p[i + k, j + k] = position_var
            p[2 + k, 2 + k] = s.initial_velocity_std_m_s**2
            for i in (4, 6):
                p[i + k, i + k] += s.leg_position_noise_m**2
        return x, p

    def transition(self, dt_s: float, stance: Pattern) -> tuple[np.ndarray, ...]:
        """Return ``(F, F^T, Q)`` of a prediction over ``dt_s`` (cached: dt is nearly fixed).

        ``Q``: white acceleration noise on the trunk, a random walk on the footholds of the
        pairs in ``stance``.
        """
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
                    q[FOOTHOLDS[leg].start + k, FOOTHOLDS[leg].start + k] = q_foot
        if len(self._period_cache) >= _MAX_CACHED_PERIODS:
            self._period_cache.clear()
        cached = (f, f.T.copy(), q)
        self._period_cache[key] = cached
        return cached

    def predict(
        self,
        x: np.ndarray,
        p: np.ndarray,
        acc_world: tuple[float, float],
        dt_s: float,
        stance: Pattern,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Constant-acceleration prediction over ``dt_s`` (``acc_world`` [m/s^2]); new arrays."""
        f, f_t, q = self.transition(dt_s, stance)
        ax, az = acc_world
        half_dt2 = 0.5 * dt_s * dt_s
        px, pz, vx, vz, *footholds = x.tolist()
        x = np.array([px + (vx * dt_s + ax * half_dt2), pz + (vz * dt_s + az * half_dt2),
                      vx + ax * dt_s, vz + az * dt_s, *footholds])
        return x, f.dot(p).dot(f_t) + q

    def _noise_scale(self, expected: Pattern | None, leg: int) -> float:
        if expected is not None and not expected[leg]:
            return self.settings.unexpected_contact_noise_scale
        return 1.0

    def gate(
        self,
        x: np.ndarray,
        p: np.ndarray,
        sensed: Pattern,
        expected: Pattern | None,
        r_dot: list[float],
        dt_s: float,
        gated_s: float,
    ) -> tuple[Pattern, float]:
        """Return the sensed pairs whose feet are still, and the time every pair was gated.

        ``gated_s``: how long every sensed pair has been gated before this step [s].
        """
        if not any(sensed):
            return sensed, 0.0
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
            return (used[0], used[1]), 0.0
        gated_s += dt_s
        if gated_s > s.max_gated_s:
            return sensed, 0.0
        return (False, False), gated_s

    def latch(
        self, x: np.ndarray, p: np.ndarray, used: Pattern, used_before: Pattern, r: list[float]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Latch the foothold of each pair that starts a stance now (state augmentation).

        A pair starts a stance when it is ``used`` now and was not in ``used_before``.
        """
        new = [u and not w for u, w in zip(used, used_before, strict=True)]
        if not any(new):
            return x, p
        x = x.copy()
        p = p.copy()
        noise = self.settings.leg_position_noise_m**2
        for leg in (0, 1):
            if new[leg]:
                foot = FOOTHOLDS[leg]
                x[foot] = x[POSITION] + r[2 * leg : 2 * leg + 2]
                p[foot, :] = p[POSITION, :]
                p[:, foot] = p[:, POSITION]
                p[foot, foot] = p[POSITION, POSITION] + np.eye(2) * noise
        return x, p

    def correct(
        self,
        x: np.ndarray,
        p: np.ndarray,
        used: Pattern,
        expected: Pattern | None,
        r: list[float],
        r_dot: list[float],
    ) -> tuple[np.ndarray, np.ndarray]:
        """Kalman update with the kinematics ``r``, ``r_dot`` (4,) of every used stance pair.

        A pair the controller did not expect in contact (``expected``) is measured with
        ``unexpected_contact_noise_scale`` times the noise.
        """
        h, rows = self._h[used]
        if not rows:
            return x, p
        unexpected = (False, False) if expected is None else (
            used[0] and not expected[0], used[1] and not expected[1])
        noise = self._noise.get((used, unexpected))
        if noise is None:
            noise = self.measurement_noise(used, unexpected)
        measured = r + [-c for c in r_dot]
        y = np.array([measured[i] for i in rows])
        hp = h.dot(p)
        innovation_cov = hp.dot(h.T)
        innovation_cov += noise
        gain_t = _solve(innovation_cov, hp)  # K^T = S^-1 H P (S, P symmetric)
        x = x + (y - h.dot(x)).dot(gain_t)
        p = p - hp.T.dot(gain_t)
        return x, (p + p.T) * 0.5

    def measurement_noise(self, used: Pattern, unexpected: Pattern) -> np.ndarray:
        """Return (and cache) the diagonal noise matrix ``R`` of a contact pattern."""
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

    def fuse_position(
        self, x: np.ndarray, p: np.ndarray, innovation_m: tuple[float, float]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Kalman update with a measured trunk position; returns ``(s, P, correction)``.

        ``innovation_m``: measured minus estimated ``x, z`` [m], the measurement's noise
        ``external_position_noise_m``. ``correction`` (8,) is what was added to the state.
        """
        innovation = np.array(innovation_m)
        innovation_cov = p[POSITION, POSITION] + self._position_noise
        rows = p[POSITION, :]
        gain_t = _solve(innovation_cov, rows)  # K^T = S^-1 H P
        correction = innovation.dot(gain_t)
        p = p - rows.T.dot(gain_t)
        return x + correction, (p + p.T) * 0.5, correction
