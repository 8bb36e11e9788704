"""Z-Y-X Euler angles of a unit quaternion ``(w, x, y, z)``: one definition for every package.

REP-103 axes (x forward, y left, z up). ``pitch`` is the rotation about +y, so positive lowers
the nose, as in :mod:`a1_robot.planar_model`; ``yaw`` positive turns left. Plain floats, for the
1 kHz loop as much as for evaluation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def roll_from_quaternion(quaternion_wxyz: Sequence[float] | np.ndarray) -> float:
    """Return the roll [rad] (about body x)."""
    w, x, y, z = (float(c) for c in quaternion_wxyz)
    return math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))


def pitch_from_quaternion(quaternion_wxyz: Sequence[float] | np.ndarray) -> float:
    """Return the pitch [rad]: positive nose-down (clamped at +-pi/2 against rounding)."""
    w, x, y, z = (float(c) for c in quaternion_wxyz)
    return math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))


def yaw_from_quaternion(quaternion_wxyz: Sequence[float] | np.ndarray) -> float:
    """Return the yaw [rad] (about world z, positive turns left)."""
    w, x, y, z = (float(c) for c in quaternion_wxyz)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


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
    w, x, y, z = (float(c) for c in quaternion_wxyz)
    vx, vy, vz = (float(c) for c in vector_body)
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
    w, x, y, z = (float(c) for c in quaternion_wxyz)
    return np.array([
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ])
