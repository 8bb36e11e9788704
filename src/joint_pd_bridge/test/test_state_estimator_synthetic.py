"""The state estimator on synthetic LowStates: a known stance, refusals, a free fall, poses.

The MuJoCo tests (``test/test_state_estimator.py``) check it against a simulated robot; these
check what can be computed by hand, without a simulator.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from a1_robot.orientation import pitch_from_quaternion, yaw_from_quaternion
from joint_pd_bridge.planar_state import planar_joints_from_sdk
from joint_pd_bridge.state_estimator import StateEstimator, UpdateStatus

PERIOD_S = 0.001
TICK_US = 1000
START_TICK = 10_000


@pytest.fixture
def estimator(estimator_settings, planar_model) -> StateEstimator:
    return StateEstimator(estimator_settings, PERIOD_S, planar_model)


@pytest.fixture
def standing(estimator, standing_state) -> StateEstimator:
    """An estimator initialized on the robot standing still (ticks up to START_TICK)."""
    for k in range(3):
        estimate = estimator.update(standing_state(START_TICK - (2 - k) * TICK_US))
        assert estimate.status is UpdateStatus.ACCEPTED and estimate.valid
    return estimator


def stance_feet(robot, planar_model) -> np.ndarray:
    """The foot sphere centres (2, 2) with the trunk at the origin, level, in the stance."""
    joints = planar_joints_from_sdk(robot.stance_joint_angles_sdk())
    return planar_model.foot_positions(np.concatenate(([0.0, 0.0, 0.0], joints)))


def test_a_known_stance_sets_the_frame_on_the_start_stone(standing, robot, planar_model):
    estimate = standing.last
    feet = stance_feet(robot, planar_model)
    radius = planar_model.params.foot_radius_m
    # x = 0 midway between the footholds, z = 0 on the stone under the rear feet
    assert estimate.q[0] == pytest.approx(-0.5 * (feet[0, 0] + feet[1, 0]), abs=1e-12)
    assert estimate.q[1] == pytest.approx(robot.stance_trunk_height_m(), abs=1e-9)
    assert estimate.q[2] == 0.0
    np.testing.assert_allclose(estimate.q[3:], planar_joints_from_sdk(
        robot.stance_joint_angles_sdk()), atol=1e-15)
    np.testing.assert_array_equal(estimate.v, np.zeros(7))
    assert estimate.contact.tolist() == [True, True]
    assert estimate.stance_used.tolist() == [True, True]
    # the footholds are the contact points under the feet (rolling: shifted with the calf)
    np.testing.assert_allclose(estimate.footholds_m[:, 1], [0.0, 0.0], atol=1e-12)
    assert estimate.footholds_m[0, 0] + estimate.footholds_m[1, 0] == pytest.approx(
        -radius * (estimate.q[3] + estimate.q[4] - estimate.q[5] - estimate.q[6]), abs=1e-12)


def test_standing_still_stays_put_with_the_leg_noise_relative_std(standing, standing_state,
                                                                  estimator_settings):
    first = standing.last
    for k in range(1, 500):
        estimate = standing.update(standing_state(START_TICK + k * TICK_US))
    assert estimate.status is UpdateStatus.ACCEPTED and estimate.valid
    np.testing.assert_allclose(estimate.q, first.q, atol=1e-12)
    np.testing.assert_allclose(estimate.v, 0.0, atol=1e-12)
    assert estimate.time_s == pytest.approx(0.501)  # since the first of the standing states
    assert estimate.foothold_relative_std_m < 1.01 * estimator_settings.leg_position_noise_m


def test_the_initial_heading_is_removed(estimator, standing_state):
    yaw = 0.7
    quaternion = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
    estimate = estimator.update(standing_state(START_TICK, quaternion_wxyz=quaternion))
    assert estimate.status is UpdateStatus.ACCEPTED
    assert yaw_from_quaternion(estimate.quaternion_wxyz) == pytest.approx(0.0, abs=1e-12)
    # a later turn shows as yaw relative to the initial heading
    turned = (math.cos((yaw + 0.02) / 2), 0.0, 0.0, math.sin((yaw + 0.02) / 2))
    estimate = estimator.update(standing_state(START_TICK + TICK_US, quaternion_wxyz=turned))
    assert yaw_from_quaternion(estimate.quaternion_wxyz) == pytest.approx(0.02, abs=1e-12)


def test_a_pitched_imu_gives_the_planar_pitch(estimator, standing_state):
    pitch = 0.04  # nose down
    quaternion = (math.cos(pitch / 2), 0.0, math.sin(pitch / 2), 0.0)
    estimate = estimator.update(standing_state(START_TICK, quaternion_wxyz=quaternion))
    assert estimate.q[2] == pytest.approx(pitch, abs=1e-12)
    assert pitch_from_quaternion(estimate.quaternion_wxyz) == pytest.approx(pitch, abs=1e-12)


@pytest.mark.parametrize(("quaternion_wxyz", "extra_body_m_s2", "lateral_m_s2"), [
    ((1.0, 0.0, 0.0, 0.0), (0.1, 0.2, 0.0), 0.2),  # level: the body's y is the world's
    ((math.cos(0.05), math.sin(0.05), 0.0, 0.0), (0.0, 0.0, 0.0), 0.0),  # rolled: gravity, no y
    ((math.cos(0.4), 0.0, 0.0, math.sin(0.4)), (0.3, 0.0, 0.0), 0.0),  # the heading is removed
])
def test_the_lateral_acceleration_is_the_specific_force_rotated_to_the_world(
        estimator, standing_state, quaternion_wxyz, extra_body_m_s2, lateral_m_s2):
    """The lateral filter's input, on the first (initializing) and on a later LowState."""
    for tick in (START_TICK, START_TICK + TICK_US):
        state = standing_state(tick, quaternion_wxyz=quaternion_wxyz)
        state.imu_accelerometer = state.imu_accelerometer + np.array(extra_body_m_s2)
        estimate = estimator.update(state)
        assert estimate.status is UpdateStatus.ACCEPTED
        assert estimate.lateral_acceleration_m_s2 == pytest.approx(lateral_m_s2, abs=1e-12)


def test_no_estimate_until_both_pairs_touch(estimator, standing_state):
    rear_in_the_air = standing_state(START_TICK, foot_force=(40, 40, 0, 0))
    estimate = estimator.update(rear_in_the_air)
    assert estimate.status is UpdateStatus.NOT_INITIALIZED and not estimate.valid
    assert not estimator.initialized
    assert estimate.contact.tolist() == [True, False]
    estimate = estimator.update(standing_state(START_TICK + TICK_US))
    assert estimate.status is UpdateStatus.ACCEPTED and estimator.initialized


@pytest.mark.parametrize("field", ["q", "imu_accelerometer"])
def test_a_non_finite_state_is_counted_and_only_predicted(standing, standing_state, field):
    before = standing.last
    state = standing_state(START_TICK + TICK_US)
    getattr(state, field)[1] = np.nan
    estimate = standing.update(state)
    assert estimate.status is UpdateStatus.NON_FINITE and estimate.rejected_total == 1
    assert standing.rejection_counts()["non_finite"] == 1
    assert np.isfinite(estimate.q).all() and estimate.valid
    np.testing.assert_allclose(estimate.q, before.q, atol=1e-12)  # at rest: predicted in place
    assert estimate.age_s == pytest.approx(PERIOD_S)
    assert estimate.velocity_std_m_s[0] > before.velocity_std_m_s[0]  # the covariance grew
    following = standing.update(standing_state(START_TICK + 2 * TICK_US))
    assert following.status is UpdateStatus.ACCEPTED and following.age_s == 0.0


def test_a_stale_tick_and_a_jumping_one(standing, standing_state):
    assert standing.update(standing_state(START_TICK)).status is UpdateStatus.STALE
    assert standing.update(standing_state(123)).status is UpdateStatus.TICK_JUMP
    # the jumping tick is the new time reference: the state after it is taken
    assert standing.update(standing_state(123 + TICK_US)).status is UpdateStatus.ACCEPTED
    counts = standing.rejection_counts()
    assert counts["stale"] == 1 and counts["tick_jump"] == 1 and sum(counts.values()) == 2


def test_a_flight_in_free_fall_follows_the_ballistic_prediction(standing, standing_state):
    start = standing.last
    steps = 100
    for k in range(1, steps + 1):
        state = standing_state(START_TICK + k * TICK_US, foot_force=(0, 0, 0, 0))
        state.imu_accelerometer[:] = 0.0  # free fall: no specific force
        estimate = standing.update(state)
        assert estimate.status is UpdateStatus.ACCEPTED
        assert not estimate.stance_used.any()
    g = standing.model.params.gravity_m_s2
    t = steps * PERIOD_S
    assert estimate.q[1] == pytest.approx(start.q[1] - 0.5 * g * t * t, abs=1e-12)
    assert estimate.v[1] == pytest.approx(-g * t, abs=1e-12)
    assert estimate.q[0] == pytest.approx(start.q[0], abs=1e-15)
    assert estimate.foothold_relative_std_m > start.foothold_relative_std_m


def test_an_external_position_pulls_the_estimate(standing, standing_state, estimator_settings):
    for k in range(1, 21):
        standing.update(standing_state(START_TICK + k * TICK_US))
    x0, z0 = standing.last.q[:2].tolist()
    assert not standing.fuse_position(0.0, math.nan, z0)
    assert not standing.fuse_position(estimator_settings.external_pose_max_age_s + 0.01, x0, z0)
    assert not standing.fuse_position(-0.001, x0, z0)  # from the future
    assert standing.fuse_position(0.005, x0 + 0.01, z0)
    x1 = standing.last.q[0]
    assert 0.0 < x1 - x0 < 0.01  # towards the measurement, by the Kalman gain
    # a second identical pose sees what is left of the error only
    assert standing.fuse_position(0.005, x0 + 0.01, z0)
    assert 0.0 < standing.last.q[0] - x1 < x1 - x0


def test_a_missed_cycle_is_predicted_and_ages_the_estimate(standing, estimator_settings):
    steps = round(estimator_settings.max_age_s / PERIOD_S) + 2
    for _ in range(steps):
        estimate = standing.predict()
    assert estimate.rejected_total == 0
    assert estimate.age_s == pytest.approx(steps * PERIOD_S)
    assert not estimate.valid  # too old
