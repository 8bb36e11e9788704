"""Which LowStates the estimator refuses, on synthetic states (no simulator)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from a1_robot.joint_order import NUM_MOTORS
from joint_pd_bridge.low_state_check import (
    REJECTIONS,
    TICK_MODULUS,
    VALUES_ACCELEROMETER,
    VALUES_DQ,
    VALUES_FOOT_FORCE,
    VALUES_GYROSCOPE,
    VALUES_Q,
    VALUES_QUATERNION,
    LowStateReference,
    UpdateStatus,
    check_low_state,
)

TICK = 5_000_000


def accepted_reference(state) -> LowStateReference:
    """The reference after ``state`` was accepted."""
    reference = LowStateReference()
    reference.accept(int(state.tick), state.q[:NUM_MOTORS].tolist(),
                     tuple(state.imu_quaternion.tolist()))
    return reference


def test_a_good_state_is_read_into_the_value_layout(standing_state, estimator_settings):
    state = standing_state(TICK)
    state.dq[:NUM_MOTORS] = np.linspace(-1.0, 1.0, NUM_MOTORS)
    state.imu_gyroscope = np.array([0.1, -0.2, 0.3])
    status, quaternion, elapsed_s, values = check_low_state(
        state, estimator_settings, LowStateReference())
    assert status is None and elapsed_s == 0.0  # no reference yet: no elapsed time
    assert quaternion == (1.0, 0.0, 0.0, 0.0)
    assert values[VALUES_QUATERNION] == state.imu_quaternion.tolist()
    assert values[VALUES_GYROSCOPE] == [0.1, -0.2, 0.3]
    assert values[VALUES_ACCELEROMETER] == state.imu_accelerometer.tolist()
    assert values[VALUES_Q] == state.q[:NUM_MOTORS].tolist()
    assert values[VALUES_DQ] == state.dq[:NUM_MOTORS].tolist()
    assert values[VALUES_FOOT_FORCE] == [40.0] * 4


def test_the_next_state_gets_the_elapsed_ticks_across_the_wrap(standing_state,
                                                               estimator_settings):
    reference = accepted_reference(standing_state(TICK_MODULUS - 400))
    status, _, elapsed_s, _ = check_low_state(standing_state(600), estimator_settings, reference)
    assert status is None
    assert elapsed_s == pytest.approx(1e-3, abs=1e-12)


@pytest.mark.parametrize(("field", "value", "status"), [
    ("q", np.nan, UpdateStatus.NON_FINITE),
    ("dq", np.inf, UpdateStatus.NON_FINITE),
    ("imu_gyroscope", np.array([0.0, np.nan, 0.0]), UpdateStatus.NON_FINITE),
    ("imu_quaternion", np.array([0.9, 0.0, 0.0, 0.0]), UpdateStatus.BAD_QUATERNION),
    ("imu_quaternion", np.zeros(4), UpdateStatus.BAD_QUATERNION),
    ("foot_force", np.array([40, 40]), UpdateStatus.MALFORMED),
    ("foot_force", 40.0, UpdateStatus.MALFORMED),  # one value would broadcast to every foot
    ("imu_accelerometer", np.zeros((3, 1)), UpdateStatus.MALFORMED),
    ("q", np.zeros(NUM_MOTORS - 1), UpdateStatus.MALFORMED),
    ("imu_quaternion", "1 0 0 0", UpdateStatus.MALFORMED),
    ("imu_gyroscope", np.array([40.0, 0.0, 0.0]), UpdateStatus.IMPLAUSIBLE_IMU),
    ("imu_accelerometer", np.array([0.0, 0.0, 200.0]), UpdateStatus.IMPLAUSIBLE_IMU),
    ("dq", 150.0, UpdateStatus.IMPLAUSIBLE_JOINT_SPEED),
])
def test_a_bad_field_is_refused_for_its_reason(standing_state, estimator_settings, field, value,
                                               status):
    state = standing_state(TICK)
    if field in ("q", "dq") and np.ndim(value) == 0:
        array = getattr(state, field).copy()
        array[4] = value  # one motor
        value = array
    state = dataclasses.replace(state, **{field: value})
    assert check_low_state(state, estimator_settings, LowStateReference())[0] is status


def test_a_slightly_denormalized_quaternion_is_normalized(standing_state, estimator_settings):
    state = standing_state(TICK, quaternion_wxyz=(1.02, 0.0, 0.0, 0.0))
    status, quaternion, _, _ = check_low_state(state, estimator_settings, LowStateReference())
    assert status is None and quaternion == (1.0, 0.0, 0.0, 0.0)


def test_a_repeated_tick_is_stale_and_a_far_one_a_jump(standing_state, estimator_settings):
    reference = accepted_reference(standing_state(TICK))
    assert check_low_state(standing_state(TICK), estimator_settings,
                           reference)[0] is UpdateStatus.STALE
    gap_us = round(estimator_settings.max_tick_gap_s * 1e6)
    for tick in (TICK + gap_us + 1, TICK - 1):  # too far ahead; backwards (wraps to far ahead)
        assert check_low_state(standing_state(tick), estimator_settings,
                               reference)[0] is UpdateStatus.TICK_JUMP
    assert check_low_state(standing_state(TICK + gap_us), estimator_settings,
                           reference)[0] is None


@pytest.mark.parametrize("margin_rad", [-0.01, 0.01])
def test_a_joint_may_move_as_fast_as_the_time_since_the_reference_allows(
        standing_state, estimator_settings, margin_rad):
    s = estimator_settings
    reference = accepted_reference(standing_state(TICK))
    reference.age_s = 0.002  # the estimate was 2 ms old when the tick was adopted
    state = standing_state(TICK + 3000)
    allowed_rad = s.max_joint_speed_rad_s * (0.003 + 0.002) + s.joint_step_margin_rad
    state.q[7] += allowed_rad + margin_rad
    status = check_low_state(state, s, reference)[0]
    assert status is (UpdateStatus.JOINT_JUMP if margin_rad > 0 else None)


@pytest.mark.parametrize("margin_rad", [-0.01, 0.01])
def test_the_orientation_may_turn_as_fast_as_the_time_since_the_reference_allows(
        standing_state, estimator_settings, margin_rad):
    s = estimator_settings
    reference = accepted_reference(standing_state(TICK))
    angle = s.max_angular_speed_rad_s * 0.001 + s.orientation_step_margin_rad + margin_rad
    state = standing_state(TICK + 1000,
                           quaternion_wxyz=(math.cos(angle / 2), 0.0, math.sin(angle / 2), 0.0))
    status = check_low_state(state, s, reference)[0]
    assert status is (UpdateStatus.ORIENTATION_JUMP if margin_rad > 0 else None)


def test_every_refusal_is_a_rejection():
    assert UpdateStatus.ACCEPTED not in REJECTIONS
    assert UpdateStatus.NOT_INITIALIZED not in REJECTIONS
    assert set(REJECTIONS) | {UpdateStatus.ACCEPTED, UpdateStatus.NOT_INITIALIZED} == set(
        UpdateStatus)
