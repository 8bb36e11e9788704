"""Quaternion arithmetic in plain floats against rotation matrices."""

from __future__ import annotations

import math

import numpy as np
import pytest

from a1_robot.orientation import (
    heading_removal,
    integrate_body_rate,
    multiply_quaternions,
    pitch_from_quaternion,
    pitch_rate_from_gyroscope,
    rotation_angle_rad,
    rotation_from_quaternion,
    rpy_from_quaternion,
    yaw_from_quaternion,
)


def axis_angle(axis: tuple[float, float, float], angle: float) -> tuple[float, ...]:
    s = math.sin(angle / 2)
    return (math.cos(angle / 2), axis[0] * s, axis[1] * s, axis[2] * s)


def random_quaternion(seed: int) -> np.ndarray:
    q = np.random.default_rng(seed).normal(size=4)
    return q / np.linalg.norm(q)


@pytest.mark.parametrize("seed", range(5))
def test_the_product_composes_the_rotations(seed):
    a, b = random_quaternion(seed), random_quaternion(seed + 100)
    product = multiply_quaternions(a, b)
    np.testing.assert_allclose(rotation_from_quaternion(product),
                               rotation_from_quaternion(a) @ rotation_from_quaternion(b),
                               atol=1e-14)


@pytest.mark.parametrize("seed", range(5))
def test_heading_removal_leaves_roll_and_pitch(seed):
    q = random_quaternion(seed)
    level = multiply_quaternions(heading_removal(q), q)
    assert yaw_from_quaternion(level) == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(rpy_from_quaternion(level)[:2], rpy_from_quaternion(q)[:2],
                               atol=1e-12)


def test_the_rotation_angle_between_two_orientations():
    a = axis_angle((0.0, 0.0, 1.0), 0.3)
    b = multiply_quaternions(a, axis_angle((0.6, 0.8, 0.0), 0.2))
    assert rotation_angle_rad(a, b) == pytest.approx(0.2, abs=1e-12)
    # q and -q: the same rotation (acos near 1 resolves ~3e-8 rad)
    assert rotation_angle_rad(a, [-c for c in a]) == pytest.approx(0.0, abs=1e-7)


def test_integrating_a_constant_body_rate_turns_about_its_axis():
    start = axis_angle((0.0, 0.0, 1.0), 0.5)
    turned = start
    for _ in range(100):
        turned = integrate_body_rate(turned, (0.0, 2.0, 0.0), 0.001)
    expected = multiply_quaternions(start, axis_angle((0.0, 1.0, 0.0), 0.2))
    np.testing.assert_allclose(turned, expected, atol=1e-12)
    assert integrate_body_rate(start, (0.0, 0.0, 0.0), 0.001) == start


def test_the_pitch_rate_is_the_derivative_of_the_pitch():
    q = axis_angle((0.6, 0.0, 0.8), 0.4)  # rolled and yawed
    rate = (0.3, -0.5, 0.7)
    dt = 1e-6
    ahead = integrate_body_rate(q, rate, dt)
    numeric = (pitch_from_quaternion(ahead) - pitch_from_quaternion(q)) / dt
    assert pitch_rate_from_gyroscope(q, rate) == pytest.approx(numeric, rel=1e-5)
