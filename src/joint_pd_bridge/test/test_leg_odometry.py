"""Leg odometry's measurements on known stances: contacts, pair means, kinematics, rolling."""

from __future__ import annotations

import numpy as np
import pytest

from a1_robot.joint_order import LEGS_SDK
from joint_pd_bridge.leg_odometry import (
    FootKinematics,
    feet_at_rest,
    foot_contacts,
    pair_contacts,
    pair_means,
    rolling_compensated,
)
from joint_pd_bridge.planar_state import PAIR_MOTORS_SDK, planar_joints_from_sdk


def test_contact_has_hysteresis(estimator_settings):
    s = estimator_settings
    assert s.liftoff_counts < s.touchdown_counts
    between = 0.5 * (s.liftoff_counts + s.touchdown_counts)
    forces = [0.0, between, s.touchdown_counts + 1.0, between, s.liftoff_counts - 1.0, between]
    contact = [False] * 4
    history = []
    for force in forces:  # the front-right foot; the others stay in the air
        contact = foot_contacts([force, 0.0, 0.0, 0.0], contact, s.touchdown_counts,
                                s.liftoff_counts)
        history.append(contact[0])
    # touches down only above touchdown, holds in between, lifts off only below lift-off
    assert history == [False, False, True, True, False, False]


def test_at_the_thresholds_themselves():
    # touchdown needs strictly more than its threshold; contact holds down to lift-off itself
    assert foot_contacts([10.0] * 4, [False] * 4, 10.0, 3.0) == [False] * 4
    assert foot_contacts([3.0] * 4, [True] * 4, 10.0, 3.0) == [True] * 4


@pytest.mark.parametrize("leg", range(4))
def test_a_pair_is_in_contact_when_either_foot_is(leg):
    feet = [False] * 4
    feet[leg] = True
    front = LEGS_SDK[leg].startswith("F")
    assert pair_contacts(feet) == (front, not front)
    assert pair_contacts([False] * 4) == (False, False)


def test_pair_means_are_the_planar_joints_of_the_sdk_motors():
    motors = np.arange(12, dtype=float) * 0.1 - 0.4
    means = pair_means(motors.tolist(), tuple(PAIR_MOTORS_SDK))
    np.testing.assert_array_equal(means, planar_joints_from_sdk(motors))


def test_the_kinematics_of_a_known_stance_are_the_planar_models(robot, planar_model):
    joints = tuple(planar_joints_from_sdk(robot.stance_joint_angles_sdk()).tolist())
    pitch = 0.05
    rates = (0.3, -0.2, 0.1, 0.4)
    out = FootKinematics(planar_model)(pitch, joints, -0.1, rates)
    q = np.array([0.0, 0.0, pitch, *joints])  # the trunk at the origin, at rest
    v = np.array([0.0, 0.0, -0.1, *rates])
    np.testing.assert_allclose(out[:4], planar_model.foot_positions(q).ravel(), atol=1e-15)
    np.testing.assert_allclose(out[4:], planar_model.foot_velocities(q, v).ravel(), atol=1e-15)


def test_the_stance_feet_are_below_the_trunk_at_the_stance_height(robot, planar_model):
    joints = tuple(planar_joints_from_sdk(robot.stance_joint_angles_sdk()).tolist())
    r = FootKinematics(planar_model)(0.0, joints, 0.0, (0.0,) * 4)
    radius = planar_model.params.foot_radius_m
    # foot sphere centres one radius above the stone, the trunk the stance height above it
    assert -r[1] + radius == pytest.approx(robot.stance_trunk_height_m(), abs=1e-9)
    assert -r[3] + radius == pytest.approx(robot.stance_trunk_height_m(), abs=1e-9)
    assert r[0] > 0.0 > r[2]  # front feet ahead of the trunk origin, rear behind
    assert r[4:] == [0.0] * 4  # at rest


def test_rolling_moves_the_fixed_point_back_by_radius_times_the_calf_angle():
    r = [0.2, -0.3, -0.2, -0.3]
    r_dot = [0.0, 0.0, 0.0, 0.0]
    joints = (0.7, -1.4, 0.8, -1.5)
    rates = (1.0, 2.0, 3.0, 4.0)
    rolled, rolled_dot = rolling_compensated(r, r_dot, 0.1, 0.5, joints, rates, 0.02)
    assert rolled == pytest.approx([0.2 - 0.02 * (0.1 + 0.7 - 1.4), -0.3,
                                    -0.2 - 0.02 * (0.1 + 0.8 - 1.5), -0.3])
    assert rolled_dot == pytest.approx([-0.02 * (0.5 + 3.0), 0.0, -0.02 * (0.5 + 7.0), 0.0])


def test_feet_at_rest_needs_both_pairs_still():
    assert feet_at_rest([0.06, 0.07, 0.0, -0.01], 0.1)
    assert not feet_at_rest([0.0, 0.0, 0.0, 0.11], 0.1)
    assert not feet_at_rest([0.08, 0.07, 0.0, 0.0], 0.1)
