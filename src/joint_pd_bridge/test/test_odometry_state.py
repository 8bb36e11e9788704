"""The ground-truth odometry state source: no sample means no state; a pitched, moving sample
gives the planar q and v (pitch about +y, nose down; world velocities from the trunk-frame
twist); joints from the LowState; contacts from the foot forces."""

import math

import numpy as np
import pytest

from a1_robot.lowlevel import LowState
from joint_pd_bridge.odometry_state import CONTACT_FORCE_N, OdometryStateSource
from joint_pd_bridge.planar_state import StateError


def about_y(angle_rad: float) -> np.ndarray:
    return np.array([math.cos(angle_rad / 2), 0.0, math.sin(angle_rad / 2), 0.0])


def about_z(angle_rad: float) -> np.ndarray:
    return np.array([math.cos(angle_rad / 2), 0.0, 0.0, math.sin(angle_rad / 2)])


def low_state(foot_force=(0, 0, 0, 0)) -> LowState:
    state = LowState()
    # SDK order FR, FL, RR, RL x (hip, thigh, calf); left and right differ so the mean shows
    state.q[:12] = [0.01, 0.7, -1.5, -0.01, 0.9, -1.7, 0.02, 0.6, -1.4, -0.02, 1.0, -1.8]
    state.dq[:12] = [0.0, 1.0, -2.0, 0.0, 3.0, -4.0, 0.0, 5.0, -6.0, 0.0, 7.0, -8.0]
    state.foot_force[:] = foot_force
    return state


def test_no_sample_yet_is_a_state_error():
    with pytest.raises(StateError, match="no ground-truth odometry"):
        OdometryStateSource().read(low_state())


def test_a_level_still_sample_gives_the_position_and_the_lowstate_joints():
    source = OdometryStateSource()
    source.set_odometry([1.2, 0.03, 0.31], [1.0, 0.0, 0.0, 0.0], np.zeros(3), np.zeros(3))
    state = source.read(low_state())
    np.testing.assert_allclose(state.q, [1.2, 0.31, 0.0, 0.8, -1.6, 0.8, -1.6], atol=1e-12)
    np.testing.assert_allclose(state.v, [0.0, 0.0, 0.0, 2.0, -3.0, 6.0, -7.0], atol=1e-12)
    assert state.lateral.y_m == pytest.approx(0.03)
    assert state.lateral.yaw_rad == pytest.approx(0.0)


def test_a_pitched_moving_sample_gives_world_velocities_and_nose_down_pitch():
    pitch = 0.3  # about +y: nose down
    source = OdometryStateSource()
    source.set_odometry([0.5, 0.0, 0.28], about_y(pitch), linear_body_m_s=[2.0, 0.0, 0.5],
                        angular_body_rad_s=[0.0, -1.5, 0.0])
    state = source.read(low_state())
    assert state.q[2] == pytest.approx(pitch)
    # body x (forward, nose down) points to (cos p, 0, -sin p) in the world; body z to (sin, 0, cos)
    vx = 2.0 * math.cos(pitch) + 0.5 * math.sin(pitch)
    vz = -2.0 * math.sin(pitch) + 0.5 * math.cos(pitch)
    np.testing.assert_allclose(state.v[:3], [vx, vz, -1.5], atol=1e-12)
    np.testing.assert_allclose(state.q[:2], [0.5, 0.28])


def test_a_yawed_sample_keeps_the_lateral_state_in_the_world_frame():
    yaw = 0.2
    source = OdometryStateSource()
    source.set_odometry([0.0, -0.04, 0.3], about_z(yaw), [1.0, 0.0, 0.0], [0.0, 0.0, 0.7])
    state = source.read(low_state())
    assert state.q[2] == pytest.approx(0.0, abs=1e-12)
    assert state.v[0] == pytest.approx(math.cos(yaw))  # the forward share of the body velocity
    assert state.lateral.y_m == pytest.approx(-0.04)
    assert state.lateral.yaw_rad == pytest.approx(yaw)
    assert state.lateral.yaw_rate_rad_s == pytest.approx(0.7)


def test_contacts_are_foot_forces_at_or_above_the_threshold():
    assert CONTACT_FORCE_N == 5.0
    source = OdometryStateSource()
    source.set_odometry(np.zeros(3), [1.0, 0.0, 0.0, 0.0], np.zeros(3), np.zeros(3))
    state = source.read(low_state(foot_force=(0, 4, 5, 120)))
    np.testing.assert_array_equal(state.foot_contact, [False, False, True, True])
    np.testing.assert_array_equal(state.pair_contact_any, [False, True])


def test_the_contact_threshold_is_a_parameter():
    source = OdometryStateSource(contact_force_n=50.0)
    source.set_odometry(np.zeros(3), [1.0, 0.0, 0.0, 0.0], np.zeros(3), np.zeros(3))
    state = source.read(low_state(foot_force=(49, 50, 10, 200)))
    np.testing.assert_array_equal(state.foot_contact, [False, True, False, True])


def test_the_newest_sample_wins():
    source = OdometryStateSource()
    source.set_odometry([1.0, 0.0, 0.3], [1.0, 0.0, 0.0, 0.0], np.zeros(3), np.zeros(3))
    source.set_odometry([2.0, 0.0, 0.3], [1.0, 0.0, 0.0, 0.0], np.zeros(3), np.zeros(3))
    assert source.read(low_state()).q[0] == 2.0


@pytest.mark.parametrize("field", ["position", "linear", "angular"])
def test_a_non_finite_sample_is_a_state_error(field):
    values = {"position": [0.0, 0.0, 0.3], "linear": [0.0, 0.0, 0.0], "angular": [0.0, 0.0, 0.0]}
    values[field] = [np.nan, 0.0, 0.0] if field != "position" else [0.0, np.nan, 0.3]
    source = OdometryStateSource()
    source.set_odometry(values["position"], [1.0, 0.0, 0.0, 0.0], values["linear"],
                        values["angular"])
    with pytest.raises(StateError):
        source.read(low_state())
