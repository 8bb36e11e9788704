"""The jumping controller's laws: mapping to SDK motors, eq. (10) sign and Jacobian, eq. (8)
composition, the lateral stabilizer's signs, and the refusal of non-finite commands."""

import numpy as np
import pytest

from a1_robot.joint_order import SDK_JOINT_NAMES
from a1_robot.planar_model import PlanarModel
from joint_pd_bridge.control_laws import (
    ControlLawError,
    cartesian_pd_torques,
    contact_feedforward,
    lowcmd_from_pairs,
    pairs_to_sdk,
    yaw_differential_nm,
    yaw_differential_torques,
)

# A mid-flight-like configuration: trunk pitched, legs bent differently front and rear.
Q = np.array([0.1, 0.35, 0.1, 0.5, -1.3, 0.9, -1.5])
KP = np.array([500.0, 500.0])
KD = np.array([10.0, 10.0])


@pytest.fixture(scope="module")
def model():
    return PlanarModel()


def test_pairs_map_to_both_legs_of_their_pair_and_hips_get_their_value():
    out = pairs_to_sdk(np.array([1.0, 2.0, 3.0, 4.0]), hip_value=-7.0)
    values = dict(zip(SDK_JOINT_NAMES, out, strict=True))
    for leg in ("FR", "FL"):
        assert (values[f"{leg}_thigh_joint"], values[f"{leg}_calf_joint"]) == (1.0, 2.0)
    for leg in ("RR", "RL"):
        assert (values[f"{leg}_thigh_joint"], values[f"{leg}_calf_joint"]) == (3.0, 4.0)
    assert all(values[f"{leg}_hip_joint"] == -7.0 for leg in ("FR", "FL", "RR", "RL"))


def test_cartesian_pd_is_zero_on_target(model):
    target = model.foot_positions(Q)
    tau = cartesian_pd_torques(model, Q, np.zeros(7), target, np.zeros((2, 2)), KP, KD)
    np.testing.assert_allclose(tau, 0.0, atol=1e-12)


@pytest.mark.parametrize("axis", [0, 1])
@pytest.mark.parametrize("pair", [0, 1])
def test_cartesian_pd_moves_the_foot_toward_its_target(model, pair, axis):
    # A foot short of its target gets joint torques whose (gradient) step brings it closer.
    target = model.foot_positions(Q)
    target[pair, axis] += 0.03
    tau = cartesian_pd_torques(model, Q, np.zeros(7), target, np.zeros((2, 2)), KP, KD)
    step = Q.copy()
    step[3:] += 1e-4 * tau
    before = np.linalg.norm(model.foot_positions(Q)[pair] - target[pair])
    after = np.linalg.norm(model.foot_positions(step)[pair] - target[pair])
    assert after < before


def test_cartesian_pd_is_the_transposed_jacobian_of_the_pd_force(model):
    # J from finite differences of the foot positions, independent of foot_jacobians().
    rng = np.random.default_rng(3)
    target = model.foot_positions(Q) + rng.normal(0.0, 0.02, (2, 2))
    v = rng.normal(0.0, 1.0, 7)
    target_velocity = rng.normal(0.0, 0.5, (2, 2))
    force = KP * (target - model.foot_positions(Q)) + KD * (
        target_velocity - model.foot_velocities(Q, v))
    expected = np.empty(4)
    for pair, columns in enumerate(((3, 4), (5, 6))):
        jacobian = np.empty((2, 2))
        for k, column in enumerate(columns):
            dq = np.zeros(7)
            dq[column] = 1e-6
            jacobian[:, k] = (model.foot_positions(Q + dq)[pair]
                              - model.foot_positions(Q - dq)[pair]) / 2e-6
        expected[2 * pair : 2 * pair + 2] = jacobian.T @ force[pair]
    tau = cartesian_pd_torques(model, Q, v, target, target_velocity, KP, KD)
    np.testing.assert_allclose(tau, expected, rtol=1e-6, atol=1e-8)


def test_cartesian_pd_refuses_a_nan_target(model):
    target = model.foot_positions(Q)
    target[0, 0] = np.nan
    with pytest.raises(ControlLawError, match="foot_target_m"):
        cartesian_pd_torques(model, Q, np.zeros(7), target, np.zeros((2, 2)), KP, KD)


def test_feedforward_is_tau_d_plus_the_clipped_correction():
    tau_d = np.array([1.0, -2.0, 3.0, -4.0])
    np.testing.assert_array_equal(contact_feedforward(tau_d, None, 5.0), tau_d)
    delta = np.array([0.5, -20.0, 20.0, 0.0])
    np.testing.assert_array_equal(contact_feedforward(tau_d, delta, 5.0),
                                  [1.5, -7.0, 8.0, -4.0])


def test_feedforward_refuses_a_nan_correction():
    with pytest.raises(ControlLawError, match="delta_tau_nm"):
        contact_feedforward(np.zeros(4), np.array([0.0, np.nan, 0.0, 0.0]), 5.0)


def test_lowcmd_carries_targets_gains_and_feedforward_with_hips_held_at_zero():
    cmd = lowcmd_from_pairs(np.array([0.1, -1.0, 0.2, -1.1]), np.array([1.0, 2.0, 3.0, 4.0]),
                            np.full(4, 100.0), np.full(4, 2.0), np.array([5.0, 6.0, 7.0, 8.0]),
                            hip_kp_nm_per_rad=40.0, hip_kd_nm_s_per_rad=1.0,
                            torque_limit_nm=33.5, extra_tau_sdk_nm=np.arange(12.0))
    hips = [0, 3, 6, 9]
    np.testing.assert_array_equal(cmd.q[hips], 0.0)
    np.testing.assert_array_equal(cmd.kp[hips], 40.0)
    np.testing.assert_array_equal(cmd.kd[hips], 1.0)
    np.testing.assert_array_equal(cmd.tau[hips], np.arange(12.0)[hips])
    assert cmd.q[1] == 0.1 and cmd.q[8] == -1.1  # FR thigh, RR calf
    assert cmd.tau[4] == 5.0 + 4.0 and cmd.tau[11] == 8.0 + 11.0  # FL thigh, RL calf + extra
    np.testing.assert_array_equal(cmd.kp[12:], 0.0)  # unused slots keep the no-torque default


@pytest.mark.parametrize("field", ["q_des", "dq_des", "kp", "kd", "tau_nm"])
def test_lowcmd_refuses_non_finite_values(field):
    values = {name: np.zeros(4) for name in ("q_des", "dq_des", "kp", "kd", "tau_nm")}
    values[field] = np.array([0.0, np.inf, 0.0, 0.0])
    with pytest.raises(ControlLawError, match=field):
        lowcmd_from_pairs(values["q_des"], values["dq_des"], values["kp"], values["kd"],
                          values["tau_nm"], 10.0, 1.0, 33.5)


def test_lowcmd_clips_every_feedforward_to_the_motor_limit():
    # Neither the motors nor the SDK limit tau: a feed-forward beyond 33.5 N m must not leave.
    cmd = lowcmd_from_pairs(np.zeros(4), np.zeros(4), np.zeros(4), np.zeros(4),
                            np.array([40.0, -50.0, 33.0, -20.0]), 0.0, 0.0, 33.5,
                            extra_tau_sdk_nm=np.full(12, 5.0))
    assert cmd.tau[1] == 33.5 and cmd.tau[2] == -33.5  # FR thigh 45 -> 33.5, calf -45 -> -33.5
    assert cmd.tau[7] == 33.5 and cmd.tau[8] == -15.0  # RR thigh 38 -> 33.5, calf -15 kept
    assert cmd.tau[0] == 5.0  # hips: the extra alone
    with pytest.raises(ControlLawError, match="torque_limit_nm"):
        lowcmd_from_pairs(np.zeros(4), np.zeros(4), np.zeros(4), np.zeros(4), np.zeros(4),
                          0.0, 0.0, 0.0)


def test_yaw_differential_turns_back_toward_the_course_line():
    gains = dict(yaw_kp_nm_per_rad=10.0, yaw_kd_nm_s_per_rad=8.0, lateral_to_yaw_rad_per_m=0.5,
                 max_yaw_target_rad=0.15, max_differential_nm=6.0)
    assert yaw_differential_nm(0.0, 0.1, 0.0, **gains) < 0.0  # turned left: push it right
    assert yaw_differential_nm(0.0, 0.0, 0.2, **gains) < 0.0  # turning left: brake
    assert yaw_differential_nm(-0.1, 0.0, 0.0, **gains) > 0.0  # drifted right: head left
    assert yaw_differential_nm(0.0, -5.0, 0.0, **gains) == 6.0  # clipped
    with pytest.raises(ControlLawError):
        yaw_differential_nm(np.nan, 0.0, 0.0, **gains)


def test_yaw_differential_goes_on_the_thighs_of_contact_pairs_only():
    out = dict(zip(SDK_JOINT_NAMES, yaw_differential_torques(np.array([False, True]), 2.0),
                   strict=True))
    assert out["RR_thigh_joint"] == 2.0 and out["RL_thigh_joint"] == -2.0
    assert sum(abs(v) for v in out.values()) == 4.0
