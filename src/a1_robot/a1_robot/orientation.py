"""Unit quaternions ``(w, x, y, z)`` and their Z-Y-X Euler angles: one definition for every package.

REP-103 axes (x forward, y left, z up). ``pitch`` is the rotation about +y, so positive lowers
the nose, as in :mod:`a1_robot.planar_model`; ``yaw`` positive turns left. Plain floats, for the
1 kHz loop as much as for evaluation: on 3- and 4-vectors a few flops cost far less than numpy
calls (numpy arrays are accepted and read as floats, with the same results).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

Quaternion = tuple[float, float, float, float]
"""(w, x, y, z), unit norm, in plain floats."""
IDENTITY: Quaternion = (1.0, 0.0, 0.0, 0.0)


def roll_from_quaternion(quaternion_wxyz: Sequence[float] | np.ndarray) -> float:
    """Return the roll [rad] (about body x)."""
    w, x, y, z = map(float, quaternion_wxyz)
    return math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))


def pitch_from_quaternion(quaternion_wxyz: Sequence[float] | np.ndarray) -> float:
    """Return the pitch [rad]: positive nose-down (clamped at +-pi/2 against rounding)."""
    w, x, y, z = map(float, quaternion_wxyz)
    return math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))


def yaw_from_quaternion(quaternion_wxyz: Sequence[float] | np.ndarray) -> float:
    """Return the yaw [rad] (about world z, positive turns left)."""
    w, x, y, z = map(float, quaternion_wxyz)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def pitch_rate_from_gyroscope(
    quaternion_wxyz: Sequence[float] | np.ndarray,
    gyroscope_body_rad_s: Sequence[float] | np.ndarray,
) -> float:
    """Return d(pitch)/dt [rad/s] from the body-frame gyroscope: ``cos(roll) w_y - sin(roll) w_z``.

    The Z-Y-X Euler kinematics; the world +y angular rate when roll and yaw are 0.
    """
    roll = roll_from_quaternion(quaternion_wxyz)
    _, rate_y, rate_z = map(float, gyroscope_body_rad_s)
    return math.cos(roll) * rate_y - math.sin(roll) * rate_z


def rpy_from_quaternion(quaternion_wxyz: Sequence[float] | np.ndarray) -> np.ndarray:
    """Return ``[roll, pitch, yaw]`` (3,) [rad]."""
    return np.array([roll_from_quaternion(quaternion_wxyz), pitch_from_quaternion(quaternion_wxyz),
                     yaw_from_quaternion(quaternion_wxyz)])


def rotate_to_world(
    quaternion_wxyz: Sequence[float] | np.ndarray, vector_body: Sequence[float] | np.ndarray
) -> tuple[float, float, float]:
    """Return ``R(q) v``, a body-frame vector in the world, in plain floats.

    The rows of :func:`rotation_from_quaternion` applied one by one: for the 1 kHz loop (the
    gyroscope's world rates, the accelerometer's world force), where a (3, 3) numpy product
    costs more than the arithmetic.
    """
    w, x, y, z = map(float, quaternion_wxyz)
    vx, vy, vz = map(float, vector_body)
    return (
        (1.0 - 2.0 * (y * y + z * z)) * vx + 2.0 * (x * y - w * z) * vy
        + 2.0 * (x * z + w * y) * vz,
        2.0 * (x * y + w * z) * vx + (1.0 - 2.0 * (x * x + z * z)) * vy
        + 2.0 * (y * z - w * x) * vz,
        2.0 * (x * z - w * y) * vx + 2.0 * (y * z + w * x) * vy
        + (1.0 - 2.0 * (x * x + y * y)) * vz,
    )


def rotation_from_quaternion(quaternion_wxyz: Sequence[float] | np.ndarray) -> np.ndarray:
    """Return the (3, 3) rotation (body to world) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = map(float, quaternion_wxyz)
    return np.array([
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ])


def multiply_quaternions(
    a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray
) -> Quaternion:
    """Return the Hamilton product ``a b`` (the rotation ``b`` followed by ``a``)."""
    aw, ax, ay, az = map(float, a)
    bw, bx, by, bz = map(float, b)
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def heading_removal(quaternion_wxyz: Sequence[float] | np.ndarray) -> Quaternion:
    """Return the rotation about world z that takes the yaw of ``quaternion_wxyz`` to 0.

    ``multiply_quaternions(heading_removal(q), q)`` is ``q`` with its heading removed.
    """
    yaw = yaw_from_quaternion(quaternion_wxyz)
    return (math.cos(0.5 * yaw), 0.0, 0.0, -math.sin(0.5 * yaw))


def rotation_angle_rad(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray) -> float:
    """Return the angle [rad] of the rotation between two unit quaternions (in [0, pi])."""
    aw, ax, ay, az = map(float, a)
    bw, bx, by, bz = map(float, b)
    dot = abs(aw * bw + ax * bx + ay * by + az * bz)
    return 2.0 * math.acos(min(1.0, dot))


def integrate_body_rate(
    quaternion_wxyz: Sequence[float] | np.ndarray,
    angular_velocity_body_rad_s: Sequence[float] | np.ndarray,
    dt_s: float,
) -> Quaternion:
    """Return the orientation turned by a constant body-frame rate for ``dt_s`` (renormalized).

    The exact rotation of the rate vector's angle about its axis; a rate below 1e-12 rad per
    step leaves the orientation as it is.
    """
    wx, wy, wz = (float(c) * dt_s for c in angular_velocity_body_rad_s)
    angle = math.sqrt(wx * wx + wy * wy + wz * wz)
    if angle < 1e-12:
        w, x, y, z = map(float, quaternion_wxyz)
        return (w, x, y, z)
    s = math.sin(0.5 * angle) / angle
    out = multiply_quaternions(quaternion_wxyz, (math.cos(0.5 * angle), wx * s, wy * s, wz * s))
    norm = math.sqrt(sum(c * c for c in out))
    return (out[0] / norm, out[1] / norm, out[2] / norm, out[3] / norm)
